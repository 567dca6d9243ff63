#include "analysis/study.h"

#include <fmt/format.h>
#include <google/protobuf/descriptor.h>
#include <google/protobuf/text_format.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <tuple>

#include "analysis/analysis.h"
#include "triax/v1/finite.h"

namespace triax::analysis {
namespace {

constexpr double kKpa = 1e3;  // Pa per kPa: tables show stresses in kPa
constexpr int kDefaultCurvePoints = 200;
constexpr double kDefaultSplitPa = 40e3;
// A job whose e still changes faster than this per unit eps_ax in its critical window
// (0.01 over the default window of 0.2) has not reached a critical state there.
constexpr double kCriticalSlopeMax = 0.05;

// ---------------------------------------------------------------- report building

// How a reader writes the quantity of a column (axis labels, legends); "" for the name.
std::string Symbol(const std::string& name) {
  static const std::map<std::string, std::string> kSymbols = {
      {"p_c", "P_c"},
      {"phi_comp", "φ_comp"},
      {"e0", "e_0"},
      {"p_crit", "p_crit"},
      {"log10_p_crit", "log₁₀(p_crit / 1 kPa)"},
      {"e_wor_crit", "e_WOR,crit"},
      {"eps_ax", "ε_ax"},
      {"q", "q"},
      {"eps_v", "ε_V (contraction > 0)"},
      {"rattler_fraction", "rattlers / N"},
      {"rattler_fraction_crit", "rattlers / N in the critical window"},
      {"z_crit", "Z_crit"},
      {"z_m_crit", "Z_m,crit"},
      {"n", "N"},
      {"q_rms", "Eq. 4 RMS error of q"},
      {"eps_v_rms", "Eq. 4 RMS error of ε_V"},
      {"wall_time", "wall time T_c"},
      {"dt_factor", "Δt / Δt_crit"},
      {"source", "source"},
  };
  auto it = kSymbols.find(name);
  return it == kSymbols.end() ? "" : it->second;
}

void AddColumn(v1::AnalysisTable* t, const std::string& name, const std::string& unit,
               const std::string& description) {
  auto* c = t->add_columns();
  c->set_name(name);
  c->set_unit(unit);
  c->set_description(description);
  c->set_symbol(Symbol(name));
}

// The identity columns most per-job tables start with (filled by RowWriter::Job).
void AddJobColumns(v1::AnalysisTable* t) {
  AddColumn(t, "job", "", "job id");
  AddColumn(t, "p_c", "kPa", "confining pressure P_c");
  AddColumn(t, "phi_comp", "deg", "particle friction at the end of compaction");
}

v1::AnalysisTable* AddTable(v1::AnalysisReport* r, const std::string& name,
                            const std::string& title) {
  auto* t = r->add_tables();
  t->set_name(name);
  t->set_title(title);
  return t;
}

// Appends cells to one row.
class RowWriter {
 public:
  explicit RowWriter(v1::AnalysisTable* t) : row_(t->add_rows()) {}
  // Appends to an existing row.
  RowWriter(v1::AnalysisTable* t, int row) : row_(t->mutable_rows(row)) {}
  RowWriter& Num(double v) {
    if (std::isfinite(v))
      row_->add_cells()->set_number(v);
    else
      row_->add_cells();  // missing: no NaN leaves the analyses
    return *this;
  }
  RowWriter& Num(std::optional<double> v) { return v ? Num(*v) : Missing(); }
  RowWriter& Text(const std::string& s) {
    row_->add_cells()->set_text(s);
    return *this;
  }
  RowWriter& Missing() {
    row_->add_cells();
    return *this;
  }
  // The cells of AddJobColumns: job id, P_c [kPa], phi_comp [deg].
  RowWriter& Job(const v1::Job& job) {
    return Text(job.id())
        .Num(job.spec().confining_pressure_pa() / kKpa)
        .Num(job.result().compaction_friction_deg());
  }

 private:
  v1::AnalysisRow* row_;
};

v1::AnalysisChart* AddChart(v1::AnalysisReport* r, const std::string& name,
                            const std::string& title, const std::string& table,
                            const std::string& x, std::vector<std::string> ys,
                            v1::ChartStyle style) {
  auto* c = r->add_charts();
  c->set_name(name);
  c->set_title(title);
  c->set_table(table);
  c->set_x_column(x);
  for (auto& y : ys) c->add_y_columns(std::move(y));
  c->set_style(style);
  return c;
}

v1::AnalysisFit* AddFit(v1::AnalysisReport* r, const std::string& name, const std::string& table,
                        const std::string& x, const std::string& y, const std::vector<double>& xs,
                        const std::vector<double>& ys) {
  auto* f = r->add_fits();
  f->set_name(name);
  f->set_table(table);
  f->set_x_column(x);
  f->set_y_column(y);
  f->set_n(static_cast<int32_t>(xs.size()));
  if (!xs.empty()) {
    f->set_x_min(*std::min_element(xs.begin(), xs.end()));
    f->set_x_max(*std::max_element(xs.begin(), xs.end()));
  }
  Result<LinearFit> lf = FitLine(xs, ys);
  if (lf.ok()) {
    f->set_ok(true);
    f->set_slope(lf->slope);
    f->set_intercept(lf->intercept);
    f->set_r2(lf->r2);
    f->set_slope_se(lf->slope_se);
  }
  return f;
}

std::string StateText(const v1::Job& j) {
  std::string s = v1::JobState_Name(j.state());
  if (s.rfind("JOB_STATE_", 0) == 0) s = s.substr(10);
  if (j.state() == v1::JOB_STATE_FAILED) {
    std::string r = v1::FailureReason_Name(j.failure_reason());
    if (r.rfind("FAILURE_REASON_", 0) == 0) r = r.substr(15);
    s += " (" + r + ")";
  }
  return s;
}

std::string ReasonText(v1::FailureReason reason) {
  std::string r = v1::FailureReason_Name(reason);
  return r.rfind("FAILURE_REASON_", 0) == 0 ? r.substr(15) : r;
}

// Splits the campaign into the jobs an analysis uses and a note on the others.
std::vector<const StudyJob*> Usable(const std::vector<StudyJob>& jobs, v1::AnalysisReport* r,
                                    bool take_failed = false) {
  std::vector<const StudyJob*> use;
  std::vector<std::string> left;
  for (const StudyJob& j : jobs) {
    const auto st = j.job.state();
    // A COMPLETED job's result is its data: one that is not finite (a forged or corrupt row;
    // the engine never emits one) would turn a fit or a chart into NaN.
    const std::string non_finite =
        st == v1::JOB_STATE_COMPLETED ? v1::FirstNonFiniteField(j.job.result()) : "";
    if (!non_finite.empty())
      left.push_back(j.job.id() + " COMPLETED with a non-finite result." + non_finite);
    else if (st == v1::JOB_STATE_COMPLETED || (take_failed && st == v1::JOB_STATE_FAILED))
      use.push_back(&j);
    else
      left.push_back(j.job.id() + " " + StateText(j.job));
  }
  if (!left.empty()) {
    std::string list;
    for (size_t i = 0; i < left.size() && i < 10; ++i) {
      if (i) list += ", ";
      list += left[i];
    }
    if (left.size() > 10) list += fmt::format(", and {} more", left.size() - 10);
    r->add_notes(fmt::format("{} of {} jobs left out ({}): {}", left.size(), jobs.size(),
                             take_failed ? "not finished or cancelled" : "not completed", list));
  }
  if (use.empty()) r->add_notes("no job to analyse yet");
  return use;
}

// The shear curve of one quantity, eps ascending (samples of other phases skipped).
Curve ShearCurve(const StudyJob& j, double (*value)(const v1::Sample&)) {
  Curve c;
  for (const v1::Sample& s : j.samples) {
    if (s.phase() != v1::PHASE_SHEAR) continue;
    c.eps.push_back(s.eps_ax());
    c.value.push_back(value(s));
  }
  return c;
}

double SampleQ(const v1::Sample& s) { return s.q_pa(); }
double SampleEpsV(const v1::Sample& s) { return s.eps_v(); }

// The Eq. 4 grid for a reference job.
struct Grid {
  double step = 0.0;
  double eps_max = 0.0;
};

Grid GridFor(const v1::AnalyzeRequest& req, const v1::Job& ref) {
  Grid g;
  g.step = req.grid_step() > 0 ? req.grid_step() : ref.spec().sampling().strain_interval();
  if (!(g.step > 0)) g.step = 0.002;
  g.eps_max = req.grid_eps_max() > 0 ? req.grid_eps_max() : ref.spec().shear().stop_strain();
  if (!(g.eps_max > 0)) g.eps_max = 0.8;
  return g;
}

// Eq. 4 of a job's q [Pa] and eps_V curves against the reference's; nullopt where the
// curves share no grid point (or a curve is empty).
struct CurveErrors {
  std::optional<double> q_pa;
  std::optional<double> eps_v;
};

CurveErrors CurveRms(const StudyJob& j, const StudyJob& ref, const Grid& g) {
  CurveErrors e;
  Result<double> q = RmsError(ShearCurve(j, SampleQ), ShearCurve(ref, SampleQ), g.step, g.eps_max);
  if (q.ok()) e.q_pa = *q;
  Result<double> v =
      RmsError(ShearCurve(j, SampleEpsV), ShearCurve(ref, SampleEpsV), g.step, g.eps_max);
  if (v.ok()) e.eps_v = *v;
  return e;
}

// The reference job: `id` if given (InvalidArgument if not in the campaign,
// FailedPrecondition if not COMPLETED), else `pick` over the completed jobs.
template <typename Pick>
Result<const StudyJob*> Reference(const std::vector<StudyJob>& jobs, const std::string& id,
                                  Pick pick) {
  if (!id.empty()) {
    for (const StudyJob& j : jobs) {
      if (j.job.id() != id) continue;
      if (j.job.state() != v1::JOB_STATE_COMPLETED)
        return Status::FailedPrecondition(
            fmt::format("reference_job_id: job {} is {}, not COMPLETED", id, StateText(j.job)));
      if (std::string f = v1::FirstNonFiniteField(j.job.result()); !f.empty())
        return Status::FailedPrecondition(fmt::format(
            "reference_job_id: job {} has a non-finite result ({}): it cannot be a reference", id,
            f));
      return &j;
    }
    return Status::InvalidField("reference_job_id",
                                fmt::format("job {} is not in this campaign", id));
  }
  const StudyJob* ref = pick();
  if (!ref)
    return Status::FailedPrecondition(
        "reference: the campaign has no completed job to compare with");
  if (std::string f = v1::FirstNonFiniteField(ref->job.result()); !f.empty())
    return Status::FailedPrecondition(
        fmt::format("reference: job {} has a non-finite result ({}): it cannot be a reference",
                    ref->job.id(), f));
  return ref;
}

// ---------------------------------------------------------------- compaction (figure 5)

Result<v1::AnalysisReport> Compaction(const v1::AnalyzeRequest&, const std::vector<StudyJob>& jobs,
                                      v1::AnalysisReport r) {
  r.set_title("initial void ratio e_0 against phi_comp per P_c (the study's figure 5, Table 2)");
  auto use = Usable(jobs, &r);
  auto* t = AddTable(&r, "e0", "e_0 of each completed job, and the study's Table 2 ends");
  AddJobColumns(t);
  AddColumn(t, "e0", "-", "void ratio at the end of compaction");
  AddColumn(t, "source", "", "triax, or the study's Table 2 (its e_0 at phi_comp 0.01 and 27 deg)");
  AddColumn(t, "compaction_steps", "-", "steps of the compaction phase");
  AddColumn(t, "compaction_wall", "s",
            "wall time of the compaction phase (on the job's threads, beside whatever else ran)");
  std::map<double, std::pair<double, double>> range;  // P_c [Pa] -> (e0 min, e0 max)
  std::map<double, int> count;
  for (const StudyJob* j : use) {
    const auto& res = j->job.result();
    RowWriter(t)
        .Job(j->job)
        .Num(res.e0())
        .Text("triax")
        .Num(static_cast<double>(res.compaction().steps()))
        .Num(res.compaction().wall_time_s());
    const double pc = j->job.spec().confining_pressure_pa();
    auto [it, fresh] = range.try_emplace(pc, res.e0(), res.e0());
    if (!fresh) {
      it->second.first = std::min(it->second.first, res.e0());
      it->second.second = std::max(it->second.second, res.e0());
    }
    ++count[pc];
  }
  auto* t2 = AddTable(&r, "table2", "e_0 range per P_c, beside the study's Table 2");
  AddColumn(t2, "p_c", "kPa", "confining pressure P_c");
  AddColumn(t2, "jobs", "-", "completed jobs at this P_c");
  AddColumn(t2, "e0_min", "-", "smallest e_0 here");
  AddColumn(t2, "e0_max", "-", "largest e_0 here");
  AddColumn(t2, "study_e0_min", "-", "the study's e_0^min (Table 2; N = 7500)");
  AddColumn(t2, "study_e0_max", "-", "the study's e_0^max (Table 2; N = 7500)");
  AddColumn(t2, "diff_e0_min", "-", "e0_min - study_e0_min");
  AddColumn(t2, "diff_e0_max", "-", "e0_max - study_e0_max");
  for (const auto& [pc, mm] : range) {
    std::optional<double> smin, smax, dmin, dmax;
    for (const Table2Row& s : StudyTable2()) {
      if (std::abs(s.confining_pressure_pa - pc) <= 0.01 * pc) {
        smin = s.e0_min;
        smax = s.e0_max;
        dmin = mm.first - s.e0_min;
        dmax = mm.second - s.e0_max;
        // The study's two ends, drawn dashed in the P_c's colour beside triax's points.
        for (const auto& [phi, e0] : {std::pair{0.01, s.e0_min}, std::pair{27.0, s.e0_max}})
          RowWriter(t)
              .Text("Table 2")
              .Num(pc / kKpa)
              .Num(phi)
              .Num(e0)
              .Text("study (Table 2)")
              .Num(std::nullopt)
              .Num(std::nullopt);
      }
    }
    RowWriter(t2)
        .Num(pc / kKpa)
        .Num(static_cast<double>(count[pc]))
        .Num(mm.first)
        .Num(mm.second)
        .Num(smin)
        .Num(smax)
        .Num(dmin)
        .Num(dmax);
  }
  auto* c = AddChart(&r, "e0_vs_phi_comp", "initial void ratio against φ_comp (figure 5)", "e0",
                     "phi_comp", {"e0"}, v1::CHART_STYLE_LINES_POINTS);
  c->set_series_column("p_c");
  c->set_dash_column("source");
  return r;
}

// ---------------------------------------------------------------- csl (figure 6)

// A shear sample inside the job's critical window (spec.shear.critical_strain_min..max).
bool InCriticalWindow(const StudyJob& j, const v1::Sample& s) {
  const auto& h = j.job.spec().shear();
  return s.phase() == v1::PHASE_SHEAR && s.eps_ax() >= h.critical_strain_min() - 1e-12 &&
         s.eps_ax() <= h.critical_strain_max() + 1e-9;
}

// A line through the jobs of one P_c fits their scatter, not a trend across pressures: with
// fewer than 2 distinct P_c (and at least 2 points) the fit is cleared to ok = false, keeping
// its name, columns, n and x range, with a note.
void RefuseSinglePressure(size_t distinct_pcs, v1::AnalysisReport* r, v1::AnalysisFit* fit) {
  if (distinct_pcs >= 2 || fit->n() < 2) return;
  r->add_notes(fmt::format("{}: {} points but a single P_c, not fitted", fit->name(), fit->n()));
  v1::AnalysisFit kept;
  kept.set_name(fit->name());
  kept.set_table(fit->table());
  kept.set_x_column(fit->x_column());
  kept.set_y_column(fit->y_column());
  kept.set_n(fit->n());
  kept.set_x_min(fit->x_min());
  kept.set_x_max(fit->x_max());
  *fit = kept;
}

// Least-squares slope against eps_ax of `y` over the job's shear samples inside its critical
// window (InCriticalWindow); nullopt for fewer than 3 samples there.
std::optional<double> WindowSlope(const StudyJob& j, double (*y)(const v1::Sample&)) {
  std::vector<double> xs, ys;
  for (const v1::Sample& x : j.samples) {
    if (!InCriticalWindow(j, x)) continue;
    xs.push_back(x.eps_ax());
    ys.push_back(y(x));
  }
  if (xs.size() < 3) return std::nullopt;
  auto fit = FitLine(xs, ys);
  if (!fit.ok()) return std::nullopt;
  return fit->slope;
}

Result<v1::AnalysisReport> Csl(const v1::AnalyzeRequest& req, const std::vector<StudyJob>& jobs,
                               v1::AnalysisReport r) {
  const double split = req.split_pressure_pa() > 0 ? req.split_pressure_pa() : kDefaultSplitPa;
  r.set_title("critical state lines with e and e_WOR (the study's figure 6)");
  auto use = Usable(jobs, &r);
  auto* t = AddTable(&r, "critical_points", "critical state of each completed job");
  AddJobColumns(t);
  AddColumn(t, "p_crit", "kPa", "critical mean stress (mean over the critical window)");
  AddColumn(t, "log10_p_crit", "-", "log10(p_crit / 1 kPa)");
  AddColumn(t, "q_crit", "kPa", "critical deviatoric stress");
  AddColumn(t, "e_crit", "-", "critical void ratio");
  AddColumn(t, "e_wor_crit", "-", "critical void ratio without rattlers (Eq. 5)");
  AddColumn(t, "de_deps_crit", "-",
            "slope of e against eps_ax over the critical window (0 at a critical state; > 0 "
            "still dilating)");
  AddColumn(t, "dq_deps_crit", "-",
            "slope of q against eps_ax over the critical window, over q_crit (0 at a "
            "critical state; < 0 still softening)");
  std::vector<CriticalPoint> pts;
  int no_p = 0;
  std::vector<std::string> not_critical;
  for (const StudyJob* j : use) {
    const auto& res = j->job.result();
    const double p = res.p_crit_pa();
    const std::optional<double> de = WindowSlope(*j, [](const v1::Sample& x) { return x.e(); });
    std::optional<double> dq = WindowSlope(*j, [](const v1::Sample& x) { return x.q_pa(); });
    if (dq && res.q_crit_pa() > 0)
      *dq /= res.q_crit_pa();
    else
      dq.reset();
    if (de && std::abs(*de) > kCriticalSlopeMax) {
      not_critical.push_back(fmt::format("{} (P_c {:g} kPa, phi_comp {:g} deg: de/deps_ax {:+.3f})",
                                         j->job.id(), j->job.spec().confining_pressure_pa() / kKpa,
                                         res.compaction_friction_deg(), *de));
    }
    RowWriter(t)
        .Job(j->job)
        .Num(p / kKpa)
        .Num(p > 0 ? std::optional<double>(std::log10(p / kKpa)) : std::nullopt)
        .Num(res.q_crit_pa() / kKpa)
        .Num(res.e_crit())
        .Num(res.e_wor_crit())
        .Num(de)
        .Num(dq);
    if (p > 0)
      pts.push_back({j->job.spec().confining_pressure_pa(), p, res.e_crit(), res.e_wor_crit()});
    else
      ++no_p;
  }
  if (!not_critical.empty()) {
    std::string list;
    for (const auto& x : not_critical) list += (list.empty() ? "" : ", ") + x;
    r.add_notes(fmt::format(
        "{} of {} jobs have not reached a critical state in their critical window (|de/deps_ax| "
        "> {:g}: e still moves by more than {:g} over a window of 0.2): {}",
        not_critical.size(), use.size(), kCriticalSlopeMax, 0.2 * kCriticalSlopeMax, list));
  }
  if (no_p > 0)
    r.add_notes(
        fmt::format("{} completed jobs have no critical p (p_crit <= 0: the shear "
                    "ended before the critical window) and are not fitted",
                    no_p));
  // The four fits of FitCsl, with their x ranges (the same membership rule as FitCsl).
  const std::vector<CslFit> fits = FitCsl(pts, split);
  std::vector<std::string> names;
  for (const CslFit& f : fits) {
    std::vector<double> xs, ys;
    std::set<double> pcs;
    const bool upper = f.range.find(">=") != std::string::npos;
    for (const CriticalPoint& p : pts) {
      if ((p.confining_pressure_pa >= split) != upper) continue;
      xs.push_back(std::log10(p.p_crit_pa / kKpa));
      ys.push_back(f.void_ratio == "e" ? p.e_crit : p.e_wor_crit);
      pcs.insert(p.confining_pressure_pa);
    }
    const std::string name = fmt::format("{}, {}", f.void_ratio, f.range);
    v1::AnalysisFit* fit = AddFit(&r, name, "critical_points", "log10_p_crit",
                                  f.void_ratio == "e" ? "e_crit" : "e_wor_crit", xs, ys);
    // A line through one P_c only fits the scatter of p_crit there, not a CSL: not fitted.
    RefuseSinglePressure(pcs.size(), &r, fit);
    names.push_back(name);
  }
  auto* c = AddChart(&r, "csl", "critical state lines (figure 6)", "critical_points",
                     "log10_p_crit", {"e_crit", "e_wor_crit"}, v1::CHART_STYLE_POINTS);
  c->set_y_label("critical void ratio e_crit, e_WOR,crit [-]");
  for (const auto& n : names) c->add_fits(n);
  // The study's figure 2: q and eps_V against eps_ax at one P_c (100 kPa when there is one,
  // else the P_c closest to it on a log scale), one curve per job, a colour per phi_comp.
  double fig2_pc = 0.0;
  for (const StudyJob* j : use) {
    const double pc = j->job.spec().confining_pressure_pa();
    if (fig2_pc <= 0 || std::abs(std::log(pc / 100e3)) < std::abs(std::log(fig2_pc / 100e3)))
      fig2_pc = pc;
  }
  auto* tq = AddTable(
      &r, "curves", fmt::format("q and eps_V through the shear at P_c = {:g} kPa", fig2_pc / kKpa));
  tq->set_bulk(true);
  AddJobColumns(tq);
  AddColumn(tq, "eps_ax", "-", "axial true strain");
  AddColumn(tq, "q", "kPa", "deviatoric stress");
  AddColumn(tq, "eps_v", "-", "volumetric true strain, contraction positive");
  const int max_points = req.max_curve_points() > 0 ? req.max_curve_points() : kDefaultCurvePoints;
  for (const StudyJob* j : use) {
    if (j->job.spec().confining_pressure_pa() != fig2_pc) continue;
    const size_t every =
        std::max<size_t>(1, (j->samples.size() + max_points - 1) / static_cast<size_t>(max_points));
    for (size_t i = 0; i < j->samples.size(); ++i) {
      if (i % every != 0 && i + 1 != j->samples.size()) continue;
      const v1::Sample& x = j->samples[i];
      RowWriter(tq).Job(j->job).Num(x.eps_ax()).Num(x.q_pa() / kKpa).Num(x.eps_v());
    }
  }
  for (const auto& [name, y, title] :
       {std::tuple{"q_vs_eps_ax", "q", "deviatoric stress through the shear (figure 2)"},
        std::tuple{"eps_v_vs_eps_ax", "eps_v", "volumetric strain through the shear (figure 2)"}}) {
    auto* cf = AddChart(&r, name, fmt::format("{}, P_c = {:g} kPa", title, fig2_pc / kKpa),
                        "curves", "eps_ax", {y}, v1::CHART_STYLE_LINES);
    cf->set_series_column("phi_comp");
    cf->set_curve_column("job");
  }
  // The study's finding, beside ours.
  std::string ours;
  for (const auto& f : r.fits()) {
    if (!f.ok()) continue;
    // "increasing" / "decreasing" only where the slope is over 2 standard errors from 0 (two
    // points have no standard error: their sign is all there is).
    const bool clear = std::abs(f.slope()) > 2 * f.slope_se();
    ours += fmt::format("{}{}: {:+.4f} +- {:.4f} per decade, R2 {:.3f}, n {} ({})",
                        ours.empty() ? "" : "; ", f.name(), f.slope(), f.slope_se(), f.r2(), f.n(),
                        !clear          ? "no clear trend"
                        : f.slope() > 0 ? "increasing"
                                        : "decreasing");
  }
  r.add_notes(fmt::format(
      "the study (N = 7500): with e the CSL increases for P_c < {0:g} kPa and decreases for "
      "P_c >= {0:g} kPa; with e_WOR it decreases on both sides. Here: {1}",
      split / kKpa, ours.empty() ? "no fit (fewer than 2 points per range)" : ours));
  return r;
}

// ---------------------------------------------------------------- rattlers (figures 7, 8)

Result<v1::AnalysisReport> Rattlers(const v1::AnalyzeRequest& req,
                                    const std::vector<StudyJob>& jobs, v1::AnalysisReport r) {
  const double split = req.split_pressure_pa() > 0 ? req.split_pressure_pa() : kDefaultSplitPa;
  const int max_points = req.max_curve_points() > 0 ? req.max_curve_points() : kDefaultCurvePoints;
  r.set_title(
      "rattlers against eps_ax (figure 7); Z_crit against the rattler proportion (figure 8)");
  auto use = Usable(jobs, &r);
  auto* t = AddTable(&r, "rattler_curves", "rattler proportion through the shear of each job");
  t->set_bulk(true);
  AddJobColumns(t);
  AddColumn(t, "eps_ax", "-", "axial true strain");
  AddColumn(t, "rattler_fraction", "-", "rattlers (0 or 1 contact) / N");
  auto* tc = AddTable(&r, "critical", "critical rattler proportion and coordination");
  AddJobColumns(tc);
  AddColumn(tc, "rattler_fraction_crit", "-", "mean rattlers / N over the critical window");
  AddColumn(tc, "z_crit", "-", "critical mean coordination number Z");
  AddColumn(tc, "z_m_crit", "-", "critical coordination number without rattlers Z_m");
  std::vector<double> fx, fy;
  std::set<double> fit_pcs;  // the P_c of the fit's points
  for (const StudyJob* j : use) {
    const auto& res = j->job.result();
    const double n = std::max(1, j->job.spec().num_clumps());
    std::vector<const v1::Sample*> shear;
    for (const v1::Sample& s : j->samples)
      if (s.phase() == v1::PHASE_SHEAR) shear.push_back(&s);
    const size_t every =
        std::max<size_t>(1, (shear.size() + max_points - 1) / static_cast<size_t>(max_points));
    for (size_t i = 0; i < shear.size(); ++i) {
      if (i % every != 0 && i + 1 != shear.size()) continue;
      RowWriter(t)
          .Job(j->job)
          .Num(shear[i]->eps_ax())
          .Num(static_cast<double>(shear[i]->rattlers()) / n);
    }
    RowWriter(tc)
        .Job(j->job)
        .Num(res.rattler_fraction_crit())
        .Num(res.z_crit())
        .Num(res.z_m_crit());
    if (j->job.spec().confining_pressure_pa() <= split) {
      fx.push_back(res.rattler_fraction_crit());
      fy.push_back(res.z_crit());
      fit_pcs.insert(j->job.spec().confining_pressure_pa());
    }
  }
  const std::string fit_name = fmt::format("z_crit, P_c <= {:g} kPa", split / kKpa);
  RefuseSinglePressure(fit_pcs.size(), &r,
                       AddFit(&r, fit_name, "critical", "rattler_fraction_crit", "z_crit", fx, fy));
  auto* c1 = AddChart(&r, "rattlers_vs_eps_ax", "rattler proportion through the shear (figure 7)",
                      "rattler_curves", "eps_ax", {"rattler_fraction"}, v1::CHART_STYLE_LINES);
  c1->set_series_column("p_c");
  c1->set_curve_column("job");
  c1->set_dash_column("phi_comp");
  auto* c2 =
      AddChart(&r, "z_vs_rattlers", "critical Z against the critical rattler proportion (figure 8)",
               "critical", "rattler_fraction_crit", {"z_crit"}, v1::CHART_STYLE_POINTS);
  c2->set_series_column("p_c");
  c2->set_dash_column("phi_comp");
  c2->add_fits(fit_name);
  r.add_notes(fmt::format(
      "the study: about 20% rattlers at low P_c; Z_crit decreases linearly with the rattler "
      "proportion for P_c <= 40 kPa. Curves are thinned to at most {} points per job",
      max_points));
  return r;
}

// ---------------------------------------------------------------- rve (figures 3, 4)
//
// Jobs are compared only with jobs of the same test: grouped by every spec field but N (and
// what a setting ignores: the seed, the labels, the thread count), each group against its
// own reference, the largest N (an N x P_c sweep: one group per P_c).

v1::JobSpec SettingSpec(const v1::JobSpec& in);
void DiffLeaves(const google::protobuf::Message& a, const google::protobuf::Message& ref,
                const std::string& prefix, std::vector<std::pair<std::string, std::string>>* out);

struct RveGroup {
  v1::JobSpec spec;  // SettingSpec without num_clumps
  std::vector<const StudyJob*> jobs;
  const StudyJob* ref = nullptr;
  std::string label;  // field=value of the fields that tell the groups apart; "all"
};

Result<v1::AnalysisReport> Rve(const v1::AnalyzeRequest& req, const std::vector<StudyJob>& jobs,
                               v1::AnalysisReport r) {
  r.set_title("RMS error of q and eps_V against the largest N (Eq. 4; figures 3 and 4)");
  auto use = Usable(jobs, &r);
  // An explicit reference (validated here) serves its own group; the others keep theirs.
  const StudyJob* chosen = nullptr;
  if (!req.reference_job_id().empty() || use.empty()) {
    auto ref = Reference(jobs, req.reference_job_id(), [] { return nullptr; });
    if (!ref.ok()) return ref.status();
    chosen = *ref;
  }
  auto group_spec = [](const v1::JobSpec& s) {
    v1::JobSpec g = SettingSpec(s);
    g.clear_num_clumps();
    return g;
  };
  std::vector<RveGroup> groups;
  std::map<std::string, size_t> at;
  for (const StudyJob* j : use) {
    v1::JobSpec g = group_spec(j->job.spec());
    auto [it, fresh] = at.try_emplace(g.SerializeAsString(), groups.size());
    if (fresh) {
      groups.emplace_back();
      groups.back().spec = std::move(g);
    }
    groups[it->second].jobs.push_back(j);
  }
  for (RveGroup& g : groups) {
    for (const StudyJob* j : g.jobs)
      if (j == chosen) g.ref = j;
    if (!g.ref)
      for (const StudyJob* j : g.jobs)
        if (!g.ref || j->job.spec().num_clumps() > g.ref->job.spec().num_clumps()) g.ref = j;
    std::stable_sort(g.jobs.begin(), g.jobs.end(), [](const StudyJob* a, const StudyJob* b) {
      return a->job.spec().num_clumps() < b->job.spec().num_clumps();
    });
  }
  // Labels: the fields in which a group differs from any other, with its values.
  for (RveGroup& g : groups) {
    std::vector<std::pair<std::string, std::string>> own;
    for (const RveGroup& o : groups) {
      if (&o == &g) continue;
      std::vector<std::pair<std::string, std::string>> d;
      DiffLeaves(g.spec, o.spec, "", &d);
      for (auto& kv : d)
        if (std::find(own.begin(), own.end(), kv) == own.end()) own.push_back(std::move(kv));
    }
    std::stable_sort(own.begin(), own.end());
    for (const auto& [path, value] : own)
      g.label += (g.label.empty() ? "" : ", ") + path + "=" + value;
    if (g.label.empty()) g.label = "all";
  }
  auto* t = AddTable(&r, "rve", "Eq. 4 errors and time cost per job, by N, per group");
  AddColumn(t, "job", "", "job id");
  AddColumn(t, "n", "-", "number of clumps N");
  AddColumn(t, "q_rms", "kPa", "Eq. 4 RMS error of q(eps_ax) against the group's reference");
  AddColumn(t, "eps_v_rms", "-", "Eq. 4 RMS error of eps_V(eps_ax) against the group's reference");
  AddColumn(t, "wall_time", "s", "time cost T_c: the job's wall time");
  AddColumn(t, "steps", "-", "time steps, both phases");
  AddColumn(t, "group", "",
            "the jobs compared with each other: every spec field equal but N and the seed "
            "(field=value of what differs between the groups)");
  AddColumn(t, "reference", "", "the group's reference job (its largest N)");
  int no_grid = 0;
  std::map<const StudyJob*, CurveErrors> against_ref;  // each job's errors, for rve_by_n too
  for (const RveGroup& g : groups) {
    const StudyJob& rj = *g.ref;
    const Grid grid = GridFor(req, rj.job);
    for (const StudyJob* j : g.jobs) {
      const CurveErrors e = CurveRms(*j, rj, grid);
      against_ref[j] = e;
      if (!e.q_pa || !e.eps_v) ++no_grid;
      RowWriter(t)
          .Text(j->job.id())
          .Num(static_cast<double>(j->job.spec().num_clumps()))
          .Num(e.q_pa ? std::optional<double>(*e.q_pa / kKpa) : std::nullopt)
          .Num(e.eps_v)
          .Num(j->job.result().wall_time_s())
          .Num(static_cast<double>(j->job.result().steps()))
          .Text(g.label)
          .Text(rj.job.id());
    }
    r.add_notes(fmt::format(
        "{}reference: job {} (N = {}); Eq. 4 on the grid eps_ax = k x {:g} up to {:g}, both "
        "curves interpolated linearly",
        groups.size() > 1 ? "group " + g.label + ": " : "", rj.job.id(), rj.job.spec().num_clumps(),
        grid.step, grid.eps_max));
  }
  if (groups.size() > 1)
    r.add_notes(fmt::format(
        "{} groups: jobs are compared only within a group (every spec field equal but "
        "num_clumps, seed, name, priority, campaign_id and numerics.threads), each with its own "
        "reference",
        groups.size()));
  if (no_grid > 0)
    r.add_notes(
        fmt::format("{} jobs share no grid point with the reference (no stored shear "
                    "curve): their errors are missing",
                    no_grid));
  // Per N: the seed mean and SD of the errors against the reference (the reference job
  // itself left out: its error is 0 by construction), the scatter between seeds at that N
  // (mean Eq. 4 RMS over pairs of its jobs), and the mean time cost.
  auto* tn = AddTable(&r, "rve_by_n",
                      "per N: errors against the reference over seeds, and "
                      "the scatter between seeds");
  AddColumn(tn, "group", "", "as in table rve");
  AddColumn(tn, "n", "-", "number of clumps N");
  AddColumn(tn, "measure", "",
            "'against the largest N' (seed mean and SD) or 'between seeds' (mean over pairs "
            "of jobs at this N)");
  AddColumn(tn, "jobs", "-", "jobs (seeds) at this N; pairs for 'between seeds'");
  AddColumn(tn, "q_rms", "kPa", "Eq. 4 RMS of q: mean");
  AddColumn(tn, "q_rms_sd", "kPa", "its seed standard deviation");
  AddColumn(tn, "eps_v_rms", "-", "Eq. 4 RMS of eps_V: mean");
  AddColumn(tn, "eps_v_rms_sd", "-", "its seed standard deviation");
  AddColumn(tn, "wall_time", "s", "mean wall time (rows 'against the largest N')");
  AddColumn(tn, "wall_time_sd", "s", "its standard deviation");
  const std::string kAgainst = "against the largest N", kBetween = "between seeds";
  for (const RveGroup& g : groups) {
    const Grid grid = GridFor(req, g.ref->job);
    std::map<int, std::vector<const StudyJob*>> by_n;
    for (const StudyJob* j : g.jobs) by_n[j->job.spec().num_clumps()].push_back(j);
    for (const auto& [n, js] : by_n) {
      std::vector<double> q, v, wall;
      for (const StudyJob* j : js) {
        wall.push_back(j->job.result().wall_time_s());
        if (j == g.ref) continue;
        const CurveErrors& e = against_ref.at(j);
        if (e.q_pa) q.push_back(*e.q_pa / kKpa);
        if (e.eps_v) v.push_back(*e.eps_v);
      }
      const SeedStats sq = MeanSd(q), sv = MeanSd(v), sw = MeanSd(wall);
      auto opt = [](const SeedStats& x, bool sd) {
        return x.n == 0 || (sd && x.n < 2) ? std::nullopt
                                           : std::optional<double>(sd ? x.sd : x.mean);
      };
      RowWriter(tn)
          .Text(g.label)
          .Num(static_cast<double>(n))
          .Text(kAgainst)
          .Num(static_cast<double>(js.size()))
          .Num(opt(sq, false))
          .Num(opt(sq, true))
          .Num(opt(sv, false))
          .Num(opt(sv, true))
          .Num(opt(sw, false))
          .Num(opt(sw, true));
      std::vector<double> pq, pv;
      for (size_t a = 0; a < js.size(); ++a)
        for (size_t b = a + 1; b < js.size(); ++b) {
          const CurveErrors e = CurveRms(*js[a], *js[b], grid);
          if (e.q_pa) pq.push_back(*e.q_pa / kKpa);
          if (e.eps_v) pv.push_back(*e.eps_v);
        }
      if (pq.empty() && pv.empty()) continue;
      const SeedStats bq = MeanSd(pq), bv = MeanSd(pv);
      RowWriter(tn)
          .Text(g.label)
          .Num(static_cast<double>(n))
          .Text(kBetween)
          .Num(static_cast<double>(std::max(pq.size(), pv.size())))
          .Num(opt(bq, false))
          .Missing()
          .Num(opt(bv, false))
          .Missing()
          .Missing()
          .Missing();
    }
  }
  for (auto [name, title, y, sd] :
       {std::tuple{"q_rms", "RMS error of q against N (figure 3; bars: seed SD)", "q_rms",
                   "q_rms_sd"},
        std::tuple{"eps_v_rms", "RMS error of ε_V against N (figure 3; bars: seed SD)", "eps_v_rms",
                   "eps_v_rms_sd"},
        std::tuple{"time_cost", "time cost against N (figure 4; bars: SD)", "wall_time",
                   "wall_time_sd"}}) {
    auto* c = AddChart(&r, name, title, "rve_by_n", "n", {y}, v1::CHART_STYLE_LINES_POINTS);
    c->set_y_error_column(sd);
    c->set_series_column("measure");
    if (groups.size() > 1) c->set_dash_column("group");
  }
  return r;
}

// ---------------------------------------------------------------- seeded settings (SPEC §6)
//
// A knob is judged over seeds: jobs are grouped into settings (every spec field equal except
// the seed, the labels and the thread count), and each setting's seed mean of each quantity
// is compared with the reference setting's, in units of the reference's seed standard
// deviation (shift_sd) and of the standard error of the difference of the two means
// (shift_se). Curves: each job's Eq. 4 RMS against the reference setting's seed-mean curve.

// The spec with everything that does not define a setting cleared.
v1::JobSpec SettingSpec(const v1::JobSpec& in) {
  v1::JobSpec s = in;
  s.clear_name();
  s.clear_campaign_id();
  s.clear_priority();
  s.clear_seed();
  s.mutable_numerics()->clear_threads();
  return s;
}

// The leaf fields of `a` that differ from `ref` (both JobSpec-like messages), as
// (path, a's value in text format, or "unset").
void DiffLeaves(const google::protobuf::Message& a, const google::protobuf::Message& ref,
                const std::string& prefix, std::vector<std::pair<std::string, std::string>>* out) {
  const auto* d = a.GetDescriptor();
  const auto* ra = a.GetReflection();
  const auto* rr = ref.GetReflection();
  for (int i = 0; i < d->field_count(); ++i) {
    const auto* f = d->field(i);
    const std::string path = prefix.empty() ? f->name() : prefix + "." + f->name();
    if (f->is_repeated()) {  // element by element (index -1 is not a repeated field's)
      const int na = ra->FieldSize(a, f), nr = rr->FieldSize(ref, f);
      bool differ = na != nr;
      for (int k = 0; k < na && !differ; ++k) {
        std::string va, vr;
        google::protobuf::TextFormat::PrintFieldValueToString(a, f, k, &va);
        google::protobuf::TextFormat::PrintFieldValueToString(ref, f, k, &vr);
        differ = va != vr;
      }
      if (differ) out->emplace_back(path, "…");
      continue;
    }
    if (f->cpp_type() == google::protobuf::FieldDescriptor::CPPTYPE_MESSAGE) {
      DiffLeaves(ra->GetMessage(a, f), rr->GetMessage(ref, f), path, out);
      continue;
    }
    const bool ha = ra->HasField(a, f), hr = rr->HasField(ref, f);
    std::string va, vr;
    if (ha) google::protobuf::TextFormat::PrintFieldValueToString(a, f, -1, &va);
    if (hr) google::protobuf::TextFormat::PrintFieldValueToString(ref, f, -1, &vr);
    if (ha != hr || va != vr) out->emplace_back(path, ha ? va : "unset");
  }
}

// Mean of eps_V over the shear samples inside the job's critical window.
std::optional<double> EpsVCrit(const StudyJob& j) {
  double sum = 0.0;
  int n = 0;
  for (const v1::Sample& s : j.samples) {
    if (InCriticalWindow(j, s)) {
      sum += s.eps_v();
      ++n;
    }
  }
  if (n == 0) return std::nullopt;
  return sum / n;
}

struct Quantity {
  const char* name;
  const char* unit;
  const char* description;
  std::optional<double> (*get)(const StudyJob&);
};

const Quantity kQuantities[] = {
    {"e0", "-", "void ratio at the end of compaction",
     [](const StudyJob& j) -> std::optional<double> { return j.job.result().e0(); }},
    {"q_peak", "kPa", "peak deviatoric stress",
     [](const StudyJob& j) -> std::optional<double> { return j.job.result().q_peak_pa() / kKpa; }},
    {"eps_ax_peak", "-", "axial strain at the peak",
     [](const StudyJob& j) -> std::optional<double> { return j.job.result().eps_ax_peak(); }},
    {"q_crit", "kPa", "critical deviatoric stress",
     [](const StudyJob& j) -> std::optional<double> { return j.job.result().q_crit_pa() / kKpa; }},
    {"p_crit", "kPa", "critical mean stress",
     [](const StudyJob& j) -> std::optional<double> { return j.job.result().p_crit_pa() / kKpa; }},
    {"e_crit", "-", "critical void ratio",
     [](const StudyJob& j) -> std::optional<double> { return j.job.result().e_crit(); }},
    {"e_wor_crit", "-", "critical void ratio without rattlers",
     [](const StudyJob& j) -> std::optional<double> { return j.job.result().e_wor_crit(); }},
    {"eps_v_crit", "-", "volumetric strain, mean over the critical window", EpsVCrit},
    {"z_crit", "-", "critical coordination number Z",
     [](const StudyJob& j) -> std::optional<double> { return j.job.result().z_crit(); }},
    {"rattler_fraction_crit", "-", "critical rattler proportion",
     [](const StudyJob& j) -> std::optional<double> {
       return j.job.result().rattler_fraction_crit();
     }},
};
constexpr int kNumQuantities = sizeof kQuantities / sizeof kQuantities[0];
// A setting is "within scatter" when no mean moves by more than this many reference seed
// SDs (SPEC §6 / issue 11's rule for defaults).
constexpr double kWithinSd = 1.0 / 3.0;

// The resolution below which quantity k's seed SD means nothing (see SeededSettings): the
// sampling grid's quantization noise for the peak strain, 0 for the others.
double SdFloor(int k, const StudyJob& j) {
  if (std::string_view(kQuantities[k].name) != "eps_ax_peak") return 0.0;
  return j.job.spec().sampling().strain_interval() / std::sqrt(12.0);
}

struct Setting {
  std::string key;
  std::vector<const StudyJob*> jobs;
  std::string knob;                  // differing field paths, ", "-joined; "reference"
  std::string label;                 // path=value, ", "-joined; "reference"
  std::optional<double> knob_value;  // the value when exactly one numeric field differs
  SeedStats q[kNumQuantities];
  SeedStats wall, steps, compaction_steps, shear_steps, q_rms, eps_v_rms;
};

// The identity columns of a setting's row: setting (field=value), knob, knob_value.
void AddSettingColumns(v1::AnalysisTable* t) {
  AddColumn(t, "setting", "", "what differs from the reference setting (field=value)");
  AddColumn(t, "knob", "", "the differing field(s)");
  AddColumn(t, "knob_value", "", "its value (when one numeric field differs)");
}

// Adds the tables "settings" and "shifts" and their charts; returns the number of
// settings with at least two seeds.
int SeededSettings(const v1::AnalyzeRequest& req, const std::vector<const StudyJob*>& use,
                   const StudyJob& rj, v1::AnalysisReport* r) {
  std::vector<Setting> settings;
  std::map<std::string, size_t> at;
  for (const StudyJob* j : use) {
    std::string key = SettingSpec(j->job.spec()).SerializeAsString();
    auto [it, fresh] = at.try_emplace(key, settings.size());
    if (fresh) {
      settings.emplace_back();
      settings.back().key = key;
    }
    settings[it->second].jobs.push_back(j);
  }
  const size_t ref_at = at.at(SettingSpec(rj.job.spec()).SerializeAsString());
  Setting& ref = settings[ref_at];
  const v1::JobSpec ref_spec = SettingSpec(rj.job.spec());
  // The reference's seed-mean curves.
  const Grid g = GridFor(req, rj.job);
  std::vector<Curve> rq, rv;
  for (const StudyJob* j : ref.jobs) {
    rq.push_back(ShearCurve(*j, SampleQ));
    rv.push_back(ShearCurve(*j, SampleEpsV));
  }
  const Curve mean_q = MeanCurve(rq, g.step, g.eps_max);
  const Curve mean_v = MeanCurve(rv, g.step, g.eps_max);
  int seeded = 0;
  for (size_t si = 0; si < settings.size(); ++si) {
    Setting& s = settings[si];
    if (si == ref_at) {
      s.knob = s.label = "reference";
    } else {
      std::vector<std::pair<std::string, std::string>> diff;
      DiffLeaves(SettingSpec(s.jobs.front()->job.spec()), ref_spec, "", &diff);
      for (const auto& [path, value] : diff) {
        s.knob += (s.knob.empty() ? "" : ", ") + path;
        s.label += (s.label.empty() ? "" : ", ") + path + "=" + value;
      }
      if (diff.size() == 1) {
        char* end = nullptr;
        const double v = std::strtod(diff[0].second.c_str(), &end);
        if (end && *end == '\0' && end != diff[0].second.c_str()) s.knob_value = v;
      }
    }
    for (int k = 0; k < kNumQuantities; ++k) {
      std::vector<double> v;
      for (const StudyJob* j : s.jobs)
        if (auto x = kQuantities[k].get(*j); x && std::isfinite(*x)) v.push_back(*x);
      s.q[k] = MeanSd(v);
    }
    std::vector<double> wall, steps, cs, ss, qr, vr;
    for (const StudyJob* j : s.jobs) {
      const auto& res = j->job.result();
      wall.push_back(res.wall_time_s());
      steps.push_back(static_cast<double>(res.steps()));
      cs.push_back(static_cast<double>(res.compaction().steps()));
      ss.push_back(static_cast<double>(res.shear().steps()));
      if (!mean_q.eps.empty())
        if (auto e = RmsError(ShearCurve(*j, SampleQ), mean_q, g.step, g.eps_max); e.ok())
          qr.push_back(*e / kKpa);
      if (!mean_v.eps.empty())
        if (auto e = RmsError(ShearCurve(*j, SampleEpsV), mean_v, g.step, g.eps_max); e.ok())
          vr.push_back(*e);
    }
    s.wall = MeanSd(wall);
    s.steps = MeanSd(steps);
    s.compaction_steps = MeanSd(cs);
    s.shear_steps = MeanSd(ss);
    s.q_rms = MeanSd(qr);
    s.eps_v_rms = MeanSd(vr);
    if (s.jobs.size() >= 2) ++seeded;
  }

  auto* sh = AddTable(r, "shifts", "seed mean of each quantity per setting, against the reference");
  AddSettingColumns(sh);
  AddColumn(sh, "quantity", "", "the measured quantity");
  AddColumn(sh, "unit", "", "its unit");
  AddColumn(sh, "seeds", "-", "seeds (completed jobs) of the setting");
  AddColumn(sh, "mean", "", "seed mean (unit: the quantity's)");
  AddColumn(sh, "sd", "", "seed standard deviation (n - 1)");
  AddColumn(sh, "ref_mean", "", "the reference setting's seed mean");
  AddColumn(sh, "ref_sd", "", "the reference setting's seed standard deviation");
  AddColumn(sh, "shift", "", "mean - ref_mean");
  AddColumn(sh, "shift_sd", "-", "shift / ref_sd: the shift in reference seed SDs");
  AddColumn(sh, "se_sd", "-",
            "standard error of the shift, sqrt(sd^2/n + ref_sd^2/n_ref), over ref_sd");
  AddColumn(sh, "shift_se", "-", "shift / its standard error (|.| > 2: beyond chance)");
  AddColumn(sh, "wall_time", "s", "the setting's mean wall time per job");
  auto* st = AddTable(r, "settings", "cost and verdict per setting (seed means)");
  AddSettingColumns(st);
  AddColumn(st, "seeds", "-", "seeds (completed jobs)");
  AddColumn(st, "wall_time", "s", "mean wall time per job");
  AddColumn(st, "wall_time_sd", "s", "its seed standard deviation");
  AddColumn(st, "steps", "-", "mean time steps per job, both phases");
  AddColumn(st, "compaction_steps", "-", "mean compaction steps");
  AddColumn(st, "shear_steps", "-", "mean shear steps");
  AddColumn(st, "q_rms", "kPa",
            "mean Eq. 4 RMS of q(eps_ax) against the reference's seed-mean curve");
  AddColumn(st, "eps_v_rms", "-",
            "mean Eq. 4 RMS of eps_V(eps_ax) against the reference's seed-mean curve");
  AddColumn(st, "worst_shift_sd", "-", "largest |shift_sd| over the quantities");
  AddColumn(st, "worst_quantity", "", "the quantity of worst_shift_sd");
  AddColumn(st, "worst_shift_se", "-", "largest |shift_se| over the quantities");
  AddColumn(st, "within_scatter", "-",
            "1 when every |shift_sd| <= 1/3 (the rule for defaults), 0 otherwise");
  AddColumn(st, "pareto", "-", "1 on the Pareto front of wall time against worst_shift_sd");

  std::vector<std::optional<double>> worst(settings.size());
  std::vector<double> worst_se(settings.size(), 0.0);
  std::vector<std::string> worst_q(settings.size());
  for (size_t si = 0; si < settings.size(); ++si) {
    const Setting& s = settings[si];
    for (int k = 0; k < kNumQuantities; ++k) {
      const SeedStats& a = s.q[k];
      const SeedStats& b = ref.q[k];
      RowWriter w(sh);
      w.Text(s.label).Text(s.knob).Num(s.knob_value).Text(kQuantities[k].name);
      w.Text(kQuantities[k].unit).Num(static_cast<double>(a.n));
      if (a.n == 0 || b.n == 0) {
        w.Missing().Missing().Missing().Missing().Missing().Missing().Missing().Missing();
        w.Num(s.wall.mean);
        continue;
      }
      const double shift = a.mean - b.mean;
      std::optional<double> shift_sd, se_sd, shift_se;
      // A quantity read off the sample grid (the peak strain) cannot be known finer than the
      // grid: seeds peaking at the same sample have SD 0 (or 1e-15 of rounding), and any
      // shift would read as infinitely many SDs. Its seed SD is floored at the grid's
      // quantization noise, strain_interval / sqrt(12), for both settings.
      const double floor_sd = SdFloor(k, *ref.jobs.front());
      const double a_sd = std::max(a.sd, floor_sd), b_sd = std::max(b.sd, floor_sd);
      const double se = std::sqrt((a.n >= 2 ? a_sd * a_sd / a.n : 0.0) + b_sd * b_sd / b.n);
      if (b.n >= 2 && b_sd > 0) {
        shift_sd = shift / b_sd;
        se_sd = se / b_sd;
        if (si != ref_at && (!worst[si] || std::abs(*shift_sd) > *worst[si])) {
          worst[si] = std::abs(*shift_sd);
          worst_q[si] = kQuantities[k].name;
        }
      }
      if (se > 0 && si != ref_at) {
        shift_se = shift / se;
        worst_se[si] = std::max(worst_se[si], std::abs(*shift_se));
      }
      w.Num(a.mean).Num(a.n >= 2 ? std::optional<double>(a.sd) : std::nullopt);
      w.Num(b.mean).Num(b.n >= 2 ? std::optional<double>(b.sd) : std::nullopt);
      w.Num(shift).Num(shift_sd).Num(se_sd).Num(shift_se).Num(s.wall.mean);
    }
  }
  if (ref_at < worst.size()) worst[ref_at] = 0.0;
  std::vector<double> cost, err;
  std::vector<size_t> idx;
  for (size_t si = 0; si < settings.size(); ++si) {
    if (!worst[si]) continue;
    cost.push_back(settings[si].wall.mean);
    err.push_back(*worst[si]);
    idx.push_back(si);
  }
  std::vector<bool> front(settings.size(), false);
  for (int k : ParetoFront(cost, err)) front[idx[static_cast<size_t>(k)]] = true;
  for (size_t si = 0; si < settings.size(); ++si) {
    const Setting& s = settings[si];
    auto sd = [](const SeedStats& x) {
      return x.n >= 2 ? std::optional<double>(x.sd) : std::nullopt;
    };
    auto mean = [](const SeedStats& x) {
      return x.n >= 1 ? std::optional<double>(x.mean) : std::nullopt;
    };
    RowWriter w(st);
    w.Text(s.label).Text(s.knob).Num(s.knob_value).Num(static_cast<double>(s.jobs.size()));
    w.Num(s.wall.mean).Num(sd(s.wall)).Num(s.steps.mean).Num(s.compaction_steps.mean);
    w.Num(s.shear_steps.mean).Num(mean(s.q_rms)).Num(mean(s.eps_v_rms));
    w.Num(worst[si]);
    if (si == ref_at || worst_q[si].empty())
      w.Missing();
    else
      w.Text(worst_q[si]);
    w.Num(si == ref_at ? std::optional<double>() : std::optional<double>(worst_se[si]));
    w.Num(worst[si] ? std::optional<double>(*worst[si] <= kWithinSd ? 1.0 : 0.0) : std::nullopt);
    w.Num(front[si] ? 1.0 : 0.0);
  }
  if (seeded == 0) {
    r->add_notes(
        "no setting has 2 or more seeds: single realisations rank nothing (SPEC §6); the "
        "per-job errors are charted instead. Add a seed axis (--axis seed=1,2,3,4,5)");
    return seeded;
  }
  auto* c = AddChart(r, "shifts", "seed-mean shift (bars: 1 SE)", "shifts", "wall_time",
                     {"shift_sd"}, v1::CHART_STYLE_POINTS);
  c->set_x_log(true);
  c->set_series_column("setting");  // one colour per setting (e.g. per dt factor)
  c->set_panel_column("quantity");
  c->set_y_error_column("se_sd");
  c->set_y_label("shift of the mean [reference seed SD]");
  c->add_y_reference_lines(-kWithinSd);
  c->add_y_reference_lines(kWithinSd);
  auto* c2 = AddChart(r, "worst_shift", "largest shift over the quantities against wall time",
                      "settings", "wall_time", {"worst_shift_sd"}, v1::CHART_STYLE_POINTS);
  c2->set_x_log(true);
  c2->set_series_column("setting");
  c2->set_highlight_column("pareto");
  c2->set_highlight_title("Pareto front");
  c2->set_y_label("largest |shift| [reference seed SD]");
  c2->add_y_reference_lines(kWithinSd);
  r->add_notes(fmt::format(
      "seeds: {} settings, {} with >= 2 seeds; the reference setting has {} seeds. A setting "
      "is within scatter when every mean stays within {:.2f} reference seed SD (shift_sd); "
      "with n seeds per side the standard error of a shift is about sqrt(2/n) SD, so "
      "shift_se (|.| > 2: beyond chance) says which shifts the seeds can resolve",
      settings.size(), seeded, ref.jobs.size(), kWithinSd));
  if (ref.jobs.size() < 2)
    r->add_notes(
        "the reference setting has fewer than 2 seeds: no seed SD, no verdict; add a "
        "seed axis (--axis seed=1,2,3,4,5)");
  return seeded;
}

// ---------------------------------------------------------------- speed-accuracy (SPEC §6)

struct Knob {
  const char* name;
  double (*get)(const v1::JobSpec&);
};

const Knob kKnobs[] = {
    {"I_n", [](const v1::JobSpec& s) { return s.shear().inertial_number(); }},
    {"dt factor", [](const v1::JobSpec& s) { return s.numerics().time_step_factor(); }},
    {"N", [](const v1::JobSpec& s) { return static_cast<double>(s.num_clumps()); }},
    {"skin", [](const v1::JobSpec& s) { return s.numerics().skin_factor(); }},
    {"precision",  // 0 / 1 double, 2 float geometry (ContactPrecision)
     [](const v1::JobSpec& s) { return static_cast<double>(s.numerics().contact_precision()); }},
};

Result<v1::AnalysisReport> SpeedAccuracy(const v1::AnalyzeRequest& req,
                                         const std::vector<StudyJob>& jobs, v1::AnalysisReport r) {
  r.set_title(
      "speed against accuracy: each setting's seed means against the reference's, and the "
      "wall time");
  auto use = Usable(jobs, &r);
  auto ref = Reference(jobs, req.reference_job_id(), [&]() -> const StudyJob* {
    return jobs.front().job.state() == v1::JOB_STATE_COMPLETED ? &jobs.front() : nullptr;
  });
  if (!ref.ok()) {
    if (req.reference_job_id().empty() && ref.status().code() == StatusCode::kFailedPrecondition)
      return Status::FailedPrecondition(
          fmt::format("reference: the campaign's first job {} (the default reference) is {}; give "
                      "reference_job_id",
                      jobs.front().job.id(), StateText(jobs.front().job)));
    return ref.status();
  }
  const StudyJob& rj = **ref;
  const Grid g = GridFor(req, rj.job);
  const auto& rres = rj.job.result();
  auto* t = AddTable(&r, "speed_accuracy", "errors against the reference and cost, per job");
  AddColumn(t, "job", "", "job id");
  AddColumn(t, "knob", "", "what differs from the reference");
  AddColumn(t, "knob_value", "", "its value here (unit of the knob; missing for several)");
  AddColumn(t, "n", "-", "number of clumps N");
  AddColumn(t, "inertial_number", "-", "shear inertial number I_n");
  AddColumn(t, "dt_factor", "-", "time step / critical time step");
  AddColumn(t, "skin_factor", "-", "neighbour skin / sphere radius");
  AddColumn(t, "wall_time", "s", "the job's wall time (cost)");
  AddColumn(t, "q_crit", "kPa", "critical deviatoric stress");
  AddColumn(t, "e_crit", "-", "critical void ratio");
  AddColumn(t, "q_crit_err", "%", "|q_crit - q_crit,ref| / q_crit,ref");
  AddColumn(t, "e_crit_err", "-", "|e_crit - e_crit,ref|");
  AddColumn(t, "q_rms", "kPa", "Eq. 4 RMS error of q(eps_ax) against the reference");
  AddColumn(t, "eps_v_rms", "-", "Eq. 4 RMS error of eps_V(eps_ax) against the reference");
  const char* kErrors[] = {"q_crit_err", "e_crit_err", "q_rms", "eps_v_rms"};
  for (const char* e : kErrors)
    AddColumn(t, fmt::format("pareto_{}", e), "-",
              fmt::format("1 on the Pareto front of wall time against {}", e));

  // Everything but the knobs (and the labels), to tell a knob change from another one.
  auto rest = [](const v1::JobSpec& in, const v1::JobSpec& knobs_from) {
    v1::JobSpec s = in;
    s.clear_name();
    s.clear_campaign_id();
    s.clear_priority();
    s.mutable_shear()->set_inertial_number(knobs_from.shear().inertial_number());
    s.mutable_numerics()->set_time_step_factor(knobs_from.numerics().time_step_factor());
    s.set_num_clumps(knobs_from.num_clumps());
    s.mutable_numerics()->set_skin_factor(knobs_from.numerics().skin_factor());
    s.mutable_numerics()->set_contact_precision(knobs_from.numerics().contact_precision());
    s.mutable_numerics()->clear_threads();
    return s.SerializeAsString();
  };
  const std::string ref_rest = rest(rj.job.spec(), rj.job.spec());
  struct Row {
    const StudyJob* j;
    std::string knob;
    std::optional<double> knob_value;
    std::optional<double> err[4];
  };
  std::vector<Row> rows;
  for (const StudyJob* j : use) {
    Row row{j, "", std::nullopt, {}};
    std::vector<const Knob*> diff;
    for (const Knob& k : kKnobs)
      if (k.get(j->job.spec()) != k.get(rj.job.spec())) diff.push_back(&k);
    const bool other = rest(j->job.spec(), rj.job.spec()) != ref_rest;
    if (j == &rj) {
      row.knob = "reference";
    } else if (diff.empty() && !other) {
      row.knob = "none";
    } else {
      for (const Knob* k : diff) {
        if (!row.knob.empty()) row.knob += '+';
        row.knob += k->name;
      }
      if (other) row.knob += row.knob.empty() ? "other" : "+other";
      if (diff.size() == 1 && !other) row.knob_value = diff[0]->get(j->job.spec());
    }
    const auto& res = j->job.result();
    if (rres.q_crit_pa() != 0.0)
      row.err[0] =
          100.0 * std::abs(res.q_crit_pa() - rres.q_crit_pa()) / std::abs(rres.q_crit_pa());
    row.err[1] = std::abs(res.e_crit() - rres.e_crit());
    const CurveErrors ce = CurveRms(*j, rj, g);
    if (ce.q_pa) row.err[2] = *ce.q_pa / kKpa;
    row.err[3] = ce.eps_v;
    rows.push_back(std::move(row));
  }
  // Pareto fronts, one per error, over the rows where that error exists.
  std::vector<std::vector<bool>> front(4, std::vector<bool>(rows.size(), false));
  for (int e = 0; e < 4; ++e) {
    std::vector<double> cost, err;
    std::vector<size_t> at;
    for (size_t i = 0; i < rows.size(); ++i) {
      if (!rows[i].err[e]) continue;
      cost.push_back(rows[i].j->job.result().wall_time_s());
      err.push_back(*rows[i].err[e]);
      at.push_back(i);
    }
    for (int k : ParetoFront(cost, err)) front[e][at[k]] = true;
  }
  for (size_t i = 0; i < rows.size(); ++i) {
    const Row& row = rows[i];
    const v1::JobSpec& s = row.j->job.spec();
    const auto& res = row.j->job.result();
    RowWriter w(t);
    w.Text(row.j->job.id())
        .Text(row.knob)
        .Num(row.knob_value)
        .Num(static_cast<double>(s.num_clumps()))
        .Num(s.shear().inertial_number())
        .Num(s.numerics().time_step_factor())
        .Num(s.numerics().skin_factor())
        .Num(res.wall_time_s())
        .Num(res.q_crit_pa() / kKpa)
        .Num(res.e_crit());
    for (int e = 0; e < 4; ++e) w.Num(row.err[e]);
    for (int e = 0; e < 4; ++e) w.Num(front[e][i] ? 1.0 : 0.0);
  }
  const int seeded = SeededSettings(req, use, rj, &r);
  const char* kTitles[] = {"error of q_crit against wall time", "error of e_crit against wall time",
                           "RMS error of the q curve against wall time",
                           "RMS error of the eps_V curve against wall time"};
  // Per-job charts only when no setting has seeds to judge it by (single realisations rank
  // nothing: SPEC §6); with seeds the charts are the seeded ones.
  for (int e = 0; e < 4 && seeded == 0; ++e) {
    auto* c = AddChart(&r, kErrors[e], kTitles[e], "speed_accuracy", "wall_time", {kErrors[e]},
                       v1::CHART_STYLE_POINTS);
    c->set_x_log(true);
    c->set_series_column("knob");
    c->set_highlight_column(fmt::format("pareto_{}", kErrors[e]));
    c->set_highlight_title("Pareto front");
  }
  r.add_notes(fmt::format(
      "reference: job {} (N = {}, I_n = {:g}, dt factor {:g}, skin {:g}); curve errors by Eq. 4 "
      "on eps_ax = k x {:g} up to {:g}; wall times depend on the machine, its load and the "
      "job's threads",
      rj.job.id(), rj.job.spec().num_clumps(), rj.job.spec().shear().inertial_number(),
      rj.job.spec().numerics().time_step_factor(), rj.job.spec().numerics().skin_factor(), g.step,
      g.eps_max));
  return r;
}

// ---------------------------------------------------------------- stability (SPEC §6)

Result<v1::AnalysisReport> Stability(const v1::AnalyzeRequest&, const std::vector<StudyJob>& jobs,
                                     v1::AnalysisReport r) {
  r.set_title("stability: where runs fail and why (time-step factor x e_n x servo gain)");
  auto use = Usable(jobs, &r, /*take_failed=*/true);
  auto* t = AddTable(&r, "runs", "outcome of each finished job");
  AddColumn(t, "job", "", "job id");
  AddColumn(t, "dt_factor", "-", "time step / critical time step");
  AddColumn(t, "e_n", "-", "particle-particle normal restitution (mean of its range)");
  AddColumn(t, "servo_gain", "-", "compaction servo gain");
  AddColumn(t, "shear_servo_gain", "-", "lateral-wall servo gain in shear");
  AddColumn(t, "n", "-", "number of clumps N");
  AddColumn(t, "outcome", "", "COMPLETED, or the failure reason");
  AddColumn(t, "phase", "", "the phase of the last stored sample");
  AddColumn(t, "eps_ax", "-", "axial strain reached (shear), else missing");
  AddColumn(t, "steps", "-", "time steps run (completed: both phases; failed: last sample's)");
  AddColumn(t, "wall_time", "s", "wall time (failed: from start to the end)");
  AddColumn(t, "error", "", "the failure message");
  AddColumn(t, "bound_factor", "-",
            "the dense-packing stability bound of the time step as a factor of the critical "
            "step (JobResult.dt_crit_packing_s / dt_crit_s); missing for older jobs");
  AddColumn(t, "dt_over_bound", "-", "dt / the dense-packing bound: > 1 is past it");
  bool any_bound = false;
  struct Tally {
    int jobs = 0;
    double dt_min = INFINITY, dt_max = -INFINITY;
  };
  std::map<std::string, Tally> tally;
  for (const StudyJob* j : use) {
    const v1::JobSpec& s = j->job.spec();
    const bool ok = j->job.state() == v1::JOB_STATE_COMPLETED;
    const std::string outcome = ok ? "COMPLETED" : ReasonText(j->job.failure_reason());
    const auto& pp = s.material().particle_particle();
    const v1::Sample& last = j->job.last_sample();
    const bool has_last = j->job.has_last_sample();
    std::string phase = "-";
    if (has_last) phase = last.phase() == v1::PHASE_SHEAR ? "shear" : "compaction";
    const double dt = s.numerics().time_step_factor();
    double wall = j->job.result().wall_time_s();
    if (!ok)
      wall = j->job.finished_unix_ms() > j->job.started_unix_ms() && j->job.started_unix_ms() > 0
                 ? (j->job.finished_unix_ms() - j->job.started_unix_ms()) / 1e3
                 : NAN;
    RowWriter(t)
        .Text(j->job.id())
        .Num(dt)
        .Num(0.5 * (pp.restitution_min() + pp.restitution_max()))
        .Num(s.compaction().servo_gain())
        .Num(s.shear().servo_gain())
        .Num(static_cast<double>(s.num_clumps()))
        .Text(outcome)
        .Text(phase)
        .Num(has_last && last.phase() == v1::PHASE_SHEAR ? std::optional<double>(last.eps_ax())
                                                         : std::nullopt)
        .Num(ok ? static_cast<double>(j->job.result().steps())
                : (has_last ? static_cast<double>(last.step()) : NAN))
        .Num(wall)
        .Text(ok ? "" : j->job.error());
    const auto& res = j->job.result();
    if (res.dt_crit_packing_s() > 0 && res.dt_crit_s() > 0 && res.dt_s() > 0) {
      any_bound = true;
      RowWriter(t, t->rows_size() - 1)
          .Num(res.dt_crit_packing_s() / res.dt_crit_s())
          .Num(res.dt_s() / res.dt_crit_packing_s());
    } else {
      RowWriter(t, t->rows_size() - 1).Missing().Missing();
    }
    Tally& y = tally[outcome];
    ++y.jobs;
    y.dt_min = std::min(y.dt_min, dt);
    y.dt_max = std::max(y.dt_max, dt);
  }
  auto* t2 = AddTable(&r, "outcomes", "jobs per outcome");
  AddColumn(t2, "outcome", "", "COMPLETED, or the failure reason");
  AddColumn(t2, "jobs", "-", "how many");
  AddColumn(t2, "dt_factor_min", "-", "smallest time-step factor with this outcome");
  AddColumn(t2, "dt_factor_max", "-", "largest time-step factor with this outcome");
  for (const auto& [o, y] : tally)
    RowWriter(t2).Text(o).Num(static_cast<double>(y.jobs)).Num(y.dt_min).Num(y.dt_max);
  auto* c = AddChart(&r, "stability_map", "outcome over time-step factor and e_n", "runs",
                     "dt_factor", {"e_n"}, v1::CHART_STYLE_POINTS);
  c->set_series_column("outcome");
  c->set_panel_column("servo_gain");
  if (any_bound) {
    auto* m = AddChart(&r, "packing_bound", "time step over the dense-packing bound, by outcome",
                       "runs", "e_n", {"dt_over_bound"}, v1::CHART_STYLE_POINTS);
    m->set_series_column("outcome");
    m->set_y_label("dt / dense-packing bound [-]");
    m->add_y_reference_lines(1.0);
    r.add_notes(
        "dt_over_bound: the time step over the dense-packing stability bound of "
        "src/dem/time_step.h (Z_k = 1.8, Z_c = 6.9); a run above 1 is expected to blow up");
  }
  return r;
}

}  // namespace

bool NeedsCurves(v1::AnalysisKind kind) {
  return kind == v1::ANALYSIS_KIND_RATTLERS || kind == v1::ANALYSIS_KIND_RVE ||
         kind == v1::ANALYSIS_KIND_SPEED_ACCURACY || kind == v1::ANALYSIS_KIND_CSL;
}

const char* AnalysisKindName(v1::AnalysisKind kind) {
  switch (kind) {
    case v1::ANALYSIS_KIND_COMPACTION:
      return "compaction";
    case v1::ANALYSIS_KIND_CSL:
      return "csl";
    case v1::ANALYSIS_KIND_RATTLERS:
      return "rattlers";
    case v1::ANALYSIS_KIND_RVE:
      return "rve";
    case v1::ANALYSIS_KIND_SPEED_ACCURACY:
      return "speed-accuracy";
    case v1::ANALYSIS_KIND_STABILITY:
      return "stability";
    default:
      return "unspecified";
  }
}

v1::AnalysisKind ParseAnalysisKind(const std::string& name) {
  for (int k = v1::ANALYSIS_KIND_COMPACTION; k <= v1::ANALYSIS_KIND_STABILITY; ++k) {
    const auto kind = static_cast<v1::AnalysisKind>(k);
    if (name == AnalysisKindName(kind)) return kind;
  }
  return v1::ANALYSIS_KIND_UNSPECIFIED;
}

const std::vector<Table2Row>& StudyTable2() {
  static const std::vector<Table2Row> kRows = {
      {250, 0.473, 0.722},   {2e3, 0.473, 0.730},   {10e3, 0.466, 0.718}, {40e3, 0.451, 0.703},
      {100e3, 0.426, 0.665}, {200e3, 0.392, 0.615}, {400e3, 0.339, 0.529}};
  return kRows;
}

Status ValidateAnalyzeRequest(const v1::AnalyzeRequest& req) {
  if (req.campaign_id().empty() && req.job_ids_size() == 0)
    return Status::InvalidField("campaign_id", "empty (give a campaign or job_ids)");
  if (req.campaign_id().empty() && req.more_campaign_ids_size() > 0)
    return Status::InvalidField("campaign_id", "empty while more_campaign_ids is set");
  if (req.campaign_id().size() > 64)
    return Status::InvalidField("campaign_id", "longer than 64 characters");
  if (!v1::AnalysisKind_IsValid(req.kind()) || req.kind() == v1::ANALYSIS_KIND_UNSPECIFIED)
    return Status::InvalidField(
        "kind",
        fmt::format("{} is not one of compaction, csl, rattlers, rve, speed-accuracy, stability",
                    static_cast<int>(req.kind())));
  if (!(req.grid_step() >= 0.0) || !std::isfinite(req.grid_step()))
    return Status::InvalidField("grid_step", fmt::format("{} is not >= 0", req.grid_step()));
  if (!(req.grid_eps_max() >= 0.0) || !std::isfinite(req.grid_eps_max()))
    return Status::InvalidField("grid_eps_max", fmt::format("{} is not >= 0", req.grid_eps_max()));
  if (!(req.split_pressure_pa() >= 0.0) || !std::isfinite(req.split_pressure_pa()))
    return Status::InvalidField("split_pressure_pa",
                                fmt::format("{} is not >= 0", req.split_pressure_pa()));
  if (req.max_curve_points() < 0)
    return Status::InvalidField("max_curve_points",
                                fmt::format("{} is negative", req.max_curve_points()));
  if (req.more_campaign_ids_size() > 16)
    return Status::InvalidField(
        "more_campaign_ids", fmt::format("{} campaigns, at most 16", req.more_campaign_ids_size()));
  for (int i = 0; i < req.more_campaign_ids_size(); ++i) {
    const std::string& c = req.more_campaign_ids(i);
    if (c.empty() || c.size() > 64)
      return Status::InvalidField(fmt::format("more_campaign_ids[{}]", i),
                                  "empty or longer than 64 characters");
    if (c == req.campaign_id())
      return Status::InvalidField(fmt::format("more_campaign_ids[{}]", i),
                                  fmt::format("{} is campaign_id", c));
    for (int k = 0; k < i; ++k)
      if (req.more_campaign_ids(k) == c)
        return Status::InvalidField(fmt::format("more_campaign_ids[{}]", i),
                                    fmt::format("{} repeats more_campaign_ids[{}]", c, k));
  }
  constexpr int kMaxJobIds = 10000;
  if (req.job_ids_size() > kMaxJobIds)
    return Status::InvalidField("job_ids",
                                fmt::format("{} jobs, at most {}", req.job_ids_size(), kMaxJobIds));
  {
    std::set<std::string> seen;
    for (int i = 0; i < req.job_ids_size(); ++i) {
      const std::string& j = req.job_ids(i);
      if (j.empty() || j.size() > 64)
        return Status::InvalidField(fmt::format("job_ids[{}]", i),
                                    "empty or longer than 64 characters");
      if (!seen.insert(j).second)
        return Status::InvalidField(fmt::format("job_ids[{}]", i),
                                    fmt::format("{} is repeated", j));
    }
  }
  if (req.reference_job_id().size() > 64)
    return Status::InvalidField("reference_job_id", "longer than 64 characters");
  const bool uses_reference =
      req.kind() == v1::ANALYSIS_KIND_RVE || req.kind() == v1::ANALYSIS_KIND_SPEED_ACCURACY;
  if (!req.reference_job_id().empty() && !uses_reference)
    return Status::InvalidField("reference_job_id", fmt::format("the {} analysis has no reference",
                                                                AnalysisKindName(req.kind())));
  return Status::Ok();
}

Result<v1::AnalysisReport> Analyze(const v1::AnalyzeRequest& req,
                                   const std::vector<StudyJob>& jobs_in) {
  TRIAX_RETURN_IF_ERROR(ValidateAnalyzeRequest(req));
  v1::AnalysisReport r;
  r.set_campaign_id(req.campaign_id());
  r.set_kind(req.kind());
  // Samples with a non-finite number (a forged or corrupt row: the engine never emits one)
  // are skipped, with a note; jobs with a non-finite result are left out by Usable.
  std::vector<StudyJob> cleaned;
  const std::vector<StudyJob>* use_jobs = &jobs_in;
  {
    size_t skipped = 0;
    std::vector<std::string> where;
    for (size_t i = 0; i < jobs_in.size() && skipped == 0; ++i)
      for (const v1::Sample& s : jobs_in[i].samples)
        if (!v1::FirstNonFiniteField(s).empty()) {
          ++skipped;
          break;
        }
    if (skipped > 0) {
      skipped = 0;
      cleaned.reserve(jobs_in.size());
      for (const StudyJob& j : jobs_in) {
        StudyJob c;
        c.job = j.job;
        size_t here = 0;
        for (const v1::Sample& s : j.samples) {
          if (std::string f = v1::FirstNonFiniteField(s); !f.empty()) {
            if (here++ == 0)
              where.push_back(fmt::format("{} (seq {}: {})", j.job.id(), s.seq(), f));
            continue;
          }
          c.samples.push_back(s);
        }
        skipped += here;
        cleaned.push_back(std::move(c));
      }
      std::string list;
      for (size_t i = 0; i < where.size() && i < 5; ++i) list += (i ? ", " : "") + where[i];
      if (where.size() > 5) list += fmt::format(", and {} more jobs", where.size() - 5);
      r.add_notes(fmt::format("{} samples with a non-finite number skipped: {}", skipped, list));
      use_jobs = &cleaned;
    }
  }
  const std::vector<StudyJob>& jobs = *use_jobs;
  if (jobs.empty()) {
    if (req.kind() == v1::ANALYSIS_KIND_RVE || req.kind() == v1::ANALYSIS_KIND_SPEED_ACCURACY)
      return Status::FailedPrecondition("reference: the campaign has no job");
  }
  switch (req.kind()) {
    case v1::ANALYSIS_KIND_COMPACTION:
      return Compaction(req, jobs, std::move(r));
    case v1::ANALYSIS_KIND_CSL:
      return Csl(req, jobs, std::move(r));
    case v1::ANALYSIS_KIND_RATTLERS:
      return Rattlers(req, jobs, std::move(r));
    case v1::ANALYSIS_KIND_RVE:
      return Rve(req, jobs, std::move(r));
    case v1::ANALYSIS_KIND_SPEED_ACCURACY:
      return SpeedAccuracy(req, jobs, std::move(r));
    case v1::ANALYSIS_KIND_STABILITY:
      return Stability(req, jobs, std::move(r));
    default:
      return Status::InvalidArgument("kind: unknown");
  }
}

}  // namespace triax::analysis

#include "analysis/study.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <string>

#include "analysis/analysis.h"

namespace triax::analysis {
namespace {

constexpr double kKpa = 1e3;  // Pa per kPa: tables show stresses in kPa
constexpr int kDefaultCurvePoints = 200;
constexpr double kDefaultSplitPa = 40e3;

// ---------------------------------------------------------------- report building

void AddColumn(v1::AnalysisTable* t, const std::string& name, const std::string& unit,
               const std::string& description) {
  auto* c = t->add_columns();
  c->set_name(name);
  c->set_unit(unit);
  c->set_description(description);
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
    if (st == v1::JOB_STATE_COMPLETED || (take_failed && st == v1::JOB_STATE_FAILED))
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
      return &j;
    }
    return Status::InvalidArgument(
        fmt::format("reference_job_id: job {} is not in this campaign", id));
  }
  const StudyJob* ref = pick();
  if (!ref)
    return Status::FailedPrecondition(
        "reference: the campaign has no completed job to compare with");
  return ref;
}

// ---------------------------------------------------------------- compaction (figure 5)

Result<v1::AnalysisReport> Compaction(const v1::AnalyzeRequest&, const std::vector<StudyJob>& jobs,
                                      v1::AnalysisReport r) {
  r.set_title("initial void ratio e_0 against phi_comp per P_c (the study's figure 5, Table 2)");
  auto use = Usable(jobs, &r);
  auto* t = AddTable(&r, "e0", "e_0 of each completed job");
  AddJobColumns(t);
  AddColumn(t, "e0", "-", "void ratio at the end of compaction");
  std::map<double, std::pair<double, double>> range;  // P_c [Pa] -> (e0 min, e0 max)
  std::map<double, int> count;
  for (const StudyJob* j : use) {
    const auto& res = j->job.result();
    RowWriter(t).Job(j->job).Num(res.e0());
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
  for (const auto& [pc, mm] : range) {
    std::optional<double> smin, smax;
    for (const Table2Row& s : StudyTable2()) {
      if (std::abs(s.confining_pressure_pa - pc) <= 0.01 * pc) {
        smin = s.e0_min;
        smax = s.e0_max;
      }
    }
    RowWriter(t2)
        .Num(pc / kKpa)
        .Num(static_cast<double>(count[pc]))
        .Num(mm.first)
        .Num(mm.second)
        .Num(smin)
        .Num(smax);
  }
  auto* c = AddChart(&r, "e0_vs_phi_comp", "initial void ratio against phi_comp (figure 5)", "e0",
                     "phi_comp", {"e0"}, v1::CHART_STYLE_LINES_POINTS);
  c->set_series_column("p_c");
  return r;
}

// ---------------------------------------------------------------- csl (figure 6)

Result<v1::AnalysisReport> Csl(const v1::AnalyzeRequest& req, const std::vector<StudyJob>& jobs,
                               v1::AnalysisReport r) {
  const double split = req.split_pressure_pa() > 0 ? req.split_pressure_pa() : kDefaultSplitPa;
  r.set_title("critical state lines with e and e_WOR (the study's figure 6)");
  auto use = Usable(jobs, &r);
  auto* t = AddTable(&r, "critical_points", "critical state of each completed job");
  AddJobColumns(t);
  AddColumn(t, "p_crit", "kPa", "critical mean stress (mean over the critical window)");
  AddColumn(t, "log10_p_crit", "-", "log10(p_crit / 1 Pa)");
  AddColumn(t, "q_crit", "kPa", "critical deviatoric stress");
  AddColumn(t, "e_crit", "-", "critical void ratio");
  AddColumn(t, "e_wor_crit", "-", "critical void ratio without rattlers (Eq. 5)");
  std::vector<CriticalPoint> pts;
  int no_p = 0;
  for (const StudyJob* j : use) {
    const auto& res = j->job.result();
    const double p = res.p_crit_pa();
    RowWriter(t)
        .Job(j->job)
        .Num(p / kKpa)
        .Num(p > 0 ? std::optional<double>(std::log10(p)) : std::nullopt)
        .Num(res.q_crit_pa() / kKpa)
        .Num(res.e_crit())
        .Num(res.e_wor_crit());
    if (p > 0)
      pts.push_back({j->job.spec().confining_pressure_pa(), p, res.e_crit(), res.e_wor_crit()});
    else
      ++no_p;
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
    const bool upper = f.range.find(">=") != std::string::npos;
    for (const CriticalPoint& p : pts) {
      if ((p.confining_pressure_pa >= split) != upper) continue;
      xs.push_back(std::log10(p.p_crit_pa));
      ys.push_back(f.void_ratio == "e" ? p.e_crit : p.e_wor_crit);
    }
    const std::string name = fmt::format("{}, {}", f.void_ratio, f.range);
    AddFit(&r, name, "critical_points", "log10_p_crit",
           f.void_ratio == "e" ? "e_crit" : "e_wor_crit", xs, ys);
    names.push_back(name);
  }
  auto* c = AddChart(&r, "csl", "critical state lines (figure 6)", "critical_points",
                     "log10_p_crit", {"e_crit", "e_wor_crit"}, v1::CHART_STYLE_POINTS);
  c->set_y_label("critical void ratio [-]");
  for (const auto& n : names) c->add_fits(n);
  // The study's finding, beside ours.
  std::string ours;
  for (const auto& f : r.fits()) {
    if (!f.ok()) continue;
    ours += fmt::format("{}{}: {:+.4f} per decade ({})", ours.empty() ? "" : "; ", f.name(),
                        f.slope(), f.slope() > 0 ? "increasing" : "decreasing");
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
    }
  }
  const std::string fit_name = fmt::format("z_crit, P_c <= {:g} kPa", split / kKpa);
  AddFit(&r, fit_name, "critical", "rattler_fraction_crit", "z_crit", fx, fy);
  auto* c1 = AddChart(&r, "rattlers_vs_eps_ax", "rattler proportion through the shear (figure 7)",
                      "rattler_curves", "eps_ax", {"rattler_fraction"}, v1::CHART_STYLE_LINES);
  c1->set_series_column("p_c");
  c1->set_curve_column("job");
  auto* c2 =
      AddChart(&r, "z_vs_rattlers", "critical Z against the critical rattler proportion (figure 8)",
               "critical", "rattler_fraction_crit", {"z_crit"}, v1::CHART_STYLE_POINTS);
  c2->set_series_column("p_c");
  c2->add_fits(fit_name);
  r.add_notes(fmt::format(
      "the study: about 20% rattlers at low P_c; Z_crit decreases linearly with the rattler "
      "proportion for P_c <= 40 kPa. Curves are thinned to at most {} points per job",
      max_points));
  return r;
}

// ---------------------------------------------------------------- rve (figures 3, 4)

Result<v1::AnalysisReport> Rve(const v1::AnalyzeRequest& req, const std::vector<StudyJob>& jobs,
                               v1::AnalysisReport r) {
  r.set_title("RMS error of q and eps_V against the largest N (Eq. 4; figures 3 and 4)");
  auto use = Usable(jobs, &r);
  auto ref = Reference(jobs, req.reference_job_id(), [&]() -> const StudyJob* {
    const StudyJob* best = nullptr;
    for (const StudyJob* j : use)
      if (!best || j->job.spec().num_clumps() > best->job.spec().num_clumps()) best = j;
    return best;
  });
  if (!ref.ok()) return ref.status();
  const StudyJob& rj = **ref;
  const Grid g = GridFor(req, rj.job);
  auto* t = AddTable(&r, "rve", "Eq. 4 errors and time cost per job, by N");
  AddColumn(t, "job", "", "job id");
  AddColumn(t, "n", "-", "number of clumps N");
  AddColumn(t, "q_rms", "kPa", "Eq. 4 RMS error of q(eps_ax) against the reference");
  AddColumn(t, "eps_v_rms", "-", "Eq. 4 RMS error of eps_V(eps_ax) against the reference");
  AddColumn(t, "wall_time", "s", "time cost T_c: the job's wall time");
  AddColumn(t, "steps", "-", "time steps, both phases");
  std::vector<const StudyJob*> sorted = use;
  std::stable_sort(sorted.begin(), sorted.end(), [](const StudyJob* a, const StudyJob* b) {
    return a->job.spec().num_clumps() < b->job.spec().num_clumps();
  });
  int no_grid = 0;
  for (const StudyJob* j : sorted) {
    const CurveErrors e = CurveRms(*j, rj, g);
    if (!e.q_pa || !e.eps_v) ++no_grid;
    RowWriter(t)
        .Text(j->job.id())
        .Num(static_cast<double>(j->job.spec().num_clumps()))
        .Num(e.q_pa ? std::optional<double>(*e.q_pa / kKpa) : std::nullopt)
        .Num(e.eps_v)
        .Num(j->job.result().wall_time_s())
        .Num(static_cast<double>(j->job.result().steps()));
  }
  r.add_notes(fmt::format(
      "reference: job {} (N = {}); Eq. 4 on the grid eps_ax = k x {:g} up to {:g}, both curves "
      "interpolated linearly",
      rj.job.id(), rj.job.spec().num_clumps(), g.step, g.eps_max));
  if (no_grid > 0)
    r.add_notes(
        fmt::format("{} jobs share no grid point with the reference (no stored shear "
                    "curve): their errors are missing",
                    no_grid));
  AddChart(&r, "q_rms", "RMS error of q against N (figure 3)", "rve", "n", {"q_rms"},
           v1::CHART_STYLE_LINES_POINTS);
  AddChart(&r, "eps_v_rms", "RMS error of eps_V against N (figure 3)", "rve", "n", {"eps_v_rms"},
           v1::CHART_STYLE_LINES_POINTS);
  AddChart(&r, "time_cost", "time cost against N (figure 4)", "rve", "n", {"wall_time"},
           v1::CHART_STYLE_LINES_POINTS);
  return r;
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
};

Result<v1::AnalysisReport> SpeedAccuracy(const v1::AnalyzeRequest& req,
                                         const std::vector<StudyJob>& jobs, v1::AnalysisReport r) {
  r.set_title("speed against accuracy: errors against the reference and wall time per job");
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
  const char* kTitles[] = {"error of q_crit against wall time", "error of e_crit against wall time",
                           "RMS error of the q curve against wall time",
                           "RMS error of the eps_V curve against wall time"};
  for (int e = 0; e < 4; ++e) {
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
  return r;
}

}  // namespace

bool NeedsCurves(v1::AnalysisKind kind) {
  return kind == v1::ANALYSIS_KIND_RATTLERS || kind == v1::ANALYSIS_KIND_RVE ||
         kind == v1::ANALYSIS_KIND_SPEED_ACCURACY;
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
  if (req.campaign_id().empty()) return Status::InvalidArgument("campaign_id: empty");
  if (req.campaign_id().size() > 64)
    return Status::InvalidArgument("campaign_id: longer than 64 characters");
  if (!v1::AnalysisKind_IsValid(req.kind()) || req.kind() == v1::ANALYSIS_KIND_UNSPECIFIED)
    return Status::InvalidArgument(fmt::format(
        "kind: {} is not one of compaction, csl, rattlers, rve, speed-accuracy, stability",
        static_cast<int>(req.kind())));
  if (!(req.grid_step() >= 0.0) || !std::isfinite(req.grid_step()))
    return Status::InvalidArgument(fmt::format("grid_step: {} is not >= 0", req.grid_step()));
  if (!(req.grid_eps_max() >= 0.0) || !std::isfinite(req.grid_eps_max()))
    return Status::InvalidArgument(fmt::format("grid_eps_max: {} is not >= 0", req.grid_eps_max()));
  if (!(req.split_pressure_pa() >= 0.0) || !std::isfinite(req.split_pressure_pa()))
    return Status::InvalidArgument(
        fmt::format("split_pressure_pa: {} is not >= 0", req.split_pressure_pa()));
  if (req.max_curve_points() < 0)
    return Status::InvalidArgument(
        fmt::format("max_curve_points: {} is negative", req.max_curve_points()));
  if (req.reference_job_id().size() > 64)
    return Status::InvalidArgument("reference_job_id: longer than 64 characters");
  const bool uses_reference =
      req.kind() == v1::ANALYSIS_KIND_RVE || req.kind() == v1::ANALYSIS_KIND_SPEED_ACCURACY;
  if (!req.reference_job_id().empty() && !uses_reference)
    return Status::InvalidArgument(fmt::format("reference_job_id: the {} analysis has no reference",
                                               AnalysisKindName(req.kind())));
  return Status::Ok();
}

Result<v1::AnalysisReport> Analyze(const v1::AnalyzeRequest& req,
                                   const std::vector<StudyJob>& jobs) {
  TRIAX_RETURN_IF_ERROR(ValidateAnalyzeRequest(req));
  v1::AnalysisReport r;
  r.set_campaign_id(req.campaign_id());
  r.set_kind(req.kind());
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

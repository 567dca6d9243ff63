// TEMPORARY fake runner for the svc branch; the lead replaces it with runner.cc — do not merge
//
// Implements runner.h without physics so the service can be built and tested: WithDefaults
// fills the proto defaults, ValidateJobSpec checks a handful of fields, and the runs emit
// deterministic synthetic samples (10 compaction samples, then one per strain_interval up to
// stop_strain), kFakeSamplePeriod apart, checking `stop` between samples.
// Checkpoint bytes: "FAKECKPT1\n<next_seq>\n<serialized JobSpec>".
// Test hooks (by job name): "fake:fail" ends FAILED (NON_FINITE) halfway;
// "fake:slow" uses 100 ms between samples.
#include <chrono>
#include <cmath>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "triaxial/runner.h"

namespace triax::protocol {
namespace {

constexpr std::chrono::milliseconds kFakeSamplePeriod{20};
constexpr int kCompactionSamples = 10;
constexpr char kMagic[] = "FAKECKPT1\n";

template <typename Msg>
void SetDefault(Msg* m, bool (Msg::*has)() const, void (Msg::*set)(double), double v) {
  if (!(m->*has)()) (m->*set)(v);
}

std::string Range(const std::string& field, double v, const char* lo_br, double lo, double hi,
                  const char* hi_br) {
  std::ostringstream os;
  os << field << ": " << v << " is outside " << lo_br << lo << ", " << hi << hi_br;
  return os.str();
}

int64_t TotalSamples(const v1::JobSpec& s) {
  const double n = std::ceil(s.shear().stop_strain() / s.sampling().strain_interval() - 1e-9);
  return kCompactionSamples + static_cast<int64_t>(n) + 1;
}

v1::Sample MakeSample(const v1::JobSpec& s, int64_t seq, double wall_s) {
  v1::Sample x;
  x.set_seq(seq);
  const double pc = s.confining_pressure_pa();
  const int n = s.num_clumps();
  x.set_wall_time_s(wall_s);
  if (seq < kCompactionSamples) {
    x.set_phase(v1::PHASE_COMPACTION);
    x.set_step(seq * s.sampling().compaction_interval_steps());
    const double f = static_cast<double>(seq + 1) / kCompactionSamples;
    x.set_p_pa(pc * f);
    x.set_e(1.0 - 0.4 * f);
    x.set_e_wor(0.95 - 0.4 * f);
    x.set_rattlers(static_cast<int64_t>(n * (0.5 - 0.3 * f)));
    x.set_z(3.0 * f);
    x.set_unbalanced(0.5 / (seq + 1));
  } else {
    const int64_t k = seq - kCompactionSamples;
    const double eps = std::min(k * s.sampling().strain_interval(), s.shear().stop_strain());
    x.set_phase(v1::PHASE_SHEAR);
    x.set_step(kCompactionSamples * s.sampling().compaction_interval_steps() + k * 1000);
    x.set_eps_ax(eps);
    const double q = pc * 1.2 * (1.0 - std::exp(-eps / 0.02));
    x.set_q_pa(q);
    x.set_p_pa(pc + q / 3.0);
    x.set_eps_v(0.01 * eps - 0.2 * eps * eps);
    x.set_e(0.6 + 0.1 * eps);
    x.set_e_wor(0.55 + 0.05 * eps);
    x.set_rattlers(static_cast<int64_t>(n * 0.2));
    x.set_z(4.0);
    x.set_z_m(4.6);
    x.set_unbalanced(0.01);
    x.set_sigma_x_pa(pc);
    x.set_sigma_y_pa(pc);
    x.set_sigma_z_pa(pc + q);
  }
  x.set_time_s(1e-5 * static_cast<double>(x.step()));
  if (x.phase() == v1::PHASE_COMPACTION) {
    x.set_sigma_x_pa(x.p_pa());
    x.set_sigma_y_pa(x.p_pa());
    x.set_sigma_z_pa(x.p_pa());
  }
  return x;
}

JobOutcome RunFrom(const v1::JobSpec& spec, int64_t first_seq, const RunCallbacks& cb,
                   std::stop_token stop) {
  JobOutcome out;
  const auto t0 = std::chrono::steady_clock::now();
  auto last_ckpt = t0;
  const int64_t total = TotalSamples(spec);
  const auto period = spec.name() == "fake:slow" ? std::chrono::milliseconds(100) : kFakeSamplePeriod;
  std::string spec_bytes;
  spec.SerializeToString(&spec_bytes);
  auto checkpoint = [&](int64_t next) {
    if (cb.on_checkpoint) cb.on_checkpoint(kMagic + std::to_string(next) + "\n" + spec_bytes, next);
  };
  for (int64_t seq = first_seq; seq < total; ++seq) {
    if (stop.stop_requested()) {
      checkpoint(seq);  // beyond the contract: a final checkpoint on stop
      out.state = v1::JOB_STATE_CANCELLED;
      out.message = "stopped";
      return out;
    }
    std::this_thread::sleep_for(period);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (spec.name() == "fake:fail" && seq == total / 2) {
      out.state = v1::JOB_STATE_FAILED;
      out.reason = v1::FAILURE_REASON_NON_FINITE;
      out.message = "non-finite velocity on body 3 at step 12000 (fake)";
      return out;
    }
    if (cb.on_sample) cb.on_sample(MakeSample(spec, seq, wall));
    const auto now = std::chrono::steady_clock::now();
    if (cb.checkpoint_interval_s > 0 &&
        std::chrono::duration<double>(now - last_ckpt).count() >= cb.checkpoint_interval_s) {
      checkpoint(seq + 1);
      last_ckpt = now;
    }
  }
  v1::Sample last = MakeSample(spec, total - 1, 0);
  v1::JobResult& r = out.result;
  r.set_e0(0.6);
  r.set_dt_s(1e-5);
  r.set_dt_crit_s(1e-4);
  r.mutable_compaction()->set_steps(kCompactionSamples * spec.sampling().compaction_interval_steps());
  r.mutable_shear()->set_steps(last.step() - r.compaction().steps());
  r.set_q_peak_pa(last.q_pa());
  r.set_eps_ax_peak(last.eps_ax());
  r.set_q_crit_pa(last.q_pa());
  r.set_p_crit_pa(last.p_pa());
  r.set_m_crit(last.q_pa() / last.p_pa());
  r.set_e_crit(last.e());
  r.set_e_wor_crit(last.e_wor());
  r.set_z_crit(last.z());
  r.set_z_m_crit(last.z_m());
  r.set_rattler_fraction_crit(static_cast<double>(last.rattlers()) / spec.num_clumps());
  r.set_steps(last.step());
  r.set_wall_time_s(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  r.set_compaction_friction_deg(spec.compaction().friction_deg());
  r.set_max_wall_speed_m_s(spec.compaction().max_wall_speed_m_s());
  out.state = v1::JOB_STATE_COMPLETED;
  return out;
}

}  // namespace

v1::JobSpec WithDefaults(const v1::JobSpec& in) {
  v1::JobSpec s = in;
  if (!s.has_num_clumps()) s.set_num_clumps(7500);
  if (!s.has_confining_pressure_pa()) s.set_confining_pressure_pa(100e3);
  if (!s.has_seed()) s.set_seed(1);
  auto* c = s.mutable_compaction();
  using C = v1::CompactionSpec;
  SetDefault(c, &C::has_friction_deg, &C::set_friction_deg, 0.01);
  if (c->has_target_e0()) SetDefault(c, &C::has_friction_deg_start, &C::set_friction_deg_start, 27);
  SetDefault(c, &C::has_max_wall_speed_m_s, &C::set_max_wall_speed_m_s, 0.5);
  SetDefault(c, &C::has_servo_gain, &C::set_servo_gain, 0.25);
  SetDefault(c, &C::has_pressure_tolerance, &C::set_pressure_tolerance, 0.005);
  SetDefault(c, &C::has_unbalanced_max, &C::set_unbalanced_max, 1e-2);
  SetDefault(c, &C::has_bounding_fraction, &C::set_bounding_fraction, 0.2);
  auto* sh = s.mutable_shear();
  using S = v1::ShearSpec;
  SetDefault(sh, &S::has_inertial_number, &S::set_inertial_number, 2e-4);
  SetDefault(sh, &S::has_stop_strain, &S::set_stop_strain, 0.8);
  SetDefault(sh, &S::has_critical_strain_min, &S::set_critical_strain_min, 0.6);
  SetDefault(sh, &S::has_critical_strain_max, &S::set_critical_strain_max, 0.8);
  SetDefault(sh, &S::has_servo_gain, &S::set_servo_gain, 0.25);
  auto* nu = s.mutable_numerics();
  using N = v1::NumericsSpec;
  SetDefault(nu, &N::has_time_step_factor, &N::set_time_step_factor, 0.1);
  SetDefault(nu, &N::has_skin_factor, &N::set_skin_factor, 0.3);
  if (!nu->has_threads()) nu->set_threads(1);
  auto* sa = s.mutable_sampling();
  if (!sa->has_strain_interval()) sa->set_strain_interval(0.002);
  if (!sa->has_compaction_interval_steps()) sa->set_compaction_interval_steps(2000);
  auto* li = s.mutable_limits();
  if (!li->has_max_steps()) li->set_max_steps(50'000'000);
  auto fill = [](v1::ContactSpec* cs, double kn, double fmin, double fmax, double rmin, double rmax) {
    if (!cs->has_k_n_n_per_m()) cs->set_k_n_n_per_m(kn);
    if (!cs->has_kt_over_kn()) cs->set_kt_over_kn(0.37);
    if (!cs->has_friction_deg_min()) cs->set_friction_deg_min(fmin);
    if (!cs->has_friction_deg_max()) cs->set_friction_deg_max(fmax);
    if (!cs->has_restitution_min()) cs->set_restitution_min(rmin);
    if (!cs->has_restitution_max()) cs->set_restitution_max(rmax);
  };
  fill(s.mutable_material()->mutable_particle_particle(), 58250, 28, 44, 0.74, 0.84);
  fill(s.mutable_material()->mutable_particle_wall(), 77666, 0, 0, 0.70, 0.82);
  return s;
}

Status ValidateJobSpec(const v1::JobSpec& s) {
  std::vector<std::string> v;
  if (!(s.num_clumps() >= 1 && s.num_clumps() <= 200000))
    v.push_back(Range("num_clumps", s.num_clumps(), "[", 1, 200000, "]"));
  if (!(s.confining_pressure_pa() > 0 && s.confining_pressure_pa() <= 1e8))
    v.push_back(Range("confining_pressure_pa", s.confining_pressure_pa(), "(", 0, 1e8, "]"));
  if (!(s.shear().inertial_number() > 0 && s.shear().inertial_number() <= 0.1))
    v.push_back(Range("shear.inertial_number", s.shear().inertial_number(), "(", 0, 0.1, "]"));
  if (!(s.shear().stop_strain() > 0 && s.shear().stop_strain() <= 1.5))
    v.push_back(Range("shear.stop_strain", s.shear().stop_strain(), "(", 0, 1.5, "]"));
  if (!(s.numerics().threads() >= 1 && s.numerics().threads() <= 64))
    v.push_back(Range("numerics.threads", s.numerics().threads(), "[", 1, 64, "]"));
  if (!(s.sampling().strain_interval() > 0 && s.sampling().strain_interval() <= 0.1))
    v.push_back(Range("sampling.strain_interval", s.sampling().strain_interval(), "(", 0, 0.1, "]"));
  if (v.empty()) return Status::Ok();
  std::string m;
  for (const auto& x : v) m += (m.empty() ? "" : "; ") + x;
  return Status::InvalidArgument(m);
}

JobOutcome RunTriaxialTest(const v1::JobSpec& spec, const RunCallbacks& callbacks,
                           std::stop_token stop) {
  const v1::JobSpec s = WithDefaults(spec);
  if (Status st = ValidateJobSpec(s); !st.ok()) {
    JobOutcome out;
    out.state = v1::JOB_STATE_FAILED;
    out.reason = v1::FAILURE_REASON_INTERNAL;
    out.message = st.message();
    return out;
  }
  return RunFrom(s, 0, callbacks, stop);
}

JobOutcome ResumeTriaxialTest(const std::string& checkpoint, const RunCallbacks& callbacks,
                              std::stop_token stop) {
  JobOutcome bad;
  bad.state = v1::JOB_STATE_FAILED;
  bad.reason = v1::FAILURE_REASON_INTERNAL;
  bad.message = "corrupt checkpoint";
  const std::string magic = kMagic;
  if (checkpoint.compare(0, magic.size(), magic) != 0) return bad;
  const size_t nl = checkpoint.find('\n', magic.size());
  if (nl == std::string::npos) return bad;
  int64_t next = 0;
  try {
    next = std::stoll(checkpoint.substr(magic.size(), nl - magic.size()));
  } catch (...) {
    return bad;
  }
  v1::JobSpec spec;
  if (!spec.ParseFromString(checkpoint.substr(nl + 1)) || next < 0) return bad;
  return RunFrom(spec, next, callbacks, stop);
}

}  // namespace triax::protocol

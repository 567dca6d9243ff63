// The triaxial test of SPEC §3: generation, isotropic compaction, drained shear.
#include "triaxial/runner.h"

#include <fmt/format.h>
#include <google/protobuf/util/message_differencer.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>
#include <optional>
#include <stop_token>

#include "core/units.h"
#include "dem/simulation.h"
#include "dem/snapshot.h"
#include "triaxial/compaction.h"
#include "triaxial/measure.h"
#include "triaxial/particles.h"
#include "triaxial/sample.h"

namespace triax::protocol {
namespace {

using Clock = std::chrono::steady_clock;

constexpr int64_t kCheckEvery = Compactor::kCheckEvery;  // steps between wall-time checks
constexpr char kJobMagic[8] = {'T', 'R', 'I', 'A', 'X', 'J', 'O', 'B'};
constexpr uint32_t kJobVersion = 1;

// The cloud density a job uses: its spec's, or the N rule when unset (sample.h).
double CloudFraction(const v1::JobSpec& spec) {
  return spec.compaction().has_bounding_fraction() ? spec.compaction().bounding_fraction()
                                                   : DefaultCloudFraction(spec.num_clumps());
}

enum class PhaseId : int32_t { kCompaction = 1, kShear = 2, kDone = 3 };

// Everything of the protocol that a resumed run needs (plain data: written raw).
struct RunState {
  PhaseId phase = PhaseId::kCompaction;
  int32_t held_checks = 0;    // consecutive checks meeting the compaction stop rule
  double friction_deg = 0.0;  // current phi_comp
  double l0_compaction[3] = {0, 0, 0};
  double l0_shear[3] = {0, 0, 0};
  int64_t next_seq = 0;
  double next_sample_strain = 0.0;
  double wall_time_s = 0.0;  // accumulated up to the last checkpoint or resume
  int64_t compaction_steps = 0;
  double compaction_wall_s = 0.0, compaction_sim_s = 0.0;
  int64_t shear_start_step = 0;
  double shear_start_time_s = 0.0, shear_start_wall_s = 0.0;
  double e0 = 0.0;
  double q_peak = -1e300, eps_peak = 0.0;
  double sum_q = 0, sum_p = 0, sum_e = 0, sum_ewor = 0, sum_z = 0, sum_zm = 0, sum_rf = 0;
  int64_t n_crit = 0;
  int32_t lateral_off_samples = 0;  // consecutive shear samples with lateral stress off by > 20%
  double servo_integral[6] = {0, 0, 0, 0, 0, 0};  // integral part of each wall's speed [m/s]
};

v1::FailureReason ReasonOf(dem::EngineFailure f) {
  switch (f) {
    case dem::EngineFailure::kNonFinite:
      return v1::FAILURE_REASON_NON_FINITE;
    case dem::EngineFailure::kExcessiveOverlap:
      return v1::FAILURE_REASON_EXCESSIVE_OVERLAP;
    case dem::EngineFailure::kThroughWall:
      return v1::FAILURE_REASON_THROUGH_WALL;
    case dem::EngineFailure::kEnergyGrowth:
      return v1::FAILURE_REASON_ENERGY_GROWTH;
    case dem::EngineFailure::kTimeStepTooLarge:
      return v1::FAILURE_REASON_TIME_STEP_TOO_LARGE;
    default:
      return v1::FAILURE_REASON_INTERNAL;
  }
}

dem::Material MaterialOf(const v1::MaterialSpec& m) {
  dem::Material out;
  auto conv = [](const v1::ContactSpec& c, dem::ContactMaterial& d) {
    d.k_n_n_per_m = c.k_n_n_per_m();
    d.kt_over_kn = c.kt_over_kn();
    d.friction_deg = {c.friction_deg_min(), c.friction_deg_max()};
    d.restitution = {c.restitution_min(), c.restitution_max()};
    if (c.has_youngs_modulus_pa()) d.youngs_modulus_pa = c.youngs_modulus_pa();
    if (c.has_poisson_ratio()) d.poisson_ratio = c.poisson_ratio();
  };
  conv(m.particle_particle(), out.particle_particle);
  conv(m.particle_wall(), out.particle_wall);
  out.restitution_law = m.restitution_law() == v1::RESTITUTION_LAW_OVERLAP_END
                            ? dem::RestitutionLaw::kOverlapEnd
                            : dem::RestitutionLaw::kForceEnd;
  out.effective_mass = m.effective_mass() == v1::EFFECTIVE_MASS_MEMBER_SPHERE
                           ? dem::EffectiveMass::kMemberSphere
                           : dem::EffectiveMass::kWholeClump;
  out.contact_model = m.contact_model() == v1::CONTACT_MODEL_HERTZ_MINDLIN
                          ? dem::ContactModelKind::kHertzMindlin
                          : dem::ContactModelKind::kLinear;
  if (m.has_hertz_reference_overlap()) out.hertz_reference_overlap = m.hertz_reference_overlap();
  return out;
}

class TestRun {
 public:
  TestRun(v1::JobSpec spec, const RunCallbacks& cb, std::stop_token stop)
      : spec_(std::move(spec)), cb_(cb), stop_(std::move(stop)) {}

  JobOutcome Start() {
    dem::EngineOptions opt;
    opt.threads = spec_.numerics().threads();
    opt.skin_factor = spec_.numerics().skin_factor();
    opt.time_step_factor = spec_.numerics().time_step_factor();
    opt.allow_supercritical_dt = spec_.numerics().allow_supercritical_dt();
    opt.seed = spec_.seed();
    CloudSpec cloud;
    cloud.n = spec_.num_clumps();
    cloud.bounding_fraction = CloudFraction(spec_);
    cloud.seed = spec_.seed();
    cloud.scales = DrawScales(spec_.size(), cloud.n, spec_.seed());
    // The set-up before the first step polls the stop request too (generation polls it
    // inside; Initialize, ~0.3 s at 200,000 clumps, is one engine call): a cancel during it
    // ends the run at once, with no checkpoint (the spec alone gives that state again).
    auto sim = GenerateCloud(dem::ClumpTemplate::Tetrahedral(), MaterialOf(spec_.material()), opt,
                             cloud, stop_);
    if (!sim.ok()) {
      if (sim.status().code() == StatusCode::kCancelled) return Cancelled();
      return Fail(v1::FAILURE_REASON_GENERATION, sim.status().message());
    }
    sim_ = std::move(*sim);
    // A restored run takes the precision and the gravity from its checkpoint (the same
    // spec's).
    if (spec_.has_gravity_m_s2()) {
      const v1::Vector3& g = spec_.gravity_m_s2();
      sim_->set_gravity(Vec3(g.x(), g.y(), g.z()));
    }
    sim_->set_geometry_precision(spec_.numerics().contact_precision() ==
                                         v1::CONTACT_PRECISION_FLOAT_GEOMETRY
                                     ? dem::GeometryPrecision::kFloat
                                     : dem::GeometryPrecision::kDouble);
    if (stop_.stop_requested()) return Cancelled();
    Status init = sim_->Initialize();
    if (!init.ok()) {
      if (sim_->failure() != dem::EngineFailure::kNone)
        return Fail(ReasonOf(sim_->failure()), sim_->failure_message());
      return Fail(v1::FAILURE_REASON_INTERNAL, init.message());
    }
    if (stop_.stop_requested()) return Cancelled();
    st_.friction_deg = spec_.compaction().has_target_e0() ? spec_.compaction().friction_deg_start()
                                                          : spec_.compaction().friction_deg();
    const Vec3 l0 = BoxLengths(*sim_);
    for (int i = 0; i < 3; ++i) st_.l0_compaction[i] = l0[i];
    return Loop();
  }

  JobOutcome Resume(const std::string& bytes, const v1::JobSpec* expected) {
    Status s = Decode(bytes);
    if (!s.ok()) return Fail(v1::FAILURE_REASON_INTERNAL, "checkpoint unusable: " + s.message());
    if (expected && !google::protobuf::util::MessageDifferencer::Equals(WithDefaults(*expected),
                                                                        WithDefaults(spec_)))
      return Fail(v1::FAILURE_REASON_INTERNAL,
                  "checkpoint unusable: it is of another spec than the job's");
    if (stop_.stop_requested()) return Cancelled();  // the caller's checkpoint is this state
    return Loop();
  }

 private:
  double WallTime() const {
    return st_.wall_time_s + std::chrono::duration<double>(Clock::now() - segment_start_).count();
  }

  JobOutcome Fail(v1::FailureReason reason, std::string message) {
    JobOutcome o;
    o.state = v1::JOB_STATE_FAILED;
    o.reason = reason;
    o.message = std::move(message);
    FillResult(o.result);
    return o;
  }

  // Stops at the top of a step (the protocol state is that of a step boundary), handing the
  // caller a checkpoint first, so a daemon that stops jobs on SIGTERM resumes them exactly.
  // No checkpoint when no step was taken since the start or the resume (the spec or the
  // caller's checkpoint gives this state again), nor when the caller says it has no use for
  // one (a cancel: encoding 200,000 clumps takes ~1 s and the job's checkpoint is deleted).
  JobOutcome CancelledAtStepBoundary() {
    const bool wanted = !cb_.checkpoint_on_stop || cb_.checkpoint_on_stop();
    if (cb_.on_checkpoint && wanted && sim_->step_count() > segment_start_step_)
      cb_.on_checkpoint(Encode(), st_.next_seq);
    return Cancelled();
  }

  JobOutcome Cancelled() {
    JobOutcome o;
    o.state = v1::JOB_STATE_CANCELLED;
    o.message = "cancelled";
    FillResult(o.result);
    return o;
  }

  // Maps a non-OK engine status to the outcome.
  JobOutcome EngineStop(const Status& s) {
    if (s.code() == StatusCode::kCancelled) return Cancelled();
    if (sim_->failure() != dem::EngineFailure::kNone)
      return Fail(ReasonOf(sim_->failure()), sim_->failure_message());
    return Fail(v1::FAILURE_REASON_INTERNAL, s.message());
  }

  JobOutcome Loop() {
    segment_start_step_ = sim_->step_count();
    segment_start_ = Clock::now();
    last_checkpoint_ = segment_start_;
    if (st_.phase == PhaseId::kCompaction) {
      if (std::optional<JobOutcome> o = Compact()) return *o;
      if (std::optional<JobOutcome> o = StartShear()) return *o;
    }
    if (st_.phase == PhaseId::kShear) {
      if (std::optional<JobOutcome> o = Shear()) return *o;
    }
    JobOutcome done;
    done.state = v1::JOB_STATE_COMPLETED;
    FillResult(done.result);
    return done;
  }

  // Common per-check duties: the wall-time limit. Returns an outcome to stop. (Cancellation
  // is polled at the top of every step instead: one atomic load, at a clean state.)
  std::optional<JobOutcome> Check() {
    if (spec_.limits().has_wall_time_s() && WallTime() > spec_.limits().wall_time_s())
      return Fail(v1::FAILURE_REASON_WALL_TIME_LIMIT,
                  fmt::format("wall time {:.1f} s passed the limit {:.1f} s", WallTime(),
                              spec_.limits().wall_time_s()));
    return std::nullopt;
  }

  // Emits a sample; then, if due, a checkpoint. REQUIRES: the protocol state is that of the
  // start of the next step (so a resumed run continues exactly), or checkpoint == false.
  // A particle snapshot of kind `snapshot` goes with the sample when snapshots are on.
  void Emit(v1::Phase phase, const double* l0, bool checkpoint = true,
            v1::SnapshotKind snapshot = v1::SNAPSHOT_KIND_UNSPECIFIED) {
    v1::Sample s = Measure(*sim_, Vec3(l0[0], l0[1], l0[2]), phase, st_.next_seq, WallTime());
    ++st_.next_seq;
    if (phase == v1::PHASE_SHEAR) Accumulate(s);
    if (cb_.on_sample) cb_.on_sample(s);
    if (snapshot != v1::SNAPSHOT_KIND_UNSPECIFIED && cb_.on_snapshot &&
        spec_.sampling().snapshot_strain_interval() > 0.0)
      cb_.on_snapshot(TakeParticleSnapshot(*sim_, s, snapshot));
    if (checkpoint && cb_.on_checkpoint && cb_.checkpoint_interval_s > 0.0 &&
        std::chrono::duration<double>(Clock::now() - last_checkpoint_).count() >=
            cb_.checkpoint_interval_s) {
      cb_.on_checkpoint(Encode(), st_.next_seq);
      last_checkpoint_ = Clock::now();
    }
  }

  // Whether the sample thresholds crossed, [from, to) in steps of strain_interval, include a
  // multiple of snapshot_strain_interval. Derived from next_sample_strain alone (checkpointed),
  // so a resumed run takes the same snapshots.
  bool SnapshotDue(double from, double to) const {
    const double every = spec_.sampling().snapshot_strain_interval();
    if (every <= 0.0) return false;
    const double d = spec_.sampling().strain_interval();
    auto index = [every](double t) { return std::floor(t / every + 1e-6); };
    return index(to - d) > index(from - d);
  }

  void Accumulate(const v1::Sample& s) {
    if (s.q_pa() > st_.q_peak) {
      st_.q_peak = s.q_pa();
      st_.eps_peak = s.eps_ax();
    }
    const auto& h = spec_.shear();
    if (s.eps_ax() >= h.critical_strain_min() - 1e-12 &&
        s.eps_ax() <= h.critical_strain_max() + 1e-9) {
      st_.sum_q += s.q_pa();
      st_.sum_p += s.p_pa();
      st_.sum_e += s.e();
      st_.sum_ewor += s.e_wor();
      st_.sum_z += s.z();
      st_.sum_zm += s.z_m();
      st_.sum_rf += static_cast<double>(s.rattlers()) / sim_->num_bodies();
      ++st_.n_crit;
    }
    const double pc = spec_.confining_pressure_pa();
    const double lateral = 0.5 * (s.sigma_x_pa() + s.sigma_y_pa());
    st_.lateral_off_samples = std::abs(lateral / pc - 1.0) > 0.2 ? st_.lateral_off_samples + 1 : 0;
  }

  // Shear: sets the four lateral walls to the servo velocity for P_c: proportional,
  // v_p = gain (F_target - F) / (K_wall dt) with K_wall its contacts' one-step response
  // (sample.h), plus an integral part v_i += kIntegral v_p per step. The proportional part
  // alone leaves a steady error F_err = v K dt / gain whenever the wall must keep moving (a
  // dilating sample); relative to P_c it grows as 1/sqrt(P_c) at fixed I_n (6% at 1 kPa),
  // which the integral removes over ~1/kIntegral steps. Both parts and their sum are capped.
  // (Compaction's servo is Compactor::Servo, compaction.h.)
  void LateralServo(double target_pa, double gain, double cap) {
    constexpr double kIntegral = 0.01;
    dem::BoxBoundary& box = sim_->box();
    const Vec3 l = box.Lengths();
    for (int a : {0, 1})
      for (dem::Side side : {dem::Side::kLo, dem::Side::kHi}) {
        double f_err = 0.0;
        double speed = box.ServoSpeed(a, side, l, target_pa, gain, cap, sim_->dt(), &f_err);
        if (box.Stiffness(a, side) > 0.0) {
          double& vi = st_.servo_integral[2 * a + static_cast<int>(side)];
          vi = std::clamp(vi + kIntegral * speed, -cap, cap);
          speed = std::clamp(speed + vi, -cap, cap);
        }
        box.SetInwardSpeed(a, side, speed);
      }
  }

  std::optional<JobOutcome> Compact() {
    const auto& k = spec_.compaction();
    const double pc = spec_.confining_pressure_pa();
    const int64_t sample_every = spec_.sampling().compaction_interval_steps();
    CompactionControl control;
    control.pressure_pa = pc;
    control.servo_gain = k.servo_gain();
    control.servo_memory = k.servo_memory();
    control.servo_memory_dead_band = k.servo_memory_dead_band();
    control.max_wall_speed_m_s = k.max_wall_speed_m_s();
    control.pressure_tolerance = k.pressure_tolerance();
    control.unbalanced_max = k.unbalanced_max();
    if (k.has_target_e0()) control.target_e0 = k.target_e0();
    Compactor compactor(control);
    CompactionProgress progress{st_.friction_deg, st_.held_checks};
    sim_->SetParticleFriction(st_.friction_deg);
    if (sim_->step_count() == 0) Emit(v1::PHASE_COMPACTION, st_.l0_compaction);
    while (true) {
      if (sim_->step_count() >= spec_.limits().max_steps())
        return Fail(
            v1::FAILURE_REASON_STEP_LIMIT,
            fmt::format("step limit reached: limits.max_steps = {} steps of compaction, before "
                        "it held {} Pa with u_F < {} (P_w = {:.4g} Pa)",
                        spec_.limits().max_steps(), pc, k.unbalanced_max(),
                        WallStresses(*sim_).mean()));
      if (stop_.stop_requested()) return CancelledAtStepBoundary();
      compactor.Servo(*sim_);
      Status s = sim_->Step(1);
      if (!s.ok()) return EngineStop(s);
      const int64_t step = sim_->step_count();
      if (step % Compactor::kCheckEvery == 0) {
        if (auto o = Check()) return o;
        std::string why;
        const CompactionVerdict v = compactor.Check(*sim_, progress, &why);
        st_.friction_deg = progress.friction_deg;
        st_.held_checks = progress.held_checks;
        if (v == CompactionVerdict::kStalled) return Fail(v1::FAILURE_REASON_SERVO_STALLED, why);
        if (v == CompactionVerdict::kDone) break;
      }
      if (step % sample_every == 0) Emit(v1::PHASE_COMPACTION, st_.l0_compaction);
    }
    // Compaction over: its last sample (no checkpoint: the state is mid-transition).
    Emit(v1::PHASE_COMPACTION, st_.l0_compaction, false, v1::SNAPSHOT_KIND_COMPACTION_END);
    const dem::ContactStats c = sim_->Contacts();
    if (c.particle_contacts == 0 || sim_->num_bodies() - c.rattlers < 4)
      return Fail(v1::FAILURE_REASON_SAMPLE_TOO_SMALL,
                  fmt::format("{} clumps hold only {} particle contacts ({} rattlers): no contact "
                              "network to shear",
                              sim_->num_bodies(), c.particle_contacts, c.rattlers));
    st_.e0 = VoidRatio(*sim_);
    st_.compaction_steps = sim_->step_count();
    st_.compaction_sim_s = sim_->time_s();
    st_.compaction_wall_s = WallTime();
    return std::nullopt;
  }

  std::optional<JobOutcome> StartShear() {
    sim_->RestoreDrawnFriction();
    const Vec3 l0 = BoxLengths(*sim_);
    for (int i = 0; i < 3; ++i) st_.l0_shear[i] = l0[i];
    st_.shear_start_step = sim_->step_count();
    st_.shear_start_time_s = sim_->time_s();
    st_.shear_start_wall_s = WallTime();
    st_.next_sample_strain = spec_.sampling().strain_interval();
    st_.phase = PhaseId::kShear;
    sim_->box().Stop();
    Emit(v1::PHASE_SHEAR, st_.l0_shear);  // eps_ax = 0
    return std::nullopt;
  }

  std::optional<JobOutcome> Shear() {
    const auto& h = spec_.shear();
    const double pc = spec_.confining_pressure_pa();
    const dem::ClumpTemplate& t = sim_->body_template(0);
    // R_sph: the smallest member sphere of any clump (mixed sizes: the smallest size sets the
    // rate, the study's own rate when the smallest is the study's clump).
    double r_sph = 1e300;
    for (const dem::ClumpTemplate& tt : sim_->particles().templates)
      for (const auto& s : tt.spheres()) r_sph = std::min(r_sph, s.radius_m);
    // SPEC §3: eps_dot = I_n sqrt(P_c / (rho R_sph^2)) [1/s].
    const double rate = h.inertial_number() * std::sqrt(pc / (t.density_kg_m3() * r_sph * r_sph));
    // The lateral walls must be able to follow a dilating sample at ~eps_dot L: their cap is
    // the compaction cap or twice that speed, whichever is larger (with the compaction cap
    // alone, I_n = 1e-2 at 400 kPa lost P_c: the walls needed ~1 m/s).
    const double l_max = std::max(st_.l0_shear[0], st_.l0_shear[1]);
    const double cap = std::max(spec_.compaction().max_wall_speed_m_s(), 2.0 * rate * l_max);
    const double l0z = st_.l0_shear[2];
    while (true) {
      if (sim_->step_count() - st_.shear_start_step >= spec_.limits().max_steps())
        return Fail(v1::FAILURE_REASON_STEP_LIMIT,
                    fmt::format("step limit reached: limits.max_steps = {} steps of shear, "
                                "before eps_ax = {}",
                                spec_.limits().max_steps(), h.stop_strain()));
      if (stop_.stop_requested()) return CancelledAtStepBoundary();
      LateralServo(pc, h.servo_gain(), cap);
      const double lz = BoxLengths(*sim_).z();
      sim_->box().SetInwardSpeed(2, dem::Side::kLo, 0.0);
      sim_->box().SetInwardSpeed(2, dem::Side::kHi, rate * lz);  // true strain rate
      Status s = sim_->Step(1);
      if (!s.ok()) return EngineStop(s);
      const double eps = std::log(l0z / BoxLengths(*sim_).z());
      const bool last = eps >= h.stop_strain();
      if (eps >= st_.next_sample_strain - 1e-12 || last) {
        const double crossed_from = st_.next_sample_strain;
        while (st_.next_sample_strain <= eps + 1e-12)
          st_.next_sample_strain += spec_.sampling().strain_interval();
        if (last) st_.phase = PhaseId::kDone;
        Emit(v1::PHASE_SHEAR, st_.l0_shear, !last,
             last                                                ? v1::SNAPSHOT_KIND_SHEAR_END
             : SnapshotDue(crossed_from, st_.next_sample_strain) ? v1::SNAPSHOT_KIND_SHEAR
                                                                 : v1::SNAPSHOT_KIND_UNSPECIFIED);
        if (st_.lateral_off_samples > 25)
          return Fail(v1::FAILURE_REASON_SERVO_STALLED,
                      fmt::format("the lateral walls lost P_c = {} Pa (off by more than 20% for 25 "
                                  "samples)",
                                  pc));
      }
      if (last) break;
      if (sim_->step_count() % kCheckEvery == 0)
        if (auto o = Check()) return o;
    }
    st_.phase = PhaseId::kDone;
    return std::nullopt;
  }

  void FillResult(v1::JobResult& r) const {
    if (!sim_) return;
    r.set_e0(st_.e0);
    r.set_dt_s(sim_->dt());
    r.set_dt_crit_s(sim_->time_step().dt_crit_s);
    r.set_dt_crit_packing_s(sim_->time_step().dt_crit_packing_s);
    r.set_compaction_friction_deg(st_.friction_deg);
    r.set_max_wall_speed_m_s(spec_.compaction().max_wall_speed_m_s());
    r.set_bounding_fraction(CloudFraction(spec_));
    const double wall = WallTime();
    auto* c = r.mutable_compaction();
    if (st_.phase == PhaseId::kCompaction) {
      c->set_steps(sim_->step_count());
      c->set_simulated_time_s(sim_->time_s());
      c->set_wall_time_s(wall);
    } else {
      c->set_steps(st_.compaction_steps);
      c->set_simulated_time_s(st_.compaction_sim_s);
      c->set_wall_time_s(st_.compaction_wall_s);
      auto* s = r.mutable_shear();
      s->set_steps(sim_->step_count() - st_.shear_start_step);
      s->set_simulated_time_s(sim_->time_s() - st_.shear_start_time_s);
      s->set_wall_time_s(wall - st_.shear_start_wall_s);
    }
    if (st_.q_peak > -1e300) {
      r.set_q_peak_pa(st_.q_peak);
      r.set_eps_ax_peak(st_.eps_peak);
    }
    if (st_.n_crit > 0) {
      const double n = static_cast<double>(st_.n_crit);
      r.set_q_crit_pa(st_.sum_q / n);
      r.set_p_crit_pa(st_.sum_p / n);
      r.set_m_crit(st_.sum_p > 0 ? st_.sum_q / st_.sum_p : 0.0);
      r.set_e_crit(st_.sum_e / n);
      r.set_e_wor_crit(st_.sum_ewor / n);
      r.set_z_crit(st_.sum_z / n);
      r.set_z_m_crit(st_.sum_zm / n);
      r.set_rattler_fraction_crit(st_.sum_rf / n);
    }
    r.set_steps(sim_->step_count());
    r.set_wall_time_s(wall);
  }

  // Checkpoint: magic, version, spec bytes, RunState, engine bytes, FNV-1a of all before it.
  std::string Encode() const {
    RunState st = st_;
    st.wall_time_s = WallTime();
    std::string out(kJobMagic, 8);
    auto put = [&out](const void* p, size_t n) { out.append(static_cast<const char*>(p), n); };
    put(&kJobVersion, 4);
    const std::string spec = spec_.SerializeAsString();
    const uint64_t spec_len = spec.size();
    put(&spec_len, 8);
    out += spec;
    put(&st, sizeof(st));
    const std::string engine = sim_->SerializeState();
    const uint64_t engine_len = engine.size();
    put(&engine_len, 8);
    out += engine;
    const uint64_t h = dem::Fnv1a64(out, 0, out.size());
    put(&h, 8);
    return out;
  }

  Status Decode(const std::string& b) {
    if (b.size() < 8 + 4 + 8 + sizeof(RunState) + 8 + 8 || std::memcmp(b.data(), kJobMagic, 8) != 0)
      return Status::DataLoss("not a triax job checkpoint");
    uint64_t h = 0;
    std::memcpy(&h, b.data() + b.size() - 8, 8);
    if (h != dem::Fnv1a64(b, 0, b.size() - 8))
      return Status::DataLoss("job checkpoint corrupt (hash)");
    size_t pos = 8;
    uint32_t version = 0;
    std::memcpy(&version, b.data() + pos, 4);
    pos += 4;
    if (version != kJobVersion)
      return Status::DataLoss(fmt::format("job checkpoint version {}", version));
    uint64_t spec_len = 0;
    std::memcpy(&spec_len, b.data() + pos, 8);
    pos += 8;
    if (spec_len > b.size() - pos) return Status::DataLoss("job checkpoint truncated");
    if (!spec_.ParseFromArray(b.data() + pos, static_cast<int>(spec_len)))
      return Status::DataLoss("job checkpoint: bad spec");
    pos += spec_len;
    if (sizeof(RunState) > b.size() - pos) return Status::DataLoss("job checkpoint truncated");
    std::memcpy(static_cast<void*>(&st_), b.data() + pos, sizeof(RunState));
    pos += sizeof(RunState);
    uint64_t engine_len = 0;
    if (8 > b.size() - pos) return Status::DataLoss("job checkpoint truncated");
    std::memcpy(&engine_len, b.data() + pos, 8);
    pos += 8;
    if (engine_len != b.size() - pos - 8) return Status::DataLoss("job checkpoint: engine length");
    auto sim =
        dem::Simulation::DeserializeState(b.substr(pos, engine_len), spec_.numerics().threads());
    if (!sim.ok()) return sim.status();
    sim_ = std::move(*sim);
    return Status::Ok();
  }

  v1::JobSpec spec_;
  const RunCallbacks& cb_;
  std::stop_token stop_;
  std::unique_ptr<dem::Simulation> sim_;
  RunState st_;
  Clock::time_point segment_start_ = Clock::now();
  int64_t segment_start_step_ = 0;  // the step this run (or resume) started at
  Clock::time_point last_checkpoint_ = Clock::now();
};

JobOutcome InternalFailure(std::string message) {
  JobOutcome o;
  o.state = v1::JOB_STATE_FAILED;
  o.reason = v1::FAILURE_REASON_INTERNAL;
  o.message = std::move(message);
  return o;
}

}  // namespace

JobOutcome RunTriaxialTest(const v1::JobSpec& spec_in, const RunCallbacks& callbacks,
                           std::stop_token stop) {
  const v1::JobSpec spec = WithDefaults(spec_in);
  if (Status s = ValidateJobSpec(spec); !s.ok()) return InternalFailure(s.message());
  try {
    TestRun run(spec, callbacks, std::move(stop));
    return run.Start();
  } catch (const std::exception& e) {
    return InternalFailure(fmt::format("internal error: {}", e.what()));
  }
}

JobOutcome ResumeTriaxialTest(const std::string& checkpoint, const RunCallbacks& callbacks,
                              std::stop_token stop, const v1::JobSpec* expected) {
  try {
    TestRun run(v1::JobSpec{}, callbacks, std::move(stop));
    return run.Resume(checkpoint, expected);
  } catch (const std::exception& e) {
    return InternalFailure(fmt::format("internal error: {}", e.what()));
  }
}

}  // namespace triax::protocol

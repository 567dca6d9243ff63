// Isotropic compaction (SPEC §3 step 2): the one loop shared by the triaxial runner and
// `triax lab bench`'s packings (CompactIsotropic in sample.h).
//
// The servo: each of the six walls moves with the speed that would cancel its force error
// through its own contacts' one-step response, v = gain (F_target - F) / (K_wall dt)
// (K_wall = sum of K_n + c_n/dt over its contacts, walls.h), capped at max_wall_speed; a
// wall touching nothing moves at the cap; a wall within half the pressure tolerance stands
// still (a dead band: u_F then falls ~10x faster at 0.25 kPa with phi_comp = 0.01 deg).
// With servo_memory m > 0 (YADE's "steady flow" servo, the study's compaction; the job's
// default since 2026-12-20): v = gain clamp((F_target - F) / (K_wall dt), +-cap) + m v_prev,
// over the same K_wall (YADE divides by K_n alone, which locks into a limit cycle at time-step
// factors <= 0.1 here), with the dead band only if servo_memory_dead_band; v_prev is the
// wall's own velocity, so the servo keeps no state of its own and a checkpoint continues it.
// Every kCheckEvery steps the controller checks:
//  - the stop rule: |P_w / P_c - 1| < tolerance and 0 < u_F < unbalanced_max, held at two
//    consecutive checks (held_checks is part of the caller's checkpointed state);
//  - in e_0 mode: while the sample is looser than the target, phi_comp is lowered by 1 %
//    per check (not below 0.01 deg), and the stop rule waits;
//  - the stall watch: some wall stress more than max(2 %, 4 x tolerance) off P_c for
//    kStallChecks checks while no box length moved by 1e-4 (relative): walls caught in a
//    period-2 limit cycle (see the servo history in docs/results.md) end the compaction
//    with a message instead of running to the wall-time limit. Not checkpointed: a resumed
//    run starts a new window.
//
// Thread safety: an object per run, on the caller's Simulation.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "core/math.h"
#include "dem/simulation.h"

namespace triax::protocol {

struct CompactionControl {
  double pressure_pa = 100e3;           // P_c [Pa], > 0
  double servo_gain = 0.5;              // dimensionless, (0, 1]
  double servo_memory = 0.0;            // [0, 1): the share of the last step's speed kept
  bool servo_memory_dead_band = false;  // with servo_memory > 0: the dead band too
  double max_wall_speed_m_s = 0.5;      // cap on each wall's speed [m/s]
  double pressure_tolerance = 0.005;    // |P_w/P_c - 1| < this
  double unbalanced_max = 1e-2;         // u_F < this
  std::optional<double> target_e0;      // e_0 mode when set
};

// The checkpointed part of a compaction's progress.
// Under gravity (Simulation::gravity, along -z: job_spec.cc) the bottom wall carries the
// weight besides P_c: it is held fixed, and the servos and the stop rule use the other five
// walls. The stresses the compaction drives to P_c: each axis' mean face stress, on the
// weight's axis the top wall's own.
bool HoldsBottomWall(const dem::Simulation& sim);
Vec3 ServoedStresses(const dem::Simulation& sim);

struct CompactionProgress {
  double friction_deg = 0.0;  // current phi_comp [deg]
  int32_t held_checks = 0;    // consecutive checks meeting the stop rule
};

enum class CompactionVerdict { kGoOn, kDone, kStalled };

class Compactor {
 public:
  static constexpr int64_t kCheckEvery = 100;  // steps between checks
  static constexpr int32_t kStallChecks = 200;

  explicit Compactor(const CompactionControl& c) : c_(c) {}

  // Sets the six walls' velocities for the next step.
  void Servo(dem::Simulation& sim) const;

  // Call after a step whose count is a multiple of kCheckEvery. Updates `p` (and the
  // particles' friction in e_0 mode). kStalled fills *why.
  CompactionVerdict Check(dem::Simulation& sim, CompactionProgress& p, std::string* why);

  const CompactionControl& control() const { return c_; }

 private:
  CompactionControl c_;
  int32_t stall_checks_ = 0;
  Vec3 stall_lengths_ = Vec3::Zero();
};

}  // namespace triax::protocol

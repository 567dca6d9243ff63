#include "triaxial/compaction.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "triaxial/measure.h"
#include "triaxial/sample.h"

namespace triax::protocol {

bool HoldsBottomWall(const dem::Simulation& sim) { return sim.gravity().z() < 0.0; }

Vec3 ServoedStresses(const dem::Simulation& sim) {
  Vec3 s = WallStresses(sim);
  if (HoldsBottomWall(sim)) {
    const dem::BoxBoundary& box = sim.box();
    s.z() = box.NormalForce(2, dem::Side::kHi) / dem::BoxBoundary::FaceArea(box.Lengths(), 2);
  }
  return s;
}

void Compactor::Servo(dem::Simulation& sim) const {
  dem::BoxBoundary& box = sim.box();
  const Vec3 l = box.Lengths();
  const double dead_band = 0.5 * c_.pressure_tolerance;
  const bool hold_bottom = HoldsBottomWall(sim);
  for (int a = 0; a < 3; ++a)
    for (dem::Side side : {dem::Side::kLo, dem::Side::kHi}) {
      if (hold_bottom && a == 2 && side == dem::Side::kLo) {
        box.SetInwardSpeed(a, side, 0.0);
        continue;
      }
      const double area = dem::BoxBoundary::FaceArea(l, a);
      double f_err = 0.0;
      double speed = 0.0;
      if (c_.servo_memory > 0.0) {
        // YADE's steady-flow servo, over the wall's one-step response K_n + c_n/dt as the
        // damped servo (walls.h; YADE's counts K_n alone, and that form locks into a limit
        // cycle at dt factors <= 0.1, where c_n/dt outgrows K_n); the full-gap speed is
        // clamped, then the gain, then the memory (YADE's order).
        f_err = box.ForceError(a, side, l, c_.pressure_pa);
        const double k_wall = box.Stiffness(a, side);
        const double cap = c_.max_wall_speed_m_s;
        const double full = k_wall > 0.0 ? std::clamp(f_err / (k_wall * sim.dt()), -cap, cap) : cap;
        speed = c_.servo_gain * full + c_.servo_memory * box.InwardSpeed(a, side);
      } else {
        speed = box.ServoSpeed(a, side, l, c_.pressure_pa, c_.servo_gain, c_.max_wall_speed_m_s,
                               sim.dt(), &f_err);
      }
      const bool dead_band_on = c_.servo_memory == 0.0 || c_.servo_memory_dead_band;
      if (dead_band_on && std::abs(f_err) < dead_band * c_.pressure_pa * area) speed = 0.0;
      box.SetInwardSpeed(a, side, speed);
    }
}

CompactionVerdict Compactor::Check(dem::Simulation& sim, CompactionProgress& p, std::string* why) {
  const double pc = c_.pressure_pa;
  const Vec3 sw = ServoedStresses(sim);
  const double pw = sw.mean();
  const double uf = sim.UnbalancedForce();
  const bool stable =
      std::abs(pw / pc - 1.0) < c_.pressure_tolerance && uf < c_.unbalanced_max && uf > 0.0;
  const bool lowering = c_.target_e0 && p.friction_deg > 0.01 && VoidRatio(sim) > *c_.target_e0;
  if (lowering) {
    p.friction_deg = std::max(0.01, p.friction_deg * 0.99);
    sim.SetParticleFriction(p.friction_deg);
  }
  // The stall watch. A servo that moves its walls (outside its dead band) changes the box
  // by ~10x more than 1e-4 over the window even at 0.25 kPa, 2 % off and N = 20,000.
  const double stall_off = std::max(0.02, 4.0 * c_.pressure_tolerance);
  const double off = (sw / pc - Vec3::Ones()).cwiseAbs().maxCoeff();
  if (off > stall_off) {
    const Vec3 lb = BoxLengths(sim);
    if (stall_checks_ == 0) stall_lengths_ = lb;
    if (++stall_checks_ >= kStallChecks) {
      const double moved = (lb.cwiseQuotient(stall_lengths_) - Vec3::Ones()).cwiseAbs().maxCoeff();
      if (moved < 1e-4) {
        if (why)
          *why = fmt::format(
              "compaction servo stalled: no wall moved the box by more than 1e-4 in {} steps "
              "while the wall stresses ({:.4g}, {:.4g}, {:.4g}) Pa stayed up to {:.0f}% off "
              "P_c = {:.4g} Pa (u_F = {:.3g})",
              kStallChecks * kCheckEvery, sw.x(), sw.y(), sw.z(), 100 * off, pc, uf);
        return CompactionVerdict::kStalled;
      }
      stall_checks_ = 0;
    }
  } else {
    stall_checks_ = 0;
  }
  p.held_checks = stable && !lowering ? p.held_checks + 1 : 0;
  return p.held_checks >= 2 ? CompactionVerdict::kDone : CompactionVerdict::kGoOn;
}

}  // namespace triax::protocol

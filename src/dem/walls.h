// Wall: an infinite plane that interacts with particles, never with other walls (SPEC §1).
//
// The wall is the set of points x with (x - point) . normal = 0; particles live on the side
// the normal points to. Its motion is imposed (velocity [m/s]); the engine reports, after
// each force evaluation, the force the particles exert on it [N], its contact count and the
// summed normal stiffness of its active contacts [N/m] (what a stiffness-based servo needs).
//
// Thread safety: plain value, owned by Simulation.
#pragma once

#include "core/math.h"

namespace triax::dem {

struct Wall {
  Vec3 point_m = Vec3::Zero();       // a point on the plane [m]
  Vec3 normal = Vec3::UnitZ();       // unit normal, pointing into the sample
  Vec3 velocity_m_s = Vec3::Zero();  // imposed velocity [m/s]

  // Reported by the last force evaluation:
  Vec3 force_n = Vec3::Zero();  // force exerted by the particles on the wall [N]
  // Sum of K_n + c_n / dt over the wall's touching sphere contacts [N/m]: the force
  // response to a displacement made in one step (elastic spring plus dashpot), which the
  // stress servos divide by. Counting K_n alone let the servos overshoot and lock into a
  // period-2 limit cycle wherever c_n / dt is comparable to K_n (small e_n or small dt).
  double stiffness_n_per_m = 0.0;
  int contacts = 0;  // touching sphere-wall pairs

  // Signed distance [m] of x from the plane, positive on the sample side.
  double Distance(const Vec3& x) const { return (x - point_m).dot(normal); }
  // Normal force magnitude pushing the wall outwards [N]: -force . normal.
  double NormalForce() const { return -force_n.dot(normal); }
};

}  // namespace triax::dem

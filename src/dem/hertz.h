// Restitution <-> damping for the Hertz normal law with the Tsuji dashpot (HertzMindlin,
// contact_model.h).
//
// Normal law: F_n = k_h delta^{3/2} + c_h delta^{1/4} d(delta)/dt, clamped at F_n >= 0, with
// k_h = 4/3 E* sqrt(R*). Scaling delta by (m* v0^2 / k_h)^{2/5} and time by that over v0 gives
//     x'' = -x^{3/2} - gamma x^{1/4} x',   x(0) = 0, x'(0) = 1,
// with the dimensionless damping gamma = c_h / sqrt(m* k_h): the restitution depends on gamma
// alone, not on the impact speed (Tsuji et al. 1992, the reason for the delta^{1/4}).
//
// Two mappings e_n -> gamma, chosen by Material::restitution_law as for the linear law:
//  - force-ended (kForceEnd, default): the contact ends when F_n reaches 0 (the engine's rule,
//    it never attracts); e(gamma) is that ODE's exit speed, integrated once by RK4 into a table
//    of 1,200 log-spaced gamma and inverted by interpolation (relative error < 1e-4, checked
//    against direct integrations in hertz_test.cc). The engine then measures e_n itself.
//  - the standard mapping (kOverlapEnd): gamma = 2 sqrt(5/6) sqrt(3/2) |beta| with
//    beta = ln e / sqrt(ln^2 e + pi^2), the linear oscillator's damping ratio (what LIGGGHTS'
//    hertz model and EDEM use). It is not the Hertz oscillator's inverse: the engine measures
//    a restitution that differs from e_n (0.551 at e_n = 0.5, +10 %; hertz_test.cc).
//
// Thread safety: the table is built once, on first use, thread-safely (function-local static).
#pragma once

#include "core/status.h"
#include "dem/restitution.h"

namespace triax::dem {

// Restitution of the force-ended Hertz-Tsuji collision with damping gamma >= 0 (the table).
double HertzRestitutionForceEnd(double gamma);

// The scaled collision integrated directly by RK4 with `steps_per_unit` steps per unit of
// scaled time (the table uses 2,000): exit speed (the restitution), contact duration and
// largest overlap, in scaled units (delta_0 = (m* v0^2/k_h)^{2/5}, T = delta_0 / v0).
struct HertzCollision {
  double restitution = 0.0;
  double contact_time = 0.0;
  double max_overlap = 0.0;
};
HertzCollision HertzCollisionScaled(double gamma, int steps_per_unit);
double HertzRestitutionForceEndDirect(double gamma, int steps_per_unit);
// gamma with HertzRestitutionForceEnd(gamma) == e_n. InvalidArgument unless 0 < e_n <= 1.
Result<double> HertzDampingForceEnd(double e_n);
// The standard mapping above. InvalidArgument unless 0 < e_n <= 1.
Result<double> HertzDampingStandard(double e_n);
Result<double> HertzDamping(RestitutionLaw law, double e_n);

// Duration of the undamped Hertz collision in scaled time: 2 (5/4)^{2/5} (2/5) B(2/5, 1/2)
// = 3.2183; t_c = this * (m*/k_h)^{2/5} v0^{-1/5} = 2.8683 (m*^2 / (E*^2 R* v0))^{1/5}.
double HertzContactTimeScaled();

}  // namespace triax::dem

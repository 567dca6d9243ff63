// Units and sign conventions, stated once for the whole code base.
//
// Everything inside triax is SI: m, kg, s, N, Pa, rad, J. A value in any other unit carries
// the unit in its name (friction_deg, confining_pressure_kpa); dimensionless values say so.
//
// Sign conventions (SPEC §2, §4):
//  - overlap delta > 0 when two bodies interpenetrate;
//  - a contact's normal n points from body B to body A, so the normal force on A is +F_n n;
//  - compression positive for stresses and strains (eps_ax = ln(L0/L) > 0 when shortened).
#pragma once

#include <numbers>

namespace triax {

inline constexpr double kPi = std::numbers::pi;
inline constexpr double DegToRad(double deg) { return deg * kPi / 180.0; }

}  // namespace triax

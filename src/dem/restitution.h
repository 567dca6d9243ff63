// Restitution <-> damping for the linear spring-dashpot normal law (SPEC §2).
//
// Normal law: F_n = k_n delta + c_n d(delta)/dt, clamped at F_n >= 0 (never attractive).
// For a binary collision the motion is that of one damped oscillator of mass m* (the
// effective mass): omega0 = sqrt(k_n / m*), beta = c_n / (2 m*), and the dimensionless
// damping ratio xi = beta / omega0 = c_n / (2 sqrt(m* k_n)). The restitution coefficient
// depends on xi alone, so everything here works in xi; DampingCoefficient() turns it into
// c_n [N s/m].
//
// Two ends of contact:
//  - overlap-based (kOverlapEnd): the contact ends when delta returns to 0. Closed form
//      xi = -ln(e) / sqrt(pi^2 + ln^2 e),   e = exp(-pi xi / sqrt(1 - xi^2)) for xi < 1.
//  - force-based (kForceEnd, the paper's choice and the default): the contact ends when
//    F_n reaches 0, before delta vanishes (Schwager & Poeschel 2007, Phys. Rev. E 75, 051304).
//    e(xi) is closed form piecewise (under-, critically and over-damped), is defined and
//    strictly decreasing for all xi in [0, inf), with e(0) = 1 and e -> 0 as xi -> inf;
//    its inverse has no closed form and is found by Newton-Raphson with a bisection fallback.
// Because no force attracts, a simulation run with the overlap-based xi still ends its
// contacts at F_n = 0, so it measures RestitutionForceEnd(DampingRatioOverlapEnd(e_n)),
// a little above e_n.
//
// Edge cases: e_n -> 1 gives xi -> 0 (no damping). e_n -> 0 gives xi -> inf for the
// force-based form (e ~ 1/(4 xi^2) for large xi) but xi -> 1 (critical damping) for the
// overlap-based closed form. e_n must be in (0, 1]; e_n = 1 returns xi = 0 exactly.
// Below ~1e-320 e underflows doubles and is clamped to the smallest positive double.
// A negative, NaN or infinite xi gives NaN from the three restitution functions.
//
// Thread safety: pure functions.
#pragma once

#include "core/status.h"

namespace triax::dem {

enum class RestitutionLaw {
  kForceEnd = 0,    // Schwager & Poeschel: contact ends at F_n = 0 (default)
  kOverlapEnd = 1,  // classic closed form: contact ends at delta = 0
};

// Restitution measured when a contact with damping ratio xi >= 0 ends at F_n = 0.
// Dimensionless, in (0, 1]. REQUIRES: xi >= 0 and finite.
double RestitutionForceEnd(double xi);

// Restitution of the overlap-based theory for xi in [0, 1): exp(-pi xi/sqrt(1-xi^2)).
// For xi >= 1 the overdamped overlap never returns to 0 and this returns 0.
double RestitutionOverlapEnd(double xi);

// Duration omega0 * t_c (dimensionless) of a force-ended contact with damping ratio xi:
// the contact lasts t_c = ContactPhaseForceEnd(xi) / omega0 seconds. REQUIRES: xi >= 0.
double ContactPhaseForceEnd(double xi);

// Closed-form damping ratio for the overlap-based end of contact.
// Returns InvalidArgument naming e_n unless 0 < e_n <= 1.
Result<double> DampingRatioOverlapEnd(double e_n);

// Damping ratio xi with RestitutionForceEnd(xi) == e_n to 1e-10 relative, by Newton-Raphson
// in ln(xi) (where -ln e is increasing and convex) kept inside a proven bracket, bisecting
// whenever a step leaves it (never returns a silent 0).
// Returns InvalidArgument naming e_n unless 0 < e_n <= 1, and Internal if the solver fails
// to converge (not expected for any e_n in (0, 1]).
Result<double> DampingRatioForceEnd(double e_n);

// Damping ratio for the chosen law.
Result<double> DampingRatio(RestitutionLaw law, double e_n);

// c_n [N s/m] = 2 xi sqrt(m_eff k_n). m_eff [kg] > 0, k_n [N/m] > 0.
double DampingCoefficient(double xi, double m_eff_kg, double k_n_n_per_m);

}  // namespace triax::dem

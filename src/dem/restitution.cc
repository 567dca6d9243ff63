// Restitution <-> damping for the linear spring-dashpot normal law (see restitution.h).
//
// Derivation used throughout (time in units of 1/omega0, velocity in units of v0):
//   delta'' + 2 xi delta' + delta = 0,  delta(0) = 0,  delta'(0) = 1,
//   F / (m* omega0 v0) = delta + 2 xi delta'.
// Write tau = omega0 t_c for the force-ended contact phase.
//
//  - Underdamped, xi = sin(a), w = sqrt(1 - xi^2) = cos(a):
//      delta = e^{-xi t} sin(w t) / w,
//      F ~ e^{-xi t} [cos(2a) sin(w t) + sin(2a) cos(w t)] = e^{-xi t} sin(w t + 2a),
//    because (1 - 2 xi^2) = cos(2a) and 2 xi w = sin(2a). So F = 0 first at
//    w t_c = pi - 2a = 2 acos(xi) = 2 atan2(w, xi): one expression for all xi in [0, 1),
//    with no branch at xi = 1/sqrt(2) (where Schwager & Poeschel switch arctan forms).
//  - Overdamped, xi = cosh(b), W = sqrt(xi^2 - 1) = sinh(b):
//      delta = e^{-xi t} sinh(W t) / W,  F ~ e^{-xi t} sinh(2b - W t),
//    since 2 xi^2 - 1 = cosh(2b) and 2 xi W = sinh(2b), i.e. tanh(W t_c) = 2 xi W / (2 xi^2 - 1)
//    gives W t_c = 2b = 2 asinh(W).
//  - Critical, xi = 1: delta = t e^{-t}, F ~ (2 - t) e^{-t}, so tau = 2.
// Hence, with s = xi^2 - 1,
//      tau(xi) = 2 g(s),  g(s) = asin(sqrt(-s)) / sqrt(-s)  (s < 0),
//                               asinh(sqrt(s)) / sqrt(s)   (s > 0),  g(0) = 1,
// and g is analytic in s: g(s) = 1 - s/6 + 3 s^2/40 - 5 s^3/112 + ... (the series of asin and
// asinh), which removes the 0/0 at xi = 1.
//
// At t_c the velocity is delta'(t_c) = -e^{-xi tau} in every regime (substituting the
// half-angle identities above gives cos(pi - 2a) - tan(a) sin(pi - 2a) = -1 and
// cosh(2b) - coth(b) sinh(2b) = -1; at xi = 1, (1 - 2) e^{-2}), so
//      e(xi) = exp(-h(xi)),  h(xi) = xi tau(xi).
// h is 0 at xi = 0, strictly increasing, h ~ pi xi for small xi and h ~ 2 ln(2 xi) for large
// xi, so e ~ 1 / (4 xi^2): no exponential underflow until xi ~ 1e161.
#include "dem/restitution.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>

namespace triax::dem {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// |s| below which the truncated series of g and h' are used. For g the first omitted term is
// 5/112 |s|^3 ~ 4e-20; the direct formulas are themselves exact to rounding except at s = 0.
constexpr double kSeriesG = 1e-6;
// For h'(xi) the direct formula cancels like eps / |s|; below 1e-4 the series (error ~|s|^3
// ~1e-12) is the better of the two. h' only steers Newton, so 1e-12 is ample.
constexpr double kSeriesDh = 1e-4;

// Damping-regime quantities for one xi >= 0.
struct Regime {
  double s;             // xi^2 - 1, computed without cancellation as (xi - 1)(xi + 1)
  double root;          // sqrt(|s|): w (underdamped) or W (overdamped); 0 when critical
  double xi_over_root;  // xi / root, overflow-safe for large xi; unused when root == 0
};

Regime MakeRegime(double xi) {
  Regime r;
  if (xi < 2.0) {
    // (xi - 1) is exact (Sterbenz) near 1, so s keeps full relative precision there.
    r.s = (xi - 1.0) * (xi + 1.0);
    r.root = std::sqrt(std::fabs(r.s));
    r.xi_over_root = r.root > 0.0 ? xi / r.root : 0.0;
  } else {
    // Scale by xi so that W = xi sqrt(1 - 1/xi^2) never overflows, even at DBL_MAX.
    const double inv = 1.0 / xi;
    const double q = std::sqrt((1.0 - inv) * (1.0 + inv));
    r.s = xi * xi - 1.0;  // may overflow to inf for xi > 1e154; only its sign is used then
    r.root = xi * q;
    r.xi_over_root = 1.0 / q;
  }
  return r;
}

// g(s) of the file comment: tau = 2 g. xi >= 0.
double PhaseHalf(double xi, const Regime& r) {
  if (std::fabs(r.s) < kSeriesG) return 1.0 + r.s * (-1.0 / 6.0 + r.s * (3.0 / 40.0));
  if (r.s < 0.0) {
    // acos(xi) written as atan2(w, xi): accurate both near xi = 0 and near xi = 1.
    return std::atan2(r.root, xi) / r.root;
  }
  return std::asinh(r.root) / r.root;
}

// h(xi) = xi tau(xi) = -ln e(xi).
double LogInverseRestitution(double xi) {
  const Regime r = MakeRegime(xi);
  if (r.s > 0.0 && std::fabs(r.s) >= kSeriesG) {
    // xi tau = 2 asinh(W) (xi / W): avoids the product xi * (tiny tau) at large xi.
    return 2.0 * std::asinh(r.root) * r.xi_over_root;
  }
  return 2.0 * xi * PhaseHalf(xi, r);
}

// dh/dxi.
//  underdamped: h = 2 xi A / w, A = acos(xi), A' = -1/w, w' = -xi/w  =>  h' = 2 (A - xi w) / w^3
//  overdamped:  h = 2 xi B / W, B = acosh(xi), B' = 1/W, W' = xi/W   =>  h' = 2 (xi W - B) / W^3
//  near s = 0:  h' = 2 g + 4 (1 + s) g'(s) = 4/3 - 2 s / 5 + 3 s^2 / 14 + O(s^3).
// Both closed forms tend to 4/3 at xi = 1; h'(0) = pi and h' ~ 2 / xi for large xi.
double LogInverseRestitutionDerivative(double xi) {
  const Regime r = MakeRegime(xi);
  if (std::fabs(r.s) < kSeriesDh) return 4.0 / 3.0 + r.s * (-2.0 / 5.0 + r.s * (3.0 / 14.0));
  if (r.s < 0.0) {
    const double a = std::atan2(r.root, xi);
    return 2.0 * (a - xi * r.root) / (r.root * r.root * r.root);
  }
  // 2 (xi W - B) / W^3 = (2 / W) (xi / W - (B / W) / W), ordered so nothing overflows.
  const double b = std::asinh(r.root);
  return (2.0 / r.root) * (r.xi_over_root - (b / r.root) / r.root);
}

bool ValidDampingRatio(double xi) { return std::isfinite(xi) && xi >= 0.0; }

// e_n must lie in (0, 1]; NaN fails both comparisons and is rejected too.
Status CheckRestitution(double e_n) {
  if (e_n > 0.0 && e_n <= 1.0) return Status::Ok();
  std::ostringstream msg;
  msg.precision(17);
  msg << "e_n: " << e_n << " is outside (0, 1]";
  return Status::InvalidArgument(msg.str());
}

}  // namespace

double RestitutionForceEnd(double xi) {
  if (!ValidDampingRatio(xi)) return kNaN;  // REQUIRES violated
  // The true e stays positive for every finite xi but drops below the smallest subnormal for
  // xi > ~1e161 (e ~ 1/(4 xi^2)); clamp so the documented range (0, 1] still holds there.
  return std::max(std::exp(-LogInverseRestitution(xi)), std::numeric_limits<double>::denorm_min());
}

double RestitutionOverlapEnd(double xi) {
  if (!ValidDampingRatio(xi)) return kNaN;  // REQUIRES violated
  if (xi >= 1.0) return 0.0;  // overdamped: delta never returns to 0 (header contract)
  // Overlap returns to 0 at w t = pi, so e = exp(-xi pi / w), w = sqrt(1 - xi^2).
  const double w = std::sqrt((1.0 - xi) * (1.0 + xi));
  return std::exp(-kPi * xi / w);
}

double ContactPhaseForceEnd(double xi) {
  if (!ValidDampingRatio(xi)) return kNaN;  // REQUIRES violated
  const Regime r = MakeRegime(xi);
  return 2.0 * PhaseHalf(xi, r);
}

Result<double> DampingRatioOverlapEnd(double e_n) {
  TRIAX_RETURN_IF_ERROR(CheckRestitution(e_n));
  if (e_n == 1.0) return 0.0;
  // Inverting e = exp(-pi xi / sqrt(1 - xi^2)): with L = -ln e, xi = L / sqrt(pi^2 + L^2).
  const double l = -std::log(e_n);
  return l / std::hypot(kPi, l);
}

Result<double> DampingRatioForceEnd(double e_n) {
  TRIAX_RETURN_IF_ERROR(CheckRestitution(e_n));
  if (e_n == 1.0) return 0.0;

  // Solve h(xi) = L with L = -ln e_n > 0. A residual dh in h is a relative error dh in e, so
  // the 1e-10 contract on e is a 1e-10 absolute tolerance on h.
  const double l = -std::log(e_n);

  // Newton runs in u = ln xi. h(e^u) is increasing and convex in u: ~pi e^u for small xi
  // (e_n -> 1), ~2 u + 2 ln 2 for large xi (e_n -> 0), so the iteration is well conditioned
  // at both ends and, from below, overshoots at most once.
  //
  // Rigorous bracket. tau decreases from pi (xi = 0) through 2 (xi = 1), so h <= pi xi, giving
  // h(L / pi) <= L. For xi <= 1, h >= 2 xi; for xi >= 1, h >= 2 acosh(xi) >= 2 ln xi. So
  // xi_hi = L / 2 (if L <= 2) or exp(L / 2) (if L > 2) has h(xi_hi) >= L.
  double u_lo = std::log(l / kPi);
  double u_hi = l <= 2.0 ? std::log(l / 2.0) : l / 2.0;

  // Start: the overlap closed form L / sqrt(pi^2 + L^2) is always below L / pi (force-based
  // contacts end earlier, so they need more damping for the same e), i.e. below the bracket;
  // the lower end L / pi -- the force law's own small-damping closed form (tau -> pi) -- is
  // the nearest start inside it. For L > 2 the large-xi asymptote h ~ 2 ln(2 xi) is far closer.
  double u = l <= 2.0 ? u_lo : std::min(u_hi, l / 2.0 - std::numbers::ln2);

  constexpr int kMaxNewton = 50;
  constexpr int kMaxBisection = 200;
  bool converged = false;
  for (int it = 0; it < kMaxNewton && !converged; ++it) {
    const double xi = std::exp(u);
    const double r = LogInverseRestitution(xi) - l;
    if (std::fabs(r) <= 1e-14 * l) {
      converged = true;
      break;
    }
    if (r < 0.0) {
      u_lo = u;
    } else {
      u_hi = u;
    }
    const double dh_du = xi * LogInverseRestitutionDerivative(xi);
    double u_next = u - r / dh_du;
    if (!(dh_du > 0.0) || !(u_next > u_lo && u_next < u_hi)) {
      u_next = 0.5 * (u_lo + u_hi);  // Newton left the bracket: bisect instead
    }
    // A step below 1e-14 in u is a relative change of 1e-14 in xi; quadratic convergence puts
    // the remaining error far below that.
    if (std::fabs(u_next - u) <= 1e-14) converged = true;
    u = u_next;
  }
  // Fallback: plain bisection on the (shrunken) bracket until it is at rounding level.
  for (int it = 0; !converged && it < kMaxBisection; ++it) {
    const double mid = 0.5 * (u_lo + u_hi);
    const double r = LogInverseRestitution(std::exp(mid)) - l;
    if (r < 0.0) {
      u_lo = mid;
    } else {
      u_hi = mid;
    }
    u = 0.5 * (u_lo + u_hi);
    if (u_hi - u_lo <= 1e-15 * std::max(1.0, std::fabs(u))) converged = true;
  }

  const double xi = std::exp(u);
  const double residual = LogInverseRestitution(xi) - l;
  if (!converged || !(std::fabs(residual) <= 1e-10) || !(xi > 0.0) || !std::isfinite(xi)) {
    std::ostringstream msg;
    msg.precision(17);
    msg << "DampingRatioForceEnd: no convergence for e_n = " << e_n << " (xi = " << xi
        << ", ln-residual = " << residual << ")";
    return Status::Internal(msg.str());
  }
  return xi;
}

Result<double> DampingRatio(RestitutionLaw law, double e_n) {
  switch (law) {
    case RestitutionLaw::kForceEnd:
      return DampingRatioForceEnd(e_n);
    case RestitutionLaw::kOverlapEnd:
      return DampingRatioOverlapEnd(e_n);
  }
  return Status::InvalidArgument("law: " + std::to_string(static_cast<int>(law)) +
                                 " is not a RestitutionLaw");
}

double DampingCoefficient(double xi, double m_eff_kg, double k_n_n_per_m) {
  // c_n = 2 xi sqrt(m* k_n) (definition of xi); the square roots are taken separately so the
  // product m* k_n cannot overflow or underflow for extreme units.
  return 2.0 * xi * std::sqrt(m_eff_kg) * std::sqrt(k_n_n_per_m);
}

}  // namespace triax::dem

#include "dem/restitution.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

namespace triax::dem {
namespace {

constexpr double kPi = std::numbers::pi;

// ---------------------------------------------------------------------------------------------
// Reference 1: brute-force integration of the collision, m x'' + c x' + k x = 0, x(0) = 0,
// x'(0) = v0, in physical units (m, k, v0 deliberately not 1, so the library's
// nondimensionalisation is checked too). Classical RK4 with a step of 1e-5 / omega0: the
// global error ~dt^4 is ~1e-20, and the linear interpolation at the stopping event costs
// O(dt^2) ~ 1e-10 relative, far inside the 1e-6 tolerance of the tests that use it.

enum class StopAt { kForceZero, kOverlapZero };

struct OdeContact {
  double restitution;  // -x'(t_end) / v0
  double phase;        // omega0 * t_end
};

OdeContact IntegrateContact(double xi, StopAt stop) {
  const double m = 0.37;                         // kg
  const double k = 2.9e3;                        // N/m
  const double v0 = 1.7;                         // m/s
  const double c = 2.0 * xi * std::sqrt(m * k);  // definition of xi, written out here
  const double omega0 = std::sqrt(k / m);
  const double dt = 1e-5 / omega0;
  auto accel = [&](double x, double v) { return -(k * x + c * v) / m; };
  // The quantity whose sign change ends the contact.
  auto event = [&](double x, double v) { return stop == StopAt::kForceZero ? k * x + c * v : x; };

  double t = 0.0, x = 0.0, v = v0;
  // The overlap starts at 0, so for kOverlapZero take one step before testing the sign.
  bool first = true;
  for (long step = 0; step < 100000000; ++step) {
    const double k1x = v, k1v = accel(x, v);
    const double k2x = v + 0.5 * dt * k1v, k2v = accel(x + 0.5 * dt * k1x, v + 0.5 * dt * k1v);
    const double k3x = v + 0.5 * dt * k2v, k3v = accel(x + 0.5 * dt * k2x, v + 0.5 * dt * k2v);
    const double k4x = v + dt * k3v, k4v = accel(x + dt * k3x, v + dt * k3v);
    const double xn = x + dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
    const double vn = v + dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    const double f0 = event(x, v), f1 = event(xn, vn);
    if (!first && f0 > 0.0 && f1 <= 0.0) {
      const double frac = f0 / (f0 - f1);  // linear interpolation of the event
      const double t_end = t + frac * dt;
      const double v_end = v + frac * (vn - v);
      return {-v_end / v0, omega0 * t_end};
    }
    first = false;
    x = xn;
    v = vn;
    t += dt;
  }
  ADD_FAILURE() << "contact did not end for xi = " << xi;
  return {std::nan(""), std::nan("")};
}

// ---------------------------------------------------------------------------------------------
// Reference 2: Schwager & Poeschel (2007), Phys. Rev. E 75, 051304, force-based end of contact,
// in the piecewise arctan / artanh form (beta = xi omega0, omega0 = 1 here), evaluated in long
// double. The restitution is taken as -x'(t_c) from the explicit velocity of the damped
// oscillator, not from the library's e = exp(-xi tau) identity.

struct PiecewiseReference {
  long double restitution;
  long double phase;
};

PiecewiseReference SchwagerPoeschel(double xi_in) {
  const long double xi = xi_in;
  long double t_c = 0.0L, vel = 0.0L;
  if (xi < std::sqrt(0.5L)) {
    const long double w = std::sqrt(1.0L - xi * xi);
    t_c =
        (std::numbers::pi_v<long double> - std::atan(2.0L * xi * w / (1.0L - 2.0L * xi * xi))) / w;
    vel = std::exp(-xi * t_c) * (std::cos(w * t_c) - xi / w * std::sin(w * t_c));
  } else if (xi < 1.0L) {
    const long double w = std::sqrt(1.0L - xi * xi);
    t_c = std::atan(2.0L * xi * w / (2.0L * xi * xi - 1.0L)) / w;
    vel = std::exp(-xi * t_c) * (std::cos(w * t_c) - xi / w * std::sin(w * t_c));
  } else {
    const long double big_w = std::sqrt(xi * xi - 1.0L);
    t_c = std::atanh(2.0L * xi * big_w / (2.0L * xi * xi - 1.0L)) / big_w;
    vel = std::exp(-xi * t_c) * (std::cosh(big_w * t_c) - xi / big_w * std::sinh(big_w * t_c));
  }
  return {-vel, t_c};
}

double RelErr(double got, double want) { return std::fabs(got - want) / std::fabs(want); }

// ---------------------------------------------------------------------------------------------

TEST(RestitutionTest, NoDampingIsElasticWithHalfPeriodContact) {
  // Undamped oscillator: x = sin(t), F = k x vanishes at t = pi with x' = -v0 (exact).
  EXPECT_EQ(RestitutionForceEnd(0.0), 1.0);
  EXPECT_DOUBLE_EQ(ContactPhaseForceEnd(0.0), kPi);
  EXPECT_EQ(RestitutionOverlapEnd(0.0), 1.0);
}

TEST(RestitutionTest, ForceEndMatchesOdeIntegration) {
  // Reference 1 (RK4 of the oscillator, own code above); tolerance 1e-6 relative.
  for (double xi : {0.05, 0.3, 0.7071, 0.9, 1.0, 1.5, 3.0}) {
    const OdeContact ode = IntegrateContact(xi, StopAt::kForceZero);
    EXPECT_LT(RelErr(RestitutionForceEnd(xi), ode.restitution), 1e-6) << "xi = " << xi;
    EXPECT_LT(RelErr(ContactPhaseForceEnd(xi), ode.phase), 1e-6) << "xi = " << xi;
  }
}

TEST(RestitutionTest, OverlapEndMatchesOdeIntegration) {
  // Reference 1 stopped at x = 0 instead of F = 0; tolerance 1e-6 relative.
  for (double xi : {0.05, 0.3, 0.7}) {
    const OdeContact ode = IntegrateContact(xi, StopAt::kOverlapZero);
    EXPECT_LT(RelErr(RestitutionOverlapEnd(xi), ode.restitution), 1e-6) << "xi = " << xi;
  }
  // Overdamped: the overlap never returns to zero (header contract).
  EXPECT_EQ(RestitutionOverlapEnd(1.0), 0.0);
  EXPECT_EQ(RestitutionOverlapEnd(2.5), 0.0);
}

TEST(RestitutionTest, ForceEndMatchesPiecewiseClosedForm) {
  // Reference 2 (Schwager & Poeschel piecewise form, long double), away from the switching
  // points xi = 1/sqrt(2) and 1 where that form is 0/0-prone, and below xi = 10: beyond, the
  // artanh argument is 1 - O(1/xi^4) and even long double loses the digits (large xi is
  // checked against high-precision values below). Tolerance 1e-13 relative.
  for (double xi : {1e-8, 0.01, 0.2, 0.5, 0.69, 0.72, 0.95, 0.999, 1.001, 1.2, 2.0, 10.0}) {
    const PiecewiseReference ref = SchwagerPoeschel(xi);
    EXPECT_LT(RelErr(RestitutionForceEnd(xi), static_cast<double>(ref.restitution)), 1e-13)
        << "xi = " << xi;
    EXPECT_LT(RelErr(ContactPhaseForceEnd(xi), static_cast<double>(ref.phase)), 1e-13)
        << "xi = " << xi;
  }
}

TEST(RestitutionTest, SpecialPointsAreExact) {
  // xi = 1/sqrt(2): 1 - 2 xi^2 = 0, so F ~ cos(w t) vanishes at w t = pi/2, w = 1/sqrt(2):
  // phase = pi / sqrt(2), e = exp(-xi * phase) = exp(-pi / 2) (hand derivation).
  EXPECT_LT(RelErr(ContactPhaseForceEnd(std::numbers::sqrt2 / 2.0), kPi / std::numbers::sqrt2),
            1e-15);
  EXPECT_LT(RelErr(RestitutionForceEnd(std::numbers::sqrt2 / 2.0), std::exp(-kPi / 2.0)), 1e-15);
  // xi = 1: x = t e^{-t}, F ~ (2 - t) e^{-t} -> t_c = 2, e = -x'(2) = e^{-2} (hand derivation).
  EXPECT_DOUBLE_EQ(ContactPhaseForceEnd(1.0), 2.0);
  EXPECT_LT(RelErr(RestitutionForceEnd(1.0), std::exp(-2.0)), 1e-15);
}

TEST(RestitutionTest, ContinuousAcrossRegimeSwitches) {
  // Reference 2 in long double at xi = x0 +- d for the two switching points. At 1 +- d the
  // piecewise formulas stay well conditioned in long double (w ~ sqrt(2 d) >= 4e-5 and no
  // subtraction of nearly equal terms), so they give a true value to ~1e-17.
  for (double x0 : {1.0, std::numbers::sqrt2 / 2.0}) {
    for (double d : {1e-6, 1e-9}) {
      for (double xi : {x0 - d, x0 + d}) {
        const PiecewiseReference ref = SchwagerPoeschel(xi);
        EXPECT_LT(RelErr(RestitutionForceEnd(xi), static_cast<double>(ref.restitution)), 1e-13)
            << "xi = " << xi;
        EXPECT_LT(RelErr(ContactPhaseForceEnd(xi), static_cast<double>(ref.phase)), 1e-13)
            << "xi = " << xi;
      }
    }
  }
  // Near critical damping, h = -ln e = 2 + (4/3) d - (2/5) d^2 + O(d^3) with d = xi - 1 (Taylor
  // series of 2 xi acos(xi)/sqrt(1 - xi^2) about xi = 1, by hand), so the jump across xi = 1
  // must be (4/3) e^{-2} * 2 d to first order; checked to 1e-6 of that slope.
  for (double d : {1e-6, 1e-9}) {
    const double slope = (RestitutionForceEnd(1.0 - d) - RestitutionForceEnd(1.0 + d)) / (2 * d);
    EXPECT_NEAR(slope, 4.0 / 3.0 * std::exp(-2.0), 1e-6) << "d = " << d;
  }
}

TEST(RestitutionTest, StrictlyDecreasingFromZeroToFifty) {
  // The header contract: e(xi) strictly decreasing. Grid step 1e-3 on [0, 50], plus a 1e-9 grid
  // across xi = 1/sqrt(2) and xi = 1.
  std::vector<double> grid;
  for (int i = 0; i <= 50000; ++i) grid.push_back(1e-3 * i);
  for (double x0 : {std::numbers::sqrt2 / 2.0, 1.0}) {
    for (int i = -50; i <= 50; ++i) grid.push_back(x0 + 1e-9 * i);
  }
  std::sort(grid.begin(), grid.end());
  double prev = 2.0;
  double prev_xi = -1.0;
  for (double xi : grid) {
    if (xi == prev_xi) continue;
    const double e = RestitutionForceEnd(xi);
    ASSERT_LT(e, prev) << "xi = " << xi;
    ASSERT_GT(e, 0.0) << "xi = " << xi;
    prev = e;
    prev_xi = xi;
  }
}

TEST(RestitutionTest, LargeDampingFollowsAsymptoteWithoutOverflow) {
  // Hand asymptotics: with xi = cosh b, h = 2 b coth b, and for large xi
  //   e = 1/(4 xi^2) * (1 + (1/2 - ln(2 xi)) / xi^2 + O(ln^2 xi / xi^4));
  // at xi >= 1e3 the omitted term is < 1e-10, so 1e-9 relative.
  for (double xi : {1e3, 1e6, 1e12, 1e50, 1e100, 1e150}) {
    const double want = 1.0 / (4.0 * xi * xi) * (1.0 + (0.5 - std::log(2.0 * xi)) / (xi * xi));
    EXPECT_LT(RelErr(RestitutionForceEnd(xi), want), 1e-9) << "xi = " << xi;
  }
  // 60-digit mpmath evaluations of e = exp(-2 xi asinh(W) / W), W = sqrt(xi^2 - 1), and of
  // omega0 t_c = 2 asinh(W) / W. The tolerance allows for exp(-h) amplifying the rounding of
  // h ~ 2 ln(2 xi) by a factor h (~40 at 1e8).
  struct Precise {
    double xi, e, phase;
  };
  for (const Precise& p : {Precise{100.0, 2.4988006200396049e-5, 0.10597114600198035},
                           Precise{1e4, 2.4999997649128205e-9, 1.9806975199107132e-3},
                           Precise{1e8, 2.4999999999999953e-17, 3.8227655849024623e-7}}) {
    EXPECT_LT(RelErr(RestitutionForceEnd(p.xi), p.e), 2e-14) << "xi = " << p.xi;
    EXPECT_LT(RelErr(ContactPhaseForceEnd(p.xi), p.phase), 1e-15) << "xi = " << p.xi;
  }
  // Beyond ~1e161 the true e is below the smallest subnormal; it must still be > 0 and finite.
  for (double xi : {1e200, 1e300, std::numeric_limits<double>::max()}) {
    const double e = RestitutionForceEnd(xi);
    EXPECT_GT(e, 0.0) << "xi = " << xi;
    EXPECT_LE(e, 1e-300) << "xi = " << xi;
    EXPECT_TRUE(std::isfinite(ContactPhaseForceEnd(xi))) << "xi = " << xi;
  }
}

TEST(RestitutionTest, ForceEndRoundTripOnDenseGrid) {
  // e -> xi -> e must reproduce e to the header's 1e-10 relative (tighter than the 1e-8 asked
  // for in review); reference: the input e itself.
  for (int i = 0; i < 200; ++i) {
    const double e = 0.01 + (0.999 - 0.01) * i / 199.0;
    const Result<double> xi = DampingRatioForceEnd(e);
    ASSERT_TRUE(xi.ok()) << "e = " << e << ": " << xi.status().ToString();
    EXPECT_GT(*xi, 0.0);
    EXPECT_LT(RelErr(RestitutionForceEnd(*xi), e), 1e-10) << "e = " << e;
  }
}

TEST(RestitutionTest, ForceEndRoundTripAtEdges) {
  // Reference: the input e; 1e-10 relative. e = 1 must give exactly xi = 0 (header).
  for (double e :
       {1e-300, 1e-6, 1e-4, 0.001, 0.9999999, 0.999999, 1.0 - 1e-12, std::nextafter(1.0, 0.0)}) {
    const Result<double> xi = DampingRatioForceEnd(e);
    ASSERT_TRUE(xi.ok()) << "e = " << e << ": " << xi.status().ToString();
    EXPECT_GT(*xi, 0.0) << "e = " << e;
    EXPECT_LT(RelErr(RestitutionForceEnd(*xi), e), 1e-10) << "e = " << e;
    // In -ln e, which is what the solver matches: 1e-12 relative.
    EXPECT_LT(RelErr(-std::log(RestitutionForceEnd(*xi)), -std::log(e)), 1e-12) << "e = " << e;
  }
  const Result<double> one = DampingRatioForceEnd(1.0);
  ASSERT_TRUE(one.ok());
  EXPECT_EQ(*one, 0.0);
  // Small damping: h = pi xi - 2 xi^2 + O(xi^3) (tau = 2 acos(xi)/sqrt(1 - xi^2) expanded), so
  // xi = L / pi to 1e-6 relative at L = 1e-7.
  const double l = -std::log(0.9999999);
  EXPECT_LT(RelErr(*DampingRatioForceEnd(0.9999999), l / kPi), 1e-6);
}

TEST(RestitutionTest, ForceEndDampingRatioReproducedByOde) {
  // The inverse checked against Reference 1: a collision simulated with the returned xi
  // must rebound with e_n, to the integrator's 1e-6.
  for (double e : {0.05, 0.5, 0.79, 0.99}) {
    const Result<double> xi = DampingRatioForceEnd(e);
    ASSERT_TRUE(xi.ok());
    EXPECT_LT(RelErr(IntegrateContact(*xi, StopAt::kForceZero).restitution, e), 1e-6)
        << "e = " << e;
  }
}

TEST(RestitutionTest, OverlapClosedFormRoundTrip) {
  // e = exp(-pi xi / sqrt(1 - xi^2)) inverted in closed form; reference: the input, 1e-12.
  for (int i = 0; i <= 200; ++i) {
    const double e = 0.01 + (1.0 - 0.01) * i / 200.0;
    const Result<double> xi = DampingRatioOverlapEnd(e);
    ASSERT_TRUE(xi.ok());
    EXPECT_LT(RelErr(RestitutionOverlapEnd(*xi), e), 1e-12) << "e = " << e;
  }
  EXPECT_EQ(*DampingRatioOverlapEnd(1.0), 0.0);
}

TEST(RestitutionTest, OverlapDampingRatioRestitutesMoreUnderForceEnd) {
  // A simulation whose force never attracts ends contacts at F = 0, which comes before x = 0,
  // so with the overlap-based xi it measures a higher e than asked for (header).
  for (int i = 1; i < 100; ++i) {
    const double e = 0.01 * i;
    const double xi = *DampingRatioOverlapEnd(e);
    EXPECT_GT(RestitutionForceEnd(xi), e) << "e = " << e;
    EXPECT_GT(*DampingRatioForceEnd(e), xi) << "e = " << e;
  }
  // YADE (linear law with the overlap-based xi, contacts ending at F = 0) measures 0.7999 for
  // e_n = 0.79. A 50-digit mpmath evaluation of xi = 0.0748224228859343 and of e(xi) gives
  // 0.798928706063014, within 0.5 % (in fact 0.12 %) of the measurement.
  const double measured = RestitutionForceEnd(*DampingRatioOverlapEnd(0.79));
  EXPECT_LT(RelErr(measured, 0.798928706063014), 1e-13);
  EXPECT_LT(RelErr(measured, 0.7999), 5e-3);
}

TEST(RestitutionTest, DampingRatioDispatchesOnLaw) {
  for (double e : {0.1, 0.5, 0.9}) {
    EXPECT_EQ(*DampingRatio(RestitutionLaw::kForceEnd, e), *DampingRatioForceEnd(e));
    EXPECT_EQ(*DampingRatio(RestitutionLaw::kOverlapEnd, e), *DampingRatioOverlapEnd(e));
  }
}

TEST(RestitutionTest, InvalidRestitutionIsRejectedNamingTheField) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (double e : {0.0, -0.1, 1.0001, nan, inf, -inf}) {
    for (RestitutionLaw law : {RestitutionLaw::kForceEnd, RestitutionLaw::kOverlapEnd}) {
      const Result<double> xi = DampingRatio(law, e);
      ASSERT_FALSE(xi.ok()) << "e = " << e;
      EXPECT_EQ(xi.status().code(), StatusCode::kInvalidArgument);
      EXPECT_NE(xi.status().message().find("e_n"), std::string::npos) << xi.status().message();
      EXPECT_NE(xi.status().message().find("(0, 1]"), std::string::npos) << xi.status().message();
    }
  }
}

TEST(RestitutionTest, DampingCoefficientIsTwoXiSqrtMk) {
  // c = 2 xi sqrt(m k): xi = 0.5, m = 2 kg, k = 8 N/m -> c = 4 N s/m (by hand).
  EXPECT_DOUBLE_EQ(DampingCoefficient(0.5, 2.0, 8.0), 4.0);
  // Tiny grains, stiff contact: m = 1e-9 kg, k = 1e7 N/m -> sqrt(m k) = 0.1.
  EXPECT_DOUBLE_EQ(DampingCoefficient(0.3, 1e-9, 1e7), 0.06);
  EXPECT_EQ(DampingCoefficient(0.0, 1.0, 1.0), 0.0);
}

}  // namespace
}  // namespace triax::dem

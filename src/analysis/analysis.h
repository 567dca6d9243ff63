// The study's analyses as pure functions on stored results (SPEC §5): linear fits of the
// critical state line, the RVE error of Eq. 4, the Pareto front of speed against accuracy.
// Needs: core only (no engine, no storage).
//
// Thread safety: pure functions.
#pragma once

#include <string>
#include <vector>

#include "core/status.h"

namespace triax::analysis {

struct LinearFit {
  double slope = 0.0;
  double intercept = 0.0;
  double r2 = 0.0;  // coefficient of determination; 1 for an exact line, 0 for n < 3 degenerate
  int n = 0;
  double slope_se = 0.0;  // standard error of the slope, sqrt(SS_res / (n - 2) / S_xx); 0 if n <= 2
};

// Least-squares y = slope x + intercept. Returns InvalidArgument for fewer than 2 points,
// mismatched lengths or all x equal.
Result<LinearFit> FitLine(const std::vector<double>& x, const std::vector<double>& y);

struct CriticalPoint {
  double confining_pressure_pa = 0.0;  // P_c of the test
  double p_crit_pa = 0.0;
  double e_crit = 0.0;
  double e_wor_crit = 0.0;
};

struct CslFit {
  std::string range;       // "P_c < 40 kPa" or "P_c >= 40 kPa"
  std::string void_ratio;  // "e" or "e_wor"
  LinearFit fit;           // void ratio against log10(p_crit / 1 Pa)
  bool ok = false;         // false when the range holds fewer than 2 distinct p
};

// The four CSL fits of the study: {P_c < split, P_c >= split} x {e, e_WOR}, against
// log10 p_crit [p in Pa]. split_pa default 40 kPa.
std::vector<CslFit> FitCsl(const std::vector<CriticalPoint>& points, double split_pa = 40e3);

// A curve s(eps_ax), eps ascending.
struct Curve {
  std::vector<double> eps;
  std::vector<double> value;
};

// Linear interpolation of c at x. REQUIRES: c non-empty and x within [eps.front, eps.back].
double Interpolate(const Curve& c, double x);

// Eq. 4 of the paper: sqrt(1/N_pts sum (s(eps) - s_ref(eps))^2) over the common grid
// eps_k = k * grid_step, 0 <= eps_k <= min(max eps of both curves, eps_max). Both curves are
// interpolated linearly onto the grid. Returns InvalidArgument for empty curves, unsorted eps,
// grid_step <= 0, or no common point.
Result<double> RmsError(const Curve& s, const Curve& reference, double grid_step, double eps_max);

// Mean and sample standard deviation (n - 1 in the denominator; 0 for n < 2) of values.
struct SeedStats {
  int n = 0;
  double mean = 0.0;
  double sd = 0.0;
};
SeedStats MeanSd(const std::vector<double>& values);

// The pointwise mean of curves on the grid eps_k = k * grid_step, 0 <= eps_k <=
// min(eps_max, every curve's last eps), each interpolated linearly. Empty when a curve is
// empty or they share no grid point. REQUIRES: grid_step > 0, each curve's eps ascending.
Curve MeanCurve(const std::vector<Curve>& curves, double grid_step, double eps_max);

// Indices of the points not dominated in (cost, error), both to be minimised: no other point
// has cost <= and error <= with one strictly smaller. Sorted by cost.
std::vector<int> ParetoFront(const std::vector<double>& cost, const std::vector<double>& error);

}  // namespace triax::analysis

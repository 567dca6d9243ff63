#include "analysis/analysis.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>

namespace triax::analysis {

Result<LinearFit> FitLine(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.size() != y.size()) return Status::InvalidArgument("fit: x and y differ in length");
  const size_t n = x.size();
  if (n < 2) return Status::InvalidArgument(fmt::format("fit: {} points, need at least 2", n));
  const double mx = std::accumulate(x.begin(), x.end(), 0.0) / n;
  const double my = std::accumulate(y.begin(), y.end(), 0.0) / n;
  double sxx = 0, sxy = 0, syy = 0;
  for (size_t i = 0; i < n; ++i) {
    sxx += (x[i] - mx) * (x[i] - mx);
    sxy += (x[i] - mx) * (y[i] - my);
    syy += (y[i] - my) * (y[i] - my);
  }
  if (sxx <= 0.0) return Status::InvalidArgument("fit: all x are equal");
  LinearFit f;
  f.slope = sxy / sxx;
  f.intercept = my - f.slope * mx;
  f.n = static_cast<int>(n);
  double ss_res = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const double r = y[i] - (f.slope * x[i] + f.intercept);
    ss_res += r * r;
  }
  f.r2 = syy > 0.0 ? 1.0 - ss_res / syy : 1.0;
  f.slope_se = n > 2 ? std::sqrt(ss_res / static_cast<double>(n - 2) / sxx) : 0.0;
  return f;
}

std::vector<CslFit> FitCsl(const std::vector<CriticalPoint>& points, double split_pa) {
  std::vector<CslFit> out;
  for (int upper = 0; upper < 2; ++upper) {
    std::vector<double> x, e, ew;
    for (const CriticalPoint& p : points) {
      const bool in =
          upper ? p.confining_pressure_pa >= split_pa : p.confining_pressure_pa < split_pa;
      if (!in || !(p.p_crit_pa > 0.0)) continue;
      x.push_back(std::log10(p.p_crit_pa));
      e.push_back(p.e_crit);
      ew.push_back(p.e_wor_crit);
    }
    const std::string range = fmt::format("P_c {} {:g} kPa", upper ? ">=" : "<", split_pa / 1e3);
    for (int w = 0; w < 2; ++w) {
      CslFit f;
      f.range = range;
      f.void_ratio = w ? "e_wor" : "e";
      Result<LinearFit> r = FitLine(x, w ? ew : e);
      if (r.ok()) {
        f.fit = *r;
        f.ok = true;
      } else {
        f.fit.n = static_cast<int>(x.size());
      }
      out.push_back(f);
    }
  }
  return out;
}

double Interpolate(const Curve& c, double x) {
  auto it = std::lower_bound(c.eps.begin(), c.eps.end(), x);
  if (it == c.eps.begin()) return c.value.front();
  if (it == c.eps.end()) return c.value.back();
  const size_t i = static_cast<size_t>(it - c.eps.begin());
  const double x0 = c.eps[i - 1], x1 = c.eps[i];
  const double t = x1 > x0 ? (x - x0) / (x1 - x0) : 0.0;
  return c.value[i - 1] + t * (c.value[i] - c.value[i - 1]);
}

Result<double> RmsError(const Curve& s, const Curve& ref, double grid_step, double eps_max) {
  for (const Curve* c : {&s, &ref}) {
    if (c->eps.empty() || c->eps.size() != c->value.size())
      return Status::InvalidArgument("rms: empty curve or mismatched lengths");
    if (!std::is_sorted(c->eps.begin(), c->eps.end()))
      return Status::InvalidArgument("rms: eps must be ascending");
  }
  if (!(grid_step > 0.0)) return Status::InvalidArgument("rms: grid_step must be > 0");
  const double lo = std::max(s.eps.front(), ref.eps.front());
  const double hi = std::min({s.eps.back(), ref.eps.back(), eps_max});
  double sum = 0.0;
  int n = 0;
  for (int k = 0;; ++k) {
    const double x = k * grid_step;
    if (x > hi + 1e-12) break;
    if (x < lo - 1e-12) continue;
    const double d = Interpolate(s, x) - Interpolate(ref, x);
    sum += d * d;
    ++n;
  }
  if (n == 0) return Status::InvalidArgument("rms: the curves share no grid point");
  return std::sqrt(sum / n);
}

SeedStats MeanSd(const std::vector<double>& values) {
  SeedStats s;
  s.n = static_cast<int>(values.size());
  if (s.n == 0) return s;
  double sum = 0.0;
  for (double v : values) sum += v;
  s.mean = sum / s.n;
  if (s.n < 2) return s;
  double ss = 0.0;
  for (double v : values) ss += (v - s.mean) * (v - s.mean);
  s.sd = std::sqrt(ss / (s.n - 1));
  return s;
}

Curve MeanCurve(const std::vector<Curve>& curves, double grid_step, double eps_max) {
  Curve out;
  if (curves.empty() || !(grid_step > 0.0)) return out;
  double lo = -INFINITY, hi = eps_max;
  for (const Curve& c : curves) {
    if (c.eps.empty() || c.eps.size() != c.value.size()) return out;
    lo = std::max(lo, c.eps.front());
    hi = std::min(hi, c.eps.back());
  }
  for (int k = 0;; ++k) {
    const double x = k * grid_step;
    if (x > hi + 1e-12) break;
    if (x < lo - 1e-12) continue;
    double sum = 0.0;
    for (const Curve& c : curves) sum += Interpolate(c, std::clamp(x, c.eps.front(), c.eps.back()));
    out.eps.push_back(x);
    out.value.push_back(sum / static_cast<double>(curves.size()));
  }
  return out;
}

std::vector<int> ParetoFront(const std::vector<double>& cost, const std::vector<double>& error) {
  std::vector<int> idx(cost.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::sort(idx.begin(), idx.end(), [&](int a, int b) {
    return cost[a] < cost[b] || (cost[a] == cost[b] && error[a] < error[b]);
  });
  std::vector<int> front;
  double best = INFINITY;
  for (int i : idx) {
    if (error[i] < best) {
      front.push_back(i);
      best = error[i];
    }
  }
  return front;
}

}  // namespace triax::analysis

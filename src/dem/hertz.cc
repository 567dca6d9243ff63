#include "dem/hertz.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

namespace triax::dem {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kTable = 1200;
constexpr double kLnGammaLo = -9.0;  // gamma = 1.2e-4: e = 0.99993
constexpr double kLnGammaHi = 4.0;   // gamma = 54.6: e ~ 2e-3

struct Table {
  std::array<double, kTable> ln_gamma{};
  std::array<double, kTable> e{};  // strictly decreasing
};

const Table& GetTable() {
  static const Table table = [] {
    Table t;
    for (int i = 0; i < kTable; ++i) {
      t.ln_gamma[i] = kLnGammaLo + (kLnGammaHi - kLnGammaLo) * i / (kTable - 1);
      t.e[i] = HertzRestitutionForceEndDirect(std::exp(t.ln_gamma[i]), 2000);
    }
    return t;
  }();
  return table;
}

}  // namespace

double HertzRestitutionForceEndDirect(double gamma, int steps_per_unit) {
  if (!(gamma >= 0.0) || !std::isfinite(gamma)) return std::nan("");
  if (gamma == 0.0) return 1.0;
  return HertzCollisionScaled(gamma, steps_per_unit).restitution;
}

HertzCollision HertzCollisionScaled(double gamma, int steps_per_unit) {
  HertzCollision out;
  if (!(gamma >= 0.0) || !std::isfinite(gamma)) {
    out.restitution = out.contact_time = out.max_overlap = std::nan("");
    return out;
  }
  // State (x, u = x'); acceleration -x^{3/2} - gamma x^{1/4} u for x > 0.
  auto acc = [gamma](double x, double u) {
    const double xp = std::max(x, 0.0);
    return -xp * std::sqrt(xp) - gamma * std::sqrt(std::sqrt(xp)) * u;
  };
  const double h = 1.0 / steps_per_unit;
  double x = 0.0, u = 1.0;
  // The force-ended exit: F = x^{3/2} + gamma x^{1/4} u reaches 0 on the way out (u < 0).
  for (int k = 0; k < 200 * steps_per_unit; ++k) {
    const double k1x = u, k1u = acc(x, u);
    const double k2x = u + 0.5 * h * k1u, k2u = acc(x + 0.5 * h * k1x, u + 0.5 * h * k1u);
    const double k3x = u + 0.5 * h * k2u, k3u = acc(x + 0.5 * h * k2x, u + 0.5 * h * k2u);
    const double k4x = u + h * k3u, k4u = acc(x + h * k3x, u + h * k3u);
    const double xn = x + h / 6.0 * (k1x + 2 * k2x + 2 * k3x + k4x);
    const double un = u + h / 6.0 * (k1u + 2 * k2u + 2 * k3u + k4u);
    const double f_old = -acc(x, u), f_new = -acc(xn, un);
    out.max_overlap = std::max(out.max_overlap, xn);
    if (un < 0.0 && (f_new <= 0.0 || xn <= 0.0)) {
      // Interpolate the exit speed where F (or x) crosses 0 within the step.
      const double g_old = xn <= 0.0 ? x : f_old, g_new = xn <= 0.0 ? xn : f_new;
      const double s = g_old > g_new ? g_old / (g_old - g_new) : 1.0;
      out.restitution = -(u + s * (un - u));
      out.contact_time = (k + s) * h;
      return out;
    }
    x = xn;
    u = un;
  }
  return out;  // never left (not reached for gamma in the table's range): e = 0
}

double HertzRestitutionForceEnd(double gamma) {
  if (!(gamma >= 0.0) || !std::isfinite(gamma)) return std::nan("");
  if (gamma == 0.0) return 1.0;
  const Table& t = GetTable();
  const double lg = std::log(gamma);
  if (lg <= kLnGammaLo) {
    // Below the table: e is linear in gamma near 0 (first order perturbation).
    return 1.0 - (1.0 - t.e[0]) * gamma / std::exp(kLnGammaLo);
  }
  if (lg >= kLnGammaHi) return t.e[kTable - 1];
  const double pos = (lg - kLnGammaLo) / (kLnGammaHi - kLnGammaLo) * (kTable - 1);
  const int i = std::min(kTable - 2, static_cast<int>(pos));
  const double f = pos - i;
  return t.e[i] + f * (t.e[i + 1] - t.e[i]);
}

Result<double> HertzDampingForceEnd(double e_n) {
  if (!(e_n > 0.0 && e_n <= 1.0))
    return Status::InvalidArgument(fmt::format("e_n: {} is outside (0, 1]", e_n));
  if (e_n == 1.0) return 0.0;
  const Table& t = GetTable();
  if (e_n >= t.e[0]) return std::exp(kLnGammaLo) * (1.0 - e_n) / (1.0 - t.e[0]);
  if (e_n <= t.e[kTable - 1])
    return Status::InvalidArgument(
        fmt::format("e_n: {} is below the Hertz damping table's {:.3g}", e_n, t.e[kTable - 1]));
  // e is decreasing: find i with e[i] >= e_n > e[i+1], interpolate ln gamma.
  const auto it = std::lower_bound(t.e.begin(), t.e.end(), e_n, std::greater<double>());
  const int i1 = static_cast<int>(it - t.e.begin());
  const int i0 = i1 - 1;
  const double f = (t.e[i0] - e_n) / (t.e[i0] - t.e[i1]);
  return std::exp(t.ln_gamma[i0] + f * (t.ln_gamma[i1] - t.ln_gamma[i0]));
}

Result<double> HertzDampingStandard(double e_n) {
  if (!(e_n > 0.0 && e_n <= 1.0))
    return Status::InvalidArgument(fmt::format("e_n: {} is outside (0, 1]", e_n));
  const double l = std::log(e_n);
  const double beta = -l / std::sqrt(l * l + kPi * kPi);
  return 2.0 * std::sqrt(5.0 / 6.0) * std::sqrt(1.5) * beta;
}

Result<double> HertzDamping(RestitutionLaw law, double e_n) {
  return law == RestitutionLaw::kOverlapEnd ? HertzDampingStandard(e_n) : HertzDampingForceEnd(e_n);
}

double HertzContactTimeScaled() {
  const double b = std::tgamma(0.4) * std::tgamma(0.5) / std::tgamma(0.9);
  return 2.0 * std::pow(1.25, 0.4) * 0.4 * b;
}

}  // namespace triax::dem

// ClumpTemplate: mass properties of a union of spheres by ray quadrature (see the header).
//
// Decomposition. With B_i the member balls, the union is the disjoint union of the pieces
// P_i = B_i \ (B_0 u ... u B_{i-1}), so every moment of the union is the sum of the moments of
// the pieces and an overlap is counted exactly once. A piece is star-shaped about c_i along
// each ray: in spherical coordinates about c_i (x = c_i + r u, dV = r^2 dr dOmega)
//   int_{P_i} f dV = int_{S^2} dOmega int_{[0, R_i] \ cut(u)} f(c_i + r u) r^2 dr,
// where cut(u) is the union over j < i of the open intervals in which the ray lies inside B_j:
//   |r u - w_j|^2 < R_j^2,  w_j = c_j - c_i  <=>  r in (b - sqrt(b^2 - q), b + sqrt(b^2 - q)),
//   b = u . w_j,  q = |w_j|^2 - R_j^2.
// For f = 1, (x - c_i), (x - c_i)(x - c_i)^T the radial integrals over an uncovered interval
// [a, e] are the exact polynomials (e^3 - a^3)/3, (e^4 - a^4)/4 u, (e^5 - a^5)/5 u u^T; only
// the directions u are integrated numerically.
//
// Direction quadrature. The direction integrand is smooth except across a few curves on the
// sphere of directions, where the cut changes form:
//  - the tangent cone of the ray to B_j (b^2 = q, inside B_i): a square-root singularity,
//    the cut length being 2 sqrt(b^2 - q);
//  - the circle dB_i n dB_j, where an end of the cut crosses r = R_i: a kink;
//  - the rays through the circle dB_j n dB_k inside B_i, where the cuts of j and k start to
//    overlap: a kink.
// The first two are circles about w_j and are found in closed form, the third ("arcs") by a
// grid search and bisection. Gauss-Legendre in x = cos(theta) runs on panels split at the
// latitudes where the phi integral is not smooth (latitudes tangent to a circle or an arc, arc
// end points, crossings of two circles); on each latitude the azimuth is split at its
// crossings with the curves, each panel taking Gauss-Legendre nodes, and a latitude that
// crosses none takes the trapezoid rule (spectral for smooth periodic functions). Every panel
// [a, b] is mapped by t = a + (b - a) s^2 (3 - 2 s): dt/ds vanishes at both ends, which turns
// an endpoint singularity ~ sqrt(t - a) into a smooth function of s.
//
// The polar axis of piece i points at its first cutter, e1 towards the next one not collinear
// with it, so the rule rotates and translates with the input and the results are invariant to
// rounding. A piece with no cutter or one cutter is axisymmetric and integrated to rounding.
// Convergence (relative error of volume and principal moments against a rule 8x finer in
// each angle): tetrahedral clump 3e-11 at the default resolution below, 2e-10 at half of it;
// 40 random clumps of 2 to 6 spheres at most 1.1e-6 (the crossings of two arcs, and of an arc
// with a circle, are not split and remain); the contract is 1e-4.
#include "dem/clump_template.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "core/units.h"

namespace triax::dem {
namespace {

// Quadrature resolution (see the convergence note above): Gauss-Legendre nodes per pi of
// polar angle and per 2 pi of azimuth, spread over the panels in proportion to their length,
// with a minimum per panel. Create() of the tetrahedral clump takes about 10 ms.
struct QuadratureOptions {
  int theta_nodes_per_pi = 128;
  int min_theta_nodes_per_panel = 8;
  int phi_nodes = 256;
  int min_phi_nodes_per_panel = 8;
};
constexpr QuadratureOptions kQuadrature;

// Principal moments that agree to this relative spread are treated as isotropic: the axes
// are then not determined by the geometry (only by quadrature noise) and the input axes are
// kept, so that the body frame of e.g. the tetrahedral clump is its input frame.
constexpr double kIsotropyTolerance = 1e-8;

// Gauss-Legendre rule on [-1, 1]: nodes are the roots of P_n, found by Newton's method from
// the asymptotic guess cos(pi (k + 3/4) / (n + 1/2)); P_n and P_n' by the three-term
// recurrence (m + 1) P_{m+1} = (2m + 1) x P_m - m P_{m-1} and
// P_n'(x) = n (x P_n - P_{n-1}) / (x^2 - 1). Weights w_k = 2 / ((1 - x_k^2) P_n'(x_k)^2).
struct QuadratureRule {
  std::vector<double> x;
  std::vector<double> w;
};

QuadratureRule GaussLegendre(int n) {
  QuadratureRule rule;
  rule.x.resize(n);
  rule.w.resize(n);
  auto legendre = [n](double x, double* p_n, double* dp_n) {
    double p_prev = 1.0;
    double p = x;
    for (int m = 1; m < n; ++m) {
      const double p_next = ((2.0 * m + 1.0) * x * p - m * p_prev) / (m + 1.0);
      p_prev = p;
      p = p_next;
    }
    *p_n = p;
    *dp_n = n * (x * p - p_prev) / (x * x - 1.0);
  };
  for (int k = 0; k < (n + 1) / 2; ++k) {
    double x = std::cos(kPi * (k + 0.75) / (n + 0.5));
    double p = 0.0;
    double dp = 0.0;
    for (int iter = 0; iter < 100; ++iter) {
      legendre(x, &p, &dp);
      const double dx = p / dp;
      x -= dx;
      if (std::abs(dx) <= 1e-16) break;
    }
    legendre(x, &p, &dp);
    const double w = 2.0 / ((1.0 - x * x) * dp * dp);
    rule.x[n - 1 - k] = x;  // ascending order
    rule.w[n - 1 - k] = w;
    rule.x[k] = -x;
    rule.w[k] = w;
  }
  if (n % 2 == 1) rule.x[n / 2] = 0.0;  // exact centre node
  return rule;
}

// One ball that may cut the piece of ball i, in the local frame of piece i.
struct Cutter {
  Vec3 w;    // c_j - c_i [m]
  double r;  // R_j [m]
  double q;  // |w|^2 - R_j^2 [m^2]; < 0 when c_i is inside ball j
};

// Moments of a piece about its ball's centre: int 1, int x, int x x^T over the piece.
struct Moments {
  double m0 = 0.0;
  Vec3 m1 = Vec3::Zero();
  Mat3 m2 = Mat3::Zero();
};

// A circle {u : u . axis = c} on the sphere of directions across which the radial integrals
// are not smooth.
struct Circle {
  Vec3 axis;  // unit
  double c;   // cosine of the angular radius, in (-1, 1)
};

// Feature circles of each cutter j, with y = u . w / d the cosine of the angle to c_j:
//  - the tangent cone of the ray to ball j, b^2 = q, y = sqrt(q) / d: when c_i lies outside
//    ball j and the tangent point (at r = sqrt(q)) inside ball i; the cut length
//    2 sqrt(b^2 - q) has a square-root singularity there. When c_i lies on the surface
//    (q = 0) the cut [0, 2b] has a kink at y = 0, and just inside it (-q small) the cut ends
//    at b + sqrt(b^2 - q), which bends on the angular scale sqrt(-q) / d around y = 0: a
//    breakpoint there too puts the clustered panel-end nodes on the bend;
//  - the circle where the surface of ball j crosses r = R_i, R_i^2 - 2 R_i d y + q = 0:
//    a kink.
std::vector<Circle> FeatureCircles(double radius, const std::vector<Cutter>& cutters) {
  std::vector<Circle> circles;
  for (const Cutter& cut : cutters) {
    const double d = cut.w.norm();
    if (d <= 1e-9 * radius) continue;  // concentric: the cut is the same along every ray
    const Vec3 axis = cut.w / d;
    if (cut.q >= -0.01 * radius * radius && cut.q < radius * radius) {
      circles.push_back({axis, std::sqrt(std::max(0.0, cut.q)) / d});
    }
    const double y = (radius * radius + cut.q) / (2.0 * radius * d);
    if (y > -1.0 && y < 1.0) circles.push_back({axis, y});
  }
  return circles;
}

// The part inside ball i of the circle where the surfaces of two cutters j, k cross. A ray
// through it is where the covered intervals of j and k start to overlap: a kink. The circle
// has centre m = w_j + h n, n = (w_k - w_j) / D, h = (D^2 + R_j^2 - R_k^2) / (2 D), radius
// rho = sqrt(R_j^2 - h^2); P(t) = m + rho (cos t e_a + sin t e_b) with e_a pointing from m
// towards the projection of c_i on the circle's plane, so that
// |P|^2 = |m|^2 + rho^2 - 2 rho |m_perp| cos t and the part inside ball i is |t| < t_max.
struct Arc {
  Vec3 m;
  Vec3 ea;
  Vec3 eb;
  double rho;
  double t_max;  // in (0, pi]
  Vec3 At(double t) const { return m + rho * (std::cos(t) * ea + std::sin(t) * eb); }
};

std::vector<Arc> FeatureArcs(double radius, const std::vector<Cutter>& cutters) {
  std::vector<Arc> arcs;
  for (size_t j = 0; j < cutters.size(); ++j) {
    for (size_t k = j + 1; k < cutters.size(); ++k) {
      const Cutter& a = cutters[j];
      const Cutter& b = cutters[k];
      const Vec3 v = b.w - a.w;
      const double dist = v.norm();
      if (dist >= a.r + b.r || dist <= std::abs(a.r - b.r)) continue;  // surfaces don't cross
      Arc arc;
      const Vec3 n = v / dist;
      const double h = (dist * dist + a.r * a.r - b.r * b.r) / (2.0 * dist);
      arc.rho = std::sqrt(std::max(0.0, a.r * a.r - h * h));
      arc.m = a.w + h * n;
      const Vec3 m_perp = arc.m - arc.m.dot(n) * n;
      const double m_perp_norm = m_perp.norm();
      if (m_perp_norm > 1e-12 * radius) {
        arc.ea = -m_perp / m_perp_norm;
      } else {  // c_i on the circle's axis: every point is as far, any e_a
        int k_min = 0;
        n.cwiseAbs().minCoeff(&k_min);
        const Vec3 e = Vec3::Unit(k_min);
        arc.ea = (e - e.dot(n) * n).normalized();
      }
      arc.eb = n.cross(arc.ea);
      const double far = arc.m.squaredNorm() + arc.rho * arc.rho - radius * radius;
      const double lever = 2.0 * arc.rho * m_perp_norm;
      if (far >= lever) continue;  // the whole circle is outside ball i
      arc.t_max = far <= -lever ? kPi : std::acos(far / lever);
      arcs.push_back(arc);
    }
  }
  return arcs;
}

// Cosine of the polar angle of a point, 2 when it is (numerically) at the centre.
inline double PolarCosine(const Vec3& p, double radius) {
  const double len = p.norm();
  return len > 1e-12 * radius ? p.z() / len : 2.0;
}

// Polar cosines where the integral over phi is not smooth because of an arc: its end points
// and the extrema of the polar angle along it (where a latitude touches the arc), found on a
// grid and refined by golden-section search.
void AddArcBreakpoints(const Arc& arc, double radius, std::vector<double>* xs) {
  auto polar = [&](double t) { return PolarCosine(arc.At(t), radius); };
  if (arc.t_max < kPi) {
    for (double t : {-arc.t_max, arc.t_max}) {
      const double x = polar(t);
      if (x <= 1.0) xs->push_back(x);
    }
  }
  constexpr int kSamples = 128;
  const double dt = 2.0 * arc.t_max / kSamples;
  std::array<double, kSamples + 1> f;
  for (int k = 0; k <= kSamples; ++k) f[k] = polar(-arc.t_max + k * dt);
  for (int k = 1; k < kSamples; ++k) {
    if (f[k] > 1.0 || f[k - 1] > 1.0 || f[k + 1] > 1.0) continue;
    const bool is_max = f[k] >= f[k - 1] && f[k] >= f[k + 1];
    const bool is_min = f[k] <= f[k - 1] && f[k] <= f[k + 1];
    if (!is_max && !is_min) continue;
    const double sign = is_max ? -1.0 : 1.0;  // minimise sign * polar
    double lo = -arc.t_max + (k - 1) * dt;
    double hi = lo + 2.0 * dt;
    const double g = 0.5 * (std::sqrt(5.0) - 1.0);
    double t1 = hi - g * (hi - lo);
    double t2 = lo + g * (hi - lo);
    double f1 = sign * polar(t1);
    double f2 = sign * polar(t2);
    for (int iter = 0; iter < 80 && hi - lo > 1e-15; ++iter) {
      if (f1 < f2) {
        hi = t2;
        t2 = t1;
        f2 = f1;
        t1 = hi - g * (hi - lo);
        f1 = sign * polar(t1);
      } else {
        lo = t1;
        t1 = t2;
        f1 = f2;
        t2 = lo + g * (hi - lo);
        f2 = sign * polar(t2);
      }
    }
    const double x = polar(0.5 * (lo + hi));
    if (x <= 1.0) xs->push_back(x);
  }
}

// Azimuths at which latitude x crosses an arc: roots of g(t) = P_z - x |P| on a grid, refined
// by bisection.
void AddArcAzimuths(const Arc& arc, double x, double radius, std::vector<double>* phis) {
  auto g = [&](double t) {
    const Vec3 p = arc.At(t);
    return p.z() - x * p.norm();
  };
  constexpr int kSamples = 48;
  const double dt = 2.0 * arc.t_max / kSamples;
  double t_prev = -arc.t_max;
  double g_prev = g(t_prev);
  for (int k = 1; k <= kSamples; ++k) {
    const double t = -arc.t_max + k * dt;
    const double g_t = g(t);
    if ((g_prev < 0.0) != (g_t < 0.0)) {
      double lo = t_prev;
      double hi = t;
      const bool lo_negative = g_prev < 0.0;
      for (int iter = 0; iter < 60 && hi - lo > 1e-15; ++iter) {
        const double mid = 0.5 * (lo + hi);
        if ((g(mid) < 0.0) == lo_negative) {
          lo = mid;
        } else {
          hi = mid;
        }
      }
      const Vec3 p = arc.At(0.5 * (lo + hi));
      if (p.norm() > 1e-12 * radius) phis->push_back(std::atan2(p.y(), p.x()));
    }
    t_prev = t;
    g_prev = g_t;
  }
}

// Polar breakpoints x = cos(theta) where the integral over phi is not smooth: the latitudes
// tangent to a feature circle (polar angle beta of its axis, angular radius gamma: theta =
// |beta - gamma| and pi - |pi - beta - gamma|) and the latitudes of the points where two
// feature circles cross (there the order of the phi breakpoints changes).
std::vector<double> PolarBreakpoints(const std::vector<Circle>& circles,
                                     const std::vector<Arc>& arcs, double radius) {
  std::vector<double> xs = {-1.0, 1.0};
  for (const Arc& arc : arcs) AddArcBreakpoints(arc, radius, &xs);
  for (const Circle& k : circles) {
    const double beta = std::acos(std::clamp(k.axis.z(), -1.0, 1.0));
    const double gamma = std::acos(k.c);
    xs.push_back(std::cos(std::abs(beta - gamma)));
    xs.push_back(std::cos(kPi - std::abs(kPi - beta - gamma)));
  }
  for (size_t a = 0; a < circles.size(); ++a) {
    for (size_t b = a + 1; b < circles.size(); ++b) {
      // u = alpha A + beta B + t (A x B) with u . A = p, u . B = r and |u| = 1.
      const Vec3& A = circles[a].axis;
      const Vec3& B = circles[b].axis;
      const double c = A.dot(B);
      const double sin2 = 1.0 - c * c;
      if (sin2 < 1e-12) continue;  // concentric circles never cross
      const double p = circles[a].c;
      const double r = circles[b].c;
      const double alpha = (p - r * c) / sin2;
      const double beta = (r - p * c) / sin2;
      const double t2 = (1.0 - (alpha * alpha + beta * beta + 2.0 * alpha * beta * c)) / sin2;
      if (t2 < 0.0) continue;
      const Vec3 base = alpha * A + beta * B;
      const Vec3 n = A.cross(B);
      const double t = std::sqrt(t2);
      xs.push_back(base.z() + t * n.z());
      xs.push_back(base.z() - t * n.z());
    }
  }
  for (double& x : xs) x = std::clamp(x, -1.0, 1.0);
  std::sort(xs.begin(), xs.end());
  std::vector<double> unique;
  for (double x : xs) {
    if (unique.empty() || x - unique.back() > 1e-12) unique.push_back(x);
  }
  if (unique.back() < 1.0) unique.back() = 1.0;
  return unique;
}

// Node counts are rounded up to 4, 6, 8, 12, 16, 24, ... so that few distinct rules are built.
int RoundedNodeCount(int n) {
  int m = 4;
  while (m < n) m = (m & (m - 1)) == 0 ? m + m / 2 : m / 3 * 4;
  return m;
}

// Gauss-Legendre rules by node count, built on first use (one cache per Create()).
class RuleCache {
 public:
  const QuadratureRule& Get(int n) {
    auto it = rules_.find(n);
    if (it == rules_.end()) it = rules_.emplace(n, GaussLegendre(n)).first;
    return it->second;
  }

 private:
  std::map<int, QuadratureRule> rules_;
};

// Node k of rule `gl` mapped to the panel [a, b] by t = a + (b - a) s^2 (3 - 2 s),
// s = (x_k + 1) / 2: dt = (b - a) 6 s (1 - s) ds vanishes at both ends (see the file comment).
inline void PanelNode(const QuadratureRule& gl, int k, double a, double b, double* t, double* w) {
  const double s = 0.5 * (gl.x[k] + 1.0);
  *t = a + (b - a) * s * s * (3.0 - 2.0 * s);
  *w = 0.5 * gl.w[k] * (b - a) * 6.0 * s * (1.0 - s);
}

// Accumulates the moments of the piece along the rays of one direction.
class RayAccumulator {
 public:
  RayAccumulator(double radius, const std::vector<Cutter>& cutters)
      : radius_(radius), cutters_(cutters) {
    cut_.reserve(cutters.size());
  }

  // Adds direction u (unit) with solid-angle weight w.
  void Add(const Vec3& u, double w) {
    // Covered intervals of [0, R]: r in (b - sqrt(b^2 - q), b + sqrt(b^2 - q)), clipped.
    cut_.clear();
    for (const Cutter& c : cutters_) {
      const double b = u.dot(c.w);
      const double disc = b * b - c.q;
      if (disc <= 0.0) continue;
      const double root = std::sqrt(disc);
      const double lo = std::max(0.0, b - root);
      const double hi = std::min(radius_, b + root);
      if (hi > lo) cut_.emplace_back(lo, hi);
    }
    // int r^2, r^3, r^4 dr over [0, R] minus the merged covered intervals.
    double i2 = Power(radius_, 3) / 3.0;
    double i3 = Power(radius_, 4) / 4.0;
    double i4 = Power(radius_, 5) / 5.0;
    if (!cut_.empty()) {
      std::sort(cut_.begin(), cut_.end());
      auto subtract = [&](double a, double e) {
        i2 -= (Power(e, 3) - Power(a, 3)) / 3.0;
        i3 -= (Power(e, 4) - Power(a, 4)) / 4.0;
        i4 -= (Power(e, 5) - Power(a, 5)) / 5.0;
      };
      double start = cut_[0].first;
      double end = cut_[0].second;
      for (size_t c = 1; c < cut_.size(); ++c) {
        if (cut_[c].first > end) {
          subtract(start, end);
          start = cut_[c].first;
        }
        end = std::max(end, cut_[c].second);
      }
      subtract(start, end);
    }
    m0_ += w * i2;
    const double w3 = w * i3;
    for (int k = 0; k < 3; ++k) m1_[k] += w3 * u[k];
    const double w4 = w * i4;
    m2_[0] += w4 * u.x() * u.x();
    m2_[1] += w4 * u.y() * u.y();
    m2_[2] += w4 * u.z() * u.z();
    m2_[3] += w4 * u.x() * u.y();
    m2_[4] += w4 * u.x() * u.z();
    m2_[5] += w4 * u.y() * u.z();
  }

  Moments Sum() const {
    Moments out;
    out.m0 = m0_;
    out.m1 = Vec3(m1_[0], m1_[1], m1_[2]);
    out.m2 << m2_[0], m2_[3], m2_[4],  //
        m2_[3], m2_[1], m2_[5],        //
        m2_[4], m2_[5], m2_[2];
    return out;
  }

 private:
  static double Power(double r, int n) {
    double p = r;
    for (int k = 1; k < n; ++k) p *= r;
    return p;
  }

  double radius_;
  const std::vector<Cutter>& cutters_;
  std::vector<std::pair<double, double>> cut_;
  // Running sums; the second moment is symmetric: xx, yy, zz, xy, xz, yz.
  double m0_ = 0.0;
  double m1_[3] = {0.0, 0.0, 0.0};
  double m2_[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
};

// Moments of the part of the ball (centre at the local origin, radius `radius`) that lies
// outside all cutters, in the local frame.
Moments PieceMoments(double radius, const std::vector<Cutter>& cutters,
                     const QuadratureOptions& opt, RuleCache& rules) {
  if (cutters.empty()) {
    // A whole ball: V = 4/3 pi R^3, int x = 0, int x x^T = (4/15) pi R^5 Id.
    Moments whole;
    whole.m0 = 4.0 / 3.0 * kPi * radius * radius * radius;
    whole.m2 = 4.0 / 15.0 * kPi * radius * radius * radius * radius * radius * Mat3::Identity();
    return whole;
  }
  const std::vector<Circle> circles = FeatureCircles(radius, cutters);
  const std::vector<Arc> arcs = FeatureArcs(radius, cutters);
  const std::vector<double> xs = PolarBreakpoints(circles, arcs, radius);

  // Azimuths of the uniform rule, used on latitudes that cross no feature circle.
  const int n_phi = opt.phi_nodes;
  std::vector<double> cos_phi(n_phi);
  std::vector<double> sin_phi(n_phi);
  for (int k = 0; k < n_phi; ++k) {
    const double phi = 2.0 * kPi * k / n_phi;
    cos_phi[k] = std::cos(phi);
    sin_phi[k] = std::sin(phi);
  }
  // Azimuth and horizontal length of each circle's axis.
  std::vector<double> axis_phi(circles.size());
  std::vector<double> axis_rho(circles.size());
  for (size_t c = 0; c < circles.size(); ++c) {
    axis_phi[c] = std::atan2(circles[c].axis.y(), circles[c].axis.x());
    axis_rho[c] = std::hypot(circles[c].axis.x(), circles[c].axis.y());
  }

  RayAccumulator acc(radius, cutters);
  std::vector<double> phis;
  for (size_t p = 0; p + 1 < xs.size(); ++p) {
    const double xa = xs[p];
    const double xb = xs[p + 1];
    const double span = std::acos(xa) - std::acos(xb);
    const int n_theta = RoundedNodeCount(
        std::max(opt.min_theta_nodes_per_panel,
                 static_cast<int>(std::ceil(opt.theta_nodes_per_pi * span / kPi))));
    const QuadratureRule& gl_theta = rules.Get(n_theta);
    for (int t = 0; t < n_theta; ++t) {
      double x = 0.0;
      double wx = 0.0;
      PanelNode(gl_theta, t, xa, xb, &x, &wx);
      const double sin_theta = std::sqrt(std::max(0.0, 1.0 - x * x));

      // Azimuths where this latitude crosses a feature circle:
      // sin(theta) rho cos(phi - phi_axis) + x a_z = c.
      phis.clear();
      for (size_t c = 0; c < circles.size(); ++c) {
        const double h = axis_rho[c] * sin_theta;
        if (h <= 1e-12) continue;
        const double arg = (circles[c].c - x * circles[c].axis.z()) / h;
        if (arg <= -1.0 || arg >= 1.0) continue;
        const double delta = std::acos(arg);
        for (double phi : {axis_phi[c] - delta, axis_phi[c] + delta}) {
          phis.push_back(phi);
        }
      }
      for (const Arc& arc : arcs) AddArcAzimuths(arc, x, radius, &phis);
      for (double& phi : phis) phi -= 2.0 * kPi * std::floor(phi / (2.0 * kPi));

      if (phis.empty()) {
        // Smooth and periodic in phi: the trapezoid rule.
        const double w = wx * 2.0 * kPi / n_phi;
        for (int k = 0; k < n_phi; ++k) {
          acc.Add(Vec3(sin_theta * cos_phi[k], sin_theta * sin_phi[k], x), w);
        }
        continue;
      }
      // Smooth between the breakpoints: mapped Gauss-Legendre panels, cyclically.
      std::sort(phis.begin(), phis.end());
      phis.push_back(phis.front() + 2.0 * kPi);
      for (size_t k = 0; k + 1 < phis.size(); ++k) {
        const double pa = phis[k];
        const double pb = phis[k + 1];
        if (pb - pa <= 0.0) continue;
        const int n = RoundedNodeCount(
            std::max(opt.min_phi_nodes_per_panel,
                     static_cast<int>(std::ceil(n_phi * (pb - pa) / (2.0 * kPi)))));
        const QuadratureRule& gl_phi = rules.Get(n);
        for (int m = 0; m < n; ++m) {
          double phi = 0.0;
          double wp = 0.0;
          PanelNode(gl_phi, m, pa, pb, &phi, &wp);
          acc.Add(Vec3(sin_theta * std::cos(phi), sin_theta * std::sin(phi), x), wx * wp);
        }
      }
    }
  }
  return acc.Sum();
}

// Local frame of piece i, from the centres of its cutters (given relative to c_i, input
// axes): e3 towards the first off-centre cutter, e1 towards the next one not collinear with
// it. The columns of the result are e1, e2, e3 in input coordinates.
Mat3 PieceFrame(const std::vector<Vec3>& offsets, double radius) {
  Vec3 e3 = Vec3::UnitZ();
  size_t axis = offsets.size();
  for (size_t k = 0; k < offsets.size(); ++k) {
    if (offsets[k].norm() > 1e-9 * radius) {
      e3 = offsets[k].normalized();
      axis = k;
      break;
    }
  }
  Vec3 e1 = Vec3::Zero();
  for (size_t k = axis + 1; k < offsets.size(); ++k) {
    const Vec3 perp = offsets[k] - offsets[k].dot(e3) * e3;
    if (perp.norm() > 1e-9 * offsets[k].norm()) {
      e1 = perp.normalized();
      break;
    }
  }
  if (e1.isZero()) {
    // Axisymmetric piece: e1 does not affect the result, any perpendicular will do. Take
    // the input axis least aligned with e3.
    int k_min = 0;
    e3.cwiseAbs().minCoeff(&k_min);
    const Vec3 a = Vec3::Unit(k_min);
    e1 = (a - a.dot(e3) * e3).normalized();
  }
  Mat3 frame;
  frame.col(0) = e1;
  frame.col(1) = e3.cross(e1);
  frame.col(2) = e3;
  return frame;
}

// Union moments about `origin`, input axes.
Moments UnionMoments(const std::vector<SphereSpec>& spheres, const Vec3& origin,
                     const QuadratureOptions& opt) {
  RuleCache rules;
  Moments total;
  for (size_t i = 0; i < spheres.size(); ++i) {
    const Vec3& ci = spheres[i].center_m;
    const double ri = spheres[i].radius_m;
    std::vector<Vec3> offsets;
    std::vector<double> radii;
    bool swallowed = false;
    for (size_t j = 0; j < i; ++j) {
      const Vec3 w = spheres[j].center_m - ci;
      const double d = w.norm();
      const double rj = spheres[j].radius_m;
      if (d + ri <= rj) {  // ball i inside ball j (identical balls included): empty piece
        swallowed = true;
        break;
      }
      if (d >= ri + rj) continue;  // disjoint: never cuts
      offsets.push_back(w);
      radii.push_back(rj);
    }
    if (swallowed) continue;

    const Mat3 frame = PieceFrame(offsets, ri);
    std::vector<Cutter> cutters(offsets.size());
    for (size_t k = 0; k < offsets.size(); ++k) {
      cutters[k].w = frame.transpose() * offsets[k];
      cutters[k].r = radii[k];
      cutters[k].q = offsets[k].squaredNorm() - radii[k] * radii[k];
    }
    const Moments local = PieceMoments(ri, cutters, opt, rules);

    // Back to input axes, then from c_i to `origin` (p = c_i - origin):
    //   int x' = m1 + m0 p,  int x' x'^T = m2 + m1 p^T + p m1^T + m0 p p^T,  x' = x - origin.
    const Vec3 m1 = frame * local.m1;
    const Mat3 m2 = frame * local.m2 * frame.transpose();
    const Vec3 p = ci - origin;
    total.m0 += local.m0;
    total.m1 += m1 + local.m0 * p;
    total.m2 += m2 + m1 * p.transpose() + p * m1.transpose() + local.m0 * p * p.transpose();
  }
  return total;
}

std::string Num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

bool PositiveFinite(double v) { return std::isfinite(v) && v > 0.0; }

}  // namespace

Result<ClumpTemplate> ClumpTemplate::Create(std::vector<SphereSpec> spheres, double density_kg_m3,
                                            std::string name) {
  if (spheres.empty()) return Status::InvalidArgument("spheres: must not be empty");
  for (size_t i = 0; i < spheres.size(); ++i) {
    const std::string field = "spheres[" + std::to_string(i) + "]";
    if (!PositiveFinite(spheres[i].radius_m)) {
      return Status::InvalidArgument(field + ".radius_m: " + Num(spheres[i].radius_m) +
                                     " must be > 0 and finite");
    }
    if (!spheres[i].center_m.allFinite()) {
      return Status::InvalidArgument(field + ".center_m: must be finite");
    }
  }
  if (!PositiveFinite(density_kg_m3)) {
    return Status::InvalidArgument("density_kg_m3: " + Num(density_kg_m3) +
                                   " must be > 0 and finite");
  }

  ClumpTemplate tmpl;
  tmpl.name_ = std::move(name);
  tmpl.density_ = density_kg_m3;

  // Moments about the first centre rather than the input origin: the results are then
  // independent of where the clump sits (no cancellation against a far-away origin).
  const Vec3 origin = spheres[0].center_m;
  const Moments m = UnionMoments(spheres, origin, kQuadrature);
  tmpl.volume_ = m.m0;
  const Vec3 g = m.m1 / m.m0;  // centre of mass relative to origin
  tmpl.com_input_ = origin + g;
  // Second moment about the centre of mass (parallel axis): C = M2 - V g g^T; inertia
  // I = rho (tr(C) Id - C), i.e. I = int rho (|x|^2 Id - x x^T) dV.
  const Mat3 c = m.m2 - m.m0 * g * g.transpose();
  const Mat3 c_sym = 0.5 * (c + c.transpose());
  tmpl.inertia_input_ = density_kg_m3 * (c_sym.trace() * Mat3::Identity() - c_sym);

  // Principal frame. Eigen returns ascending eigenvalues and orthonormal eigenvectors; the
  // signs are made canonical (largest component of e1 and e2 positive, e3 = e1 x e2) so the
  // frame does not depend on the solver's conventions and is a proper rotation.
  Eigen::SelfAdjointEigenSolver<Mat3> eigen(tmpl.inertia_input_);
  tmpl.principal_moments_ = eigen.eigenvalues();
  const double spread = tmpl.principal_moments_(2) - tmpl.principal_moments_(0);
  if (spread <= kIsotropyTolerance * tmpl.principal_moments_(2)) {
    tmpl.principal_axes_ = Mat3::Identity();
  } else {
    Mat3 axes = eigen.eigenvectors();
    for (int k = 0; k < 2; ++k) {
      int i_max = 0;
      axes.col(k).cwiseAbs().maxCoeff(&i_max);
      if (axes(i_max, k) < 0.0) axes.col(k) = -axes.col(k);
    }
    axes.col(2) = axes.col(0).cross(axes.col(1));
    tmpl.principal_axes_ = axes;
  }

  tmpl.body_spheres_.reserve(spheres.size());
  for (const SphereSpec& s : spheres) {
    SphereSpec b;
    b.center_m = tmpl.principal_axes_.transpose() * (s.center_m - tmpl.com_input_);
    b.radius_m = s.radius_m;
    tmpl.bounding_radius_ = std::max(tmpl.bounding_radius_, b.center_m.norm() + b.radius_m);
    tmpl.body_spheres_.push_back(b);
  }
  return tmpl;
}

ClumpTemplate ClumpTemplate::Scaled(double factor) const {
  ClumpTemplate t = *this;
  const double f3 = factor * factor * factor, f5 = f3 * factor * factor;
  t.name_ = name_ + " x" + std::to_string(factor);
  t.volume_ = volume_ * f3;
  t.com_input_ = com_input_ * factor;
  t.inertia_input_ = inertia_input_ * f5;
  t.principal_moments_ = principal_moments_ * f5;
  for (SphereSpec& sp : t.body_spheres_) {
    sp.center_m *= factor;
    sp.radius_m *= factor;
  }
  t.bounding_radius_ = bounding_radius_ * factor;
  return t;
}

ClumpTemplate ClumpTemplate::Tetrahedral(double sphere_radius_m, double outer_diameter_m,
                                         double density_kg_m3) {
  // The sphere centres lie on a circumscribed sphere of radius D/2 - R, so the member
  // spheres touch the outer sphere of diameter D from inside. Vertices of the regular
  // tetrahedron: the even-parity corners (+-1, +-1, +-1) of the cube, of length sqrt(3).
  const double a = 0.5 * outer_diameter_m - sphere_radius_m;
  if (!(a >= 0.0)) {
    std::fprintf(stderr, "ClumpTemplate::Tetrahedral: outer diameter %g < 2 x radius %g\n",
                 outer_diameter_m, sphere_radius_m);
    std::abort();
  }
  const double s = a / std::sqrt(3.0);
  std::vector<SphereSpec> spheres = {
      {Vec3(s, s, s), sphere_radius_m},
      {Vec3(s, -s, -s), sphere_radius_m},
      {Vec3(-s, s, -s), sphere_radius_m},
      {Vec3(-s, -s, s), sphere_radius_m},
  };
  Result<ClumpTemplate> r = Create(std::move(spheres), density_kg_m3, "tetrahedral");
  if (!r.ok()) {
    std::fprintf(stderr, "ClumpTemplate::Tetrahedral: %s\n", r.status().ToString().c_str());
    std::abort();
  }
  return std::move(r).value();
}

ClumpTemplate ClumpTemplate::Sphere(double radius_m, double density_kg_m3) {
  Result<ClumpTemplate> r = Create({SphereSpec{Vec3::Zero(), radius_m}}, density_kg_m3, "sphere");
  if (!r.ok()) {
    std::fprintf(stderr, "ClumpTemplate::Sphere: %s\n", r.status().ToString().c_str());
    std::abort();
  }
  return std::move(r).value();
}

double ClumpTemplate::summed_sphere_volume_m3() const {
  double v = 0.0;
  for (const SphereSpec& s : body_spheres_) {
    v += 4.0 / 3.0 * kPi * s.radius_m * s.radius_m * s.radius_m;
  }
  return v;
}

}  // namespace triax::dem

#include "dem/clump_template.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/rng.h"
#include "core/units.h"

namespace triax::dem {
namespace {

constexpr double kRho = 1111.0;  // kg/m^3, the study's density

double SphereVolume(double r) { return 4.0 / 3.0 * kPi * r * r * r; }

double RelDiff(double value, double reference) {
  return std::abs(value - reference) / std::abs(reference);
}

// Mass properties of spheres that do not overlap: volumes add, and the inertia about the
// common centre of mass is the sum of 2/5 m r^2 Id and the parallel-axis terms
// m (|p|^2 Id - p p^T), p = centre - com.
struct Disjoint {
  double volume = 0.0;
  Vec3 com = Vec3::Zero();
  Mat3 inertia = Mat3::Zero();
};

Disjoint DisjointReference(const std::vector<SphereSpec>& spheres, double rho) {
  Disjoint ref;
  for (const SphereSpec& s : spheres) {
    ref.volume += SphereVolume(s.radius_m);
    ref.com += SphereVolume(s.radius_m) * s.center_m;
  }
  ref.com /= ref.volume;
  for (const SphereSpec& s : spheres) {
    const double m = rho * SphereVolume(s.radius_m);
    const Vec3 p = s.center_m - ref.com;
    ref.inertia += 0.4 * m * s.radius_m * s.radius_m * Mat3::Identity() +
                   m * (p.squaredNorm() * Mat3::Identity() - p * p.transpose());
  }
  return ref;
}

// Independent Monte-Carlo estimate: points uniform in the bounding box of the spheres,
// counted once when inside any sphere. Estimates, with their standard errors sigma from the
// sample variance, of the volume, of int (x - about) dV and of
// rho int (|x - about|^2 Id - (x - about)(x - about)^T) dV.
struct MonteCarlo {
  double volume = 0.0;
  double volume_sigma = 0.0;
  Vec3 first = Vec3::Zero();
  Vec3 first_sigma = Vec3::Zero();
  Mat3 inertia = Mat3::Zero();
  Mat3 inertia_sigma = Mat3::Zero();
};

MonteCarlo MonteCarloEstimate(const std::vector<SphereSpec>& spheres, double rho, const Vec3& about,
                              int samples, uint64_t seed) {
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 hi = -lo;
  for (const SphereSpec& s : spheres) {
    lo = lo.cwiseMin(s.center_m - Vec3::Constant(s.radius_m));
    hi = hi.cwiseMax(s.center_m + Vec3::Constant(s.radius_m));
  }
  const double box = (hi - lo).prod();
  // 10 integrands: 1, y (3), |y|^2 Id - y y^T (xx, yy, zz, xy, xz, yz) with y = x - about.
  double sum[10] = {};
  double sum_sq[10] = {};
  Rng rng(seed);
  for (int n = 0; n < samples; ++n) {
    const Vec3 x(rng.Uniform(lo.x(), hi.x()), rng.Uniform(lo.y(), hi.y()),
                 rng.Uniform(lo.z(), hi.z()));
    bool inside = false;
    for (const SphereSpec& s : spheres) {
      if ((x - s.center_m).squaredNorm() < s.radius_m * s.radius_m) {
        inside = true;
        break;
      }
    }
    if (!inside) continue;
    const Vec3 y = x - about;
    const double y2 = y.squaredNorm();
    const double f[10] = {1.0,
                          y.x(),
                          y.y(),
                          y.z(),
                          y2 - y.x() * y.x(),
                          y2 - y.y() * y.y(),
                          y2 - y.z() * y.z(),
                          -y.x() * y.y(),
                          -y.x() * y.z(),
                          -y.y() * y.z()};
    for (int k = 0; k < 10; ++k) {
      sum[k] += f[k];
      sum_sq[k] += f[k] * f[k];
    }
  }
  double mean[10];
  double sigma[10];
  for (int k = 0; k < 10; ++k) {
    const double m = sum[k] / samples;
    const double var = sum_sq[k] / samples - m * m;
    mean[k] = box * m;
    sigma[k] = box * std::sqrt(var / samples);
  }
  MonteCarlo mc;
  mc.volume = mean[0];
  mc.volume_sigma = sigma[0];
  mc.first = Vec3(mean[1], mean[2], mean[3]);
  mc.first_sigma = Vec3(sigma[1], sigma[2], sigma[3]);
  const int index[3][3] = {{4, 7, 8}, {7, 5, 9}, {8, 9, 6}};
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      mc.inertia(r, c) = rho * mean[index[r][c]];
      mc.inertia_sigma(r, c) = rho * sigma[index[r][c]];
    }
  }
  return mc;
}

// Quadrature against Monte Carlo: every estimate within 3 sigma, and sigma itself below 1e-3
// of the quantity's scale (the volume, the mean principal moment, V times the bounding radius
// for the first moment about the centre of mass, which should vanish).
void ExpectMatchesMonteCarlo(const ClumpTemplate& t, const MonteCarlo& mc) {
  EXPECT_LT(mc.volume_sigma, 1e-3 * t.volume_m3());
  EXPECT_NEAR(t.volume_m3(), mc.volume, 3.0 * mc.volume_sigma);
  const double first_scale = t.volume_m3() * t.bounding_radius_m();
  for (int k = 0; k < 3; ++k) {
    EXPECT_LT(mc.first_sigma(k), 1e-3 * first_scale) << k;
    EXPECT_NEAR(0.0, mc.first(k), 3.0 * mc.first_sigma(k)) << k;
  }
  const Mat3& inertia = t.input_inertia_kgm2();
  const double scale = inertia.trace() / 3.0;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      EXPECT_LT(mc.inertia_sigma(r, c), 1e-3 * scale) << r << c;
      EXPECT_NEAR(inertia(r, c), mc.inertia(r, c), 3.0 * mc.inertia_sigma(r, c)) << r << c;
    }
  }
}

void ExpectProperRotation(const Mat3& r) {
  EXPECT_LT((r.transpose() * r - Mat3::Identity()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
}

// Three spheres of different radii in a bent line; each pair overlaps, so the last sphere is
// cut by two others and no piece is axisymmetric about a common axis.
std::vector<SphereSpec> BentChain() {
  return {{Vec3(0.0, 0.0, 0.0), 1.0e-3},
          {Vec3(1.0e-3, 0.0, 0.0), 0.8e-3},
          {Vec3(1.4e-3, 0.6e-3, 0.2e-3), 0.6e-3}};
}

TEST(ClumpTemplateTest, SingleSphereHasClosedFormMassProperties) {
  // Reference: V = 4/3 pi R^3, I = 2/5 m R^2 about every axis through the centre.
  const double r = 2.5e-3;
  const ClumpTemplate t = ClumpTemplate::Sphere(r, kRho);
  EXPECT_EQ(t.name(), "sphere");
  const double v = SphereVolume(r);
  EXPECT_LT(RelDiff(t.volume_m3(), v), 1e-6);
  EXPECT_LT(RelDiff(t.mass_kg(), kRho * v), 1e-6);
  const double moment = 0.4 * kRho * v * r * r;
  for (int k = 0; k < 3; ++k) {
    EXPECT_LT(RelDiff(t.principal_moments_kgm2()(k), moment), 1e-6) << k;
    EXPECT_LT(RelDiff(t.input_inertia_kgm2()(k, k), moment), 1e-6) << k;
  }
  EXPECT_LT(t.input_centre_of_mass_m().norm(), 1e-9 * r);
  EXPECT_LT(RelDiff(t.bounding_radius_m(), r), 1e-9);
  EXPECT_LT(RelDiff(t.summed_sphere_volume_m3(), v), 1e-12);

  // The same sphere off the origin: the centre of mass is its centre.
  const Vec3 c(0.1, -0.02, 0.3);
  Result<ClumpTemplate> moved = ClumpTemplate::Create({{c, r}}, kRho);
  ASSERT_TRUE(moved.ok()) << moved.status().ToString();
  EXPECT_LT((moved->input_centre_of_mass_m() - c).norm(), 1e-12);
  EXPECT_LT(RelDiff(moved->volume_m3(), v), 1e-6);
  ASSERT_EQ(moved->spheres().size(), 1u);
  EXPECT_LT(moved->spheres()[0].center_m.norm(), 1e-12);
}

TEST(ClumpTemplateTest, TwoOverlappingEqualSpheresMatchLensFormula) {
  // Reference: V_union = 2 V_sphere - V_lens with V_lens = pi (4R + d)(2R - d)^2 / 12. The
  // lens is two caps of height h = R - d/2, a cap's moment about its axis being
  // pi rho h^3 (20 R^2 - 15 R h + 3 h^2) / 30, so the union's axial (smallest) principal
  // moment is 2 (2/5 m_sphere R^2) - 2 I_cap. The line of centres is oblique to the axes.
  const double r = 1.0e-3;
  const Vec3 axis = Vec3(1.0, 2.0, -0.5).normalized();
  const Vec3 base(0.02, -0.01, 0.005);
  for (double d : {0.3 * r, 1.0 * r, 1.7 * r}) {
    SCOPED_TRACE(d);
    Result<ClumpTemplate> t = ClumpTemplate::Create({{base, r}, {base + d * axis, r}}, kRho);
    ASSERT_TRUE(t.ok()) << t.status().ToString();
    const double lens = kPi * (4.0 * r + d) * (2.0 * r - d) * (2.0 * r - d) / 12.0;
    EXPECT_LT(RelDiff(t->volume_m3(), 2.0 * SphereVolume(r) - lens), 1e-5);
    const double h = r - 0.5 * d;
    const double cap = kPi * kRho * h * h * h * (20.0 * r * r - 15.0 * r * h + 3.0 * h * h) / 30.0;
    const double axial = 2.0 * 0.4 * kRho * SphereVolume(r) * r * r - 2.0 * cap;
    EXPECT_LT(RelDiff(t->principal_moments_kgm2()(0), axial), 1e-5);
    // The smallest principal axis is the line of centres; by symmetry the centre of mass is
    // the midpoint.
    EXPECT_NEAR(std::abs(t->principal_axes().col(0).dot(axis)), 1.0, 1e-9);
    EXPECT_LT((t->input_centre_of_mass_m() - (base + 0.5 * d * axis)).norm(), 1e-9 * r);
    EXPECT_LT(RelDiff(t->bounding_radius_m(), r + 0.5 * d), 1e-9);
  }
}

TEST(ClumpTemplateTest, DisjointAndTouchingSpheresSumExactly) {
  // Reference: DisjointReference (volumes add, parallel-axis theorem), exact for spheres that
  // at most touch.
  const Vec3 dir = Vec3(0.3, -0.8, 0.5).normalized();
  const double r1 = 1.0e-3;
  const double r2 = 0.5e-3;
  for (double gap : {1.5e-3, 0.0}) {
    SCOPED_TRACE(gap);
    const std::vector<SphereSpec> spheres = {{Vec3(0.01, 0.0, 0.0), r1},
                                             {Vec3(0.01, 0.0, 0.0) + (r1 + r2 + gap) * dir, r2}};
    Result<ClumpTemplate> t = ClumpTemplate::Create(spheres, kRho);
    ASSERT_TRUE(t.ok()) << t.status().ToString();
    const Disjoint ref = DisjointReference(spheres, kRho);
    EXPECT_LT(RelDiff(t->volume_m3(), ref.volume), 1e-12);
    EXPECT_LT(RelDiff(t->volume_m3(), t->summed_sphere_volume_m3()), 1e-12);
    EXPECT_LT((t->input_centre_of_mass_m() - ref.com).norm(), 1e-12 * r1);
    const double scale = ref.inertia.trace();
    EXPECT_LT((t->input_inertia_kgm2() - ref.inertia).cwiseAbs().maxCoeff(), 1e-10 * scale);
  }
}

TEST(ClumpTemplateTest, TetrahedralMatchesSpecAndMonteCarlo) {
  const ClumpTemplate t = ClumpTemplate::Tetrahedral();
  EXPECT_EQ(t.name(), "tetrahedral");
  EXPECT_DOUBLE_EQ(t.density_kg_m3(), 1111.0);
  ASSERT_EQ(t.spheres().size(), 4u);
  // Geometry: centres 5 mm - 3.101 mm = 1.899 mm from the clump centre; the outer sphere of
  // diameter 10 mm touches every member.
  for (const SphereSpec& s : t.spheres()) {
    EXPECT_NEAR(s.center_m.norm(), 1.899e-3, 1e-12);
    EXPECT_DOUBLE_EQ(s.radius_m, 3.101e-3);
  }
  EXPECT_NEAR(t.bounding_radius_m(), 5e-3, 1e-12);

  // SPEC §1 numbers: union volume 3.329e-7 m^3 (the summed 4.996e-7 over-counts by 50 %),
  // mass 3.698e-4 kg, isotropic inertia 2.868e-9 kg m^2.
  EXPECT_LT(RelDiff(t.volume_m3(), 3.329e-7), 1e-3);
  EXPECT_LT(RelDiff(t.summed_sphere_volume_m3(), 4.996e-7), 1e-3);
  EXPECT_LT(RelDiff(t.mass_kg(), 3.698e-4), 1e-3);
  for (int k = 0; k < 3; ++k) {
    EXPECT_LT(RelDiff(t.principal_moments_kgm2()(k), 2.868e-9), 1e-3) << k;
  }

  // Isotropy (tetrahedral symmetry makes the inertia a multiple of Id).
  const Vec3& pm = t.principal_moments_kgm2();
  EXPECT_LT((pm(2) - pm(0)) / pm(2), 1e-6);
  const Mat3& inertia = t.input_inertia_kgm2();
  const double trace = inertia.trace();
  EXPECT_LT(std::abs(inertia(0, 1)), 1e-6 * trace);
  EXPECT_LT(std::abs(inertia(0, 2)), 1e-6 * trace);
  EXPECT_LT(std::abs(inertia(1, 2)), 1e-6 * trace);
  EXPECT_LT(t.input_centre_of_mass_m().norm(), 1e-12);
  ExpectProperRotation(t.principal_axes());

  // Monte Carlo with 2^22 samples in the bounding box, about the symmetry centre (the exact
  // centre of mass): sigma is about 4e-4 of the volume.
  std::vector<SphereSpec> input;
  const double s = 1.899e-3 / std::sqrt(3.0);
  for (const Vec3& c : {Vec3(s, s, s), Vec3(s, -s, -s), Vec3(-s, s, -s), Vec3(-s, -s, s)}) {
    input.push_back({c, 3.101e-3});
  }
  const MonteCarlo mc = MonteCarloEstimate(input, kRho, Vec3::Zero(), 1 << 22, 20240611);
  ExpectMatchesMonteCarlo(t, mc);
  RecordProperty("mc_volume_rel_diff", std::to_string(t.volume_m3() / mc.volume - 1.0));
  RecordProperty("mc_volume_rel_sigma", std::to_string(mc.volume_sigma / mc.volume));

  // Deterministic: a second build gives the same bits.
  const ClumpTemplate again = ClumpTemplate::Tetrahedral();
  EXPECT_EQ(again.volume_m3(), t.volume_m3());
  EXPECT_EQ(again.principal_axes(), t.principal_axes());
}

TEST(ClumpTemplateTest, AsymmetricClumpMatchesMonteCarlo) {
  Result<ClumpTemplate> t = ClumpTemplate::Create(BentChain(), kRho);
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  EXPECT_LT(t->volume_m3(), t->summed_sphere_volume_m3());
  // Monte Carlo about the quadrature's centre of mass: the first moment must vanish and the
  // inertia is then the tensor about the centre of mass. The chain fills little of its box,
  // so 2^23 samples keep sigma near 6e-4 of the moments.
  const MonteCarlo mc =
      MonteCarloEstimate(BentChain(), kRho, t->input_centre_of_mass_m(), 1 << 23, 77);
  ExpectMatchesMonteCarlo(*t, mc);
}

TEST(ClumpTemplateTest, BodyFrameIsPrincipal) {
  Result<ClumpTemplate> t = ClumpTemplate::Create(BentChain(), kRho, "chain");
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  EXPECT_EQ(t->name(), "chain");
  const Vec3& pm = t->principal_moments_kgm2();
  EXPECT_LT(pm(0), pm(1));
  EXPECT_LT(pm(1), pm(2));
  ExpectProperRotation(t->principal_axes());
  // R^T I R is diag(moments).
  const Mat3& r = t->principal_axes();
  const Mat3 rotated = r.transpose() * t->input_inertia_kgm2() * r;
  EXPECT_LT((rotated - Mat3(pm.asDiagonal())).cwiseAbs().maxCoeff(), 1e-12 * pm.sum());

  // Rebuild from the body-frame spheres: diagonal inertia, centre of mass at the origin, the
  // same moments and a body frame that is (up to signs) the identity.
  Result<ClumpTemplate> body = ClumpTemplate::Create(t->spheres(), kRho);
  ASSERT_TRUE(body.ok()) << body.status().ToString();
  const Mat3& ib = body->input_inertia_kgm2();
  const double trace = ib.trace();
  EXPECT_LT(std::abs(ib(0, 1)), 1e-6 * trace);
  EXPECT_LT(std::abs(ib(0, 2)), 1e-6 * trace);
  EXPECT_LT(std::abs(ib(1, 2)), 1e-6 * trace);
  EXPECT_LT(body->input_centre_of_mass_m().norm(), 1e-9);
  for (int k = 0; k < 3; ++k) {
    EXPECT_LT(RelDiff(body->principal_moments_kgm2()(k), pm(k)), 1e-8) << k;
    EXPECT_NEAR(ib(k, k), pm(k), 1e-8 * trace) << k;
  }
  EXPECT_LT(RelDiff(body->volume_m3(), t->volume_m3()), 1e-8);
  EXPECT_LT(RelDiff(body->bounding_radius_m(), t->bounding_radius_m()), 1e-9);

  // Bounding radius: farthest sphere surface from the centre of mass.
  double farthest = 0.0;
  for (const SphereSpec& s : BentChain()) {
    farthest = std::max(farthest, (s.center_m - t->input_centre_of_mass_m()).norm() + s.radius_m);
  }
  EXPECT_LT(RelDiff(t->bounding_radius_m(), farthest), 1e-12);
}

TEST(ClumpTemplateTest, RigidMotionLeavesMassPropertiesUnchanged) {
  const std::vector<SphereSpec> spheres = BentChain();
  Result<ClumpTemplate> t = ClumpTemplate::Create(spheres, kRho);
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  const Mat3 q = Eigen::AngleAxisd(1.234, Vec3(0.2, -0.7, 0.4).normalized()).toRotationMatrix();
  const Vec3 shift(0.5, -1.2, 2.0);
  std::vector<SphereSpec> moved = spheres;
  for (SphereSpec& s : moved) s.center_m = q * s.center_m + shift;
  Result<ClumpTemplate> m = ClumpTemplate::Create(moved, kRho);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_LT(RelDiff(m->volume_m3(), t->volume_m3()), 1e-8);
  for (int k = 0; k < 3; ++k) {
    EXPECT_LT(RelDiff(m->principal_moments_kgm2()(k), t->principal_moments_kgm2()(k)), 1e-8);
  }
  EXPECT_LT((m->input_centre_of_mass_m() - (q * t->input_centre_of_mass_m() + shift)).norm(),
            1e-12);
  EXPECT_LT(RelDiff(m->bounding_radius_m(), t->bounding_radius_m()), 1e-9);

  // Another order of the spheres is another decomposition into pieces: agreement to the
  // quadrature's accuracy, well inside the 1e-4 contract.
  Result<ClumpTemplate> reversed =
      ClumpTemplate::Create({spheres[2], spheres[1], spheres[0]}, kRho);
  ASSERT_TRUE(reversed.ok()) << reversed.status().ToString();
  EXPECT_LT(RelDiff(reversed->volume_m3(), t->volume_m3()), 1e-6);
  for (int k = 0; k < 3; ++k) {
    EXPECT_LT(RelDiff(reversed->principal_moments_kgm2()(k), t->principal_moments_kgm2()(k)), 1e-6);
  }
}

TEST(ClumpTemplateTest, ContainedAndDuplicatedSpheresAddNothing) {
  const ClumpTemplate tet = ClumpTemplate::Tetrahedral();
  const std::vector<SphereSpec> base = tet.spheres();
  auto expect_same = [&](const std::vector<SphereSpec>& spheres, double tol) {
    Result<ClumpTemplate> t = ClumpTemplate::Create(spheres, kRho);
    ASSERT_TRUE(t.ok()) << t.status().ToString();
    EXPECT_LT(RelDiff(t->volume_m3(), tet.volume_m3()), tol);
    for (int k = 0; k < 3; ++k) {
      EXPECT_LT(RelDiff(t->principal_moments_kgm2()(k), tet.principal_moments_kgm2()(k)), tol);
    }
    EXPECT_LT(t->input_centre_of_mass_m().norm(), 1e-12);
    EXPECT_LT(RelDiff(t->bounding_radius_m(), tet.bounding_radius_m()), 1e-12);
  };
  // A small sphere inside member 1, on its outer side, clear of the other members (so that
  // their pieces are unchanged when it comes first), appended or put first.
  const double r = base[1].radius_m;
  const SphereSpec inner{base[1].center_m + 0.55 * r * base[1].center_m.normalized(), 0.35 * r};
  ASSERT_LT((inner.center_m - base[1].center_m).norm() + inner.radius_m, r);
  for (int k : {0, 2, 3}) {
    ASSERT_GT((inner.center_m - base[k].center_m).norm(), r + inner.radius_m) << k;
  }
  std::vector<SphereSpec> appended = base;
  appended.push_back(inner);
  expect_same(appended, 1e-12);
  std::vector<SphereSpec> first = {inner};
  first.insert(first.end(), base.begin(), base.end());
  expect_same(first, 1e-9);
  // Duplicates: a copy of member 2 at the end, a copy of member 0 at the front.
  std::vector<SphereSpec> dup_end = base;
  dup_end.push_back(base[2]);
  expect_same(dup_end, 1e-12);
  std::vector<SphereSpec> dup_front = {base[0]};
  dup_front.insert(dup_front.end(), base.begin(), base.end());
  expect_same(dup_front, 1e-12);
  // Two identical spheres are one sphere.
  Result<ClumpTemplate> twice =
      ClumpTemplate::Create({{Vec3::Zero(), 1e-3}, {Vec3::Zero(), 1e-3}}, kRho);
  ASSERT_TRUE(twice.ok());
  EXPECT_LT(RelDiff(twice->volume_m3(), SphereVolume(1e-3)), 1e-12);
  EXPECT_LT(RelDiff(twice->summed_sphere_volume_m3(), 2.0 * SphereVolume(1e-3)), 1e-12);
}

TEST(ClumpTemplateTest, RejectsBadInput) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  auto expect_invalid = [](const Result<ClumpTemplate>& r, const std::string& field) {
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(r.status().message().find(field), std::string::npos) << r.status().message();
  };
  expect_invalid(ClumpTemplate::Create({}, kRho), "spheres");
  const SphereSpec good{Vec3::Zero(), 1e-3};
  expect_invalid(ClumpTemplate::Create({good, {Vec3::Zero(), 0.0}}, kRho), "spheres[1].radius_m");
  expect_invalid(ClumpTemplate::Create({{Vec3::Zero(), nan}}, kRho), "spheres[0].radius_m");
  expect_invalid(ClumpTemplate::Create({{Vec3::Zero(), inf}}, kRho), "spheres[0].radius_m");
  expect_invalid(ClumpTemplate::Create({good, good, {Vec3::Zero(), -1.0}}, kRho),
                 "spheres[2].radius_m");
  EXPECT_EQ(ClumpTemplate::Create({good, good, {Vec3::Zero(), -1.0}}, kRho).status().message(),
            "spheres[2].radius_m: -1 must be > 0 and finite");
  expect_invalid(ClumpTemplate::Create({{Vec3(0.0, nan, 0.0), 1e-3}}, kRho), "spheres[0].center_m");
  expect_invalid(ClumpTemplate::Create({good}, 0.0), "density_kg_m3");
  expect_invalid(ClumpTemplate::Create({good}, -5.0), "density_kg_m3");
  expect_invalid(ClumpTemplate::Create({good}, nan), "density_kg_m3");
}

}  // namespace
}  // namespace triax::dem

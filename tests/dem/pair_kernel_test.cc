// The vectorized pair kernels (pair_kernel.h) against the scalar code they replaced, lane by
// lane, bit for bit: random contacts (touching, new and old, sliding and sticking, with and
// without friction, onset inside a step) through ContactGeometryKernel + LawKernel +
// TorqueKernel and through the Eigen expressions + a branchy scalar law written here
// independently of contact_law.h (the engine's law before it was written once, lane-generic),
// for the linear law and for Hertz-Mindlin; and the one-contact EvaluateLinearContact
// against the same reference.
#include "dem/pair_kernel.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "core/rng.h"
#include "dem/contact_law.h"

namespace triax::dem {
namespace {

bool Same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// The scalar reference: the pair loop's arithmetic before it was split into kernels.
struct Scalar {
  Vec3 force, torque_a, torque_b, ft;
  double f_n, e_damp, e_slip, e_el;
};

double Onset(double f_n_prev, const Vec3& ft_prev, double delta, double vn_now, double dt) {
  if (f_n_prev > 0.0 || dt <= 0.0 || vn_now >= 0.0) return 1.0;
  if (ft_prev.x() != 0.0 || ft_prev.y() != 0.0 || ft_prev.z() != 0.0) return 1.0;
  const double tau = delta / -vn_now;
  return tau < dt ? 0.5 + tau / dt : 1.0;
}

// The tangential spring with branches, as the engine had it: `k_t` may depend on the overlap.
// Returns the slip work; ft updated.
double BranchyTangential(const Vec3& n, const Vec3& v_rel, double spin_n, double tan_phi,
                         double f_n, double k_t, double dt, Vec3& ft) {
  const double ft2_old = ft.squaredNorm();
  if (ft2_old > 0.0) {
    Vec3 t = ft - n * n.dot(ft);
    t += (spin_n * dt) * n.cross(t);
    const double t2 = t.squaredNorm();
    ft = t2 > 0.0 ? Vec3(t * std::sqrt(ft2_old / t2)) : Vec3::Zero();
  }
  const Vec3 v_t = v_rel - v_rel.dot(n) * n;
  ft -= (k_t * dt) * v_t;
  const double ft_max = tan_phi * f_n;
  const double ft2 = ft.squaredNorm();
  double e_slip = 0.0;
  if (ft2 > ft_max * ft_max) {
    const double ft_mag = std::sqrt(ft2);
    if (k_t > 0.0) e_slip = (ft_mag - ft_max) * ft_max / k_t;
    ft *= ft_max / ft_mag;
  }
  return e_slip;
}

struct BranchyResult {
  Vec3 force;
  double f_n, e_damp, e_slip, e_el;
};

BranchyResult BranchyLinear(const Vec3& n, double delta, const Vec3& v_rel, double vn_now,
                            double spin_n, double k_n, double k_t, double c_n, double tan_phi,
                            double dt, Vec3& ft) {
  BranchyResult r{};
  const double delta_dot = -vn_now;
  const double f_elastic = k_n * delta;
  double f_n = f_elastic + c_n * delta_dot;
  if (f_n < 0.0) f_n = 0.0;
  r.f_n = f_n;
  r.e_damp = (f_n - f_elastic) * delta_dot * dt;
  if (tan_phi == 0.0) {
    ft.setZero();
    r.force = f_n * n;
    r.e_el = 0.5 * f_elastic * delta;
    return r;
  }
  r.e_slip = BranchyTangential(n, v_rel, spin_n, tan_phi, f_n, k_t, dt, ft);
  r.force = f_n * n + ft;
  r.e_el = 0.5 * f_elastic * delta + (k_t > 0.0 ? 0.5 * ft.squaredNorm() / k_t : 0.0);
  return r;
}

BranchyResult BranchyHertz(const Vec3& n, double delta, double r_eff, const Vec3& v_rel,
                           double vn_now, double spin_n, double e_star, double g_star, double c_h,
                           double tan_phi, double dt, Vec3& ft) {
  BranchyResult r{};
  const double sqrt_rd = std::sqrt(r_eff * delta);
  const double k_h = 4.0 / 3.0 * e_star * std::sqrt(r_eff);
  const double f_elastic = k_h * delta * std::sqrt(delta);
  const double c = c_h * std::sqrt(std::sqrt(delta));
  const double delta_dot = -vn_now;
  double f_n = f_elastic + c * delta_dot;
  if (f_n < 0.0) f_n = 0.0;
  r.f_n = f_n;
  r.e_damp = (f_n - f_elastic) * delta_dot * dt;
  const double e_el_n = 0.4 * f_elastic * delta;
  if (tan_phi == 0.0) {
    ft.setZero();
    r.force = f_n * n;
    r.e_el = e_el_n;
    return r;
  }
  const double k_t = 8.0 * g_star * sqrt_rd;
  r.e_slip = BranchyTangential(n, v_rel, spin_n, tan_phi, f_n, k_t, dt, ft);
  r.force = f_n * n + ft;
  r.e_el = e_el_n + 0.5 * ft.squaredNorm() / k_t;
  return r;
}

enum class Law { kLinear, kHertz };

void CheckKernelsAgainstBranchyLaw(Law law) {
  Rng rng(law == Law::kLinear ? 7 : 8);
  const double e_star = 5.3e7, g_star = 2.1e7;  // Hertz: E 1e8 Pa, nu 0.25
  const double k_n = 58250.0, k_t = 0.37 * 58250.0, dt = 5e-6;
  PairBlock b;
  const int lanes = PairBlock::kLanes;
  Scalar ref[PairBlock::kLanes];
  int sliding = 0, fresh = 0, frictionless = 0;
  for (int round = 0; round < 2560 / lanes; ++round) {
    for (int k = 0; k < lanes; ++k) {
      const double ra = 3.1e-3 * rng.Uniform(0.8, 1.2), rb = 3.1e-3 * rng.Uniform(0.8, 1.2);
      const Vec3 sb(rng.Uniform(0, 0.05), rng.Uniform(0, 0.05), rng.Uniform(0, 0.05));
      Vec3 dir(rng.Normal(), rng.Normal(), rng.Normal());
      dir.normalize();
      const bool is_new = rng.Uniform(0, 1) < 0.3;
      // A new contact overlaps by less than one step's approach (the onset correction).
      const double sep =
          is_new ? (ra + rb) - rng.Uniform(1e-9, 4e-7) : (ra + rb) * rng.Uniform(0.97, 0.9999);
      const Vec3 sa = sb + dir * sep;
      const Vec3 pa = sa + Vec3(rng.Normal(), rng.Normal(), rng.Normal()) * 2e-3;
      const Vec3 pb = sb + Vec3(rng.Normal(), rng.Normal(), rng.Normal()) * 2e-3;
      auto rv = [&](double s) { return Vec3(Vec3(rng.Normal(), rng.Normal(), rng.Normal()) * s); };
      const Vec3 va = rv(0.05), vb = rv(0.05), wa = rv(20), wb = rv(20);
      const Vec3 nva = va + rv(1e-3), nvb = vb + rv(1e-3), nwa = wa + rv(0.1), nwb = wb + rv(0.1);
      const double tan_phi = rng.Uniform(0, 1) < 0.2 ? 0.0 : std::tan(rng.Uniform(0.1, 0.7));
      const double c = 0.05 * rng.Uniform(0.5, 1.5);
      const double fn_prev = is_new ? 0.0 : rng.Uniform(0.0, 2.0);
      const Vec3 ft_prev = is_new ? Vec3(Vec3::Zero()) : rv(rng.Uniform(0.0, 1.0));
      // Block lane.
      const Vec3 d = sa - sb;
      b.dx[k] = d.x();
      b.dy[k] = d.y();
      b.dz[k] = d.z();
      b.d2[k] = (d.x() * d.x() + d.y() * d.y()) + d.z() * d.z();
      b.rsum[k] = ra + rb;
      b.bx[k] = sb.x();
      b.by[k] = sb.y();
      b.bz[k] = sb.z();
      b.br[k] = rb;
      b.ar[k] = ra;
      b.pax[k] = pa.x(), b.pay[k] = pa.y(), b.paz[k] = pa.z();
      b.pbx[k] = pb.x(), b.pby[k] = pb.y(), b.pbz[k] = pb.z();
      b.vax[k] = va.x(), b.vay[k] = va.y(), b.vaz[k] = va.z();
      b.vbx[k] = vb.x(), b.vby[k] = vb.y(), b.vbz[k] = vb.z();
      b.wax[k] = wa.x(), b.way[k] = wa.y(), b.waz[k] = wa.z();
      b.wbx[k] = wb.x(), b.wby[k] = wb.y(), b.wbz[k] = wb.z();
      b.nvax[k] = nva.x(), b.nvay[k] = nva.y(), b.nvaz[k] = nva.z();
      b.nvbx[k] = nvb.x(), b.nvby[k] = nvb.y(), b.nvbz[k] = nvb.z();
      b.nwax[k] = nwa.x(), b.nway[k] = nwa.y(), b.nwaz[k] = nwa.z();
      b.nwbx[k] = nwb.x(), b.nwby[k] = nwb.y(), b.nwbz[k] = nwb.z();
      b.tan_phi[k] = tan_phi;
      b.c[k] = c;
      b.fn[k] = fn_prev;
      b.ftx[k] = ft_prev.x(), b.fty[k] = ft_prev.y(), b.ftz[k] = ft_prev.z();
      // Scalar reference, as the pair loop computed it with Eigen.
      const double dist = std::sqrt(d.squaredNorm());
      const Vec3 n = d / dist;
      const double delta = (ra + rb) - dist;
      const Vec3 cpt = sb + n * (rb - 0.5 * delta);
      const Vec3 arm_a = cpt - pa, arm_b = cpt - pb;
      const Vec3 v_rel = va + wa.cross(arm_a) - vb - wb.cross(arm_b);
      const double vn_now = (nva + nwa.cross(arm_a) - nvb - nwb.cross(arm_b)).dot(n);
      const double spin_n = 0.5 * (wa + wb).dot(n);
      Vec3 ft = ft_prev;
      BranchyResult r{};
      if (law == Law::kLinear) {
        const double scale = Onset(fn_prev, ft_prev, delta, vn_now, dt);
        fresh += scale != 1.0;
        r = BranchyLinear(n, delta, v_rel, vn_now, spin_n, k_n, k_t, c * scale, tan_phi, dt, ft);
        // The one-contact form of the same law (contact_law.h) agrees with it too.
        Vec3 ft1 = ft_prev;
        const ContactResult one = EvaluateLinearContact(
            n, delta, v_rel, vn_now, spin_n, LawParams{k_n, k_t, c * scale, tan_phi}, dt, ft1);
        EXPECT_TRUE(Same(one.force.x(), r.force.x()) && Same(one.force.z(), r.force.z()) &&
                    Same(one.e_elastic, r.e_el) && Same(one.e_slip, r.e_slip) &&
                    Same(ft1.y(), ft.y()))
            << "EvaluateLinearContact, lane " << k;
      } else {
        fresh += fn_prev == 0.0;
        r = BranchyHertz(n, delta, ra * rb / (ra + rb), v_rel, vn_now, spin_n, e_star, g_star, c,
                         tan_phi, dt, ft);
      }
      sliding += r.e_slip > 0.0;
      frictionless += tan_phi == 0.0;
      ref[k] = {r.force, arm_a.cross(r.force), arm_b.cross(r.force), ft, r.f_n, r.e_damp, r.e_slip,
                r.e_el};
    }
    ContactGeometryKernel(b, lanes);
    if (law == Law::kLinear)
      LawKernel(LinearLaw{k_n, k_t}, b, lanes, dt, LaneKind::kSpherePairs);
    else
      LawKernel(HertzLaw{e_star, g_star}, b, lanes, dt, LaneKind::kSpherePairs);
    TorqueKernel(b, lanes);
    for (int k = 0; k < lanes; ++k) {
      const Scalar& s = ref[k];
      ASSERT_TRUE(Same(b.fx[k], s.force.x()) && Same(b.fy[k], s.force.y()) &&
                  Same(b.fz[k], s.force.z()))
          << "force, round " << round << " lane " << k << ": " << b.fx[k] << " vs " << s.force.x();
      ASSERT_TRUE(Same(b.tax[k], s.torque_a.x()) && Same(b.tay[k], s.torque_a.y()) &&
                  Same(b.taz[k], s.torque_a.z()) && Same(b.tbx[k], s.torque_b.x()) &&
                  Same(b.tby[k], s.torque_b.y()) && Same(b.tbz[k], s.torque_b.z()))
          << "torque, lane " << k;
      ASSERT_TRUE(Same(b.ftx[k], s.ft.x()) && Same(b.fty[k], s.ft.y()) && Same(b.ftz[k], s.ft.z()))
          << "history, lane " << k;
      ASSERT_TRUE(Same(b.fn[k], s.f_n) && Same(b.e_damp[k], s.e_damp) &&
                  Same(b.e_slip[k], s.e_slip) && Same(b.e_el[k], s.e_el))
          << "scalars, lane " << k;
    }
  }
  // The draw covered every branch of the law.
  EXPECT_GT(sliding, 100);
  EXPECT_GT(fresh, 50);
  EXPECT_GT(frictionless, 100);
}

TEST(PairKernelTest, LinearKernelIsBitIdenticalToTheBranchyLaw) {
  CheckKernelsAgainstBranchyLaw(Law::kLinear);
}

TEST(PairKernelTest, HertzKernelIsBitIdenticalToTheBranchyLaw) {
  CheckKernelsAgainstBranchyLaw(Law::kHertz);
}

// The float geometry (SPEC §6's knob) against the double kernel on the same lanes: within
// single precision of lengths ~6e-3 m and speeds ~0.1 m/s, and not equal to it.
TEST(PairKernelTest, FloatGeometryIsWithinSinglePrecisionOfDouble) {
  Rng rng(11);
  PairBlock b;
  const int lanes = PairBlock::kLanes;
  int differ = 0;
  for (int round = 0; round < 64; ++round) {
    for (int k = 0; k < lanes; ++k) {
      const double ra = 3.1e-3 * rng.Uniform(0.8, 1.2), rb = 3.1e-3 * rng.Uniform(0.8, 1.2);
      const Vec3 sb(rng.Uniform(0, 0.05), rng.Uniform(0, 0.05), rng.Uniform(0, 0.05));
      Vec3 dir(rng.Normal(), rng.Normal(), rng.Normal());
      dir.normalize();
      const Vec3 d = dir * ((ra + rb) * rng.Uniform(0.97, 0.9999));
      const Vec3 pa = sb + d + Vec3(rng.Normal(), rng.Normal(), rng.Normal()) * 2e-3;
      const Vec3 pb = sb + Vec3(rng.Normal(), rng.Normal(), rng.Normal()) * 2e-3;
      b.dx[k] = d.x(), b.dy[k] = d.y(), b.dz[k] = d.z();
      b.d2[k] = (d.x() * d.x() + d.y() * d.y()) + d.z() * d.z();
      b.rsum[k] = ra + rb, b.ar[k] = ra, b.br[k] = rb;
      b.bx[k] = sb.x(), b.by[k] = sb.y(), b.bz[k] = sb.z();
      b.pax[k] = pa.x(), b.pay[k] = pa.y(), b.paz[k] = pa.z();
      b.pbx[k] = pb.x(), b.pby[k] = pb.y(), b.pbz[k] = pb.z();
      double* v[] = {b.vax,  b.vay,  b.vaz,  b.vbx,  b.vby,  b.vbz,
                     b.nvax, b.nvay, b.nvaz, b.nvbx, b.nvby, b.nvbz};
      for (double* x : v) x[k] = 0.05 * rng.Normal();
      double* w[] = {b.wax,  b.way,  b.waz,  b.wbx,  b.wby,  b.wbz,
                     b.nwax, b.nway, b.nwaz, b.nwbx, b.nwby, b.nwbz};
      for (double* x : w) x[k] = 20.0 * rng.Normal();
    }
    PairBlock f = b;
    ContactGeometryKernel(b, lanes);
    ContactGeometryKernelFloat(f, lanes);
    for (int k = 0; k < lanes; ++k) {
      EXPECT_NEAR(f.delta[k], b.delta[k], 3e-9) << k;  // ~4 float ulps of r_a + r_b
      EXPECT_NEAR(f.overlap_ratio[k], b.overlap_ratio[k], 2e-6) << k;
      const double n[3][2] = {{f.nx[k], b.nx[k]}, {f.ny[k], b.ny[k]}, {f.nz[k], b.nz[k]}};
      for (const auto& c : n) EXPECT_NEAR(c[0], c[1], 1e-6) << k;
      const double arm[6][2] = {{f.aax[k], b.aax[k]}, {f.aay[k], b.aay[k]}, {f.aaz[k], b.aaz[k]},
                                {f.abx[k], b.abx[k]}, {f.aby[k], b.aby[k]}, {f.abz[k], b.abz[k]}};
      for (const auto& c : arm) EXPECT_NEAR(c[0], c[1], 3e-9) << k;
      // Speeds up to ~0.5 m/s: float's 6e-8 relative, a few roundings.
      const double vel[4][2] = {{f.vrx[k], b.vrx[k]},
                                {f.vry[k], b.vry[k]},
                                {f.vrz[k], b.vrz[k]},
                                {f.vn_now[k], b.vn_now[k]}};
      for (const auto& c : vel) EXPECT_NEAR(c[0], c[1], 1e-6 * (1.0 + std::abs(c[1]))) << k;
      // The spin about n: a sum of terms up to ~|w_a + w_b|, float-rounded each.
      const double spin_scale =
          0.5 * (std::abs(b.wax[k] + b.wbx[k]) + std::abs(b.way[k] + b.wby[k]) +
                 std::abs(b.waz[k] + b.wbz[k]));
      EXPECT_NEAR(f.spin_n[k], b.spin_n[k], 4e-7 * spin_scale) << k;
      differ += f.delta[k] != b.delta[k];
    }
  }
  EXPECT_GT(differ, 64 * lanes / 2);  // it is float
}

}  // namespace
}  // namespace triax::dem

// The contact law of SPEC §2: linear visco-elastic normal force, incremental tangential
// spring with Coulomb slip; and the Hertz normal law that contact_model.h composes with the
// same tangential spring. Each part is written once, as an inline function of one contact's
// scalars with selects instead of branches ("lane-generic"): the block kernels
// (pair_kernel.cc) call it in a loop over lanes, which the compiler vectorizes, and a
// single contact (EvaluateLinearContact, the models' Evaluate) calls it directly, so the one
// contact and the block do the same IEEE operations in the same order.
//
//   F_n = K_n delta + c_n d(delta)/dt, clamped to F_n >= 0 (never attractive)
//   F_t: carried incrementally. Each step it is first turned into the current tangent plane
//        (projected on the plane normal to n, then rotated about n by the mean spin of the
//        two bodies along n times dt, its magnitude kept), then F_t -= K_t v_t dt with v_t
//        the tangential relative velocity at the contact point, then capped at
//        |F_t| <= tan(phi) F_n (Coulomb slip, the excess dissipated).
//   No rolling resistance, no numerical damping.
//
// Conventions (core/units.h): n points from B to A; the returned force acts on A (B gets
// the opposite); v_rel is the velocity of A's material point at the contact minus B's.
// Two velocities enter: v_rel at the half step (the displacement over the step is
// v_rel dt exactly, so it drives the tangential spring) and vn_now, the normal relative
// velocity predicted at the force's own time t_{n+1} (v_{n+1/2} + a_n dt/2), which drives the
// dashpot. Using the half-step velocity in the dashpot lags it by dt/2, which adds a damping
// error of relative size xi omega0 dt: a first-order bias in the restitution (-0.5% at 160
// steps per contact for e_n = 0.5) that the prediction removes.
// Energies: damping work (F_n - K_n delta) * d(delta)/dt * dt and slip work, both >= 0 up to
// the integrator's O(dt) error, are accumulated for the energy balance.
//
// Thread safety: pure functions on their arguments.
#pragma once

#include <cmath>

#include "core/math.h"

namespace triax::dem {

// ---- The parts, on one contact's scalars (inline; selects, no branches) ----

// Leapfrog applies the force evaluated at t_{n+1} over [t_{n+1/2}, t_{n+3/2}]. A contact
// that began at t_{n+1} - tau, inside the last step, has a dashpot force that jumps to
// c_n v0 at onset, so its true impulse over that window plus the part of [t_n, t_{n+1/2}]
// after onset is c_n v0 (dt/2 + tau): the first evaluation's dashpot is scaled by
// 1/2 + tau/dt, tau = delta / (d delta/dt). Without it the onset phase makes a random error
// of relative size ~ xi omega0 dt in the restitution (0.9% at 180 steps per contact for
// e_n = 0.5); with it the error is second order. 1 for a contact already touching (a normal
// or tangential force in its history), for dt <= 0 and for a contact not closing.
[[gnu::always_inline]] inline double OnsetDampingScale(double fn_prev, double ftx, double fty,
                                                       double ftz, double delta, double vn_now,
                                                       double dt) {
  // Masks combine with & (not &&): no branches, so a loop of these vectorizes.
  const bool fresh = !(fn_prev > 0.0) & !(dt <= 0.0) & !(vn_now >= 0.0) & (ftx == 0.0) &
                     (fty == 0.0) & (ftz == 0.0);
  const double tau = delta / -vn_now;
  const double tau_over_dt = tau / dt;  // all arithmetic unconditional, then selects
  const double onset = tau < dt ? 0.5 + tau_over_dt : 1.0;
  return fresh ? onset : 1.0;
}

// A normal law's result: F_n >= 0, its elastic part, the dashpot's work this step and the
// elastic energy stored in the normal spring.
struct NormalForce {
  double f_n, f_elastic, e_damp, e_elastic;
};

// The dashpot and the clamp, for an elastic force and a damping constant c [N s/m].
[[gnu::always_inline]] inline NormalForce DampedNormal(double f_elastic, double c, double e_elastic,
                                                       double vn_now, double dt) {
  const double delta_dot = -vn_now;
  double f_n = f_elastic + c * delta_dot;
  f_n = f_n < 0.0 ? 0.0 : f_n;
  return {f_n, f_elastic, ((f_n - f_elastic) * delta_dot) * dt, e_elastic};
}

// Linear (SPEC §2): K_n delta + c_n d(delta)/dt, elastic energy K_n delta^2 / 2.
[[gnu::always_inline]] inline NormalForce LinearNormal(double k_n, double c_n, double delta,
                                                       double vn_now, double dt) {
  const double f_elastic = k_n * delta;
  return DampedNormal(f_elastic, c_n, (0.5 * f_elastic) * delta, vn_now, dt);
}

// Hertz with Tsuji's dashpot: k_h delta^{3/2} + c_h delta^{1/4} d(delta)/dt, elastic energy
// 2/5 k_h delta^{5/2}.
[[gnu::always_inline]] inline NormalForce HertzNormal(double k_h, double c_h, double delta,
                                                      double vn_now, double dt) {
  const double f_elastic = k_h * delta * std::sqrt(delta);
  const double c = c_h * std::sqrt(std::sqrt(delta));
  return DampedNormal(f_elastic, c, 0.4 * f_elastic * delta, vn_now, dt);
}

// The tangential spring and Coulomb's cap, and the contact's total force.
struct ContactForce {
  double fx, fy, fz;     // total force on A [N]
  double ftx, fty, ftz;  // the tangential history after this step [N]
  double e_slip;         // slip work this step [J]
  double e_elastic;      // normal + tangential elastic energy [J]
};

// ft* [N]: the history before this step; k_t [N/m] > 0 for the energies to be booked.
// tan_phi == 0 (the study's walls): no tangential force at all, the history cleared.
[[gnu::always_inline]] inline ContactForce TangentialCoulomb(double nx, double ny, double nz,
                                                             double vrx, double vry, double vrz,
                                                             double spin_n, double tan_phi,
                                                             const NormalForce& nf, double k_t,
                                                             double ftx0, double fty0, double ftz0,
                                                             double dt) {
  const double f_n = nf.f_n;
  const double vn = (vrx * nx + vry * ny) + vrz * nz;
  // Turn the history into the tangent plane, keeping its magnitude.
  const double ft2_old = (ftx0 * ftx0 + fty0 * fty0) + ftz0 * ftz0;
  const double ndf = (nx * ftx0 + ny * fty0) + nz * ftz0;
  double tx = ftx0 - nx * ndf, ty = fty0 - ny * ndf, tz = ftz0 - nz * ndf;
  const double crx = ny * tz - nz * ty, cry = nz * tx - nx * tz, crz = nx * ty - ny * tx;
  const double sdt = spin_n * dt;
  tx = tx + sdt * crx;
  ty = ty + sdt * cry;
  tz = tz + sdt * crz;
  const double t2 = (tx * tx + ty * ty) + tz * tz;
  const double rs = std::sqrt(ft2_old / t2);
  const bool turn = ft2_old > 0.0;
  const bool keep = t2 > 0.0;
  const double txr = tx * rs, tyr = ty * rs, tzr = tz * rs;
  const double rx = keep ? txr : 0.0, ry = keep ? tyr : 0.0, rz = keep ? tzr : 0.0;
  double fx1 = turn ? rx : ftx0;
  double fy1 = turn ? ry : fty0;
  double fz1 = turn ? rz : ftz0;
  // Increment and Coulomb cap.
  const double kdt = k_t * dt;
  fx1 = fx1 - kdt * (vrx - vn * nx);
  fy1 = fy1 - kdt * (vry - vn * ny);
  fz1 = fz1 - kdt * (vrz - vn * nz);
  const double ft_max = tan_phi * f_n;
  const double ft2 = (fx1 * fx1 + fy1 * fy1) + fz1 * fz1;
  const bool slip = ft2 > ft_max * ft_max;
  const bool kt_pos = k_t > 0.0;
  const double mag = std::sqrt(ft2);
  const double cap = ft_max / mag;
  const double slip_work = ((mag - ft_max) * ft_max) / k_t;
  const double e_slip = (slip & kt_pos) ? slip_work : 0.0;
  const double fxc = fx1 * cap, fyc = fy1 * cap, fzc = fz1 * cap;
  fx1 = slip ? fxc : fx1;
  fy1 = slip ? fyc : fy1;
  fz1 = slip ? fzc : fz1;
  const double sq = (fx1 * fx1 + fy1 * fy1) + fz1 * fz1;
  const double e_t_all = (0.5 * sq) / k_t;
  const double e_t = kt_pos ? e_t_all : 0.0;
  const double e_n = nf.e_elastic;
  const bool frictionless = tan_phi == 0.0;
  const double fnx = f_n * nx, fny = f_n * ny, fnz = f_n * nz;
  const double fxt = fnx + fx1, fyt = fny + fy1, fzt = fnz + fz1, e_all = e_n + e_t;
  ContactForce r;
  r.ftx = frictionless ? 0.0 : fx1;
  r.fty = frictionless ? 0.0 : fy1;
  r.ftz = frictionless ? 0.0 : fz1;
  r.fx = frictionless ? fnx : fxt;
  r.fy = frictionless ? fny : fyt;
  r.fz = frictionless ? fnz : fzt;
  r.e_slip = frictionless ? 0.0 : e_slip;
  r.e_elastic = frictionless ? e_n : e_all;
  return r;
}

// ---- The laws a contact model runs: one contact in, its force out ----

// One contact as a law sees it: a lane of a PairBlock (pair_kernel.h) or a wall contact.
struct LawInput {
  double nx, ny, nz;         // unit normal, from B to A
  double delta;              // overlap [m], > 0
  double r_eff;              // R* [m] (read only by laws with kUsesRadius)
  double vrx, vry, vrz;      // relative velocity of A's contact point at the half step [m/s]
  double vn_now;             // normal relative velocity predicted at the force's time [m/s]
  double spin_n;             // mean spin of the two bodies along n [rad/s]
  double tan_phi;            // Coulomb coefficient of the pair
  double c;                  // the pair's damping constant (history)
  double fn, ftx, fty, ftz;  // normal force and tangential history at the last step [N]
};

struct LawOutput {
  ContactForce f;
  double f_n = 0.0;        // [N], the history's new normal force
  double e_damp = 0.0;     // [J]
  double stiffness = 0.0;  // one-step stiffness k + c/dt [N/m] (kStiffness only: the walls')
};

// A normal law's result composed with the tangential spring of stiffness k_t [N/m].
[[gnu::always_inline]] inline LawOutput WithTangential(const LawInput& in, const NormalForce& nf,
                                                       double k_t, double dt) {
  LawOutput o;
  o.f = TangentialCoulomb(in.nx, in.ny, in.nz, in.vrx, in.vry, in.vrz, in.spin_n, in.tan_phi, nf,
                          k_t, in.ftx, in.fty, in.ftz, dt);
  o.f_n = nf.f_n;
  o.e_damp = nf.e_damp;
  return o;
}

// SPEC §2's law with the dashpot's onset correction.
struct LinearLaw {
  static constexpr bool kUsesRadius = false;
  double k_n = 0.0, k_t = 0.0;  // [N/m]
  template <bool kStiffness>
  [[gnu::always_inline]] LawOutput Evaluate(const LawInput& in, double dt) const {
    const double scale = OnsetDampingScale(in.fn, in.ftx, in.fty, in.ftz, in.delta, in.vn_now, dt);
    const NormalForce nf = LinearNormal(k_n, in.c * scale, in.delta, in.vn_now, dt);
    LawOutput o = WithTangential(in, nf, k_t, dt);
    if constexpr (kStiffness) {
      const double k1 = k_n + in.c / dt;  // the onset correction of the first step left out
      o.stiffness = dt > 0.0 ? k1 : k_n;
    }
    return o;
  }
};

// Hertz-Mindlin (contact_model.h): k_h = 4/3 E* sqrt(R*), Mindlin's k_t = 8 G* sqrt(R* delta)
// on the same tangential spring; no onset correction (Tsuji's dashpot starts at zero).
struct HertzLaw {
  static constexpr bool kUsesRadius = true;
  double e_star = 0.0, g_star = 0.0;  // [Pa]
  template <bool kStiffness>
  [[gnu::always_inline]] LawOutput Evaluate(const LawInput& in, double dt) const {
    const double sqrt_rd = std::sqrt(in.r_eff * in.delta);
    const double k_h = 4.0 / 3.0 * e_star * std::sqrt(in.r_eff);
    const NormalForce nf = HertzNormal(k_h, in.c, in.delta, in.vn_now, dt);
    const double k_t = 8.0 * g_star * sqrt_rd;
    LawOutput o = WithTangential(in, nf, k_t, dt);
    if constexpr (kStiffness) {
      const double k_tangent = 2.0 * e_star * sqrt_rd;  // dF/d(delta) = 2 E* sqrt(R* delta)
      const double c = in.c * std::sqrt(std::sqrt(in.delta));
      const double k1 = k_tangent + c / dt;
      o.stiffness = dt > 0.0 ? k1 : k_tangent;
    }
    return o;
  }
};

// ---- The linear law on one contact, in vector form (the tests' hand checks of the law) ----

struct LawParams {
  double k_n = 0.0;      // [N/m]
  double k_t = 0.0;      // [N/m]
  double c_n = 0.0;      // [N s/m]
  double tan_phi = 0.0;  // dimensionless
};

struct ContactResult {
  Vec3 force = Vec3::Zero();  // total force on A [N]
  double f_n = 0.0;           // normal force magnitude [N], >= 0
  double e_damp = 0.0;        // energy dissipated by the dashpot this step [J]
  double e_slip = 0.0;        // energy dissipated by Coulomb slip this step [J]
  double e_elastic = 0.0;     // elastic energy stored now [J]
};

// REQUIRES: |n| = 1, delta > 0, dt > 0. `ft` [N] is the contact's tangential history, updated.
// The parts above, without the onset correction (p.c_n is the dashpot as used).
inline ContactResult EvaluateLinearContact(const Vec3& n, double delta, const Vec3& v_rel,
                                           double vn_now, double spin_n, const LawParams& p,
                                           double dt, Vec3& ft) {
  const NormalForce nf = LinearNormal(p.k_n, p.c_n, delta, vn_now, dt);
  const ContactForce c =
      TangentialCoulomb(n.x(), n.y(), n.z(), v_rel.x(), v_rel.y(), v_rel.z(), spin_n, p.tan_phi, nf,
                        p.k_t, ft.x(), ft.y(), ft.z(), dt);
  ft = Vec3(c.ftx, c.fty, c.ftz);
  ContactResult r;
  r.force = Vec3(c.fx, c.fy, c.fz);
  r.f_n = nf.f_n;
  r.e_damp = nf.e_damp;
  r.e_slip = c.e_slip;
  r.e_elastic = c.e_elastic;
  return r;
}

}  // namespace triax::dem

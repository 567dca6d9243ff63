// The contact law of SPEC §2: linear visco-elastic normal force, incremental tangential
// spring with Coulomb slip. One sphere pair (or sphere-wall pair) at a time; header only,
// inlined into the force loop.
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
[[gnu::always_inline]] inline ContactResult EvaluateLinearContact(const Vec3& n, double delta,
                                                                  const Vec3& v_rel, double vn_now,
                                                                  double spin_n, const LawParams& p,
                                                                  double dt, Vec3& ft) {
  ContactResult r;
  const double vn = v_rel.dot(n);
  const double delta_dot = -vn_now;
  const double f_elastic = p.k_n * delta;
  double f_n = f_elastic + p.c_n * delta_dot;
  if (f_n < 0.0) f_n = 0.0;
  r.f_n = f_n;
  r.e_damp = (f_n - f_elastic) * delta_dot * dt;

  if (p.tan_phi == 0.0) {  // frictionless (the study's walls): no tangential force at all
    ft.setZero();
    r.force = f_n * n;
    r.e_elastic = 0.5 * f_elastic * delta;
    return r;
  }
  // Turn the history into the current tangent plane, keeping its magnitude.
  const double ft2_old = ft.squaredNorm();
  if (ft2_old > 0.0) {
    Vec3 t = ft - n * n.dot(ft);
    t += (spin_n * dt) * n.cross(t);
    const double t2 = t.squaredNorm();
    ft = t2 > 0.0 ? Vec3(t * std::sqrt(ft2_old / t2)) : Vec3::Zero();
  }
  const Vec3 v_t = v_rel - vn * n;
  ft -= (p.k_t * dt) * v_t;
  const double ft_max = p.tan_phi * f_n;
  const double ft2 = ft.squaredNorm();
  if (ft2 > ft_max * ft_max) {
    const double ft_mag = std::sqrt(ft2);
    if (p.k_t > 0.0) r.e_slip = (ft_mag - ft_max) * ft_max / p.k_t;
    ft *= ft_max / ft_mag;
  }
  r.force = f_n * n + ft;
  r.e_elastic = 0.5 * f_elastic * delta + (p.k_t > 0.0 ? 0.5 * ft.squaredNorm() / p.k_t : 0.0);
  return r;
}

}  // namespace triax::dem

// Contact models: what the engine's one pair loop (Simulation::ComputeForcesWith) evaluates
// for every touching sphere pair and sphere-wall pair.
//
// A model is a type with
//   - its parameters per contact type (particle-particle, particle-wall), from the Material;
//   - its per-contact history (`History`, carried across neighbour rebuilds by NeighborList);
//   - NewContact(): the history of a contact that just entered the list (its damping constant
//     from e_n, the effective mass and radius) — serial, from the rebuild's merge;
//   - Evaluate(): contact geometry + relative velocity -> force, energies and the one-step
//     stiffness (k + c/dt, what the wall servos divide by) — pure, called from many threads;
//   - EvaluateBlock(): the same for a block of sphere-sphere contacts (pair_kernel.h), the
//     form the pair loop calls; a model may vectorize it (the linear one does) or loop;
//   - TimeStepStiffness(): its stiffness and damping ratio for the critical step (time_step.h).
// Adding a model means a class here, an enum value and one line in Simulation's variant: the
// pair loop, the neighbour list, the integrator and the protocol do not change.
//
// Models:
//  - LinearSpringDashpot: SPEC §2 (contact_law.h), the study's law and the default.
//  - HertzMindlin: F_n = 4/3 E* sqrt(R*) delta^{3/2} + c_h delta^{1/4} d(delta)/dt (Hertz with
//    Tsuji's dashpot, so e_n does not depend on the impact speed; c_h from e_n by hertz.h),
//    tangential Mindlin no-slip stiffness k_t = 8 G* sqrt(R* delta) on the same incremental
//    spring with the Coulomb cap as the linear law (no tangential dashpot, as SPEC §2).
//    E* and G* from E and nu of the particle (and of the wall for particle-wall contacts):
//    1/E* = (1 - nu_1^2)/E_1 + (1 - nu_2^2)/E_2, 1/G* = (2 - nu_1)/G_1 + (2 - nu_2)/G_2,
//    G = E / (2 (1 + nu)); R* = r_1 r_2 / (r_1 + r_2), a wall has R = inf.
//    Its stiffness grows with the overlap, so the critical step is taken at a reference
//    overlap delta_ref = hertz_reference_overlap * r_max (Material; 5 % by default): a packing
//    whose overlaps exceed it runs closer to the stability limit (the time-step factor is
//    the margin; at 4x the reference overlap the stiffness doubles).
//
// Thread safety: Evaluate() is const and pure; NewContact() mutates a memo and is serial.
#pragma once

#include <cmath>

#include "core/math.h"
#include "dem/contact_law.h"
#include "dem/hertz.h"
#include "dem/material.h"
#include "dem/pair_kernel.h"
#include "dem/restitution.h"

namespace triax::dem {

enum class ContactType : int { kParticleParticle = 0, kParticleWall = 1 };

// Per-contact history of both models (40 bytes). `c` is the model's damping constant for the
// pair: c_n [N s/m] for the linear law, c_h [N s/m^{5/4}] for Hertz.
struct ContactHistory {
  double c = 0.0;
  double f_n = 0.0;        // normal force at the last evaluation [N] (0: not touching)
  Vec3 ft = Vec3::Zero();  // tangential force history [N] on the first sphere

  // A pair found apart: its forces cleared (c kept), written only if it held one; true if
  // it did.
  bool ClearForces() {
    if (f_n != 0.0 || ft.x() != 0.0 || ft.y() != 0.0 || ft.z() != 0.0) {
      ft.setZero();
      f_n = 0.0;
      return true;
    }
    return false;
  }
};

// What NewContact needs to know of a new pair.
struct NewContactInfo {
  ContactType type = ContactType::kParticleParticle;
  double e_n = 1.0;       // restitution of the pair (mean of the two bodies, or the body's)
  double m_eff_kg = 0.0;  // effective mass (Material::effective_mass)
  double r_eff_m = 0.0;   // R* [m]
};

// The geometry and kinematics of one touching contact, computed by the pair loop.
struct ContactState {
  Vec3 n;          // unit normal, from B to A
  double delta;    // overlap [m], > 0
  double r_eff;    // R* [m]
  Vec3 v_rel;      // relative velocity of A's contact point at the half step [m/s]
  double vn_now;   // normal relative velocity predicted at the force's time [m/s]
  double spin_n;   // mean spin of the two bodies along n [rad/s]
  double tan_phi;  // Coulomb coefficient of the pair
};

struct ModelStiffness {
  double k_n_per_m = 0.0;  // max(k_n, k_t) at the reference state [N/m]
  double xi = 0.0;         // equivalent damping ratio of the stiffest mode
};

// Memo of the last e_n -> damping solve (fixed e_n costs one solve per simulation).
struct DampingMemo {
  double e = -1.0;
  double value = 0.0;
};

class LinearSpringDashpot {
 public:
  using History = ContactHistory;
  static constexpr bool kOnsetCorrection = true;  // simulation.cc, OnsetDampingScale

  LinearSpringDashpot() = default;
  explicit LinearSpringDashpot(const Material& m) : law_(m.restitution_law) {
    const ContactMaterial* c[2] = {&m.particle_particle, &m.particle_wall};
    for (int i = 0; i < 2; ++i) {
      k_n_[i] = c[i]->k_n_n_per_m;
      k_t_[i] = c[i]->k_n_n_per_m * c[i]->kt_over_kn;
    }
  }

  History NewContact(const NewContactInfo& info) {
    DampingMemo& memo = memo_[static_cast<int>(info.type)];
    if (info.e_n != memo.e) {
      Result<double> xi = DampingRatio(law_, info.e_n);
      memo.e = info.e_n;
      memo.value = xi.ok() ? *xi : 0.0;  // e_n was validated in (0, 1]
    }
    History h;
    h.c = DampingCoefficient(memo.value, info.m_eff_kg, k_n_[static_cast<int>(info.type)]);
    return h;
  }

  // `c_scale` multiplies the dashpot (the onset correction of the first evaluation).
  [[gnu::always_inline]] ContactResult Evaluate(ContactType type, const ContactState& s,
                                                double c_scale, double dt, History& h,
                                                double* one_step_stiffness) const {
    const int t = static_cast<int>(type);
    const LawParams p{k_n_[t], k_t_[t], h.c * c_scale, s.tan_phi};
    const ContactResult r =
        EvaluateLinearContact(s.n, s.delta, s.v_rel, s.vn_now, s.spin_n, p, dt, h.ft);
    h.f_n = r.f_n;
    if (one_step_stiffness) *one_step_stiffness = dt > 0.0 ? k_n_[t] + h.c / dt : k_n_[t];
    return r;
  }

  // Sphere-sphere contacts of a block (pair_kernel.h): the vectorized form of Evaluate, with
  // the onset correction, bit-identical to it.
  void EvaluateBlock(PairBlock& b, int lanes, double dt) const {
    LinearContactKernel(b, lanes, k_n_[0], k_t_[0], dt);
  }

  ModelStiffness TimeStepStiffness(ContactType type, double /*r_max*/, double e_min) const {
    const int t = static_cast<int>(type);
    Result<double> xi = DampingRatio(law_, e_min);
    return {std::max(k_n_[t], k_t_[t]), xi.ok() ? *xi : 0.0};
  }

 private:
  RestitutionLaw law_ = RestitutionLaw::kForceEnd;
  double k_n_[2] = {0, 0}, k_t_[2] = {0, 0};
  DampingMemo memo_[2];
};

class HertzMindlin {
 public:
  using History = ContactHistory;
  static constexpr bool kOnsetCorrection = false;

  HertzMindlin() = default;
  explicit HertzMindlin(const Material& m)
      : law_(m.restitution_law), ref_overlap_(m.hertz_reference_overlap) {
    const ContactMaterial& p = m.particle_particle;
    const ContactMaterial& w = m.particle_wall;
    auto shear = [](double e, double nu) { return e / (2.0 * (1.0 + nu)); };
    e_star_[0] = 1.0 / (2.0 * (1.0 - p.poisson_ratio * p.poisson_ratio) / p.youngs_modulus_pa);
    g_star_[0] =
        1.0 / (2.0 * (2.0 - p.poisson_ratio) / shear(p.youngs_modulus_pa, p.poisson_ratio));
    // Particle-wall: the particle's E, nu (particle_particle) with the wall's (particle_wall).
    e_star_[1] = 1.0 / ((1.0 - p.poisson_ratio * p.poisson_ratio) / p.youngs_modulus_pa +
                        (1.0 - w.poisson_ratio * w.poisson_ratio) / w.youngs_modulus_pa);
    g_star_[1] = 1.0 / ((2.0 - p.poisson_ratio) / shear(p.youngs_modulus_pa, p.poisson_ratio) +
                        (2.0 - w.poisson_ratio) / shear(w.youngs_modulus_pa, w.poisson_ratio));
  }

  double e_star(ContactType t) const { return e_star_[static_cast<int>(t)]; }
  double g_star(ContactType t) const { return g_star_[static_cast<int>(t)]; }

  History NewContact(const NewContactInfo& info) {
    DampingMemo& memo = memo_[static_cast<int>(info.type)];
    if (info.e_n != memo.e) {
      Result<double> g = HertzDamping(law_, info.e_n);
      memo.e = info.e_n;
      memo.value = g.ok() ? *g : 0.0;
    }
    const double k_h = 4.0 / 3.0 * e_star_[static_cast<int>(info.type)] * std::sqrt(info.r_eff_m);
    History h;
    h.c = memo.value * std::sqrt(info.m_eff_kg * k_h);  // c_h = gamma sqrt(m* k_h)
    return h;
  }

  [[gnu::always_inline]] ContactResult Evaluate(ContactType type, const ContactState& s,
                                                double /*c_scale*/, double dt, History& h,
                                                double* one_step_stiffness) const {
    const int t = static_cast<int>(type);
    ContactResult r;
    const double sqrt_rd = std::sqrt(s.r_eff * s.delta);
    const double k_h = 4.0 / 3.0 * e_star_[t] * std::sqrt(s.r_eff);
    const double f_elastic = k_h * s.delta * std::sqrt(s.delta);
    const double c = h.c * std::sqrt(std::sqrt(s.delta));  // c_h delta^{1/4} [N s/m]
    const double delta_dot = -s.vn_now;
    double f_n = f_elastic + c * delta_dot;
    if (f_n < 0.0) f_n = 0.0;
    r.f_n = f_n;
    h.f_n = f_n;
    r.e_damp = (f_n - f_elastic) * delta_dot * dt;
    const double e_el_n = 0.4 * f_elastic * s.delta;  // 2/5 k_h delta^{5/2}
    if (one_step_stiffness) {
      const double k_tangent = 2.0 * e_star_[t] * sqrt_rd;  // dF/d(delta) = 2 E* sqrt(R* delta)
      *one_step_stiffness = dt > 0.0 ? k_tangent + c / dt : k_tangent;
    }
    if (s.tan_phi == 0.0) {
      h.ft.setZero();
      r.force = f_n * s.n;
      r.e_elastic = e_el_n;
      return r;
    }
    const double k_t = 8.0 * g_star_[t] * sqrt_rd;
    const Vec3& n = s.n;
    const double ft2_old = h.ft.squaredNorm();
    if (ft2_old > 0.0) {
      Vec3 tv = h.ft - n * n.dot(h.ft);
      tv += (s.spin_n * dt) * n.cross(tv);
      const double t2 = tv.squaredNorm();
      h.ft = t2 > 0.0 ? Vec3(tv * std::sqrt(ft2_old / t2)) : Vec3::Zero();
    }
    const Vec3 v_t = s.v_rel - s.v_rel.dot(n) * n;
    h.ft -= (k_t * dt) * v_t;
    const double ft_max = s.tan_phi * f_n;
    const double ft2 = h.ft.squaredNorm();
    if (ft2 > ft_max * ft_max) {
      const double ft_mag = std::sqrt(ft2);
      r.e_slip = (ft_mag - ft_max) * ft_max / k_t;
      h.ft *= ft_max / ft_mag;
    }
    r.force = f_n * n + h.ft;
    r.e_elastic = e_el_n + 0.5 * h.ft.squaredNorm() / k_t;
    return r;
  }

  // Sphere-sphere contacts of a block: Evaluate lane by lane (not vectorized).
  void EvaluateBlock(PairBlock& b, int lanes, double dt) const {
    for (int k = 0; k < lanes; ++k) {
      ContactState s;
      s.n = Vec3(b.nx[k], b.ny[k], b.nz[k]);
      s.delta = b.delta[k];
      s.r_eff = b.ar[k] * b.br[k] / b.rsum[k];
      s.v_rel = Vec3(b.vrx[k], b.vry[k], b.vrz[k]);
      s.vn_now = b.vn_now[k];
      s.spin_n = b.spin_n[k];
      s.tan_phi = b.tan_phi[k];
      History h;
      h.c = b.c[k];
      h.f_n = b.fn[k];
      h.ft = Vec3(b.ftx[k], b.fty[k], b.ftz[k]);
      const ContactResult r = Evaluate(ContactType::kParticleParticle, s, 1.0, dt, h, nullptr);
      b.fx[k] = r.force.x();
      b.fy[k] = r.force.y();
      b.fz[k] = r.force.z();
      b.e_damp[k] = r.e_damp;
      b.e_slip[k] = r.e_slip;
      b.e_el[k] = r.e_elastic;
      b.fn[k] = h.f_n;
      b.ftx[k] = h.ft.x();
      b.fty[k] = h.ft.y();
      b.ftz[k] = h.ft.z();
    }
  }

  // At delta_ref = ref_overlap * r_max with R* = r_max / 2 (pairs) or r_max (walls); the
  // equivalent damping ratio of c_h delta^{1/4} against the tangent stiffness 3/2 k_h delta^{1/2}
  // is gamma / (2 sqrt(3/2)), independent of delta.
  ModelStiffness TimeStepStiffness(ContactType type, double r_max, double e_min) const {
    const int t = static_cast<int>(type);
    const double r_eff = type == ContactType::kParticleParticle ? 0.5 * r_max : r_max;
    const double sqrt_rd = std::sqrt(r_eff * ref_overlap_ * r_max);
    const double k_n = 2.0 * e_star_[t] * sqrt_rd;
    const double k_t = 8.0 * g_star_[t] * sqrt_rd;
    Result<double> g = HertzDamping(law_, e_min);
    return {std::max(k_n, k_t), (g.ok() ? *g : 0.0) / (2.0 * std::sqrt(1.5))};
  }

 private:
  RestitutionLaw law_ = RestitutionLaw::kForceEnd;
  double ref_overlap_ = 0.05;
  double e_star_[2] = {0, 0}, g_star_[2] = {0, 0};
  DampingMemo memo_[2];
};

}  // namespace triax::dem

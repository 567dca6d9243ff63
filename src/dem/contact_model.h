// Contact models: what the engine's one pair loop (pair_force.h) evaluates for every touching
// sphere pair and sphere-wall pair.
//
// A model is a type with
//   - its law (contact_law.h): a normal law composed with the tangential spring and Coulomb's
//     cap, written once on one contact's scalars; its parameters per contact type
//     (particle-particle, particle-wall), from the Material (law(type));
//   - its per-contact history (`History`, carried across neighbour rebuilds by NeighborList);
//   - NewContact(): the history of a contact that just entered the list (its damping constant
//     from e_n, the effective mass and radius) — serial, from the rebuild's merge;
//   - EvaluateBlock(): its law on a block of contacts (pair_kernel.h, LawKernel, vectorized),
//     sphere pairs and sphere-wall contacts alike (for walls with the one-step stiffness
//     k + c/dt that the wall servos divide by) — pure, called from many threads;
//   - TimeStepStiffness(): its stiffness and damping ratio for the critical step (time_step.h).
// Adding a model means a law struct in contact_law.h (and its LawKernel overload), a class
// here, an enum value with its spec message and one alternative in `ContactModel` below: the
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
// Thread safety: EvaluateBlock() is const and pure; NewContact() mutates a memo and is serial.
#pragma once

#include <cmath>
#include <variant>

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

  LinearLaw law(ContactType type) const {
    const int t = static_cast<int>(type);
    return {k_n_[t], k_t_[t]};
  }
  void EvaluateBlock(PairBlock& b, int lanes, ContactType type, double dt) const {
    LawKernel(law(type), b, lanes, dt,
              type == ContactType::kParticleWall ? LaneKind::kWalls : LaneKind::kSpherePairs);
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

  HertzLaw law(ContactType type) const {
    const int t = static_cast<int>(type);
    return {e_star_[t], g_star_[t]};
  }
  void EvaluateBlock(PairBlock& b, int lanes, ContactType type, double dt) const {
    LawKernel(law(type), b, lanes, dt,
              type == ContactType::kParticleWall ? LaneKind::kWalls : LaneKind::kSpherePairs);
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

// The models the engine can run (Material::contact_model picks one).
using ContactModel = std::variant<LinearSpringDashpot, HertzMindlin>;

}  // namespace triax::dem

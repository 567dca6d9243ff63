// Material: contact stiffnesses, friction and restitution of particles and walls (SPEC §1).
//
// Each contact type (particle-particle, particle-wall) has a normal stiffness K_n [N/m]
// (a contact stiffness, used as given, not a modulus), a ratio K_t/K_n (dimensionless), and
// intervals for the friction angle phi [deg] and the normal restitution e_n (dimensionless).
// Default (SPEC §1): each particle draws its own phi and e_n uniformly from each interval,
// seeded; a contact uses the smaller phi of its two bodies and the mean e_n. A wall has no
// draw of its own: a particle-wall contact uses the particle's particle-wall values.
// An interval with lo == hi fixes the value.
// With the Hertz-Mindlin model (contact_model.h) the stiffnesses come from E and nu instead
// of K_n and K_t/K_n; friction and restitution are used the same way.
//
// Thread safety: plain values.
#pragma once

#include <string>

#include "core/status.h"
#include "dem/restitution.h"

namespace triax::dem {

struct Interval {
  double lo = 0.0;
  double hi = 0.0;
  bool fixed() const { return lo == hi; }
  double mid() const { return 0.5 * (lo + hi); }
};

// Table 1 of the paper, per contact type.
struct ContactMaterial {
  double k_n_n_per_m = 58250.0;       // normal contact stiffness [N/m], > 0
  double kt_over_kn = 0.37;           // K_t / K_n, dimensionless, >= 0
  Interval friction_deg{28.0, 44.0};  // phi [deg], each end in [0, 90)
  Interval restitution{0.74, 0.84};   // e_n, dimensionless, each end in (0, 1]
  // Hertz-Mindlin only (contact_model.h): Young's modulus [Pa] > 0 and Poisson's ratio in
  // [0, 0.5) of the particle (particle_particle) or of the wall (particle_wall).
  double youngs_modulus_pa = 1e8;
  double poisson_ratio = 0.25;
};

// Which contact model the pair loop evaluates (contact_model.h).
enum class ContactModelKind {
  kLinear = 0,        // SPEC §2: linear spring-dashpot, Coulomb slip (the study's, default)
  kHertzMindlin = 1,  // Hertz normal + Tsuji dashpot, Mindlin tangential, Coulomb slip
};

// How the effective mass m* of a contact is formed for its damping coefficient.
enum class EffectiveMass {
  kWholeClump = 0,    // m* = m_A m_B / (m_A + m_B) with whole-clump masses (SPEC §2, default)
  kMemberSphere = 1,  // YADE's choice: masses of the two member spheres (rho 4/3 pi r^3)
};

struct Material {
  ContactMaterial particle_particle{58250.0, 0.37, {28.0, 44.0}, {0.74, 0.84}};
  ContactMaterial particle_wall{77666.0, 0.37, {0.0, 0.0}, {0.70, 0.82}};
  RestitutionLaw restitution_law = RestitutionLaw::kForceEnd;
  EffectiveMass effective_mass = EffectiveMass::kWholeClump;
  ContactModelKind contact_model = ContactModelKind::kLinear;
  // Hertz only: the overlap at which its stiffness sets the critical step, as a fraction of
  // the largest sphere radius, in (0, 0.5].
  double hertz_reference_overlap = 0.05;

  // Every violation as "prefix.field: value is outside range"; OK when valid.
  Status Validate(const std::string& prefix = "material") const;
};

}  // namespace triax::dem

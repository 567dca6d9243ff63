// Calibration experiments on the engine: the head-on collision behind `triax lab collide`
// (the drop tests of the study) and the tests that check the restitution law.
//
// A head-on collision puts two bodies (or one body and a wall) on the x axis, each turned so
// that one member sphere points at the other along the line through the centres of mass, so
// exactly one sphere pair touches and no torque arises: the motion is the one-dimensional
// damped oscillator of restitution.h, with m* the effective mass of the two bodies; under
// Hertz-Mindlin, the Hertz-Tsuji oscillator of hertz.h (theory by direct RK4 integration).
//
// Thread safety: pure functions.
#pragma once

#include "core/status.h"
#include "dem/clump_template.h"
#include "dem/material.h"
#include "dem/pair_kernel.h"

namespace triax::dem {

enum class CollisionPartner { kClump = 0, kWall = 1 };

struct CollisionSetup {
  ClumpTemplate body = ClumpTemplate::Tetrahedral();
  CollisionPartner partner = CollisionPartner::kClump;
  double restitution = 0.79;  // e_n target, (0, 1]
  RestitutionLaw law = RestitutionLaw::kForceEnd;
  EffectiveMass effective_mass = EffectiveMass::kWholeClump;
  double impact_speed_m_s = 0.5;  // relative approach speed [m/s], > 0
  double time_step_factor = 0.1;  // as EngineOptions::time_step_factor
  // The contact model; Hertz-Mindlin uses E and nu (both partners alike, the wall too).
  ContactModelKind model = ContactModelKind::kLinear;
  double youngs_modulus_pa = 1e8;
  double poisson_ratio = 0.25;
  double hertz_reference_overlap = 0.05;
  // SPEC §6's float-vs-double knob (pair_kernel.h); clump-clump collisions only (walls
  // stay double).
  GeometryPrecision precision = GeometryPrecision::kDouble;
};

struct CollisionResult {
  double en_target = 0.0;              // e_n asked for
  double en_theory = 0.0;              // force-ended restitution predicted for the damping used
  double en_measured = 0.0;            // -(relative velocity after)/(relative velocity before)
  double xi = 0.0;                     // damping ratio used (Hertz: gamma), dimensionless
  double contact_time_s = 0.0;         // duration of F_n > 0 [s]
  double contact_time_theory_s = 0.0;  // ContactPhaseForceEnd(xi)/omega0 [s]
  double max_overlap_m = 0.0;          // largest sphere overlap [m]
  double max_overlap_theory_m = 0.0;   // of the damped oscillator [m]
  double dt_s = 0.0;                   // time step [s]
  double steps_per_contact = 0.0;
  double m_eff_kg = 0.0;
  double k_n_n_per_m = 0.0;  // linear: K_n [N/m]; Hertz: k_h [N/m^{3/2}]
};

// Runs the collision until the bodies separate (or 100 contact times pass).
// Returns InvalidArgument naming the field for a bad setup.
Result<CollisionResult> RunHeadOnCollision(const CollisionSetup& setup);

}  // namespace triax::dem

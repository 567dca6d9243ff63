// Critical time step (SPEC §3 "Time step").
//
// One contact of stiffness k between two rigid bodies couples translation and rotation: a
// force at lever arm r from each centre of mass meets the mobility 1/m* + r^2/I*, with
// m* = m_A m_B/(m_A+m_B) and I* likewise (a wall: m* = m, I* = I). The fastest mode of that
// contact has omega^2 = k (1/m* + r^2/I*) = omega_t^2 + omega_r^2, with the translational part
// omega_t^2 = k/m* and the rotational part omega_r^2 = k r^2/I*. For the study's clump the
// rotational part dominates (r = 5 mm, I = 2.868e-9 kg m^2), as SPEC §3 warns.
// Velocity Verlet is stable for omega dt < 2; a viscous dashpot of damping ratio xi lowers
// that to omega dt < 2 (sqrt(1 + xi^2) - xi). The critical step is the smallest over the
// contact types, taken on the lightest body and the smallest principal moment, with
// k = max(K_n, K_t) and r the template's bounding radius. The step used is factor * that.
//
// This is a one-contact bound: a body with Z contacts has modes up to sqrt(Z) faster, which
// is why the default factor is well below 1 (see EngineOptions::time_step_factor).
//
// The packing bound (dt_crit_packing_s) accounts for that, measured rather than assumed: on a
// compacting packing of 200 tetrahedral clumps at 100 kPa, the largest stable factor fell
// from 0.6 (e_n = 0.9) to 0.5 (0.79), 0.4 (0.7), 0.3 (0.5) and below 0.3 (e_n <= 0.3), far
// faster than the one-contact damping term does (docs/results.md, "the time step on a dense
// damped packing"). The fastest mode of a body in a packing behaves like one contact of
// stiffness Z_k k with the dashpots of Z_c contacts: omega_p = sqrt(Z_k) omega and
// xi_p = (Z_c / sqrt(Z_k)) xi, so dt_crit_packing = 2/omega_p (sqrt(1 + xi_p^2) - xi_p).
// Z_k = 1.8, Z_c = 6.9 fit all 36 runs of that map (6 e_n x 6 factors from 0.3 to 0.85):
// every stable run lies below the bound and every unstable one above it, each by at least
// 7 %, the best worst-case margin over a grid of (Z_k, Z_c). At the study's material (e_n
// from 0.74, xi = 0.102) the bound is 0.50 of dt_crit_s. It is an empirical bound for dense
// packings of this kind of clump, from one N = 200 map: the engine logs a warning when dt
// exceeds it and its energy-growth failure names it, but it refuses nothing.
//
// Thread safety: pure function.
#pragma once

namespace triax::dem {

struct ContactStiffness {
  double k_max_n_per_m = 0.0;  // max(K_n, K_t) of the contact type [N/m]
  double m_eff_kg = 0.0;       // m* on the lightest bodies [kg]
  double i_eff_kgm2 = 0.0;     // I* on the smallest principal moments [kg m^2]
  double arm_m = 0.0;          // lever arm [m]
  double xi = 0.0;             // largest damping ratio of the type, dimensionless
};

struct TimeStepInfo {
  double dt_crit_s = 0.0;              // critical step, coupled translation + rotation [s]
  double dt_crit_packing_s = 0.0;      // the packing bound (above), <= dt_crit_s [s]
  double dt_crit_translation_s = 0.0;  // 2/omega_t alone [s]
  double dt_crit_rotation_s = 0.0;     // 2/omega_r alone [s]
  double factor = 0.0;                 // safety factor, dimensionless
  double dt_s = 0.0;                   // factor * dt_crit_s [s]
};

// The packing bound's effective contact counts (see above).
inline constexpr double kPackingStiffnessContacts = 1.8;  // Z_k
inline constexpr double kPackingDampingContacts = 6.9;    // Z_c

// Critical step of one contact type; REQUIRES all fields > 0 except xi >= 0.
TimeStepInfo CriticalTimeStep(const ContactStiffness& c, double factor);

// The smaller of two (by dt_crit_s).
TimeStepInfo MinTimeStep(const TimeStepInfo& a, const TimeStepInfo& b);

}  // namespace triax::dem

// The measured quantities of SPEC §4, from the engine's state between steps.
//
//   eps_ax = ln(L0_z / L_z) (compression positive; z is the axial direction)
//   eps_v  = sum_i ln(L0_i / L_i)
//   sigma_i = mean over the two walls of axis i of (normal force / current face area)
//   p = (sigma_x + sigma_y + sigma_z)/3,  q = sigma_z - (sigma_x + sigma_y)/2
//   e = V_box / V_part - 1, V_part = sum of the clumps' union volumes
//   e_WOR = (V_void + N_r V_clp) / (V_part - N_r V_clp)  (Eq. 5 of the paper)
//
// Thread safety: pure functions of a Simulation the caller owns.
#pragma once

#include "dem/simulation.h"
#include "triax/v1/triax.pb.h"

namespace triax::protocol {

// Takes a sample. l0: reference box lengths [m] of the phase; wall_time_s: since job start.
// REQUIRES: the six-wall box of sample.h.
v1::Sample Measure(const dem::Simulation& sim, const Vec3& l0, v1::Phase phase, int64_t seq,
                   double wall_time_s);

// Void ratio of the current box, and total particle volume [m^3].
double ParticleVolume(const dem::Simulation& sim);
double VoidRatio(const dem::Simulation& sim);

}  // namespace triax::protocol

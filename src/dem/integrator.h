// The integrator: velocity Verlet for rigid clumps (SPEC §6), over a range of bodies.
//
//   FirstHalf:  v += F/m dt/2, L += T dt/2 (L: angular momentum in the world frame); drift
//               x += v dt; orientation q <- exp(omega_mid dt) q with omega from L at the mid
//               orientation (exact for an isotropic clump, second order otherwise); the
//               velocities predicted at t_{n+1} for the dashpots (contact_law.h); the member
//               spheres' world positions, with the largest squared displacement since `ref`.
//   SecondHalf: v += F/m dt/2, L += T dt/2 with the new forces; omega from L. Returns false
//               if a position, velocity or angular momentum is not finite.
// Each call touches only bodies [b_begin, b_end) and their spheres: threads take disjoint
// ranges.
//
// Thread safety: disjoint ranges may run concurrently.
#pragma once

#include <vector>

#include "core/math.h"
#include "dem/particle_data.h"

namespace triax::dem {

// max_disp2 (and *max_near2 when near_ref is given): ParticleData::UpdateSpheres.
void IntegrateFirstHalf(ParticleData& pd, int b_begin, int b_end, double dt,
                        const std::vector<Vec3>& ref, double& max_disp2,
                        const Vec3* near_ref = nullptr, double* max_near2 = nullptr);
bool IntegrateSecondHalf(ParticleData& pd, int b_begin, int b_end, double dt);

}  // namespace triax::dem

// Small scenes shared by the engine tests: a box of six walls and a random gas of clumps.
#pragma once

#include <memory>

#include "core/rng.h"
#include "dem/simulation.h"

namespace triax::testutil {

// Material with every interval fixed: phi_pp, e_pp, e_pw as given, frictionless walls.
inline dem::Material FixedMaterial(double phi_deg, double e_pp, double e_pw,
                                   dem::RestitutionLaw law = dem::RestitutionLaw::kForceEnd) {
  dem::Material m;
  m.particle_particle.friction_deg = {phi_deg, phi_deg};
  m.particle_particle.restitution = {e_pp, e_pp};
  m.particle_wall.restitution = {e_pw, e_pw};
  m.restitution_law = law;
  return m;
}

// Six walls bounding [0, side]^3, normals pointing inwards.
inline void AddBox(dem::Simulation& sim, double side) {
  sim.AddBox(Vec3::Zero(), Vec3::Constant(side));
}

inline Quat RandomQuat(Rng& rng) {
  Quat q(rng.Normal(), rng.Normal(), rng.Normal(), rng.Normal());
  return q.normalized();
}

// n clumps of template t on a jittered cubic lattice inside a box of the given side, with
// random orientations, velocities of magnitude ~speed and spins ~spin. Non-overlapping when
// side / ceil(cbrt(n)) > 2 * bounding radius.
inline std::unique_ptr<dem::Simulation> MakeGas(int n, double side, const dem::ClumpTemplate& t,
                                                const dem::Material& m, dem::EngineOptions opt,
                                                double speed, double spin, uint64_t seed) {
  auto sim = std::make_unique<dem::Simulation>(m, opt);
  const int id = sim->AddTemplate(t);
  AddBox(*sim, side);
  Rng rng(seed);
  int per_side = 1;
  while (per_side * per_side * per_side < n) ++per_side;
  const double cell = side / per_side;
  const double jitter = std::max(0.0, 0.5 * cell - t.bounding_radius_m()) * 0.9;
  int placed = 0;
  for (int i = 0; i < per_side && placed < n; ++i)
    for (int j = 0; j < per_side && placed < n; ++j)
      for (int k = 0; k < per_side && placed < n; ++k, ++placed) {
        Vec3 c((i + 0.5) * cell, (j + 0.5) * cell, (k + 0.5) * cell);
        c += Vec3(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1)) * jitter;
        Vec3 v(rng.Normal(), rng.Normal(), rng.Normal());
        Vec3 w(rng.Normal(), rng.Normal(), rng.Normal());
        sim->AddBody(id, c, RandomQuat(rng), v * speed, w * spin);
      }
  return sim;
}

}  // namespace triax::testutil

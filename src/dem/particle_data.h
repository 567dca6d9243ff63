// ParticleData: the bodies (rigid clumps), their member spheres and their per-body material
// draws, as a structure of arrays. Index = tag: bodies are never reordered.
//
// Owned by Simulation; read by the neighbour list (sphere positions, radii, body of each
// sphere), the pair loop (velocities, positions, per-body friction and e_n) and the
// integrator (which writes positions, orientations, velocities, angular momenta and the
// derived sphere positions). Its checkpoint section is "bodies" (snapshot.cc).
//
// Thread safety: plain data; the integrator and pair loop write disjoint ranges per thread.
#pragma once

#include <cstdint>
#include <vector>

#include "core/math.h"
#include "core/rng.h"
#include "dem/clump_template.h"
#include "dem/material.h"

namespace triax::dem {

struct SphereWorld {  // 32 bytes: one cache-line half per gather in the pair loop
  double x, y, z, r;
};

// Angular velocity from angular momentum L for orientation q and principal inverse inertia
// inv_i: R diag(inv_i) R^T L.
inline Vec3 BodyOmegaFromL(const Quat& q, const Vec3& inv_i, const Vec3& l) {
  const Mat3 r = q.toRotationMatrix();
  return r * inv_i.cwiseProduct(r.transpose() * l);
}

struct ParticleData {
  std::vector<ClumpTemplate> templates;

  // Bodies.
  std::vector<int32_t> tmpl;
  std::vector<Vec3> pos, vel, angmom, angvel, force, torque;
  // Velocities predicted at the force evaluation time (v + F/m dt/2, omega of L + T dt/2):
  // derived in each step's drift, used only by the dashpots.
  std::vector<Vec3> vel_now, angvel_now;
  std::vector<Quat> ori;
  std::vector<double> mass, inv_mass;
  std::vector<Vec3> inv_inertia;   // principal, body frame [1/(kg m^2)]
  std::vector<uint8_t> isotropic;  // principal moments equal: omega = L / I
  std::vector<int32_t> sph_begin;  // first sphere of each body; size N+1
  // Per-body material draws (SPEC §1).
  std::vector<double> phi_pp_drawn_deg, tan_phi_pp, tan_phi_pw, en_pp, en_pw;

  // Spheres.
  std::vector<int32_t> sph_body;
  std::vector<Vec3> sph_local;   // centre in the body frame [m]
  std::vector<SphereWorld> sph;  // world centre and radius

  int num_bodies() const { return static_cast<int>(pos.size()); }
  int num_spheres() const { return static_cast<int>(sph_body.size()); }

  // Adds a clump; returns its tag. See Simulation::AddBody.
  int AddBody(int template_id, const Vec3& position_m, const Quat& orientation,
              const Vec3& velocity_m_s, const Vec3& angular_velocity_rad_s);
  // Per-body draws in tag order, four per body: phi_pp, e_pp, phi_pw, e_pw (SPEC §1).
  void DrawMaterial(const Material& m, Rng& rng);
  // omega from L at the current orientation (inline: the integrator's second half calls it
  // per body).
  void UpdateOmega(int b) {
    angvel[b] = isotropic[b] ? Vec3(angmom[b] * inv_inertia[b].x())
                             : BodyOmegaFromL(ori[b], inv_inertia[b], angmom[b]);
  }
  // World positions of the member spheres of bodies [b_begin, b_end); max_disp2 gets the
  // largest squared displacement since `ref` (the neighbour list's reference positions), and
  // *max_near2 the same since near_ref when it is given (the near list's, neighbor_list.h).
  void UpdateSpheres(int b_begin, int b_end, const std::vector<Vec3>& ref, double& max_disp2,
                     const Vec3* near_ref = nullptr, double* max_near2 = nullptr);
  double KineticEnergy() const;
  // Mass used for a contact's damping (Material::effective_mass): the whole clump or the
  // member sphere.
  double DampingMass(const Material& m, int body, int sphere) const;
  size_t MemoryBytes() const;
};

}  // namespace triax::dem

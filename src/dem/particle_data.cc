#include "dem/particle_data.h"

#include <algorithm>
#include <cmath>

#include "core/units.h"

namespace triax::dem {

int ParticleData::AddBody(int template_id, const Vec3& position_m, const Quat& orientation,
                          const Vec3& velocity_m_s, const Vec3& angular_velocity_rad_s) {
  const ClumpTemplate& t = templates.at(template_id);
  const int b = num_bodies();
  if (sph_begin.empty()) sph_begin.push_back(0);
  tmpl.push_back(template_id);
  pos.push_back(position_m);
  const Quat q = orientation.normalized();
  ori.push_back(q);
  vel.push_back(velocity_m_s);
  const Vec3 moments = t.principal_moments_kgm2();
  const Mat3 r = q.toRotationMatrix();
  angmom.push_back(r * moments.cwiseProduct(r.transpose() * angular_velocity_rad_s));
  angvel.push_back(angular_velocity_rad_s);
  vel_now.push_back(velocity_m_s);
  angvel_now.push_back(angular_velocity_rad_s);
  force.push_back(Vec3::Zero());
  torque.push_back(Vec3::Zero());
  mass.push_back(t.mass_kg());
  inv_mass.push_back(1.0 / t.mass_kg());
  inv_inertia.push_back(moments.cwiseInverse());
  const double spread = (moments.maxCoeff() - moments.minCoeff()) / moments.maxCoeff();
  isotropic.push_back(spread < 1e-9 ? 1 : 0);
  for (const SphereSpec& s : t.spheres()) {
    sph_body.push_back(b);
    sph_local.push_back(s.center_m);
    const Vec3 x = position_m + r * s.center_m;
    sph.push_back({x.x(), x.y(), x.z(), s.radius_m});
  }
  sph_begin.push_back(static_cast<int32_t>(sph_body.size()));
  return b;
}

void ParticleData::DrawMaterial(const Material& m, Rng& rng) {
  const int n = num_bodies();
  phi_pp_drawn_deg.resize(n);
  tan_phi_pp.resize(n);
  tan_phi_pw.resize(n);
  en_pp.resize(n);
  en_pw.resize(n);
  const ContactMaterial& pp = m.particle_particle;
  const ContactMaterial& pw = m.particle_wall;
  for (int b = 0; b < n; ++b) {
    phi_pp_drawn_deg[b] = rng.Uniform(pp.friction_deg.lo, pp.friction_deg.hi);
    en_pp[b] = rng.Uniform(pp.restitution.lo, pp.restitution.hi);
    tan_phi_pw[b] = std::tan(DegToRad(rng.Uniform(pw.friction_deg.lo, pw.friction_deg.hi)));
    en_pw[b] = rng.Uniform(pw.restitution.lo, pw.restitution.hi);
    tan_phi_pp[b] = std::tan(DegToRad(phi_pp_drawn_deg[b]));
  }
}

void ParticleData::UpdateSpheres(int b_begin, int b_end, const std::vector<Vec3>& ref,
                                 double& max_disp2, const Vec3* near_ref, double* max_near2) {
  // Raw pointers and local maxima: stores through sph would otherwise make the compiler
  // reload every vector's data pointer (and *max_near2) after each one.
  const Quat* q = ori.data();
  const Vec3* p = pos.data();
  const int32_t* first = sph_begin.data();
  const Vec3* local = sph_local.data();
  const Vec3* r0 = ref.data();
  SphereWorld* out = sph.data();
  double m_disp2 = max_disp2, m_near2 = near_ref ? *max_near2 : 0.0;
  for (int b = b_begin; b < b_end; ++b) {
    const Mat3 r = q[b].toRotationMatrix();
    const Vec3 pb = p[b];
    for (int s = first[b]; s < first[b + 1]; ++s) {
      const Vec3 x = pb + r * local[s];
      out[s].x = x.x();
      out[s].y = x.y();
      out[s].z = x.z();
      m_disp2 = std::max(m_disp2, (x - r0[s]).squaredNorm());
      if (near_ref) m_near2 = std::max(m_near2, (x - near_ref[s]).squaredNorm());
    }
  }
  max_disp2 = m_disp2;
  if (near_ref) *max_near2 = m_near2;
}

double ParticleData::KineticEnergy() const {
  double e = 0.0;
  for (int b = 0; b < num_bodies(); ++b)
    e += 0.5 * mass[b] * vel[b].squaredNorm() + 0.5 * angvel[b].dot(angmom[b]);
  return e;
}

double ParticleData::DampingMass(const Material& m, int body, int sphere) const {
  if (m.effective_mass == EffectiveMass::kMemberSphere)
    return 4.0 / 3.0 * kPi * templates[tmpl[body]].density_kg_m3() * std::pow(sph[sphere].r, 3);
  return mass[body];
}

size_t ParticleData::MemoryBytes() const {
  auto cap = [](const auto& v) { return v.capacity() * sizeof(v[0]); };
  return cap(tmpl) + cap(pos) + cap(vel) + cap(angmom) + cap(angvel) + cap(vel_now) +
         cap(angvel_now) + cap(force) + cap(torque) + cap(ori) + cap(mass) + cap(inv_mass) +
         cap(inv_inertia) + cap(isotropic) + cap(sph_begin) + cap(phi_pp_drawn_deg) +
         cap(tan_phi_pp) + cap(tan_phi_pw) + cap(en_pp) + cap(en_pw) + cap(sph_body) +
         cap(sph_local) + cap(sph);
}

}  // namespace triax::dem

#include "triaxial/particles.h"

namespace triax::protocol {

v1::ParticleSnapshot TakeParticleSnapshot(const dem::Simulation& sim, const v1::Sample& at,
                                          v1::SnapshotKind kind) {
  v1::ParticleSnapshot p;
  p.set_seq(at.seq());
  p.set_kind(kind);
  p.set_phase(at.phase());
  p.set_step(at.step());
  p.set_time_s(at.time_s());
  p.set_eps_ax(at.eps_ax());
  for (int a = 0; a < 3; ++a) {
    p.add_box_lo_m(sim.box().Position(a, dem::Side::kLo));
    p.add_box_hi_m(sim.box().Position(a, dem::Side::kHi));
  }
  const int ns = sim.num_spheres();
  const int nb = sim.num_bodies();
  p.mutable_sphere_xyz_m()->Reserve(3 * ns);
  p.mutable_sphere_radius_m()->Reserve(ns);
  p.mutable_sphere_clump()->Reserve(ns);
  for (int s = 0; s < ns; ++s) {
    const Vec3 x = sim.sphere_position(s);
    for (int i = 0; i < 3; ++i) p.add_sphere_xyz_m(static_cast<float>(x[i]));
    p.add_sphere_radius_m(static_cast<float>(sim.sphere_radius(s)));
    p.add_sphere_clump(sim.sphere_body(s));
  }
  const dem::ContactStats c = sim.Contacts();
  p.mutable_clump_velocity_m_s()->Reserve(3 * nb);
  p.mutable_clump_contacts()->Reserve(nb);
  for (int b = 0; b < nb; ++b) {
    const Vec3& v = sim.velocity(b);
    for (int i = 0; i < 3; ++i) p.add_clump_velocity_m_s(static_cast<float>(v[i]));
    p.add_clump_contacts(c.contacts_per_body[b]);
  }
  const std::vector<dem::TouchingContact> tc = sim.TouchingContacts();
  const int nc = static_cast<int>(tc.size());
  p.mutable_contact_a()->Reserve(nc);
  p.mutable_contact_b()->Reserve(nc);
  p.mutable_contact_force_n()->Reserve(nc);
  for (const dem::TouchingContact& t : tc) {
    p.add_contact_a(t.a);
    p.add_contact_b(t.with_wall ? -1 - t.b : t.b);
    p.add_contact_force_n(static_cast<float>(t.normal_force_n));
  }
  return p;
}

}  // namespace triax::protocol

#include "triaxial/measure.h"

#include <cmath>

#include "triaxial/sample.h"

namespace triax::protocol {

double ParticleVolume(const dem::Simulation& sim) {
  double v = 0.0;
  for (int b = 0; b < sim.num_bodies(); ++b) v += sim.body_template(b).volume_m3();
  return v;
}

double VoidRatio(const dem::Simulation& sim) {
  const Vec3 l = BoxLengths(sim);
  return l.x() * l.y() * l.z() / ParticleVolume(sim) - 1.0;
}

v1::Sample Measure(const dem::Simulation& sim, const Vec3& l0, v1::Phase phase, int64_t seq,
                   double wall_time_s) {
  v1::Sample s;
  s.set_seq(seq);
  s.set_phase(phase);
  s.set_step(sim.step_count());
  s.set_time_s(sim.time_s());
  const Vec3 l = BoxLengths(sim);
  const Vec3 sigma = WallStresses(sim);
  s.set_eps_ax(std::log(l0.z() / l.z()));
  s.set_eps_v(std::log(l0.x() / l.x()) + std::log(l0.y() / l.y()) + std::log(l0.z() / l.z()));
  s.set_sigma_x_pa(sigma.x());
  s.set_sigma_y_pa(sigma.y());
  s.set_sigma_z_pa(sigma.z());
  s.set_p_pa(sigma.mean());
  s.set_q_pa(sigma.z() - 0.5 * (sigma.x() + sigma.y()));
  const double v_box = l.x() * l.y() * l.z();
  const double v_part = ParticleVolume(sim);
  const dem::ContactStats c = sim.Contacts();
  // The rattlers' volume: each rattler's own (mixed sizes); with one template, their count
  // times the mean clump volume (the same number, and the arithmetic of the study's runs).
  double v_rattlers = 0.0;
  if (sim.particles().templates.size() == 1) {
    v_rattlers = static_cast<double>(c.rattlers) * (v_part / sim.num_bodies());
  } else {
    for (int b = 0; b < sim.num_bodies(); ++b)
      if (c.contacts_per_body[b] <= 1) v_rattlers += sim.body_template(b).volume_m3();
  }
  s.set_e(v_box / v_part - 1.0);
  const double denom = v_part - v_rattlers;
  // e_WOR and Z_m are undefined (left unset) when every particle is a rattler.
  if (denom > 0.0 && c.rattlers < static_cast<int64_t>(sim.num_bodies())) {
    s.set_e_wor((v_box - v_part + v_rattlers) / denom);
    s.set_z_m(c.z_m);
  }
  s.set_rattler_volume_fraction(v_rattlers / v_part);
  const Mat3 sigma_c = sim.ContactStressSum() / v_box;
  s.set_p_contact_pa(sigma_c.trace() / 3.0);
  s.set_q_contact_pa(sigma_c(2, 2) - 0.5 * (sigma_c(0, 0) + sigma_c(1, 1)));
  s.set_rattlers(c.rattlers);
  s.set_z(c.z);
  s.set_unbalanced(sim.UnbalancedForce());
  s.set_wall_time_s(wall_time_s);
  return s;
}

}  // namespace triax::protocol

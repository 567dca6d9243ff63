#include "dem/calibration.h"

#include <fmt/format.h>

#include <cmath>

#include "core/units.h"
#include "dem/simulation.h"

namespace triax::dem {
namespace {

// Rotation taking unit vector `from` to unit vector `to`.
Quat Align(const Vec3& from, const Vec3& to) { return Quat::FromTwoVectors(from, to); }

}  // namespace

Result<CollisionResult> RunHeadOnCollision(const CollisionSetup& s) {
  if (!(s.restitution > 0.0 && s.restitution <= 1.0))
    return Status::InvalidArgument(fmt::format("en: {} is outside (0, 1]", s.restitution));
  if (!(s.impact_speed_m_s > 0.0 && std::isfinite(s.impact_speed_m_s)))
    return Status::InvalidArgument(fmt::format("speed: {} must be > 0 m/s", s.impact_speed_m_s));
  if (!(s.time_step_factor > 0.0 && s.time_step_factor <= 1.0))
    return Status::InvalidArgument(
        fmt::format("dt_factor: {} is outside (0, 1]", s.time_step_factor));

  Material m;
  m.particle_particle.friction_deg = {0.0, 0.0};
  m.particle_particle.restitution = {s.restitution, s.restitution};
  m.particle_wall.restitution = {s.restitution, s.restitution};
  m.restitution_law = s.law;
  m.effective_mass = s.effective_mass;
  m.contact_model = s.model;
  m.hertz_reference_overlap = s.hertz_reference_overlap;
  for (ContactMaterial* c : {&m.particle_particle, &m.particle_wall}) {
    c->youngs_modulus_pa = s.youngs_modulus_pa;
    c->poisson_ratio = s.poisson_ratio;
  }
  EngineOptions opt;
  opt.time_step_factor = s.time_step_factor;
  Simulation sim(m, opt);
  sim.set_geometry_precision(s.precision);
  const int id = sim.AddTemplate(s.body);

  // The member sphere farthest from the centre of mass is the tip that hits first.
  const auto& spheres = s.body.spheres();
  int tip = 0;
  for (int i = 0; i < static_cast<int>(spheres.size()); ++i)
    if (spheres[i].center_m.norm() + spheres[i].radius_m >
        spheres[tip].center_m.norm() + spheres[tip].radius_m)
      tip = i;
  const Vec3 tip_c = spheres[tip].center_m;
  const double r = spheres[tip].radius_m;
  const Vec3 tip_dir = tip_c.norm() > 0 ? Vec3(tip_c.normalized()) : Vec3::UnitX();
  const double reach = tip_c.norm() + r;  // centre of mass to the tip's surface
  const double gap = 0.05 * r;            // initial clearance [m]
  const double v = s.impact_speed_m_s;
  int a = 0;
  const Vec3 x_axis = Vec3::UnitX();
  double k_n = 0.0, m_eff = 0.0;
  if (s.partner == CollisionPartner::kClump) {
    a = sim.AddBody(id, Vec3(-(reach + 0.5 * gap), 0, 0), Align(tip_dir, x_axis),
                    Vec3(0.5 * v, 0, 0));
    sim.AddBody(id, Vec3(reach + 0.5 * gap, 0, 0), Align(tip_dir, -x_axis), Vec3(-0.5 * v, 0, 0));
    k_n = m.particle_particle.k_n_n_per_m;
  } else {
    Wall w;
    w.point_m = Vec3::Zero();
    w.normal = x_axis;
    sim.AddWall(w);
    a = sim.AddBody(id, Vec3(reach + gap, 0, 0), Align(tip_dir, -x_axis), Vec3(-v, 0, 0));
    k_n = m.particle_wall.k_n_n_per_m;
  }
  TRIAX_RETURN_IF_ERROR(sim.Initialize());
  const bool pair = s.partner == CollisionPartner::kClump;
  const double mass = s.body.mass_kg();
  if (s.effective_mass == EffectiveMass::kMemberSphere) {
    const double ms = 4.0 / 3.0 * kPi * r * r * r * s.body.density_kg_m3();
    m_eff = pair ? 0.5 * ms : ms;
  } else {
    m_eff = pair ? 0.5 * mass : mass;
  }
  const double m_dyn = pair ? 0.5 * mass : mass;  // the mass that actually oscillates
  CollisionResult out;
  if (s.model == ContactModelKind::kHertzMindlin) {
    const HertzMindlin* hm = sim.hertz_model();
    if (!hm) return Status::Internal("collision: the engine did not set up Hertz-Mindlin");
    const ContactType type = pair ? ContactType::kParticleParticle : ContactType::kParticleWall;
    const double r_eff = pair ? 0.5 * r : r;
    const double k_h = 4.0 / 3.0 * hm->e_star(type) * std::sqrt(r_eff);
    Result<double> g_law = HertzDamping(s.law, s.restitution);
    TRIAX_RETURN_IF_ERROR(g_law.status());
    const double c_h = *g_law * std::sqrt(m_eff * k_h);
    const double gamma = c_h / std::sqrt(m_dyn * k_h);
    const HertzCollision th = HertzCollisionScaled(gamma, 20000);
    const double delta0 = std::pow(m_dyn * v * v / k_h, 0.4);
    out.xi = gamma;
    out.en_theory = th.restitution;
    out.contact_time_theory_s = th.contact_time * delta0 / v;
    out.max_overlap_theory_m = th.max_overlap * delta0;
    k_n = k_h;
  }
  const double omega0 = std::sqrt(k_n / m_dyn);
  double xi = 0.0;
  if (s.model == ContactModelKind::kLinear) {
    Result<double> xi_law = DampingRatio(s.law, s.restitution);
    TRIAX_RETURN_IF_ERROR(xi_law.status());
    const double c_n = DampingCoefficient(*xi_law, m_eff, k_n);
    xi = c_n / (2.0 * std::sqrt(m_dyn * k_n));
    out.xi = xi;
    out.en_theory = RestitutionForceEnd(xi);
    out.contact_time_theory_s = ContactPhaseForceEnd(xi) / omega0;
  }
  out.en_target = s.restitution;
  out.dt_s = sim.dt();
  out.m_eff_kg = m_dyn;
  out.k_n_n_per_m = k_n;
  // Largest overlap of the damped oscillator: at the first zero of d(delta)/dt.
  if (s.model == ContactModelKind::kLinear) {
    const double t_peak = [&] {
      if (xi < 1.0) {
        const double wd = omega0 * std::sqrt(1.0 - xi * xi);
        return std::atan2(wd, xi * omega0) / wd;
      }
      if (xi == 1.0) return 1.0 / omega0;
      const double om = omega0 * std::sqrt(xi * xi - 1.0);
      return std::atanh(om / (xi * omega0)) / om;
    }();
    const double beta = xi * omega0;
    double delta = 0.0;
    if (xi < 1.0) {
      const double wd = omega0 * std::sqrt(1.0 - xi * xi);
      delta = v / wd * std::exp(-beta * t_peak) * std::sin(wd * t_peak);
    } else if (xi == 1.0) {
      delta = v * t_peak * std::exp(-beta * t_peak);
    } else {
      const double om = omega0 * std::sqrt(xi * xi - 1.0);
      delta = v / om * std::exp(-beta * t_peak) * std::sinh(om * t_peak);
    }
    out.max_overlap_theory_m = delta;
  }

  auto rel_velocity = [&]() {
    return pair ? sim.velocity(a).x() - sim.velocity(1).x() : -sim.velocity(a).x();
  };
  const double v_before = rel_velocity();
  const int64_t max_steps = static_cast<int64_t>(100.0 * out.contact_time_theory_s / sim.dt()) +
                            static_cast<int64_t>(4.0 * gap / v / sim.dt()) + 1000;
  bool touched = false;
  double t_start = 0.0;
  // The first step's forces: contact begins part-way through a step, the duration is counted
  // between the last force-free step before and the last step with force, and each end is
  // refined by linear interpolation of F_n.
  double f_prev = 0.0, f_prev2 = 0.0;
  for (int64_t k = 0; k < max_steps; ++k) {
    TRIAX_RETURN_IF_ERROR(sim.Step(1));
    const double f = std::abs(sim.force(a).x());
    double overlap = 0.0;
    if (pair) {
      const Vec3 d = sim.sphere_position(sim.num_spheres() / 2 + tip) - sim.sphere_position(tip);
      overlap = 2.0 * r - d.norm();
    } else {
      overlap = r - sim.sphere_position(tip).x();
    }
    out.max_overlap_m = std::max(out.max_overlap_m, overlap);
    if (!touched && f > 0.0) {
      touched = true;
      t_start = sim.time_s() - sim.dt();  // contact began within the last step
      // Refine: at the previous step F was 0 by geometry; overlap grows linearly at speed v.
      t_start = sim.time_s() - std::max(0.0, overlap) / v;
    }
    if (touched && f == 0.0 && f_prev > 0.0) {
      // Ended within the last step: extrapolate F_n linearly from the last two steps with
      // force to where it crosses 0 (at most one step on).
      double tail = 0.0;
      if (f_prev2 > f_prev) tail = std::min(1.0, f_prev / (f_prev2 - f_prev)) * sim.dt();
      out.contact_time_s = sim.time_s() - sim.dt() + tail - t_start;
      break;
    }
    f_prev2 = f_prev;
    f_prev = f;
  }
  if (!touched) return Status::Internal("collision: the bodies never touched");
  // Integrate a few more steps so that both bodies are clear (no force) and read velocities.
  out.en_measured = -rel_velocity() / v_before;
  out.steps_per_contact = out.contact_time_theory_s / sim.dt();
  return out;
}

}  // namespace triax::dem

#include "client/lab.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "dem/calibration.h"
#include "dem/clump_template.h"
#include "triax/v1/json.h"
#include "triax/v1/lab.pb.h"

namespace triax::client {

int RunLabClump(const LabClumpArgs& args) {
  const dem::ClumpTemplate t = dem::ClumpTemplate::Tetrahedral();
  const Vec3 I = t.principal_moments_kgm2();
  if (args.json) {
    v1::LabClump m;
    m.set_template_(t.name());
    m.set_spheres(static_cast<int32_t>(t.spheres().size()));
    m.set_sphere_radius_m(t.spheres()[0].radius_m);
    m.set_density_kg_m3(t.density_kg_m3());
    m.set_volume_m3(t.volume_m3());
    m.set_summed_sphere_volume_m3(t.summed_sphere_volume_m3());
    m.set_mass_kg(t.mass_kg());
    m.set_inertia_kgm2(I.mean());
    for (int a = 0; a < 3; ++a) m.add_principal_moments_kgm2(I[a]);
    m.set_bounding_radius_m(t.bounding_radius_m());
    fmt::print("{}\n", v1::ToJson(m));
    return 0;
  }
  fmt::print("template            {} ({} spheres of radius {:.4g} mm)\n", t.name(),
             t.spheres().size(), t.spheres()[0].radius_m * 1e3);
  fmt::print("density             {:.6g} kg/m^3\n", t.density_kg_m3());
  fmt::print("union volume        {:.6e} m^3   (sum of spheres {:.6e}: +{:.1f}%)\n", t.volume_m3(),
             t.summed_sphere_volume_m3(),
             100.0 * (t.summed_sphere_volume_m3() / t.volume_m3() - 1.0));
  fmt::print("mass                {:.6e} kg\n", t.mass_kg());
  fmt::print("principal moments   {:.6e} {:.6e} {:.6e} kg m^2\n", I.x(), I.y(), I.z());
  fmt::print("bounding radius     {:.6e} m\n", t.bounding_radius_m());
  return 0;
}

int RunLabCollide(const LabCollideArgs& args) {
  dem::CollisionSetup s;
  if (args.with == "clump") {
    s.partner = dem::CollisionPartner::kClump;
  } else if (args.with == "wall") {
    s.partner = dem::CollisionPartner::kWall;
  } else if (args.with == "sphere") {
    s.partner = dem::CollisionPartner::kClump;
    s.body = dem::ClumpTemplate::Sphere(3.101e-3, 1111.0);
  } else {
    spdlog::error("--with: '{}' is not one of clump, wall, sphere", args.with);
    return 2;
  }
  if (args.law == "force") {
    s.law = dem::RestitutionLaw::kForceEnd;
  } else if (args.law == "overlap") {
    s.law = dem::RestitutionLaw::kOverlapEnd;
  } else {
    spdlog::error("--law: '{}' is not one of force, overlap", args.law);
    return 2;
  }
  if (args.effective_mass == "clump") {
    s.effective_mass = dem::EffectiveMass::kWholeClump;
  } else if (args.effective_mass == "sphere") {
    s.effective_mass = dem::EffectiveMass::kMemberSphere;
  } else {
    spdlog::error("--effective-mass: '{}' is not one of clump, sphere", args.effective_mass);
    return 2;
  }
  s.restitution = args.en;
  s.impact_speed_m_s = args.speed_m_s;
  s.time_step_factor = args.dt_factor;
  Result<dem::CollisionResult> r = dem::RunHeadOnCollision(s);
  if (!r.ok()) {
    spdlog::error("{}", r.status().message());
    return 2;
  }
  const dem::CollisionResult& c = *r;
  if (args.json) {
    v1::LabCollision m;
    m.set_with(args.with);
    m.set_law(args.law);
    m.set_speed_m_s(args.speed_m_s);
    m.set_en_target(c.en_target);
    m.set_en_theory(c.en_theory);
    m.set_en_measured(c.en_measured);
    m.set_damping_ratio(c.xi);
    m.set_contact_time_s(c.contact_time_s);
    m.set_contact_time_theory_s(c.contact_time_theory_s);
    m.set_max_overlap_m(c.max_overlap_m);
    m.set_max_overlap_theory_m(c.max_overlap_theory_m);
    m.set_dt_s(c.dt_s);
    m.set_steps_per_contact(c.steps_per_contact);
    fmt::print("{}\n", v1::ToJson(m));
    return 0;
  }
  fmt::print("head-on collision with a {}, {} law, impact speed {:.4g} m/s\n", args.with, args.law,
             args.speed_m_s);
  fmt::print("  e_n target            {:.6f}\n", c.en_target);
  fmt::print("  e_n theory (F_n = 0)  {:.6f}   damping ratio {:.6f}\n", c.en_theory, c.xi);
  fmt::print("  e_n measured          {:.6f}   ({:+.3f}% vs theory)\n", c.en_measured,
             100.0 * (c.en_measured / c.en_theory - 1.0));
  fmt::print("  contact time          {:.4e} s (theory {:.4e} s)\n", c.contact_time_s,
             c.contact_time_theory_s);
  fmt::print("  largest overlap       {:.4e} m (theory {:.4e} m)\n", c.max_overlap_m,
             c.max_overlap_theory_m);
  fmt::print("  time step             {:.4e} s, {:.1f} steps per contact\n", c.dt_s,
             c.steps_per_contact);
  return 0;
}

}  // namespace triax::client

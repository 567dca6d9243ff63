// Defaults and validation of the job spec (triax.proto is the reference for both).
#include <fmt/format.h>

#include <cmath>
#include <string>
#include <vector>

#include "triaxial/runner.h"

namespace triax::protocol {
namespace {

void DefaultContact(v1::ContactSpec* c, double kn, double phi_lo, double phi_hi, double e_lo,
                    double e_hi) {
  if (!c->has_k_n_n_per_m()) c->set_k_n_n_per_m(kn);
  if (!c->has_kt_over_kn()) c->set_kt_over_kn(0.37);
  if (!c->has_friction_deg_min()) c->set_friction_deg_min(phi_lo);
  if (!c->has_friction_deg_max()) c->set_friction_deg_max(phi_hi);
  if (!c->has_restitution_min()) c->set_restitution_min(e_lo);
  if (!c->has_restitution_max()) c->set_restitution_max(e_hi);
}

class Checker {
 public:
  void Range(const std::string& field, double v, double lo, double hi, bool lo_open, bool hi_open) {
    const bool ok =
        std::isfinite(v) && (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
    if (!ok)
      Add(field, fmt::format("{} is outside {}{}, {}{}", v, lo_open ? "(" : "[", lo, hi,
                             hi_open ? ")" : "]"));
  }
  void Add(std::string field, std::string description) {
    errors_.push_back({std::move(field), std::move(description)});
  }
  // OK, or INVALID_ARGUMENT carrying every violation (message: "field: description"s joined
  // by "; ").
  Status Result() const { return errors_.empty() ? Status::Ok() : Status::InvalidFields(errors_); }

 private:
  std::vector<FieldViolation> errors_;
};

void CheckContact(Checker& c, const std::string& p, const v1::ContactSpec& s) {
  c.Range(p + ".k_n_n_per_m", s.k_n_n_per_m(), 0.0, 1e12, true, false);
  c.Range(p + ".kt_over_kn", s.kt_over_kn(), 0.0, 10.0, false, false);
  c.Range(p + ".friction_deg_min", s.friction_deg_min(), 0.0, 90.0, false, true);
  c.Range(p + ".friction_deg_max", s.friction_deg_max(), 0.0, 90.0, false, true);
  if (s.friction_deg_min() > s.friction_deg_max())
    c.Add(p + ".friction_deg_min", fmt::format("{} exceeds friction_deg_max {}",
                                               s.friction_deg_min(), s.friction_deg_max()));
  c.Range(p + ".restitution_min", s.restitution_min(), 0.0, 1.0, true, false);
  c.Range(p + ".restitution_max", s.restitution_max(), 0.0, 1.0, true, false);
  if (s.restitution_min() > s.restitution_max())
    c.Add(p + ".restitution_min",
          fmt::format("{} exceeds restitution_max {}", s.restitution_min(), s.restitution_max()));
}

// Whether `s` is a spec resolved by a triax from before compaction.servo_memory (2026-12-20):
// every WithDefaults since the first (2026-12-13) has filled these three, which no client sets
// on its own, and every one since servo_memory has filled that too.
bool ResolvedBeforeServoMemory(const v1::JobSpec& s) {
  return s.limits().has_max_steps() && s.compaction().has_pressure_tolerance() &&
         s.compaction().has_unbalanced_max() && !s.compaction().has_servo_memory();
}

}  // namespace

v1::JobSpec WithDefaults(const v1::JobSpec& in) {
  v1::JobSpec s = in;
  if (!s.has_num_clumps()) s.set_num_clumps(7500);
  if (!s.has_confining_pressure_pa()) s.set_confining_pressure_pa(100e3);
  if (!s.has_seed()) s.set_seed(1);
  auto* c = s.mutable_compaction();
  // The compaction servo is YADE's steady-flow servo (the study's), with the dead band, in a
  // cloud of solid fraction 0.3 at N = 7,500 (issue 11: Table 2's loose end within 0.02 of the
  // study's at N = 7,500; docs/results.md, ARCHITECTURE.md decisions). A spec resolved before
  // servo_memory existed (a stored job, a campaign archive) ran the damped servo: it keeps it.
  if (ResolvedBeforeServoMemory(in)) {
    c->set_servo_memory(0.0);
    c->set_servo_memory_dead_band(false);
  }
  if (!c->has_servo_memory()) c->set_servo_memory(0.8);
  if (!c->has_servo_memory_dead_band()) c->set_servo_memory_dead_band(true);
  // The gain and the cap belong to the servo's form: 1 and 1 m/s with memory, 0.5 and 0.5 m/s
  // for the damped servo (servo_memory 0). YADE's gain is 0.75 (1 - stressDamping) over K_n
  // alone: 0.75 (1 + c_n/(K_n dt)) ~ 1.36 over the one-step response at the default step
  // (factor 0.3, the walls' mean e_n); 1, the whole error per step, is the most the field
  // allows. The cap is YADE's max_vel, 1 m/s.
  const bool memory = c->servo_memory() > 0.0;
  if (!c->has_friction_deg()) c->set_friction_deg(0.01);
  if (!c->has_friction_deg_start()) c->set_friction_deg_start(27.0);
  if (!c->has_max_wall_speed_m_s()) c->set_max_wall_speed_m_s(memory ? 1.0 : 0.5);
  if (!c->has_servo_gain()) c->set_servo_gain(memory ? 1.0 : 0.5);
  if (!c->has_pressure_tolerance()) c->set_pressure_tolerance(0.005);
  if (!c->has_unbalanced_max()) c->set_unbalanced_max(1e-2);
  // bounding_fraction stays unset: the runner takes DefaultCloudFraction(num_clumps) (sample.h),
  // so that N as a knob varies one field.
  auto* sh = s.mutable_shear();
  if (!sh->has_inertial_number()) sh->set_inertial_number(2e-4);
  if (!sh->has_stop_strain()) sh->set_stop_strain(0.8);
  if (!sh->has_critical_strain_max()) sh->set_critical_strain_max(sh->stop_strain());
  if (!sh->has_critical_strain_min())
    sh->set_critical_strain_min(sh->critical_strain_max() - 0.25 * sh->critical_strain_max());
  if (!sh->has_servo_gain()) sh->set_servo_gain(0.5);
  auto* m = s.mutable_material();
  DefaultContact(m->mutable_particle_particle(), 58250.0, 28.0, 44.0, 0.74, 0.84);
  DefaultContact(m->mutable_particle_wall(), 77666.0, 0.0, 0.0, 0.70, 0.82);
  if (m->restitution_law() == v1::RESTITUTION_LAW_UNSPECIFIED)
    m->set_restitution_law(v1::RESTITUTION_LAW_FORCE_END);
  if (m->effective_mass() == v1::EFFECTIVE_MASS_UNSPECIFIED)
    m->set_effective_mass(v1::EFFECTIVE_MASS_WHOLE_CLUMP);
  // contact_model stays UNSPECIFIED (= LINEAR) so that the study's resolved specs do not
  // change; the Hertz parameters are filled only under Hertz-Mindlin.
  if (m->contact_model() == v1::CONTACT_MODEL_HERTZ_MINDLIN) {
    for (v1::ContactSpec* c : {m->mutable_particle_particle(), m->mutable_particle_wall()}) {
      if (!c->has_youngs_modulus_pa()) c->set_youngs_modulus_pa(1e8);
      if (!c->has_poisson_ratio()) c->set_poisson_ratio(0.25);
    }
    if (!m->has_hertz_reference_overlap()) m->set_hertz_reference_overlap(0.05);
  }
  auto* n = s.mutable_numerics();
  // 0.3: every seed mean within 1/3 of the reference's (factor 0.05) seed SD over 40 seeds a
  // side, with margin below the dense-packing bound (0.50 at the study's material);
  // docs/results.md "Forty seeds a side", ARCHITECTURE.md decisions.
  if (!n->has_time_step_factor()) n->set_time_step_factor(0.3);
  if (!n->has_skin_factor()) n->set_skin_factor(0.3);
  if (!n->has_threads()) n->set_threads(1);
  if (!n->has_allow_supercritical_dt()) n->set_allow_supercritical_dt(false);
  auto* sa = s.mutable_sampling();
  if (!sa->has_strain_interval()) sa->set_strain_interval(0.002);
  if (!sa->has_compaction_interval_steps()) sa->set_compaction_interval_steps(2000);
  auto* l = s.mutable_limits();
  if (!l->has_max_steps()) l->set_max_steps(50'000'000);
  return s;
}

Status ValidateJobSpec(const v1::JobSpec& s) {
  Checker c;
  if (s.name().size() > 200)
    c.Add("name", fmt::format("{} characters exceed 200", s.name().size()));
  if (s.num_clumps() < 1 || s.num_clumps() > 200000)
    c.Add("num_clumps", fmt::format("{} is outside [1, 200000]", s.num_clumps()));
  c.Range("confining_pressure_pa", s.confining_pressure_pa(), 0.0, 1e8, true, false);
  const auto& k = s.compaction();
  c.Range("compaction.friction_deg", k.friction_deg(), 0.0, 90.0, false, true);
  if (k.has_target_e0()) c.Range("compaction.target_e0", k.target_e0(), 0.3, 1.5, true, true);
  c.Range("compaction.friction_deg_start", k.friction_deg_start(), 0.0, 90.0, false, true);
  c.Range("compaction.max_wall_speed_m_s", k.max_wall_speed_m_s(), 0.0, 10.0, true, false);
  c.Range("compaction.servo_gain", k.servo_gain(), 0.0, 1.0, true, false);
  c.Range("compaction.pressure_tolerance", k.pressure_tolerance(), 0.0, 0.5, true, false);
  c.Range("compaction.unbalanced_max", k.unbalanced_max(), 0.0, 1.0, true, false);
  if (k.has_bounding_fraction())
    c.Range("compaction.bounding_fraction", k.bounding_fraction(), 0.0, 0.3, true, false);
  c.Range("compaction.servo_memory", k.servo_memory(), 0.0, 1.0, false, true);
  const auto& h = s.shear();
  c.Range("shear.inertial_number", h.inertial_number(), 0.0, 0.1, true, false);
  c.Range("shear.stop_strain", h.stop_strain(), 0.0, 1.5, true, false);
  c.Range("shear.critical_strain_max", h.critical_strain_max(), 0.0, h.stop_strain(), true, false);
  c.Range("shear.critical_strain_min", h.critical_strain_min(), 0.0, h.critical_strain_max(), false,
          true);
  c.Range("shear.servo_gain", h.servo_gain(), 0.0, 1.0, true, false);
  CheckContact(c, "material.particle_particle", s.material().particle_particle());
  CheckContact(c, "material.particle_wall", s.material().particle_wall());
  if (!v1::RestitutionLaw_IsValid(s.material().restitution_law()))
    c.Add("material.restitution_law",
          fmt::format("{} is not a known law", static_cast<int>(s.material().restitution_law())));
  if (!v1::EffectiveMass_IsValid(s.material().effective_mass()))
    c.Add("material.effective_mass",
          fmt::format("{} is not known", static_cast<int>(s.material().effective_mass())));
  if (!v1::ContactPrecision_IsValid(s.numerics().contact_precision()))
    c.Add("numerics.contact_precision",
          fmt::format("{} is not a known precision",
                      static_cast<int>(s.numerics().contact_precision())));
  if (!v1::ContactModel_IsValid(s.material().contact_model()))
    c.Add("material.contact_model",
          fmt::format("{} is not a known model", static_cast<int>(s.material().contact_model())));
  for (const auto& [name, cs] :
       {std::pair<const char*, const v1::ContactSpec*>{"material.particle_particle",
                                                       &s.material().particle_particle()},
        {"material.particle_wall", &s.material().particle_wall()}}) {
    if (cs->has_youngs_modulus_pa())
      c.Range(fmt::format("{}.youngs_modulus_pa", name), cs->youngs_modulus_pa(), 0.0, 1e13, true,
              false);
    if (cs->has_poisson_ratio())
      c.Range(fmt::format("{}.poisson_ratio", name), cs->poisson_ratio(), 0.0, 0.5, false, true);
  }
  if (s.material().has_hertz_reference_overlap())
    c.Range("material.hertz_reference_overlap", s.material().hertz_reference_overlap(), 0.0, 0.5,
            true, false);
  if (s.has_gravity_m_s2()) {
    const v1::Vector3& g = s.gravity_m_s2();
    if (g.x() != 0.0)
      c.Add("gravity_m_s2.x", fmt::format("{} is not 0 (gravity acts along the axial direction z "
                                          "only: the shear holds the bottom wall fixed)",
                                          g.x()));
    if (g.y() != 0.0)
      c.Add("gravity_m_s2.y", fmt::format("{} is not 0 (gravity acts along the axial direction z "
                                          "only: the shear holds the bottom wall fixed)",
                                          g.y()));
    c.Range("gravity_m_s2.z", g.z(), -1000.0, 0.0, false, false);
  }
  if (s.has_size()) {
    const v1::SizeSpec& z = s.size();
    if (!v1::SizeDistribution_IsValid(z.distribution()))
      c.Add("size.distribution",
            fmt::format("{} is not a known distribution", static_cast<int>(z.distribution())));
    if (z.has_size_ratio()) c.Range("size.size_ratio", z.size_ratio(), 1.0, 10.0, false, false);
    if (z.has_lognormal_sigma())
      c.Range("size.lognormal_sigma", z.lognormal_sigma(), 0.0, 3.0, true, false);
    const bool discrete = z.distribution() == v1::SIZE_DISTRIBUTION_DISCRETE;
    if (discrete) {
      if (z.sizes_size() == 0) c.Add("size.sizes", "a discrete mix needs at least one size");
      if (z.volume_fractions_size() != z.sizes_size())
        c.Add("size.volume_fractions",
              fmt::format("{} values for {} sizes", z.volume_fractions_size(), z.sizes_size()));
      double sum = 0.0;
      for (int i = 0; i < z.sizes_size(); ++i)
        c.Range(fmt::format("size.sizes[{}]", i), z.sizes(i), 0.0, 10.0, true, false);
      for (int i = 0; i < z.volume_fractions_size(); ++i) {
        c.Range(fmt::format("size.volume_fractions[{}]", i), z.volume_fractions(i), 0.0, 1.0, false,
                false);
        sum += z.volume_fractions(i);
      }
      if (z.volume_fractions_size() > 0 && std::abs(sum - 1.0) > 1e-6)
        c.Add("size.volume_fractions", fmt::format("they sum to {}, not 1", sum));
    } else if (z.sizes_size() > 0 || z.volume_fractions_size() > 0) {
      c.Add("size.sizes", "given for a distribution that is not DISCRETE");
    }
  }
  const auto& n = s.numerics();
  c.Range("numerics.time_step_factor", n.time_step_factor(), 0.0, 10.0, true, false);
  c.Range("numerics.skin_factor", n.skin_factor(), 0.0, 10.0, true, false);
  if (n.threads() < 1 || n.threads() > 64)
    c.Add("numerics.threads", fmt::format("{} is outside [1, 64]", n.threads()));
  c.Range("sampling.strain_interval", s.sampling().strain_interval(), 1e-5, 0.1, false, false);
  if (s.sampling().compaction_interval_steps() < 10 ||
      s.sampling().compaction_interval_steps() > 100'000'000)
    c.Add("sampling.compaction_interval_steps",
          fmt::format("{} is outside [10, 100000000]", s.sampling().compaction_interval_steps()));
  // Snapshots are ~1 MB each at N = 7,500 (particles.h): at most 100 in shear, + 2 ends.
  if (s.sampling().snapshot_strain_interval() != 0.0)
    c.Range("sampling.snapshot_strain_interval", s.sampling().snapshot_strain_interval(),
            h.stop_strain() / 100.0, 1.5, false, false);
  if (s.limits().has_wall_time_s())
    c.Range("limits.wall_time_s", s.limits().wall_time_s(), 0.0, 1e9, true, false);
  if (s.limits().max_steps() < 100 || s.limits().max_steps() > 10'000'000'000LL)
    c.Add("limits.max_steps",
          fmt::format("{} is outside [100, 10000000000]", s.limits().max_steps()));
  return c.Result();
}

}  // namespace triax::protocol

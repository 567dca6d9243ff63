#include "dem/material.h"

#include <fmt/format.h>

#include <cmath>

namespace triax::dem {
namespace {

void CheckContact(const ContactMaterial& c, const std::string& p, std::string& out) {
  auto add = [&out](const std::string& s) {
    if (!out.empty()) out += "; ";
    out += s;
  };
  if (!(c.k_n_n_per_m > 0.0) || !std::isfinite(c.k_n_n_per_m))
    add(fmt::format("{}.k_n_n_per_m: {} must be > 0", p, c.k_n_n_per_m));
  if (!(c.kt_over_kn >= 0.0) || !std::isfinite(c.kt_over_kn))
    add(fmt::format("{}.kt_over_kn: {} must be >= 0", p, c.kt_over_kn));
  for (auto [v, name] : {std::pair{c.friction_deg.lo, "friction_deg.lo"},
                         std::pair{c.friction_deg.hi, "friction_deg.hi"}}) {
    if (!(v >= 0.0 && v < 90.0)) add(fmt::format("{}.{}: {} is outside [0, 90)", p, name, v));
  }
  if (c.friction_deg.lo > c.friction_deg.hi)
    add(fmt::format("{}.friction_deg: lo {} > hi {}", p, c.friction_deg.lo, c.friction_deg.hi));
  for (auto [v, name] : {std::pair{c.restitution.lo, "restitution.lo"},
                         std::pair{c.restitution.hi, "restitution.hi"}}) {
    if (!(v > 0.0 && v <= 1.0)) add(fmt::format("{}.{}: {} is outside (0, 1]", p, name, v));
  }
  if (c.restitution.lo > c.restitution.hi)
    add(fmt::format("{}.restitution: lo {} > hi {}", p, c.restitution.lo, c.restitution.hi));
  if (!(c.youngs_modulus_pa > 0.0) || !std::isfinite(c.youngs_modulus_pa))
    add(fmt::format("{}.youngs_modulus_pa: {} must be > 0", p, c.youngs_modulus_pa));
  if (!(c.poisson_ratio >= 0.0 && c.poisson_ratio < 0.5))
    add(fmt::format("{}.poisson_ratio: {} is outside [0, 0.5)", p, c.poisson_ratio));
}

}  // namespace

Status Material::Validate(const std::string& prefix) const {
  std::string errors;
  CheckContact(particle_particle, prefix + ".particle_particle", errors);
  CheckContact(particle_wall, prefix + ".particle_wall", errors);
  if (!(hertz_reference_overlap > 0.0 && hertz_reference_overlap <= 0.5)) {
    if (!errors.empty()) errors += "; ";
    errors += fmt::format("{}.hertz_reference_overlap: {} is outside (0, 0.5]", prefix,
                          hertz_reference_overlap);
  }
  if (contact_model != ContactModelKind::kLinear &&
      contact_model != ContactModelKind::kHertzMindlin) {
    if (!errors.empty()) errors += "; ";
    errors += fmt::format("{}.contact_model: {} is not a known model", prefix,
                          static_cast<int>(contact_model));
  }
  if (errors.empty()) return Status::Ok();
  return Status::InvalidArgument(errors);
}

}  // namespace triax::dem

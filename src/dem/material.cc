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
}

}  // namespace

Status Material::Validate(const std::string& prefix) const {
  std::string errors;
  CheckContact(particle_particle, prefix + ".particle_particle", errors);
  CheckContact(particle_wall, prefix + ".particle_wall", errors);
  if (errors.empty()) return Status::Ok();
  return Status::InvalidArgument(errors);
}

}  // namespace triax::dem

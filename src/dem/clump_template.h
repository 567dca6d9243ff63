// ClumpTemplate: a rigid particle made of overlapping spheres, and its mass properties.
//
// SPEC §1: mass and inertia come from the volume of the union of the spheres (overlaps
// counted once), never from the sum of the sphere volumes. Create() computes the union
// volume, the centre of mass and the inertia tensor by quadrature to better than 1e-4
// relative (tests check 1e-3 against an independent Monte-Carlo estimate), then moves the
// template into its principal frame: origin at the centre of mass, axes along the principal
// axes, so the engine sees a diagonal inertia tensor.
//
// Quadrature: V = sum_i of the volume of sphere i not covered by spheres j < i. For sphere i
// each ray from its centre is cut analytically by the other spheres (interval arithmetic),
// so the radial integrals (of r^2, r^3, r^4 with the Jacobian) are exact; the directions are
// integrated by Gauss-Legendre in cos(theta) times the trapezoid rule in phi, both split into
// panels where the cut changes form (see clump_template.cc). An uncut sphere uses its closed form.
//
// Thread safety: immutable after Create(); share freely.
#pragma once

#include <string>
#include <vector>

#include "core/math.h"
#include "core/status.h"

namespace triax::dem {

struct SphereSpec {
  Vec3 center_m = Vec3::Zero();  // centre [m] in the frame the spheres are given in
  double radius_m = 0.0;         // radius [m], > 0
};

class ClumpTemplate {
 public:
  // Builds a template from its spheres, given in any frame, and a density [kg/m^3] > 0.
  // Returns InvalidArgument naming the field ("spheres", "spheres[i].radius_m",
  // "density_kg_m3") for an empty list, a non-positive or non-finite radius or density.
  static Result<ClumpTemplate> Create(std::vector<SphereSpec> spheres, double density_kg_m3,
                                      std::string name = "custom");

  // REQUIRES (Tetrahedral, Sphere): positive finite sizes and outer_diameter_m >= 2
  // sphere_radius_m; a violation aborts with a message (they are for built-in templates;
  // user templates go through Create()).
  // SPEC §1: 4 spheres of radius sphere_radius_m on the vertices of a regular tetrahedron,
  // circumscribed by a sphere of diameter outer_diameter_m (defaults: the study's clump,
  // R = 3.101 mm, D = 10 mm, rho = 1111 kg/m^3).
  static ClumpTemplate Tetrahedral(double sphere_radius_m = 3.101e-3,
                                   double outer_diameter_m = 10e-3, double density_kg_m3 = 1111.0);

  // A single sphere (for tests and calibration).
  static ClumpTemplate Sphere(double radius_m, double density_kg_m3);

  // The same shape scaled by `factor` > 0 about its centre of mass, the density kept: lengths
  // x factor, volume and mass x factor^3, inertia x factor^5 (exact: the quadrature's result
  // scaled, not recomputed). For size distributions (mixed sizes, sample.h).
  ClumpTemplate Scaled(double factor) const;

  const std::string& name() const { return name_; }
  double density_kg_m3() const { return density_; }
  double volume_m3() const { return volume_; }  // union volume
  double mass_kg() const { return density_ * volume_; }
  // Centre of mass [m] in the frame the spheres were given in.
  const Vec3& input_centre_of_mass_m() const { return com_input_; }
  // Inertia tensor [kg m^2] about the centre of mass, axes of the input frame.
  const Mat3& input_inertia_kgm2() const { return inertia_input_; }
  // Principal moments [kg m^2], ascending.
  const Vec3& principal_moments_kgm2() const { return principal_moments_; }
  // Columns are the principal axes expressed in the input frame (a proper rotation).
  const Mat3& principal_axes() const { return principal_axes_; }
  // Spheres in the principal (body) frame: what the engine uses.
  const std::vector<SphereSpec>& spheres() const { return body_spheres_; }
  // Largest distance [m] from the centre of mass to a sphere surface.
  double bounding_radius_m() const { return bounding_radius_; }
  // Sum of the member sphere volumes [m^3] (over-counts overlaps; reported, never used for mass).
  double summed_sphere_volume_m3() const;

 private:
  friend class SnapshotCodec;  // checkpoints restore the computed properties bit for bit
  ClumpTemplate() = default;
  std::string name_;
  double density_ = 0.0;
  double volume_ = 0.0;
  Vec3 com_input_ = Vec3::Zero();
  Mat3 inertia_input_ = Mat3::Zero();
  Vec3 principal_moments_ = Vec3::Zero();
  Mat3 principal_axes_ = Mat3::Identity();
  std::vector<SphereSpec> body_spheres_;
  double bounding_radius_ = 0.0;
};

}  // namespace triax::dem

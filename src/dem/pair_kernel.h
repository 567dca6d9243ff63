// The sphere-sphere pair loop's arithmetic, on blocks of touching pairs in SIMD-friendly
// structure-of-arrays form (Simulation::ComputeForcesWith).
//
// The pair loop (pair_force.h) runs in three stages per block of contacts:
//   A. gather (scalar): the touching pairs' separations, body velocities and histories into a
//      PairBlock, one lane per contact (for sphere-wall contacts the gather also computes the
//      geometry);
//   B. compute (these kernels): contact geometry and kinematics, the model's law
//      (contact_law.h, LawKernel), the torques — loops over lanes without branches, which the
//      compiler vectorizes;
//   C. scatter (scalar): histories back, forces and torques onto the bodies and the energy
//      sums in contact order.
// The geometry kernel performs the same IEEE operations in the same order as the Eigen
// expressions it replaced, and the laws are the inline functions of contact_law.h that a
// single contact also calls, so a lane and a lone contact agree bit for bit
// (tests/dem/pair_kernel_test.cc compares them lane by lane). Each kernel is compiled three times,
// for AVX-512F, AVX2 and the x86-64 baseline (GCC target_clones), and the loader picks the one the
// CPU runs.
//
// Thread safety: pure functions on their block.
#pragma once

#include "dem/contact_law.h"

namespace triax::dem {

struct PairBlock {
  static constexpr int kLanes = 16;
  // Stage A inputs.
  double dx[kLanes], dy[kLanes], dz[kLanes];  // centre of A minus centre of B [m]
  double d2[kLanes], rsum[kLanes];
  double bx[kLanes], by[kLanes], bz[kLanes], br[kLanes];  // sphere B centre and radius
  double ar[kLanes];                                      // sphere A radius
  double pax[kLanes], pay[kLanes], paz[kLanes], pbx[kLanes], pby[kLanes], pbz[kLanes];
  double vax[kLanes], vay[kLanes], vaz[kLanes], vbx[kLanes], vby[kLanes], vbz[kLanes];
  double wax[kLanes], way[kLanes], waz[kLanes], wbx[kLanes], wby[kLanes], wbz[kLanes];
  double nvax[kLanes], nvay[kLanes], nvaz[kLanes], nvbx[kLanes], nvby[kLanes], nvbz[kLanes];
  double nwax[kLanes], nway[kLanes], nwaz[kLanes], nwbx[kLanes], nwby[kLanes], nwbz[kLanes];
  double tan_phi[kLanes];
  // History in, updated in place (stage C writes it back).
  double c[kLanes], fn[kLanes], ftx[kLanes], fty[kLanes], ftz[kLanes];
  // Geometry (ContactGeometryKernel).
  double nx[kLanes], ny[kLanes], nz[kLanes], delta[kLanes];
  double overlap_ratio[kLanes];  // delta / min(r_a, r_b), for the engine's overlap check
  double aax[kLanes], aay[kLanes], aaz[kLanes], abx[kLanes], aby[kLanes], abz[kLanes];  // arms
  double vrx[kLanes], vry[kLanes], vrz[kLanes], vn_now[kLanes], spin_n[kLanes];
  // Model outputs.
  double fx[kLanes], fy[kLanes], fz[kLanes];
  double e_damp[kLanes], e_slip[kLanes], e_el[kLanes];
  double k1[kLanes];  // one-step stiffness k + c/dt (wall lanes only)
  // Torques (TorqueKernel): arm_a x F and arm_b x F.
  double tax[kLanes], tay[kLanes], taz[kLanes], tbx[kLanes], tby[kLanes], tbz[kLanes];
};

// Normal, overlap, contact point arms, relative velocities (half step and predicted), spin.
void ContactGeometryKernel(PairBlock& b, int lanes);
// The same geometry in single precision (SPEC §6's float-vs-double knob, GeometryPrecision):
// the inputs rounded to float after the double differences that make them relative (the
// separation, and the second sphere's centre relative to each body's), the outputs widened
// back. Not bit-identical to the double kernel: its error is what the speed-accuracy study
// charts (pair_kernel_test.cc bounds it per lane).
void ContactGeometryKernelFloat(PairBlock& b, int lanes);

// Which geometry kernel the pair loop runs (Simulation::set_geometry_precision).
enum class GeometryPrecision : unsigned char { kDouble = 0, kFloat = 1 };
// What the lanes of a block are: sphere-sphere pairs (R* from both radii) or sphere-wall
// contacts (R* = the sphere's radius, ar; the one-step stiffness k1 computed for the servos).
enum class LaneKind : unsigned char { kSpherePairs = 0, kWalls = 1 };
// The model's law on each lane (contact_law.h): reads n, delta, the velocities, tan_phi and
// the history (c, fn, ft*), writes f*, fn, ft*, the energies (and k1 for walls). One overload
// per law: a new model's law is one more line here and in pair_kernel.cc.
void LawKernel(const LinearLaw& law, PairBlock& b, int lanes, double dt, LaneKind kind);
void LawKernel(const HertzLaw& law, PairBlock& b, int lanes, double dt, LaneKind kind);
void TorqueKernel(PairBlock& b, int lanes);

}  // namespace triax::dem

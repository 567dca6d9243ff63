// Sample generation and isotropic compaction in a box of six walls (SPEC §3 steps 1-2).
//
// Walls are numbered 2a (the low wall of axis a, normal +e_a) and 2a+1 (the high wall,
// normal -e_a). The box is the space between the wall planes.
//
// Servo (stiffness-based, like YADE's TriaxialStressController): each wall moves with the
// velocity that would cancel its force error through its own contacts' one-step response,
// v = gain * (F_target - F) / (K_wall dt), capped at max_wall_speed; a wall without contacts
// moves at the cap. The springs of the sample are in series with the wall's contacts, so
// this under-corrects (never overshoots) for gain <= 1. The compaction loop is Compactor
// (compaction.h).
//
// Thread safety: functions on a Simulation the caller owns.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <stop_token>
#include <vector>

#include "core/status.h"
#include "dem/simulation.h"
#include "triax/v1/triax.pb.h"

namespace triax::protocol {

// Side lengths [m] of the sample's box (dem/boundary.h): sim.box().Lengths().
inline Vec3 BoxLengths(const dem::Simulation& sim) { return sim.box().Lengths(); }
// Mean normal stress [Pa] on the two faces of each axis: sim.box().Stresses().
inline Vec3 WallStresses(const dem::Simulation& sim) { return sim.box().Stresses(); }

struct CloudSpec {
  int n = 1000;                     // clumps, >= 1
  double bounding_fraction = 0.25;  // solid fraction of the bounding spheres in the cube
  uint64_t seed = 1;
  // Mixed sizes: clump i is the template scaled by scales[i] (ClumpTemplate::Scaled), one
  // template per distinct value. Empty: every clump the template itself (and the placement is
  // bit for bit what it was before mixed sizes existed).
  std::vector<double> scales;
};

// The scale factors of n clumps drawn from a SizeSpec (triax.proto), from their own Rng
// stream seeded by `seed` (the cloud's positions keep theirs). Empty for one size. Continuous
// distributions are drawn in 64 log-spaced classes between the smallest and the largest
// (templates per class, not per clump; a class is 1.7 % wide at size ratio 3).
// REQUIRES: the spec validated (job_spec.cc).
std::vector<double> DrawScales(const v1::SizeSpec& size, int n, uint64_t seed);

// The default cloud density for n clumps (compaction.bounding_fraction unset): 0.3 at the
// study's N = 7,500 and above (issue 11), and below it a cloud as dense inside the box its
// centres can reach (side - 2 r_b, where the walls let them be; 0.342 at N = 7,500). A small
// box is mostly wall layer, so 0.3 over the whole box would be more than random sequential
// addition can place (it jams near 0.38): N = 1,000 gets 0.2662, N = 300 0.237, N = 100 0.2043.
// Rounded down to 1e-4.
double DefaultCloudFraction(int64_t n);

// A loose cloud: centres drawn uniformly in a cube (bounding spheres never overlap),
// orientations uniformly random, at rest, with six walls on the cube's faces. The bodies
// are added in cell order of their positions (better memory locality in the force loop).
// Returns InvalidArgument naming n or bounding_fraction, ResourceExhausted when the
// rejection sampler cannot place every clump, Cancelled when `stop` is requested (polled
// every 1,024 draws and bodies, so within a millisecond; ~1 s to generate 200,000 clumps).
Result<std::unique_ptr<dem::Simulation>> GenerateCloud(const dem::ClumpTemplate& t,
                                                       const dem::Material& material,
                                                       const dem::EngineOptions& options,
                                                       const CloudSpec& spec,
                                                       std::stop_token stop = {});

// A compaction outside a job (`triax lab bench`'s packings, tests): the damped servo (the job's
// with compaction.servo_memory 0, its default before 2026-12-20), run by the same Compactor
// (compaction.h) as the triaxial runner.
struct CompactionSpec {
  double pressure_pa = 100e3;         // target P_c [Pa], > 0
  double friction_deg = 0.01;         // phi_comp [deg]
  double gain = 0.5;                  // servo gain, dimensionless, (0, 1]
  double max_wall_speed_m_s = 0.5;    // cap on each wall's speed [m/s]
  double pressure_tolerance = 0.005;  // |P_w/P_c - 1| < this
  double unbalanced_max = 1e-2;       // u_F < this
  int64_t max_steps = 5'000'000;
};

struct CompactionResult {
  int64_t steps = 0;
  double pressure_pa = 0.0;  // mean wall pressure at the end
  double unbalanced = 0.0;
  double solid_fraction = 0.0;  // N V_clp / V_box
};

// Compacts until the stop rule holds at two consecutive checks (Compactor, compaction.h).
// `progress` (may be empty) is called at every check. Returns Aborted (engine failure), or
// DeadlineExceeded after max_steps or when the servo stalls (the message says which).
Result<CompactionResult> CompactIsotropic(
    dem::Simulation& sim, const CompactionSpec& spec,
    const std::function<void(const CompactionResult&)>& progress = {});

}  // namespace triax::protocol

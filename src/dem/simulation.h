// Simulation: the DEM engine for rigid clumps between plane walls (SPEC §1, §2, §6).
//
// It is the composition of the engine's pieces, each owning its data (ARCHITECTURE.md):
//   - ParticleData (particle_data.h): bodies, member spheres, per-body material draws (SoA);
//   - NeighborList (neighbor_list.h): candidate pairs within the skin, the rebuild rule and
//     the contact histories carried across rebuilds;
//   - a contact model (contact_model.h), chosen by Material::contact_model;
//   - PairForce (pair_force.h), the force compute: the one pair loop over sphere pairs and
//     sphere-wall pairs, running the model's law, with its per-thread buffers and reduction;
//   - the walls, and the BoxBoundary (boundary.h) view the protocol talks to;
//   - the integrator (integrator.h), velocity Verlet.
// It advances them with Step(). It knows nothing of jobs, storage or networking; a protocol
// drives it (moves walls, switches friction, samples diagnostics between steps).
//
// Hot loop, per step:
//   1. first half of velocity Verlet (integrator.h), walls moved by their imposed velocity;
//   2. neighbour lists rebuilt only when the rebuild rule says so; histories carried over;
//   3. contact forces (PairForce): sphere-sphere pairs of different clumps and sphere-wall
//      pairs through the model's law, accumulated per thread into private per-body buffers,
//      then summed in thread order;
//   4. second half of velocity Verlet with the new forces.
// No allocation in steps 1, 3, 4; step 2 reuses its buffers.
//
// Determinism: for a fixed seed, bodies and thread count, results are bit-identical. The
// pair lists do not depend on the thread count; only the order of the force sums does.
// A checkpoint holds the whole state, so a run continued from it is bit-identical too.
//
// Failures (SPEC §6) are data: Step() stops at the first failing step and returns Aborted,
// with failure() giving the reason. The engine checks per step, never per contact:
// non-finite state, an overlap beyond the smaller radius, a sphere through a wall, energy
// growing without work input.
//
// Thread safety: not thread-safe; one thread drives a Simulation (it forks its own team of
// `threads` members, core/thread_team.h, for its loops). RequestStop() alone may be called
// from another thread.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <variant>
#include <vector>

#include "core/math.h"
#include "core/rng.h"
#include "core/status.h"
#include "core/thread_team.h"
#include "dem/boundary.h"
#include "dem/clump_template.h"
#include "dem/contact_model.h"
#include "dem/material.h"
#include "dem/neighbor_list.h"
#include "dem/pair_force.h"
#include "dem/pair_kernel.h"
#include "dem/particle_data.h"
#include "dem/time_step.h"
#include "dem/walls.h"

namespace triax::dem {

struct EngineOptions {
  // Worker threads for the force and integration loops, >= 1. Results are bit-identical for
  // a fixed count; another count differs by rounding only.
  int threads = 1;
  // Neighbour-list skin as a multiple of the smallest sphere radius, > 0. A larger skin means
  // fewer rebuilds but more candidate pairs per step; 0.3 was fastest in `triax lab bench`.
  double skin_factor = 0.3;
  // dt = time_step_factor * critical step (time_step.h), in (0, 10]. The critical step is a
  // one-contact bound, and a clump in a dense packing has ~15 sphere contacts (modes up to
  // ~4x faster). 0.1 keeps the RMS energy error of a colliding gas of clumps near 6e-4
  // (0.2: 1.4e-3; energy_test.cc) and gives dt ~ 5e-6 s for the study's material. A factor
  // above 1 is refused by Initialize() unless allow_supercritical_dt (stability studies).
  double time_step_factor = 0.1;
  bool allow_supercritical_dt = false;
  // Seed of the per-body material draws.
  uint64_t seed = 1;
};

enum class EngineFailure {
  kNone = 0,
  kNonFinite = 1,         // NaN or Inf in positions, velocities or forces
  kExcessiveOverlap = 2,  // a sphere-sphere overlap beyond the smaller radius
  kThroughWall = 3,       // a sphere centre behind a wall plane
  kEnergyGrowth = 4,      // energy grew beyond the work put in: unstable time step
  kTimeStepTooLarge = 5,  // time_step_factor > 1 without allow_supercritical_dt
};
const char* EngineFailureName(EngineFailure f);

// Contact counts per SPEC §4: a contact is a pair of bodies (particle-particle or
// particle-wall) with at least one touching sphere pair.
struct ContactStats {
  int64_t particle_contacts = 0;       // particle-particle body pairs in contact
  int64_t wall_contacts = 0;           // particle-wall body pairs in contact
  int64_t sphere_contacts = 0;         // touching sphere pairs (both kinds)
  int64_t rattlers = 0;                // particles with 0 or 1 contacts
  double z = 0.0;                      // 2 particle_contacts / N
  double z_m = 0.0;                    // the same among non-rattlers: 2 C_m / (N - rattlers)
  double mean_contact_force_n = 0.0;   // mean |force| over touching sphere pairs [N]
  std::vector<int> contacts_per_body;  // contacts of each body (tag order), walls included
};

// One touching contact, counted as Contacts() counts them (centres closer than the radii
// sum, or a sphere centre closer to a wall than its radius): sphere `a` and either sphere
// `b` (of another clump) or wall `b` (with_wall). For snapshots (force chains).
struct TouchingContact {
  int32_t a = 0;
  int32_t b = 0;
  bool with_wall = false;
  double normal_force_n = 0.0;  // normal force magnitude at the last force evaluation [N]
};

struct EnergyBalance {
  double kinetic_j = 0.0;       // translational + rotational
  double elastic_j = 0.0;       // stored in the contact springs
  double damping_j = 0.0;       // dissipated by the dashpots since start
  double slip_j = 0.0;          // dissipated by Coulomb slip since start
  double wall_work_j = 0.0;     // work done by the walls on the particles since start
  double initial_j = 0.0;       // kinetic + elastic at Initialize()
  double gravity_work_j = 0.0;  // work done by gravity on the particles since start
  // (kinetic + elastic + damping + slip) - (initial + wall_work + gravity_work): zero for
  // exact integration.
  double Error() const {
    return kinetic_j + elastic_j + damping_j + slip_j - initial_j - wall_work_j - gravity_work_j;
  }
};

class Simulation {
 public:
  Simulation(Material material, EngineOptions options);
  ~Simulation();
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  // ---- Scene set-up (before Initialize) ----
  // Returns the template id.
  int AddTemplate(ClumpTemplate t);
  // Adds a clump of template `template_id` with its centre of mass at `position_m`,
  // orientation q (body -> world), velocity [m/s] and angular velocity [rad/s].
  // Returns the body's tag (its index; bodies are never reordered).
  int AddBody(int template_id, const Vec3& position_m, const Quat& orientation,
              const Vec3& velocity_m_s = Vec3::Zero(),
              const Vec3& angular_velocity_rad_s = Vec3::Zero());
  int AddWall(const Wall& wall);
  // Adds six walls bounding [lo, hi] (normals inwards, faces in the order x-lo, x-hi, y-lo,
  // ...) and makes them the box the protocol talks to (box()). Returns the first wall index.
  int AddBox(const Vec3& lo_m, const Vec3& hi_m);

  // Draws the per-body material, computes the time step and the first forces.
  // Returns InvalidArgument for a bad material or options (field named), FailedPrecondition
  // with failure() == kTimeStepTooLarge for a factor above 1 without the override.
  Status Initialize();

  // Advances n steps. Returns OK, Cancelled if RequestStop() was called (the state is that of
  // a completed step), or Aborted with failure() set. REQUIRES: Initialize() succeeded.
  Status Step(int64_t n = 1);
  void RequestStop() { stop_requested_.store(true, std::memory_order_relaxed); }

  // ---- Control between steps ----
  Wall& wall(int i) { return walls_[i]; }
  const Wall& wall(int i) const { return walls_[i]; }
  int num_walls() const { return static_cast<int>(walls_.size()); }
  // The box added by AddBox (box().valid() is false without one).
  BoxBoundary& box() { return box_; }
  const BoxBoundary& box() const { return box_; }
  // Sets every particle's particle-particle friction angle [deg] (compaction under phi_comp);
  // RestoreDrawnFriction() goes back to the per-body draws (shear). Existing tangential forces
  // are capped at the next step.
  void SetParticleFriction(double friction_deg);
  void RestoreDrawnFriction();
  // Overwrite a body's velocity [m/s] or angular velocity [rad/s] (tests, calibration).
  // Forces are not recomputed; the kinetic energy change is booked as work put in, so the
  // energy balance (and its blow-up check) stays true.
  void SetVelocity(int body, const Vec3& v);
  void SetAngularVelocity(int body, const Vec3& w);
  // A uniform body force per unit mass on every particle [m/s^2] (gravity), zero by default
  // (and then no arithmetic is added: results are bit-identical to a build without it). The
  // weight m g joins each body's net force after the contact forces are summed; its work
  // (m g . v dt per step, exact for the drift) is booked in EnergyBalance::gravity_work_j.
  // Stored in the checkpoint (setup section, version 3). Any time; takes effect at the next
  // force evaluation.
  void set_gravity(const Vec3& g_m_s2) { gravity_ = g_m_s2; }
  const Vec3& gravity() const { return gravity_; }

  // Rebuilds the neighbour lists now (histories kept). For benchmarks: a static packing
  // never triggers a rebuild, so its cost and scratch memory would not show otherwise.
  void RebuildNeighborListsNow() { RebuildNeighbors(); }

  // ---- State ----
  int num_bodies() const { return pd_.num_bodies(); }
  int num_spheres() const { return pd_.num_spheres(); }
  const Vec3& position(int b) const { return pd_.pos[b]; }
  const Quat& orientation(int b) const { return pd_.ori[b]; }
  const Vec3& velocity(int b) const { return pd_.vel[b]; }
  const Vec3& angular_velocity(int b) const { return pd_.angvel[b]; }
  const Vec3& angular_momentum(int b) const { return pd_.angmom[b]; }
  const Vec3& force(int b) const { return pd_.force[b]; }
  const Vec3& torque(int b) const { return pd_.torque[b]; }
  double mass(int b) const { return pd_.mass[b]; }
  const ClumpTemplate& body_template(int b) const { return pd_.templates[pd_.tmpl[b]]; }
  Vec3 sphere_position(int s) const { return Vec3(pd_.sph[s].x, pd_.sph[s].y, pd_.sph[s].z); }
  double sphere_radius(int s) const { return pd_.sph[s].r; }
  int sphere_body(int s) const { return pd_.sph_body[s]; }
  double particle_friction_deg(int b) const;  // drawn value
  double particle_restitution(int b) const { return pd_.en_pp[b]; }
  double wall_restitution(int b) const { return pd_.en_pw[b]; }
  const ParticleData& particles() const { return pd_; }
  const NeighborList& neighbors() const { return nl_; }
  // The Hertz-Mindlin model's parameters (E*, G*), or null under another model.
  const HertzMindlin* hertz_model() const { return std::get_if<HertzMindlin>(&model_); }

  double dt() const { return ts_.dt_s; }
  const TimeStepInfo& time_step() const { return ts_; }
  double time_s() const { return time_; }
  int64_t step_count() const { return step_; }
  EngineFailure failure() const { return failure_; }
  const std::string& failure_message() const { return failure_message_; }
  const Material& material() const { return material_; }
  const EngineOptions& options() const { return options_; }
  Rng& rng() { return rng_; }

  // ---- Diagnostics (any step; O(contacts)) ----
  ContactStats Contacts() const;
  // Every touching contact: sphere pairs in (a, b) order, then sphere-wall pairs.
  std::vector<TouchingContact> TouchingContacts() const;
  EnergyBalance Energy() const;
  double KineticEnergy() const;
  // SPEC §3: mean over particles of |net force| / mean |force| over touching sphere pairs.
  // 0 when there is no contact. Under gravity the net force includes the weight.
  double UnbalancedForce() const;
  // Love-Weber: sum over every touching contact of -(f (x) l), f the force on a particle and
  // l its arm from that particle's centre of mass to the contact point (both particles of a
  // sphere pair, the particle alone at a wall), symmetrised [N m]. Divided by the volume it
  // is the mean stress in the particles, compression positive (the sign of the wall
  // stresses): at static equilibrium without body forces it equals the boundary's stress.
  // From the forces of the last evaluation at the current positions. O(contacts).
  Mat3 ContactStressSum() const;
  int64_t neighbor_rebuilds() const { return nl_.rebuilds(); }
  int64_t candidate_pairs() const { return nl_.num_candidates(); }
  // The near list (neighbor_list.h): a pure speed setting, results do not depend on it. Not
  // in the checkpoint (a restored simulation has the default, 0.1).
  // SPEC §6's float-vs-double knob: the touching pairs' contact geometry in single precision
  // (pair_kernel.h, ContactGeometryKernelFloat); forces, histories and sums stay double.
  // Stored in the checkpoint (setup section, version 2). Default kDouble.
  void set_geometry_precision(GeometryPrecision p) { geometry_precision_ = p; }
  GeometryPrecision geometry_precision() const { return geometry_precision_; }
  void set_near_fraction(double fraction) { nl_.set_near_fraction(fraction); }
  double near_fraction() const { return nl_.near_fraction(); }
  int64_t near_pairs() const { return nl_.num_near(); }
  int64_t near_rebuilds() const { return nl_.near_rebuilds(); }
  // Seconds spent since Initialize in: neighbour search, forces, integration.
  std::array<double, 3> phase_seconds() const { return phase_s_; }
  // Bytes held by the engine's arrays (capacity), for the bench's bytes-per-sphere figure.
  size_t MemoryBytes() const;

  // ---- Checkpoints (snapshot.cc) ----
  // Writes the whole state to `path` (atomically: a temporary file renamed over it).
  // Returns Unavailable/DataLoss with the path's error on I/O failure.
  Status SaveCheckpoint(const std::string& path) const;
  // Rebuilds a Simulation from a checkpoint. `threads` > 0 overrides the saved count.
  // Returns DataLoss for a corrupt, truncated or foreign file, naming what is wrong.
  static Result<std::unique_ptr<Simulation>> LoadCheckpoint(const std::string& path,
                                                            int threads = 0);
  // The checkpoint as bytes / from bytes (what the file holds).
  std::string SerializeState() const;
  static Result<std::unique_ptr<Simulation>> DeserializeState(const std::string& bytes,
                                                              int threads = 0);

 private:
  // The integrator's per-member results of a step (the force compute keeps its own).
  struct MemberScratch {
    double max_disp2 = 0, max_near2 = 0;
    double gravity_power_w = 0;  // sum of m g . v over the member's bodies (first half-step)
    bool finite = true;
  };

  void SetUpThreads();  // the team and the per-member buffers
  void SetUpModel();    // model_ from material_
  void RebuildNeighbors();
  // Forces at the current state (PairForce); dt [s] is the history increment (0: none, first
  // evaluation). reduce = false leaves the members' force buffers unsummed (Step sums them in
  // its second-half pass); the energies and overlap checks are booked from its totals.
  void ComputeForces(double dt, bool reduce = true);
  // Adds the weight m g of bodies [b_begin, b_end) to their net force (a no-op without
  // gravity), after the contact forces are summed.
  void AddWeights(int64_t b_begin, int64_t b_end);
  bool has_gravity() const {
    return gravity_.x() != 0.0 || gravity_.y() != 0.0 || gravity_.z() != 0.0;
  }
  // The history of a contact entering the neighbour list (serial, from the rebuild's merge).
  ContactHistory NewContact(int32_t sphere, int32_t other, bool wall);
  Status CheckHealth();
  Status Fail(EngineFailure f, std::string message);
  int Threads() const { return options_.threads; }

  Material material_;
  EngineOptions options_;
  Rng rng_;
  bool initialized_ = false;

  ParticleData pd_;
  NeighborList nl_;
  ContactModel model_;
  PairForce forces_;
  double r_min_ = 0.0, r_max_ = 0.0;
  std::vector<Wall> walls_;
  BoxBoundary box_;
  int box_first_wall_ = -1;

  std::unique_ptr<ThreadTeam> team_;
  std::vector<MemberScratch> scratch_;  // one per team member
  TimeStepInfo ts_;
  double time_ = 0.0;
  int64_t step_ = 0;
  EnergyBalance energy_;
  double max_overlap_ratio_ = 0.0;
  GeometryPrecision geometry_precision_ = GeometryPrecision::kDouble;
  Vec3 gravity_ = Vec3::Zero();  // [m/s^2]
  bool through_wall_ = false;
  EngineFailure failure_ = EngineFailure::kNone;
  std::string failure_message_;
  std::atomic<bool> stop_requested_{false};
  std::array<double, 3> phase_s_{0, 0, 0};

  friend class SnapshotCodec;
};

}  // namespace triax::dem

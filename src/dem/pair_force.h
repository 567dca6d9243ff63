// PairForce: the contact forces of a step — the engine's force compute (HOOMD's ForceCompute,
// LIGGGHTS' pair style). It owns the pair loop, its blocks (pair_kernel.h), the per-thread
// force buffers and their reduction, and reports the energies and wall sums of the last
// evaluation. It reads the particles (ParticleData) and the neighbour list's loop view, and
// runs the model's law (contact_model.h); it knows nothing of the integrator or the protocol.
//
// One loop for every model and both kinds of contact: sphere-sphere pairs from the near list
// and sphere-wall pairs, each gathered in blocks of 16 touching contacts, computed by the
// model's vectorized law, scattered in contact order. The law is the model's alone; the loop
// does not know which law it runs.
//
// Determinism: each team member takes a fixed contiguous share of the candidates
// (NeighborList::NearShare) and sums into its own buffers (member 0 straight into
// ParticleData's force and torque), added in member order by Reduce: bit-identical for a
// fixed thread count.
//
// Thread safety: Compute forks the given team; one thread drives it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "core/math.h"
#include "core/thread_team.h"
#include "dem/contact_model.h"
#include "dem/neighbor_list.h"
#include "dem/pair_kernel.h"
#include "dem/particle_data.h"
#include "dem/walls.h"

namespace triax::dem {

// What the last evaluation added up over all contacts.
struct ForceTotals {
  double e_damp_j = 0.0;           // dashpot work this step
  double e_slip_j = 0.0;           // slip work this step
  double e_elastic_j = 0.0;        // elastic energy stored now
  double wall_power_w = 0.0;       // sum of F . v_wall over wall contacts
  double max_overlap_ratio = 0.0;  // largest overlap / smaller radius
  bool through_wall = false;       // a sphere centre behind a wall plane
};

class PairForce {
 public:
  // Buffers for a team of `threads` members, `bodies` bodies and `walls` walls.
  void SetUp(int threads, int bodies, int walls);

  // The forces at the current state, dt [s] the history increment (0: none, the first
  // evaluation). Writes every body's force and torque (member 0's share straight into
  // pd.force / pd.torque; with reduce = false the other members' buffers are left for Reduce,
  // which Simulation::Step calls in its second-half pass), each wall's force, stiffness and
  // contact count, and totals(). REQUIRES: nl.near_valid(), SetUp for this team and scene.
  void Compute(const ContactModel& model, ParticleData& pd, NeighborList& nl,
               std::vector<Wall>& walls, ThreadTeam& team, double dt, GeometryPrecision precision,
               bool reduce);
  // Adds the members' buffers of bodies [b_begin, b_end) into pd's, in member order.
  void Reduce(ParticleData& pd, int64_t b_begin, int64_t b_end) const;

  const ForceTotals& totals() const { return totals_; }
  size_t MemoryBytes() const;

 private:
  struct Member {
    std::vector<Vec3> force, torque;  // empty for member 0
    std::vector<Vec3> wall_force;
    std::vector<double> wall_stiffness;
    std::vector<int> wall_contacts;
    ForceTotals totals;
    std::shared_ptr<PairBlock> block;  // the loop's SoA scratch
  };
  template <typename M>
  void ComputeWith(const M& model, ParticleData& pd, NeighborList& nl, std::vector<Wall>& walls,
                   ThreadTeam& team, double dt, GeometryPrecision precision);

  std::vector<Member> members_;
  ForceTotals totals_;
};

}  // namespace triax::dem

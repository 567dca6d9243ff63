// NeighborList: candidate sphere-sphere pairs (of different bodies) and sphere-wall pairs
// within the skin, with the contact histories carried across rebuilds.
//
// Build: a cell grid over the spheres' bounding box (cells no smaller than 2 r_max + skin,
// capped at a few cells per sphere), each thread searching a contiguous range of spheres;
// pairs sorted by (a, b) and (sphere, wall), so the list does not depend on the thread count.
// A pair already in the old list keeps its history; a new one gets the history the contact
// model's NewContact() gives it (serially, in list order: the models' damping memo).
// Rebuild rule: when a sphere moved more than half the skin since the last build, or a
// sphere and a wall together more than the skin.
//
// Storage is split hot/cold: the topology (16 bytes a pair) that every step reads, and the
// history (ContactHistory, 40 bytes) that touching pairs need.
// Its checkpoint section is "neighbors" (snapshot.cc).
//
// Thread safety: Build() forks the given team; otherwise plain data owned by Simulation.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "core/thread_team.h"
#include "dem/contact_model.h"
#include "dem/particle_data.h"
#include "dem/walls.h"

namespace triax::dem {

struct SpherePair {  // a candidate sphere-sphere pair, a < b
  int32_t a, b;      // sphere indices
  int32_t body_a, body_b;
};
struct WallPair {  // a candidate sphere-wall pair
  int32_t sphere, wall, body, pad;
};

class NeighborList {
 public:
  // The history of a pair entering the list: (sphere a, sphere b or wall, is a wall pair).
  using NewContactFn = std::function<ContactHistory(int32_t, int32_t, bool)>;

  void set_skin(double skin_m) { skin_ = skin_m; }
  double skin() const { return skin_; }

  // Reference positions for the rebuild rule (sized by Reset).
  void Reset(const ParticleData& pd, const std::vector<Wall>& walls);
  bool NeedsRebuild(double max_disp2, const std::vector<Wall>& walls) const;
  void Build(const ParticleData& pd, const std::vector<Wall>& walls, double r_max, ThreadTeam& team,
             const NewContactFn& new_contact);

  const std::vector<Vec3>& sphere_ref() const { return sph_ref_; }

  std::vector<SpherePair> pairs;
  std::vector<ContactHistory> history;
  std::vector<WallPair> wall_pairs;
  std::vector<ContactHistory> wall_history;

  int64_t rebuilds() const { return rebuilds_; }
  size_t MemoryBytes() const;

 private:
  friend class SnapshotCodec;
  double skin_ = 0.0;
  int64_t rebuilds_ = 0;
  std::vector<Vec3> sph_ref_;     // sphere centres at the last build
  std::vector<double> wall_ref_;  // wall offsets along their normals at the last build
  // Scratch, kept between builds.
  std::vector<SpherePair> old_pairs_;
  std::vector<ContactHistory> old_history_;
  std::vector<WallPair> old_wall_pairs_;
  std::vector<ContactHistory> old_wall_history_;
  std::vector<int32_t> cell_start_, cell_items_, sph_cell_;
  std::vector<std::vector<SpherePair>> thread_pairs_;
  std::vector<std::vector<WallPair>> thread_wall_pairs_;
  std::vector<std::vector<int64_t>> thread_new_;
};

}  // namespace triax::dem

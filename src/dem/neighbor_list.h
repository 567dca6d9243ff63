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
//
// The near list: a list within the list. About half the candidates within the skin are apart
// at any step, and reading their spheres and histories (and mispredicting the branch that
// skips them) was a third of the pair loop. `near` holds, in increasing order, the indices of
// the candidates closer than near_skin (0.1 of the skin by default) to touching at its last build;
// the pair loop visits only those. A candidate left out is apart by at least near_skin, so it
// cannot touch before some sphere has moved near_skin / 2 since that build (the rule
// NearNeedsRebuild applies, with a margin, to the displacements UpdateSpheres measures against
// near_ref); its history is cleared when it is left out, as the pair loop would clear it. The
// near list is rebuilt from the candidates (one pass, no grid) at every Build() and whenever
// the rule says, so it is derived state: not in the checkpoint, rebuilt after a restore. The
// touching pairs are the same and are visited in the same order, so results are bit-identical
// with and without it (tests/dem/neighbor_test.cc, NearListChangesNothingButTheWork).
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

  // The near list (above). fraction of the skin in (0, 1]; 1 keeps every candidate (the loop
  // then visits the whole list, as before the near list existed).
  void set_near_fraction(double fraction) {
    near_fraction_ = fraction;
    near_valid_ = false;
  }
  double near_fraction() const { return near_fraction_; }
  bool near_valid() const { return near_valid_; }
  // max_near_disp2: the largest squared sphere displacement since the near build (near_ref).
  bool NearNeedsRebuild(double max_near_disp2) const;
  void BuildNear(const ParticleData& pd, ThreadTeam& team);
  const std::vector<Vec3>& near_ref() const { return near_ref_; }
  int64_t near_rebuilds() const { return near_rebuilds_; }

  // What the pair loop (pair_force.h) reads and updates: the near pairs in near order
  // (read-only) with their histories, and the wall pairs with theirs. The histories are the
  // loop's to update for the step; nobody else writes them. REQUIRES: near_valid().
  struct LoopView {
    const SpherePair* pairs;
    ContactHistory* history;
    const WallPair* wall_pairs;
    ContactHistory* wall_history;
    int64_t num_wall_pairs;
  };
  LoopView loop_view() {
    return {near_pairs_.data(), near_history_.data(), wall_pairs_.data(), wall_history_.data(),
            static_cast<int64_t>(wall_pairs_.size())};
  }
  // A member's share of the near entries: the near entries whose candidate index lies in the
  // member's contiguous share of the whole candidate list, so that each member sums the same
  // pairs in the same order with or without the near list (and at any near width).
  void NearShare(int member, int threads, int64_t& k_begin, int64_t& k_end) const;

  int64_t num_candidates() const { return static_cast<int64_t>(pairs_.size()); }
  int64_t num_near() const { return static_cast<int64_t>(near_.size()); }
  int64_t num_wall_pairs() const { return static_cast<int64_t>(wall_pairs_.size()); }

  // Calls f(pair, history) for each candidate that may hold a force, in increasing pair
  // index: the near entries while near_valid(), otherwise all (the others are apart and their
  // forces zero, so sums over touching pairs come out the same either way).
  template <typename F>
  void ForEachPair(F&& f) const {
    if (near_valid_) {
      for (size_t k = 0; k < near_.size(); ++k) f(near_pairs_[k], near_history_[k]);
    } else {
      for (size_t i = 0; i < pairs_.size(); ++i) f(pairs_[i], history_[i]);
    }
  }
  // Calls f(wall pair, history) for every sphere-wall candidate, in list order.
  template <typename F>
  void ForEachWallPair(F&& f) const {
    for (size_t i = 0; i < wall_pairs_.size(); ++i) f(wall_pairs_[i], wall_history_[i]);
  }
  // Every candidate's history, current (the checkpoint's copy).
  std::vector<ContactHistory> CurrentHistory() const;
  const std::vector<SpherePair>& pairs() const { return pairs_; }

  int64_t rebuilds() const { return rebuilds_; }
  size_t MemoryBytes() const;

 private:
  friend class SnapshotCodec;
  // The candidates, sorted by (a, b), and their histories. Who holds a history when: while
  // near_valid(), the near pairs' histories live in near_history_ and history_ is stale for
  // them (the other candidates are apart: their forces are zero in history_). Build and
  // BuildNear store near_history_ back first (StoreNear); readers outside go through
  // ForEachPair, CurrentHistory or loop_view, which the privacy of these arrays enforces.
  std::vector<SpherePair> pairs_;
  std::vector<ContactHistory> history_;
  std::vector<WallPair> wall_pairs_;
  std::vector<ContactHistory> wall_history_;
  std::vector<int32_t> near_;  // indices into pairs_, increasing (valid when near_valid())
  // Copies of pairs_[near_[k]] and of their histories, in near order, for the pair loop to
  // read in sequence (+11 % on the bench against reading through near_[k]).
  std::vector<SpherePair> near_pairs_;
  std::vector<ContactHistory> near_history_;
  double skin_ = 0.0;
  int64_t rebuilds_ = 0;
  std::vector<Vec3> sph_ref_;     // sphere centres at the last build
  std::vector<double> wall_ref_;  // wall offsets along their normals at the last build
  double near_fraction_ = 0.1;
  bool near_valid_ = false;
  int64_t near_rebuilds_ = 0;
  std::vector<Vec3> near_ref_;  // sphere centres at the last near build
  std::vector<std::vector<int32_t>> thread_near_;
  void StoreNear();                                        // near_history_ back into history_
  void ScatterNear(std::vector<ContactHistory>& h) const;  // near_history_ into h, if valid
  // Scratch, kept between builds (sized by FitTo in neighbor_list.cc: 1/16 headroom).
  std::vector<SpherePair> old_pairs_;
  std::vector<ContactHistory> old_history_;
  std::vector<WallPair> old_wall_pairs_;
  std::vector<ContactHistory> old_wall_history_;
  std::vector<int32_t> cell_start_, cell_items_, sph_cell_;
  std::vector<SphereWorld> cell_sph_;  // the spheres in cell_items_ order
  std::vector<std::vector<SpherePair>> thread_pairs_;
  std::vector<std::vector<WallPair>> thread_wall_pairs_;
  std::vector<std::vector<int64_t>> thread_new_;
};

}  // namespace triax::dem

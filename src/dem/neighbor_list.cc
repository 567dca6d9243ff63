#include "dem/neighbor_list.h"

#include <algorithm>
#include <cmath>

namespace triax::dem {
namespace {

bool PairLess(const SpherePair& x, const SpherePair& y) {
  return x.a < y.a || (x.a == y.a && x.b < y.b);
}
bool WallPairLess(const WallPair& x, const WallPair& y) {
  return x.sphere < y.sphere || (x.sphere == y.sphere && x.wall < y.wall);
}

// Copies `src` into dst[offset...] and gives each pair the history of the same pair in the old
// (sorted) list, or marks it new (history left for the caller) in `fresh`.
template <typename Pair, typename Less>
void CarryOver(const std::vector<Pair>& src, size_t offset, const std::vector<Pair>& old_pairs,
               const std::vector<ContactHistory>& old_hist, std::vector<Pair>& dst,
               std::vector<ContactHistory>& hist, std::vector<int64_t>& fresh, Less less) {
  fresh.clear();
  if (src.empty()) return;
  size_t j = static_cast<size_t>(
      std::lower_bound(old_pairs.begin(), old_pairs.end(), src.front(), less) - old_pairs.begin());
  for (size_t i = 0; i < src.size(); ++i) {
    const Pair& p = src[i];
    dst[offset + i] = p;
    while (j < old_pairs.size() && less(old_pairs[j], p)) ++j;
    if (j < old_pairs.size() && !less(p, old_pairs[j])) {
      hist[offset + i] = old_hist[j];
    } else {
      fresh.push_back(static_cast<int64_t>(offset + i));
    }
  }
}

// Sizes v to n, its old contents dropped (every caller rewrites all n entries). Grown with
// 1/16 headroom and shrunk when it holds more than 1/4 slack, not resize's doubling, so that
// the lists' memory follows their size through a compaction (1 KB per sphere is a target).
template <typename T>
void FitTo(std::vector<T>& v, size_t n) {
  if (v.capacity() < n || v.capacity() > n + n / 4) {
    std::vector<T>().swap(v);
    v.reserve(n + n / 16);
  }
  v.resize(n);
}

}  // namespace

void NeighborList::Reset(const ParticleData& pd, const std::vector<Wall>& walls) {
  sph_ref_.resize(pd.num_spheres());
  for (int s = 0; s < pd.num_spheres(); ++s)
    sph_ref_[s] = Vec3(pd.sph[s].x, pd.sph[s].y, pd.sph[s].z);
  wall_ref_.resize(walls.size());
  for (size_t w = 0; w < walls.size(); ++w) wall_ref_[w] = walls[w].point_m.dot(walls[w].normal);
}

bool NeighborList::NeedsRebuild(double max_disp2, const std::vector<Wall>& walls) const {
  const double d = std::sqrt(max_disp2);
  if (2.0 * d > skin_) return true;
  double wall_disp = 0.0;
  for (size_t w = 0; w < walls.size(); ++w)
    wall_disp = std::max(wall_disp, std::abs(walls[w].point_m.dot(walls[w].normal) - wall_ref_[w]));
  return d + wall_disp > skin_;
}

void NeighborList::Build(const ParticleData& pd, const std::vector<Wall>& walls, double r_max,
                         ThreadTeam& team, const NewContactFn& new_contact) {
  ++rebuilds_;
  const int ns = pd.num_spheres();
  const std::vector<SphereWorld>& sph = pd.sph;
  const int threads = team.size();
  thread_pairs_.resize(threads);
  thread_wall_pairs_.resize(threads);
  thread_new_.resize(threads);

  // Cell grid over the spheres' bounding box; cells no smaller than the largest cut-off.
  Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
  for (const SphereWorld& s : sph) {
    lo = lo.cwiseMin(Vec3(s.x, s.y, s.z));
    hi = hi.cwiseMax(Vec3(s.x, s.y, s.z));
  }
  double h = 2.0 * r_max + skin_;
  const Vec3 ext = (hi - lo).cwiseMax(Vec3::Constant(h));
  // Cap the number of cells (a loose cloud in a large box) at a few per sphere.
  const double max_cells = std::max(64.0, 4.0 * ns);
  while ((std::floor(ext.x() / h) * std::floor(ext.y() / h) * std::floor(ext.z() / h)) > max_cells)
    h *= 1.25;
  const int nx = std::max(1, static_cast<int>(ext.x() / h));
  const int ny = std::max(1, static_cast<int>(ext.y() / h));
  const int nz = std::max(1, static_cast<int>(ext.z() / h));
  const Vec3 inv_cell(nx / ext.x(), ny / ext.y(), nz / ext.z());
  const int ncells = nx * ny * nz;
  cell_start_.assign(ncells + 1, 0);
  sph_cell_.resize(ns);
  auto cell_coord = [&](double v, double l, double inv, int nmax) {
    return std::clamp(static_cast<int>((v - l) * inv), 0, nmax - 1);
  };
  for (int s = 0; s < ns; ++s) {
    const int cx = cell_coord(sph[s].x, lo.x(), inv_cell.x(), nx);
    const int cy = cell_coord(sph[s].y, lo.y(), inv_cell.y(), ny);
    const int cz = cell_coord(sph[s].z, lo.z(), inv_cell.z(), nz);
    sph_cell_[s] = (cz * ny + cy) * nx + cx;
    ++cell_start_[sph_cell_[s] + 1];
  }
  for (int c = 0; c < ncells; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_items_.resize(ns);
  cell_sph_.resize(ns);
  {
    std::vector<int32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
    for (int s = 0; s < ns; ++s) {
      const int32_t k = fill[sph_cell_[s]]++;
      cell_items_[k] = s;  // increasing within each cell
      cell_sph_[k] = sph[s];
    }
  }

  old_pairs_.swap(pairs_);
  StoreNear();
  near_valid_ = false;
  old_history_.swap(history_);
  old_wall_pairs_.swap(wall_pairs_);
  old_wall_history_.swap(wall_history_);
  const double skin = skin_;
  const int nw = static_cast<int>(walls.size());
  // 1. Search, each member over its range of spheres: sphere pairs and wall pairs. Raw
  // pointers by value: the pushes would otherwise make the compiler reload the members'.
  const int32_t* const body_of = pd.sph_body.data();
  const int32_t* const cstart = cell_start_.data();
  const int32_t* const items = cell_items_.data();
  const SphereWorld* const csph = cell_sph_.data();
  const int32_t* const scell = sph_cell_.data();
  const SphereWorld* const sp = sph.data();
  team.Run([&, body_of, cstart, items, csph, scell, sp](int member) {
    std::vector<SpherePair>& out = thread_pairs_[member];
    std::vector<WallPair>& wout = thread_wall_pairs_[member];
    out.clear();
    wout.clear();
    int32_t local[512];
    int64_t a_begin = 0, a_end = 0;
    ThreadTeam::Range(ns, member, threads, a_begin, a_end);
    for (int a = static_cast<int>(a_begin); a < a_end; ++a) {
      const SphereWorld sa = sp[a];
      const int body_a = body_of[a];
      const int c = scell[a];
      const int cx = c % nx, cy = (c / nx) % ny, cz = c / (nx * ny);
      int nlocal = 0;
      for (int z = std::max(0, cz - 1); z <= std::min(nz - 1, cz + 1); ++z)
        for (int y = std::max(0, cy - 1); y <= std::min(ny - 1, cy + 1); ++y)
          for (int x = std::max(0, cx - 1); x <= std::min(nx - 1, cx + 1); ++x) {
            const int cc = (z * ny + y) * nx + x;
            // A cell's items are in increasing sphere order: start past a (pairs a < b), and
            // read the spheres from their cell-ordered copy (contiguous).
            const int k_end = cstart[cc + 1];
            const int k0 =
                static_cast<int>(std::upper_bound(items + cstart[cc], items + k_end, a) - items);
            for (int k = k0; k < k_end; ++k) {
              const SphereWorld& sb = csph[k];
              const double dx = sa.x - sb.x, dy = sa.y - sb.y, dz = sa.z - sb.z;
              const double cut = sa.r + sb.r + skin;
              const int b = items[k];
              if (dx * dx + dy * dy + dz * dz < cut * cut && body_of[b] != body_a) {
                if (nlocal == 512) {  // flush (never seen: ~10 candidates a sphere)
                  std::sort(local, local + nlocal);
                  for (int i = 0; i < nlocal; ++i)
                    out.push_back({a, local[i], body_a, body_of[local[i]]});
                  nlocal = 0;
                }
                local[nlocal++] = b;
              }
            }
          }
      std::sort(local, local + nlocal);
      for (int i = 0; i < nlocal; ++i) out.push_back({a, local[i], body_a, body_of[local[i]]});
      const Vec3 xa(sa.x, sa.y, sa.z);
      for (int w = 0; w < nw; ++w)
        if (walls[w].Distance(xa) < sa.r + skin) wout.push_back({a, w, body_a, 0});
    }
    // A flushed sphere's pairs may be out of order: restore (a, b) order within the range.
    if (!std::is_sorted(out.begin(), out.end(), PairLess))
      std::sort(out.begin(), out.end(), PairLess);
  });
  // 2. Concatenate in member order and carry the histories over, in parallel.
  std::vector<size_t> off(threads + 1, 0), woff(threads + 1, 0);
  for (int t = 0; t < threads; ++t) {
    off[t + 1] = off[t] + thread_pairs_[t].size();
    woff[t + 1] = woff[t] + thread_wall_pairs_[t].size();
  }
  FitTo(pairs_, off[threads]);
  FitTo(history_, off[threads]);
  FitTo(wall_pairs_, woff[threads]);
  FitTo(wall_history_, woff[threads]);
  std::vector<std::vector<int64_t>> wall_new(threads);
  team.Run([&](int member) {
    CarryOver(thread_pairs_[member], off[member], old_pairs_, old_history_, pairs_, history_,
              thread_new_[member], PairLess);
    CarryOver(thread_wall_pairs_[member], woff[member], old_wall_pairs_, old_wall_history_,
              wall_pairs_, wall_history_, wall_new[member], WallPairLess);
  });
  // 3. New contacts, serially in list order (the model's damping memo).
  for (int t = 0; t < threads; ++t)
    for (int64_t i : thread_new_[t]) history_[i] = new_contact(pairs_[i].a, pairs_[i].b, false);
  for (int t = 0; t < threads; ++t)
    for (int64_t i : wall_new[t])
      wall_history_[i] = new_contact(wall_pairs_[i].sphere, wall_pairs_[i].wall, true);

  // The old lists stay allocated for the next build (~56 bytes a candidate, 200 bytes a sphere
  // in a dense packing): released and allocated afresh, a rebuild took 22.4 ms against 20.0
  // (bench, 1 thread, 7,500 clumps; 681 against 883 bytes a sphere, both inside 1 KB).
  for (int s = 0; s < ns; ++s) sph_ref_[s] = Vec3(sph[s].x, sph[s].y, sph[s].z);
  for (int w = 0; w < nw; ++w) wall_ref_[w] = walls[w].point_m.dot(walls[w].normal);
  BuildNear(pd, team);
}

bool NeighborList::NearNeedsRebuild(double max_near_disp2) const {
  if (!near_valid_) return true;
  if (near_fraction_ >= 1.0) return false;  // every candidate is in it
  // A left-out pair was apart by near_skin; two spheres that each moved d close it by <= 2 d.
  // The margin (0.98) keeps rounding in the distances away from the boundary.
  const double near_skin = near_fraction_ * skin_;
  return 2.0 * std::sqrt(max_near_disp2) > 0.98 * near_skin;
}

void NeighborList::ScatterNear(std::vector<ContactHistory>& h) const {
  if (!near_valid_) return;
  for (size_t k = 0; k < near_.size(); ++k) h[near_[k]] = near_history_[k];
}

void NeighborList::StoreNear() { ScatterNear(history_); }

std::vector<ContactHistory> NeighborList::CurrentHistory() const {
  std::vector<ContactHistory> h = history_;
  ScatterNear(h);
  return h;
}

void NeighborList::BuildNear(const ParticleData& pd, ThreadTeam& team) {
  ++near_rebuilds_;
  StoreNear();
  const int ns = pd.num_spheres();
  const SphereWorld* sph = pd.sph.data();
  near_ref_.resize(ns);
  const int threads = team.size();
  thread_near_.resize(threads);
  const int64_t np = static_cast<int64_t>(pairs_.size());
  const double near_skin = near_fraction_ * skin_;
  const bool all = near_fraction_ >= 1.0;
  team.Run([&](int member) {
    int64_t s_begin = 0, s_end = 0;
    ThreadTeam::Range(ns, member, threads, s_begin, s_end);
    for (int64_t s = s_begin; s < s_end; ++s) near_ref_[s] = Vec3(sph[s].x, sph[s].y, sph[s].z);
    int64_t p_begin = 0, p_end = 0;
    ThreadTeam::Range(np, member, threads, p_begin, p_end);
    std::vector<int32_t>& out = thread_near_[member];
    out.clear();
    for (int64_t i = p_begin; i < p_end; ++i) {
      const SpherePair& p = pairs_[i];
      const SphereWorld& a = sph[p.a];
      const SphereWorld& b = sph[p.b];
      const double dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
      const double cut = a.r + b.r + near_skin;
      if (all || (dx * dx + dy * dy) + dz * dz < cut * cut) {
        out.push_back(static_cast<int32_t>(i));
      } else {
        history_[i].ClearForces();  // apart: what the pair loop would do this step
      }
    }
  });
  size_t total = 0;
  for (const auto& v : thread_near_) total += v.size();
  FitTo(near_, total);
  FitTo(near_pairs_, total);
  FitTo(near_history_, total);
  size_t off = 0;
  for (const auto& v : thread_near_) {
    std::copy(v.begin(), v.end(), near_.begin() + static_cast<std::ptrdiff_t>(off));
    off += v.size();
  }
  team.Run([&](int member) {
    int64_t k_begin = 0, k_end = 0;
    ThreadTeam::Range(static_cast<int64_t>(total), member, threads, k_begin, k_end);
    for (int64_t k = k_begin; k < k_end; ++k) {
      near_pairs_[k] = pairs_[near_[k]];
      near_history_[k] = history_[near_[k]];
    }
  });
  near_valid_ = true;
}

void NeighborList::NearShare(int member, int threads, int64_t& k_begin, int64_t& k_end) const {
  int64_t p_begin = 0, p_end = 0;
  ThreadTeam::Range(static_cast<int64_t>(pairs_.size()), member, threads, p_begin, p_end);
  k_begin = std::lower_bound(near_.begin(), near_.end(), p_begin) - near_.begin();
  k_end = std::lower_bound(near_.begin(), near_.end(), p_end) - near_.begin();
}

size_t NeighborList::MemoryBytes() const {
  auto cap = [](const auto& v) { return v.capacity() * sizeof(v[0]); };
  size_t bytes = cap(pairs_) + cap(history_) + cap(wall_pairs_) + cap(wall_history_) +
                 cap(old_pairs_) + cap(old_history_) + cap(old_wall_pairs_) +
                 cap(old_wall_history_) + cap(cell_start_) + cap(cell_items_) + cap(cell_sph_) +
                 cap(sph_cell_) + cap(sph_ref_) + cap(wall_ref_) + cap(near_) + cap(near_ref_) +
                 cap(near_pairs_) + cap(near_history_);
  for (const auto& v : thread_pairs_) bytes += cap(v);
  for (const auto& v : thread_near_) bytes += cap(v);
  for (const auto& v : thread_wall_pairs_) bytes += cap(v);
  return bytes;
}

}  // namespace triax::dem

#include "dem/snapshot.h"

#include <fmt/format.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <type_traits>

#include "dem/simulation.h"

namespace triax::dem {

uint64_t Fnv1a64(const std::string& bytes, size_t begin, size_t end) {
  uint64_t h = 0xcbf29ce484222325ULL;
  for (size_t i = begin; i < end; ++i) {
    h ^= static_cast<unsigned char>(bytes[i]);
    h *= 0x100000001b3ULL;
  }
  return h;
}

namespace {

class Writer {
 public:
  template <typename T>
  void Pod(const T& v) {
    // T is plain data: scalars, enums, Eigen fixed-size arrays, structs of them.
    out_.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  template <typename T>
  void Vec(const std::vector<T>& v) {
    Pod<uint64_t>(v.size());
    if (!v.empty()) out_.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
  void Str(const std::string& s) {
    Pod<uint64_t>(s.size());
    out_.append(s);
  }
  std::string& bytes() { return out_; }

 private:
  std::string out_;
};

class Reader {
 public:
  Reader(const std::string& b, size_t begin, size_t end) : b_(b), pos_(begin), end_(end) {}
  template <typename T>
  bool Pod(T& v) {
    if (end_ - pos_ < sizeof(T)) return Bad();
    std::memcpy(static_cast<void*>(&v), b_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return true;
  }
  template <typename T>
  bool Vec(std::vector<T>& v) {
    uint64_t n = 0;
    if (!Pod(n) || n > (end_ - pos_) / sizeof(T)) return Bad();
    v.resize(n);
    if (n) std::memcpy(static_cast<void*>(v.data()), b_.data() + pos_, n * sizeof(T));
    pos_ += n * sizeof(T);
    return true;
  }
  bool Str(std::string& s) {
    uint64_t n = 0;
    if (!Pod(n) || n > end_ - pos_) return Bad();
    s.assign(b_.data() + pos_, n);
    pos_ += n;
    return true;
  }
  bool ok() const { return ok_; }
  bool at_end() const { return pos_ == end_; }

 private:
  bool Bad() {
    ok_ = false;
    return false;
  }
  const std::string& b_;
  size_t pos_, end_;
  bool ok_ = true;
};

}  // namespace

// Friend of Simulation and ClumpTemplate: the one place that knows their fields' order.
class SnapshotCodec {
 public:
  static std::string Encode(const Simulation& s) {
    Writer w;
    w.Pod(s.options_);
    w.Pod(s.material_);
    w.Pod<uint64_t>(s.templates_.size());
    for (const ClumpTemplate& t : s.templates_) {
      w.Str(t.name_);
      w.Pod(t.density_);
      w.Pod(t.volume_);
      w.Pod(t.com_input_);
      w.Pod(t.inertia_input_);
      w.Pod(t.principal_moments_);
      w.Pod(t.principal_axes_);
      w.Vec(t.body_spheres_);
      w.Pod(t.bounding_radius_);
    }
    w.Pod(s.rng_.state());
    w.Vec(s.tmpl_);
    w.Vec(s.pos_);
    w.Vec(s.vel_);
    w.Vec(s.angmom_);
    w.Vec(s.force_);
    w.Vec(s.torque_);
    w.Vec(s.ori_);
    w.Vec(s.phi_pp_drawn_deg_);
    w.Vec(s.tan_phi_pp_);
    w.Vec(s.tan_phi_pw_);
    w.Vec(s.en_pp_);
    w.Vec(s.en_pw_);
    w.Vec(s.sph_ref_);
    w.Vec(s.walls_);
    w.Vec(s.wall_ref_);
    w.Vec(s.pairs_);
    w.Vec(s.wpairs_);
    w.Pod(s.ts_);
    w.Pod(s.xi_pp_max_);
    w.Pod(s.time_);
    w.Pod(s.step_);
    w.Pod(s.rebuilds_);
    w.Pod(s.energy_);
    w.Pod(s.r_min_);
    w.Pod(s.r_max_);
    w.Pod(s.skin_);
    return std::move(w.bytes());
  }

  static Result<std::unique_ptr<Simulation>> Decode(const std::string& b, size_t begin, size_t end,
                                                    int threads) {
    Reader r(b, begin, end);
    EngineOptions options;
    Material material;
    r.Pod(options);
    r.Pod(material);
    if (threads > 0) options.threads = threads;
    auto sim = std::make_unique<Simulation>(material, options);
    uint64_t nt = 0;
    r.Pod(nt);
    if (!r.ok() || nt > 1024) return Status::DataLoss("checkpoint: bad template count");
    for (uint64_t i = 0; i < nt && r.ok(); ++i) {
      ClumpTemplate t;
      r.Str(t.name_);
      r.Pod(t.density_);
      r.Pod(t.volume_);
      r.Pod(t.com_input_);
      r.Pod(t.inertia_input_);
      r.Pod(t.principal_moments_);
      r.Pod(t.principal_axes_);
      r.Vec(t.body_spheres_);
      r.Pod(t.bounding_radius_);
      sim->templates_.push_back(std::move(t));
    }
    std::array<uint64_t, 4> rng_state{};
    r.Pod(rng_state);
    std::vector<int32_t> tmpl;
    std::vector<Vec3> pos, vel, angmom, force, torque;
    std::vector<Quat> ori;
    r.Vec(tmpl);
    r.Vec(pos);
    r.Vec(vel);
    r.Vec(angmom);
    r.Vec(force);
    r.Vec(torque);
    r.Vec(ori);
    if (!r.ok()) return Status::DataLoss("checkpoint: truncated body arrays");
    const size_t n = tmpl.size();
    if (pos.size() != n || vel.size() != n || angmom.size() != n || force.size() != n ||
        torque.size() != n || ori.size() != n)
      return Status::DataLoss("checkpoint: body arrays of different lengths");
    for (size_t i = 0; i < n; ++i) {
      if (tmpl[i] < 0 || static_cast<uint64_t>(tmpl[i]) >= nt)
        return Status::DataLoss(
            fmt::format("checkpoint: body {} has unknown template {}", i, tmpl[i]));
      sim->AddBody(tmpl[i], pos[i], ori[i], vel[i]);
    }
    Simulation& s = *sim;
    // AddBody normalised the orientation and derived L from omega: restore the exact words.
    s.ori_ = ori;
    s.angmom_ = angmom;
    s.force_ = force;
    s.torque_ = torque;
    r.Vec(s.phi_pp_drawn_deg_);
    r.Vec(s.tan_phi_pp_);
    r.Vec(s.tan_phi_pw_);
    r.Vec(s.en_pp_);
    r.Vec(s.en_pw_);
    r.Vec(s.sph_ref_);
    r.Vec(s.walls_);
    r.Vec(s.wall_ref_);
    r.Vec(s.pairs_);
    r.Vec(s.wpairs_);
    r.Pod(s.ts_);
    r.Pod(s.xi_pp_max_);
    r.Pod(s.time_);
    r.Pod(s.step_);
    r.Pod(s.rebuilds_);
    r.Pod(s.energy_);
    r.Pod(s.r_min_);
    r.Pod(s.r_max_);
    r.Pod(s.skin_);
    if (!r.ok() || !r.at_end())
      return Status::DataLoss("checkpoint: truncated or oversized payload");
    if (s.phi_pp_drawn_deg_.size() != n || s.tan_phi_pp_.size() != n || s.en_pp_.size() != n ||
        s.en_pw_.size() != n || s.tan_phi_pw_.size() != n ||
        s.sph_ref_.size() != s.sph_body_.size() || s.wall_ref_.size() != s.walls_.size())
      return Status::DataLoss("checkpoint: inconsistent array lengths");
    const int32_t ns = static_cast<int32_t>(s.sph_body_.size());
    for (const auto& p : s.pairs_)
      if (p.a < 0 || p.a >= ns || p.b < 0 || p.b >= ns || p.body_a != s.sph_body_[p.a] ||
          p.body_b != s.sph_body_[p.b])
        return Status::DataLoss("checkpoint: a sphere pair refers to unknown spheres");
    for (const auto& p : s.wpairs_)
      if (p.sphere < 0 || p.sphere >= ns || p.wall < 0 ||
          p.wall >= static_cast<int32_t>(s.walls_.size()) || p.body != s.sph_body_[p.sphere])
        return Status::DataLoss("checkpoint: a wall pair refers to unknown spheres or walls");
    s.rng_.set_state(rng_state);
    // Derived state, recomputed by the same code as in a live run.
    const int nb = static_cast<int>(n);
    s.SetUpThreads();
    for (int i = 0; i < nb; ++i) s.UpdateOmega(i);
    double unused = 0.0;
    s.UpdateSpheres(0, nb, unused);
    s.initialized_ = true;
    return sim;
  }
};

std::string Simulation::SerializeState() const {
  std::string payload = SnapshotCodec::Encode(*this);
  std::string out(kCheckpointMagic, 8);
  auto put = [&out](const auto& v) { out.append(reinterpret_cast<const char*>(&v), sizeof(v)); };
  put(kCheckpointVersion);
  put(uint32_t{0x01020304});
  put(static_cast<uint64_t>(payload.size()));
  out += payload;
  put(Fnv1a64(payload, 0, payload.size()));
  return out;
}

Result<std::unique_ptr<Simulation>> Simulation::DeserializeState(const std::string& b,
                                                                 int threads) {
  if (b.size() < 32 || std::memcmp(b.data(), kCheckpointMagic, 8) != 0)
    return Status::DataLoss("checkpoint: not a triax checkpoint (bad magic)");
  uint32_t version = 0, bom = 0;
  uint64_t len = 0, hash = 0;
  std::memcpy(&version, b.data() + 8, 4);
  std::memcpy(&bom, b.data() + 12, 4);
  std::memcpy(&len, b.data() + 16, 8);
  if (version != kCheckpointVersion)
    return Status::DataLoss(
        fmt::format("checkpoint: format version {} is not supported (expected {})", version,
                    kCheckpointVersion));
  if (bom != 0x01020304) return Status::DataLoss("checkpoint: written with another byte order");
  if (len != b.size() - 32) return Status::DataLoss("checkpoint: truncated (length mismatch)");
  std::memcpy(&hash, b.data() + 24 + len, 8);
  if (hash != Fnv1a64(b, 24, 24 + len))
    return Status::DataLoss("checkpoint: corrupt (hash mismatch)");
  return SnapshotCodec::Decode(b, 24, 24 + len, threads);
}

Status Simulation::SaveCheckpoint(const std::string& path) const {
  const std::string bytes = SerializeState();
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) return Status::Unavailable(fmt::format("checkpoint: cannot open {} for writing", tmp));
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    f.flush();
    if (!f) return Status::Unavailable(fmt::format("checkpoint: write to {} failed", tmp));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    return Status::Unavailable(fmt::format("checkpoint: cannot rename {} to {}", tmp, path));
  return Status::Ok();
}

Result<std::unique_ptr<Simulation>> Simulation::LoadCheckpoint(const std::string& path,
                                                               int threads) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return Status::NotFound(fmt::format("checkpoint: cannot open {}", path));
  std::stringstream ss;
  ss << f.rdbuf();
  return DeserializeState(ss.str(), threads);
}

}  // namespace triax::dem

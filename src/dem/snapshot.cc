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

// Sections of the payload, in this order, each "tag (u32), version (u32), length (u64),
// bytes", one per piece of the engine that owns the data (simulation.h). A section whose tag,
// version or length does not match is refused by name.
enum SectionTag : uint32_t {
  kSecSetup = 0x50545553,      // "SUTP": EngineOptions, Material
  kSecTemplates = 0x504d4554,  // "TEMP": clump templates with their computed properties
  kSecBodies = 0x59444f42,     // "BODY": ParticleData (state and per-body draws)
  kSecWalls = 0x4c4c4157,      // "WALL": the walls and the box
  kSecNeighbors = 0x5253424e,  // "NBRS": NeighborList (pairs, histories, reference positions)
  kSecClock = 0x4b4c4343,      // "CCLK": time step, time, step, energy accounts, Rng
};
// Setup version 2 (2026-12-21) adds the geometry precision after the material, version 3
// (2026-12-24) gravity after it; 1 and 2 are still read (double precision; no gravity).
// Clock version 2 (2026-12-24) adds gravity's work after the Rng state; 1 is still read (none).
constexpr uint32_t kSetupVersion = 3, kTemplatesVersion = 1, kBodiesVersion = 1, kWallsVersion = 1,
                   kNeighborsVersion = 1, kClockVersion = 2;

// The energy accounts as clock version 1 stored them (EnergyBalance before gravity_work_j).
struct EnergyBalanceV1 {
  double kinetic_j, elastic_j, damping_j, slip_j, wall_work_j, initial_j;
};
EnergyBalanceV1 ToV1(const EnergyBalance& e) {
  return {e.kinetic_j, e.elastic_j, e.damping_j, e.slip_j, e.wall_work_j, e.initial_j};
}

std::string SectionName(uint32_t tag) {
  std::string s(4, ' ');
  std::memcpy(s.data(), &tag, 4);
  return s;
}

// Friend of Simulation, NeighborList and ClumpTemplate: the one place that knows their
// fields' order.
class SnapshotCodec {
 public:
  static std::string Encode(const Simulation& s) {
    Writer out;
    auto section = [&out](uint32_t tag, uint32_t version, const std::string& bytes) {
      out.Pod(tag);
      out.Pod(version);
      out.Str(bytes);
    };
    {
      Writer w;
      w.Pod(s.options_);
      w.Pod(s.material_);
      w.Pod(static_cast<uint8_t>(s.geometry_precision_));
      w.Pod(s.gravity_);
      section(kSecSetup, kSetupVersion, w.bytes());
    }
    {
      Writer w;
      w.Pod<uint64_t>(s.pd_.templates.size());
      for (const ClumpTemplate& t : s.pd_.templates) {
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
      section(kSecTemplates, kTemplatesVersion, w.bytes());
    }
    {
      const ParticleData& pd = s.pd_;
      Writer w;
      w.Vec(pd.tmpl);
      w.Vec(pd.pos);
      w.Vec(pd.vel);
      w.Vec(pd.angmom);
      w.Vec(pd.force);
      w.Vec(pd.torque);
      w.Vec(pd.ori);
      w.Vec(pd.phi_pp_drawn_deg);
      w.Vec(pd.tan_phi_pp);
      w.Vec(pd.tan_phi_pw);
      w.Vec(pd.en_pp);
      w.Vec(pd.en_pw);
      section(kSecBodies, kBodiesVersion, w.bytes());
    }
    {
      Writer w;
      w.Vec(s.walls_);
      w.Pod(s.box_first_wall_);
      section(kSecWalls, kWallsVersion, w.bytes());
    }
    {
      const NeighborList& nl = s.nl_;
      Writer w;
      w.Pod(nl.skin_);
      w.Pod(nl.rebuilds_);
      w.Vec(nl.sph_ref_);
      w.Vec(nl.wall_ref_);
      w.Vec(nl.pairs_);
      w.Vec(nl.CurrentHistory());
      w.Vec(nl.wall_pairs_);
      w.Vec(nl.wall_history_);
      section(kSecNeighbors, kNeighborsVersion, w.bytes());
    }
    {
      Writer w;
      w.Pod(s.ts_);
      w.Pod(s.time_);
      w.Pod(s.step_);
      w.Pod(ToV1(s.energy_));
      w.Pod(s.r_min_);
      w.Pod(s.r_max_);
      w.Pod(s.rng_.state());
      w.Pod(s.energy_.gravity_work_j);
      section(kSecClock, kClockVersion, w.bytes());
    }
    return std::move(out.bytes());
  }

  static Result<std::unique_ptr<Simulation>> Decode(const std::string& b, size_t begin, size_t end,
                                                    int threads) {
    Reader outer(b, begin, end);
    std::string sec[6];
    uint32_t setup_version = kSetupVersion, clock_version = kClockVersion;
    const uint32_t tags[6] = {kSecSetup, kSecTemplates, kSecBodies,
                              kSecWalls, kSecNeighbors, kSecClock};
    const uint32_t versions[6] = {kSetupVersion, kTemplatesVersion, kBodiesVersion,
                                  kWallsVersion, kNeighborsVersion, kClockVersion};
    for (int i = 0; i < 6; ++i) {
      uint32_t tag = 0, version = 0;
      if (!outer.Pod(tag) || !outer.Pod(version) || !outer.Str(sec[i]))
        return Status::DataLoss(
            fmt::format("checkpoint: section {} is truncated", SectionName(tags[i])));
      if (tag != tags[i])
        return Status::DataLoss(fmt::format("checkpoint: expected section {}, found {}",
                                            SectionName(tags[i]), SectionName(tag)));
      if (i == 0 && (version == 1 || version == 2)) {
        setup_version = version;
      } else if (i == 5 && version == 1) {
        clock_version = 1;
      } else if (version != versions[i]) {
        return Status::DataLoss(
            fmt::format("checkpoint: section {} has version {} (this build reads {})",
                        SectionName(tag), version, versions[i]));
      }
    }
    if (!outer.at_end()) return Status::DataLoss("checkpoint: bytes after the last section");

    EngineOptions options;
    Material material;
    uint8_t precision = 0;        // version 1: double
    Vec3 gravity = Vec3::Zero();  // versions 1 and 2: none
    {
      Reader r(sec[0], 0, sec[0].size());
      r.Pod(options);
      r.Pod(material);
      if (setup_version >= 2) {
        r.Pod(precision);
        if (precision > static_cast<uint8_t>(GeometryPrecision::kFloat))
          return Status::DataLoss("checkpoint: unknown geometry precision");
      }
      if (setup_version >= 3) {
        r.Pod(gravity);
        if (!gravity.allFinite()) return Status::DataLoss("checkpoint: gravity is not finite");
      }
      if (!r.ok() || !r.at_end()) return Status::DataLoss("checkpoint: bad SUTP section");
    }
    if (threads > 0) options.threads = threads;
    auto sim = std::make_unique<Simulation>(material, options);
    Simulation& s = *sim;
    s.geometry_precision_ = static_cast<GeometryPrecision>(precision);
    s.gravity_ = gravity;
    uint64_t nt = 0;
    {
      Reader r(sec[1], 0, sec[1].size());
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
        s.pd_.templates.push_back(std::move(t));
      }
      if (!r.ok() || !r.at_end()) return Status::DataLoss("checkpoint: bad TEMP section");
    }
    size_t n = 0;
    {
      Reader r(sec[2], 0, sec[2].size());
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
      n = tmpl.size();
      if (pos.size() != n || vel.size() != n || angmom.size() != n || force.size() != n ||
          torque.size() != n || ori.size() != n)
        return Status::DataLoss("checkpoint: body arrays of different lengths");
      for (size_t i = 0; i < n; ++i) {
        if (tmpl[i] < 0 || static_cast<uint64_t>(tmpl[i]) >= nt)
          return Status::DataLoss(
              fmt::format("checkpoint: body {} has unknown template {}", i, tmpl[i]));
        s.AddBody(tmpl[i], pos[i], ori[i], vel[i]);
      }
      ParticleData& pd = s.pd_;
      // AddBody normalised the orientation and derived L from omega: restore the exact words.
      pd.ori = ori;
      pd.angmom = angmom;
      pd.force = force;
      pd.torque = torque;
      r.Vec(pd.phi_pp_drawn_deg);
      r.Vec(pd.tan_phi_pp);
      r.Vec(pd.tan_phi_pw);
      r.Vec(pd.en_pp);
      r.Vec(pd.en_pw);
      if (!r.ok() || !r.at_end()) return Status::DataLoss("checkpoint: bad BODY section");
      if (pd.phi_pp_drawn_deg.size() != n || pd.tan_phi_pp.size() != n || pd.en_pp.size() != n ||
          pd.en_pw.size() != n || pd.tan_phi_pw.size() != n)
        return Status::DataLoss("checkpoint: inconsistent per-body array lengths");
    }
    {
      Reader r(sec[3], 0, sec[3].size());
      r.Vec(s.walls_);
      r.Pod(s.box_first_wall_);
      if (!r.ok() || !r.at_end()) return Status::DataLoss("checkpoint: bad WALL section");
      if (s.box_first_wall_ >= 0) {
        if (s.box_first_wall_ + 6 > static_cast<int>(s.walls_.size()))
          return Status::DataLoss("checkpoint: the box refers to unknown walls");
        s.box_ = BoxBoundary(&s.walls_, s.box_first_wall_);
      }
    }
    const int32_t ns = static_cast<int32_t>(s.pd_.sph_body.size());
    {
      NeighborList& nl = s.nl_;
      Reader r(sec[4], 0, sec[4].size());
      nl.near_valid_ = false;  // derived state: rebuilt on the next step
      r.Pod(nl.skin_);
      r.Pod(nl.rebuilds_);
      r.Vec(nl.sph_ref_);
      r.Vec(nl.wall_ref_);
      r.Vec(nl.pairs_);
      r.Vec(nl.history_);
      r.Vec(nl.wall_pairs_);
      r.Vec(nl.wall_history_);
      if (!r.ok() || !r.at_end()) return Status::DataLoss("checkpoint: bad NBRS section");
      if (nl.sph_ref_.size() != static_cast<size_t>(ns) || nl.wall_ref_.size() != s.walls_.size() ||
          nl.history_.size() != nl.pairs_.size() ||
          nl.wall_history_.size() != nl.wall_pairs_.size())
        return Status::DataLoss("checkpoint: inconsistent neighbour array lengths");
      for (const auto& p : nl.pairs_)
        if (p.a < 0 || p.a >= ns || p.b < 0 || p.b >= ns || p.body_a != s.pd_.sph_body[p.a] ||
            p.body_b != s.pd_.sph_body[p.b])
          return Status::DataLoss("checkpoint: a sphere pair refers to unknown spheres");
      for (const auto& p : nl.wall_pairs_)
        if (p.sphere < 0 || p.sphere >= ns || p.wall < 0 ||
            p.wall >= static_cast<int32_t>(s.walls_.size()) || p.body != s.pd_.sph_body[p.sphere])
          return Status::DataLoss("checkpoint: a wall pair refers to unknown spheres or walls");
    }
    std::array<uint64_t, 4> rng_state{};
    {
      Reader r(sec[5], 0, sec[5].size());
      r.Pod(s.ts_);
      r.Pod(s.time_);
      r.Pod(s.step_);
      EnergyBalanceV1 e{};
      r.Pod(e);
      s.energy_.kinetic_j = e.kinetic_j;
      s.energy_.elastic_j = e.elastic_j;
      s.energy_.damping_j = e.damping_j;
      s.energy_.slip_j = e.slip_j;
      s.energy_.wall_work_j = e.wall_work_j;
      s.energy_.initial_j = e.initial_j;
      r.Pod(s.r_min_);
      r.Pod(s.r_max_);
      r.Pod(rng_state);
      if (clock_version >= 2) r.Pod(s.energy_.gravity_work_j);
      if (!r.ok() || !r.at_end()) return Status::DataLoss("checkpoint: bad CCLK section");
    }
    s.rng_.set_state(rng_state);
    // Derived state, recomputed by the same code as in a live run.
    const int nb = static_cast<int>(n);
    s.SetUpModel();
    s.SetUpThreads();
    for (int i = 0; i < nb; ++i) s.pd_.UpdateOmega(i);
    double unused = 0.0;
    s.pd_.UpdateSpheres(0, nb, s.nl_.sph_ref_, unused);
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

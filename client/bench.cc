// `triax lab bench`: steps per second of a dense packing, like `yade --performance`.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "client/lab.h"
#include "dem/simulation.h"
#include "triax/v1/json.h"
#include "triax/v1/lab.pb.h"
#include "triaxial/sample.h"

namespace triax::client {
namespace {

std::string CacheDir(const std::string& given) {
  if (!given.empty()) return given;
  if (const char* x = std::getenv("XDG_CACHE_HOME")) return std::string(x) + "/triax";
  if (const char* h = std::getenv("HOME")) return std::string(h) + "/.cache/triax";
  return "/tmp/triax-cache";
}

// A dense packing: a loose cloud compacted to the pressure under phi_comp = 0.5 deg, then
// checkpointed, so a second run starts from the file.
Result<std::unique_ptr<dem::Simulation>> DensePacking(const LabBenchArgs& a) {
  const std::string dir = CacheDir(a.cache_dir);
  const std::string path =
      fmt::format("{}/bench-packing-n{}-p{:.0f}-dt{}{}-v4.ckpt", dir, a.clumps, a.pressure_pa,
                  dem::EngineOptions{}.time_step_factor, a.hertz_mindlin ? "-hertz" : "");
  if (std::filesystem::exists(path)) {
    auto sim = dem::Simulation::LoadCheckpoint(path, a.threads);
    if (sim.ok()) return sim;
    spdlog::warn("ignoring cached packing {}: {}", path, sim.status().message());
  }
  fmt::print(stderr, "building a packing of {} clumps at {} Pa (cached in {})...\n", a.clumps,
             a.pressure_pa, dir);
  dem::EngineOptions opt;
  opt.threads = a.threads;
  opt.skin_factor = a.skin_factor;
  protocol::CloudSpec cloud;
  cloud.n = a.clumps;
  dem::Material material;
  if (a.hertz_mindlin) material.contact_model = dem::ContactModelKind::kHertzMindlin;
  auto sim = protocol::GenerateCloud(dem::ClumpTemplate::Tetrahedral(), material, opt, cloud);
  if (!sim.ok()) return sim.status();
  TRIAX_RETURN_IF_ERROR((*sim)->Initialize());
  protocol::CompactionSpec cs;
  cs.pressure_pa = a.pressure_pa;
  cs.friction_deg = 0.5;
  auto r = protocol::CompactIsotropic(**sim, cs, [](const protocol::CompactionResult& p) {
    if (p.steps % 5000 == 0)
      fmt::print(stderr, "  step {:>8}  P_w {:10.1f} Pa  u_F {:.3e}  solid fraction {:.4f}\n",
                 p.steps, p.pressure_pa, p.unbalanced, p.solid_fraction);
  });
  if (!r.ok()) return r.status();
  (*sim)->RestoreDrawnFriction();
  std::filesystem::create_directories(dir);
  Status saved = (*sim)->SaveCheckpoint(path);
  if (!saved.ok()) spdlog::warn("could not cache the packing: {}", saved.message());
  return sim;
}

// The packing as a LIGGGHTS data file (atom_style hybrid granular molecular: one atom per
// member sphere, its clump as the molecule, so `fix rigid molecule` makes the clumps rigid)
// and an include file of `variable` lines: time step, skin, wall planes and the linear
// contact law at the mean of the drawn friction and restitution (LIGGGHTS takes one value per
// type pair; triax draws them per body). Damping is absolute (N s/m): the dashpot of a
// critically checked linear spring, c = 2 zeta sqrt(k m*), with triax's whole-clump m*
// (M/2 particle-particle, M particle-wall) and zeta from e_n by the classic
// zeta = -ln e / sqrt(pi^2 + ln^2 e) (triax solves the force-ended law; the two differ in
// e_n by < 2 %, which does not matter for speed). bench/liggghts_compare.sh reads both.
Status WriteLiggghts(const dem::Simulation& sim, double skin_factor, const std::string& prefix) {
  const std::string data_path = prefix + ".data", vars_path = prefix + ".vars";
  FILE* f = std::fopen(data_path.c_str(), "w");
  if (!f)
    return Status::InvalidArgument(fmt::format("--export-liggghts: cannot write {}", data_path));
  double r_min = 1e300, r_max = 0.0;
  for (int s = 0; s < sim.num_spheres(); ++s) {
    r_min = std::min(r_min, sim.sphere_radius(s));
    r_max = std::max(r_max, sim.sphere_radius(s));
  }
  std::fprintf(f, "LIGGGHTS data file from triax lab bench: %d clumps, %d spheres\n\n",
               sim.num_bodies(), sim.num_spheres());
  std::fprintf(f, "%d atoms\n2 atom types\n\n", sim.num_spheres());
  const char* names[3][2] = {{"xlo", "xhi"}, {"ylo", "yhi"}, {"zlo", "zhi"}};
  for (int ax = 0; ax < 3; ++ax)  // the walls inside the simulation box, 2 r_max of margin
    std::fprintf(f, "%.12g %.12g %s %s\n", sim.box().Position(ax, dem::Side::kLo) - 2 * r_max,
                 sim.box().Position(ax, dem::Side::kHi) + 2 * r_max, names[ax][0], names[ax][1]);
  // atom-ID atom-type x y z diameter density molecule-ID; each of the n spheres of a clump
  // carries 1/n of its mass, so a rigid body weighs what the triax clump weighs.
  std::fprintf(f, "\nAtoms\n\n");
  std::vector<int> members(sim.num_bodies(), 0);
  for (int s = 0; s < sim.num_spheres(); ++s) ++members[sim.sphere_body(s)];
  for (int s = 0; s < sim.num_spheres(); ++s) {
    const int b = sim.sphere_body(s);
    const double r = sim.sphere_radius(s);
    const double density = sim.mass(b) / members[b] / (4.0 / 3.0 * M_PI * r * r * r);
    const Vec3 x = sim.sphere_position(s);
    std::fprintf(f, "%d 1 %.12g %.12g %.12g %.12g %.9g %d\n", s + 1, x.x(), x.y(), x.z(), 2 * r,
                 density, b + 1);
  }
  std::fclose(f);

  FILE* v = std::fopen(vars_path.c_str(), "w");
  if (!v)
    return Status::InvalidArgument(fmt::format("--export-liggghts: cannot write {}", vars_path));
  const dem::Material& m = sim.material();
  auto zeta = [](double e) {
    const double l = std::log(e);
    return -l / std::sqrt(M_PI * M_PI + l * l);
  };
  const double mass = sim.mass(0);  // one clump template in the bench packing
  const auto& pp = m.particle_particle;
  const auto& pw = m.particle_wall;
  const double e_pp = 0.5 * (pp.restitution.lo + pp.restitution.hi);
  const double e_pw = 0.5 * (pw.restitution.lo + pw.restitution.hi);
  const double phi_pp = 0.5 * (pp.friction_deg.lo + pp.friction_deg.hi);
  const double phi_pw = 0.5 * (pw.friction_deg.lo + pw.friction_deg.hi);
  std::fprintf(v, "# triax lab bench packing: %d clumps, %d spheres (include before read_data)\n",
               sim.num_bodies(), sim.num_spheres());
  std::fprintf(v, "variable spheres equal %d\n", sim.num_spheres());
  std::fprintf(v, "variable dt equal %.9g\n", sim.dt());
  std::fprintf(v, "variable skin equal %.9g\n", skin_factor * r_min);
  std::fprintf(v, "variable kn equal %.9g\nvariable kt equal %.9g\n", pp.k_n_n_per_m,
               pp.kt_over_kn * pp.k_n_n_per_m);
  std::fprintf(v, "variable knw equal %.9g\nvariable ktw equal %.9g\n", pw.k_n_n_per_m,
               pw.kt_over_kn * pw.k_n_n_per_m);
  std::fprintf(v, "variable gn equal %.9g\nvariable gnw equal %.9g\n",
               2 * zeta(e_pp) * std::sqrt(pp.k_n_n_per_m * mass / 2),
               2 * zeta(e_pw) * std::sqrt(pw.k_n_n_per_m * mass));
  std::fprintf(v, "variable mu equal %.9g\nvariable muw equal %.9g\n",
               std::tan(phi_pp * M_PI / 180), std::tan(phi_pw * M_PI / 180));
  for (int ax = 0; ax < 3; ++ax)
    std::fprintf(v, "variable %s equal %.12g\nvariable %s equal %.12g\n", names[ax][0],
                 sim.box().Position(ax, dem::Side::kLo), names[ax][1],
                 sim.box().Position(ax, dem::Side::kHi));
  std::fclose(v);
  return Status::Ok();
}

}  // namespace

int RunLabBench(const LabBenchArgs& a) {
  if (a.clumps < 2 || a.threads < 1 || a.steps < 1) {
    spdlog::error("--clumps >= 2, --threads >= 1 and --steps >= 1 are required");
    return 2;
  }
  auto packed = DensePacking(a);
  if (!packed.ok()) {
    spdlog::error("{}", packed.status().ToString());
    return 1;
  }
  dem::Simulation& sim = **packed;
  if (!a.export_path.empty()) {
    // Text form for peers: "# box" then 3 lines lo hi per axis; "# spheres" then one line per
    // member sphere: clump_id x y z r [m]; then the material line.
    FILE* f = std::fopen(a.export_path.c_str(), "w");
    if (!f) {
      spdlog::error("--export: cannot write {}", a.export_path);
      return 2;
    }
    std::fprintf(f, "# triax packing: %d clumps, %d spheres, density %.6g kg/m3, dt %.9g s\n",
                 sim.num_bodies(), sim.num_spheres(), sim.body_template(0).density_kg_m3(),
                 sim.dt());
    std::fprintf(f, "# clump mass %.9g kg, principal inertia %.9g kg m2\n", sim.mass(0),
                 sim.body_template(0).principal_moments_kgm2().x());
    std::fprintf(f, "# box lo hi per axis [m]\n");
    for (int ax = 0; ax < 3; ++ax)
      std::fprintf(f, "%.12g %.12g\n", sim.box().Position(ax, dem::Side::kLo),
                   sim.box().Position(ax, dem::Side::kHi));
    std::fprintf(f, "# clump_id x y z r [m]\n");
    for (int s = 0; s < sim.num_spheres(); ++s) {
      const Vec3 x = sim.sphere_position(s);
      std::fprintf(f, "%d %.12g %.12g %.12g %.12g\n", sim.sphere_body(s), x.x(), x.y(), x.z(),
                   sim.sphere_radius(s));
    }
    std::fclose(f);
  }
  if (!a.export_liggghts.empty()) {
    if (Status s = WriteLiggghts(sim, a.skin_factor, a.export_liggghts); !s.ok()) {
      spdlog::error("{}", s.ToString());
      return 2;
    }
  }
  // Warm up: one neighbour build (timed on its own: a static packing never needs one, but a
  // shear rebuilds every few hundred steps) and a few steps; then time.
  if (a.near_fraction > 0.0) sim.set_near_fraction(a.near_fraction);
  if (a.float_geometry) sim.set_geometry_precision(dem::GeometryPrecision::kFloat);
  // The first build after loading makes every history new; a rebuild in a run carries them
  // over: the figure is the mean of 5 such rebuilds after the first.
  sim.RebuildNeighborListsNow();
  const auto tb = std::chrono::steady_clock::now();
  constexpr int kBuilds = 5;
  for (int i = 0; i < kBuilds; ++i) sim.RebuildNeighborListsNow();
  const double build_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - tb).count() / kBuilds;
  if (Status s = sim.Step(50); !s.ok()) {
    spdlog::error("{}", s.ToString());
    return 1;
  }
  const auto phases0 = sim.phase_seconds();
  const int64_t rebuilds0 = sim.neighbor_rebuilds();
  const int64_t near_rebuilds0 = sim.near_rebuilds();
  const auto t0 = std::chrono::steady_clock::now();
  if (Status s = sim.Step(a.steps); !s.ok()) {
    spdlog::error("{}", s.ToString());
    return 1;
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto phases1 = sim.phase_seconds();
  const double per_step = wall / a.steps;
  const double sps = static_cast<double>(sim.num_spheres()) * a.steps / wall;
  const dem::ContactStats c = sim.Contacts();
  const double contacts_per_sphere = 2.0 * c.sphere_contacts / sim.num_spheres();
  const double bytes_per_sphere = static_cast<double>(sim.MemoryBytes()) / sim.num_spheres();
  const double ns = (phases1[0] - phases0[0]) / a.steps, nf = (phases1[1] - phases0[1]) / a.steps,
               ni = (phases1[2] - phases0[2]) / a.steps;
  if (a.json) {
    v1::LabBench m;
    m.set_clumps(sim.num_bodies());
    m.set_spheres(sim.num_spheres());
    m.set_threads(a.threads);
    m.set_steps(a.steps);
    m.set_wall_time_s(wall);
    m.set_sphere_steps_per_s(sps);
    m.set_time_per_step_s(per_step);
    m.set_neighbor_s_per_step(ns);
    m.set_forces_s_per_step(nf);
    m.set_integration_s_per_step(ni);
    m.set_rebuilds(sim.neighbor_rebuilds() - rebuilds0);
    m.set_contacts_per_sphere(contacts_per_sphere);
    m.set_candidate_pairs(sim.candidate_pairs());
    m.set_bytes_per_sphere(bytes_per_sphere);
    m.set_dt_s(sim.dt());
    m.set_skin_factor(a.skin_factor);
    m.set_neighbor_build_s(build_s);
    m.set_near_fraction(sim.near_fraction());
    m.set_float_geometry(a.float_geometry);
    m.set_hertz_mindlin(sim.hertz_model() != nullptr);
    m.set_near_pairs(sim.near_pairs());
    m.set_near_rebuilds(sim.near_rebuilds() - near_rebuilds0);
    fmt::print("{}\n", v1::ToJson(m));
    return 0;
  }
  fmt::print("dense packing: {} clumps, {} spheres, {} threads, {} steps, dt {:.3e} s, {}\n",
             sim.num_bodies(), sim.num_spheres(), a.threads, a.steps, sim.dt(),
             sim.hertz_model() ? "Hertz-Mindlin" : "linear law");
  fmt::print("  sphere-steps per second   {:.3e}\n", sps);
  fmt::print(
      "  time per step             {:.3f} ms  (neighbours {:.3f}, forces {:.3f}, integration "
      "{:.3f})\n",
      per_step * 1e3, ns * 1e3, nf * 1e3, ni * 1e3);
  fmt::print(
      "  neighbour rebuilds        {} in the timed steps; one full build takes {:.2f} ms (mean of "
      "5)\n",
      sim.neighbor_rebuilds() - rebuilds0, build_s * 1e3);
  fmt::print("  contacts per sphere       {:.3f}  ({} candidate pairs)\n", contacts_per_sphere,
             sim.candidate_pairs());
  fmt::print("  near list                 {} pairs within {:g} of the skin; {} rebuilds timed\n",
             sim.near_pairs(), sim.near_fraction(), sim.near_rebuilds() - near_rebuilds0);
  fmt::print("  memory per sphere         {:.0f} bytes\n", bytes_per_sphere);
  return 0;
}

}  // namespace triax::client

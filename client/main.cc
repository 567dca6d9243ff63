// triax: the command-line client. `lab` commands run the engine in-process (no daemon).
// CLI11 is confined to this file (it is the most expensive header to compile).
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "client/lab.h"
#include "client/run_local.h"

int main(int argc, char** argv) {
  CLI::App app{"triax: drained triaxial DEM tests of clumped particles"};
  app.require_subcommand(1);
  auto* lab = app.add_subcommand("lab", "calibration and benchmarks, run locally (no daemon)");
  lab->require_subcommand(1);

  triax::client::LabClumpArgs clump_args;
  auto* clump = lab->add_subcommand("clump", "volume, mass and inertia of the tetrahedral clump");
  clump->add_flag("--json", clump_args.json, "print one JSON object");

  triax::client::LabCollideArgs col;
  auto* collide = lab->add_subcommand("collide", "head-on collision: measured vs target restitution");
  collide->add_option("--with", col.with, "partner: clump, wall, or sphere (two single spheres)")
      ->check(CLI::IsMember({"clump", "wall", "sphere"}));
  collide->add_option("--en", col.en, "target normal restitution, in (0, 1]");
  collide->add_option("--speed", col.speed_m_s, "relative impact speed [m/s]");
  collide->add_option("--law", col.law, "end of contact: force (Schwager-Poeschel) or overlap (closed form)")
      ->check(CLI::IsMember({"force", "overlap"}));
  collide->add_option("--effective-mass", col.effective_mass,
                      "mass for c_n: clump (whole clumps) or sphere (YADE: member spheres)")
      ->check(CLI::IsMember({"clump", "sphere"}));
  collide->add_option("--dt-factor", col.dt_factor, "time step / critical time step, in (0, 1]");
  collide->add_flag("--json", col.json, "print one JSON object");

  triax::client::LabBenchArgs bench;
  auto* bench_cmd = lab->add_subcommand("bench", "time steps of a dense packing under 100 kPa");
  bench_cmd->add_option("--clumps", bench.clumps, "number of tetrahedral clumps");
  bench_cmd->add_option("--threads", bench.threads, "engine threads");
  bench_cmd->add_option("--steps", bench.steps, "timed steps");
  bench_cmd->add_option("--skin", bench.skin_factor, "neighbour skin / smallest sphere radius");
  bench_cmd->add_option("--pressure", bench.pressure_pa, "confining pressure of the packing [Pa]");
  bench_cmd->add_option("--cache-dir", bench.cache_dir, "where packings are cached");
  bench_cmd->add_option("--export", bench.export_path, "write the packing's spheres and box as text");
  bench_cmd->add_flag("--json", bench.json, "print one JSON object");

  triax::client::RunLocalArgs run_args;
  bool local = false;
  auto* run = app.add_subcommand("run", "run one triaxial test in this process (the standalone worker)");
  run->add_flag("--local", local, "run here, without a daemon (required for now)")->required();
  run->add_option("spec", run_args.spec_path, "JobSpec as protobuf JSON (default: all defaults)");
  run->add_option("--out", run_args.out_dir, "folder for samples.csv and result.json");
  run->add_flag("--json", run_args.json, "print result.json's summary on stdout");
  run->add_flag("--quiet", run_args.quiet, "no progress line");
  run->add_option("--n", run_args.n, "number of clumps N");
  run->add_option("--pc", run_args.pc_pa, "confining pressure P_c [Pa]");
  run->add_option("--phi-comp", run_args.phi_comp_deg, "friction during compaction [deg]");
  run->add_option("--target-e0", run_args.target_e0, "compact to this void ratio instead");
  run->add_option("--inertial-number", run_args.inertial_number, "I_n of the shear strain rate");
  run->add_option("--seed", run_args.seed, "seed of the cloud and the material draws");
  run->add_option("--threads", run_args.threads, "engine threads");
  run->add_option("--stop-strain", run_args.stop_strain, "axial strain at which shear stops");

  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::warn);
  if (clump->parsed()) return triax::client::RunLabClump(clump_args);
  if (collide->parsed()) return triax::client::RunLabCollide(col);
  if (bench_cmd->parsed()) return triax::client::RunLabBench(bench);
  if (run->parsed()) return triax::client::RunLocal(run_args);
  return 1;
}

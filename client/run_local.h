// `triax run --local [SPEC.json]`: one triaxial test in this process (no daemon), with live
// progress on stderr, samples.csv and result.json written to --out. The same code path is
// the standalone worker a cluster scheduler runs.
#pragma once

#include <optional>
#include <string>

namespace triax::client {

struct RunLocalArgs {
  std::string spec_path;  // protobuf-JSON JobSpec; empty: all defaults
  std::string out_dir = ".";
  bool json = false;   // print result.json to stdout as well
  bool quiet = false;  // no progress line
  std::optional<int> n;
  std::optional<double> pc_pa, phi_comp_deg, target_e0, inertial_number, stop_strain;
  std::optional<unsigned long long> seed;
  std::optional<int> threads;
  // ParaView snapshots (client/report/vtk.h) to this folder; empty: none unless the spec
  // sets sampling.snapshot_strain_interval (then they go to out_dir/snapshots).
  std::string snapshots_dir;
  std::optional<double> snapshot_strain_interval;
};

// Exit code: 0 completed, 1 failed or cancelled, 2 bad input.
int RunLocal(const RunLocalArgs& args);

}  // namespace triax::client

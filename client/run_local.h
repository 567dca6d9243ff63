// `triax run --local [SPEC.json]`: one triaxial test in this process (no daemon), with live
// progress on stderr, samples.csv (the CSV of `triax export`) and result.json (the Job as
// `triax show --json` prints it) written to --out. The same code path is
// the standalone worker a cluster scheduler runs.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace triax::client {

struct RunLocalArgs {
  std::string spec_path;  // protobuf-JSON JobSpec; empty: all defaults
  std::string out_dir = ".";
  bool json = false;   // print result.json to stdout as well
  bool quiet = false;  // no progress line
  // The spec flags given (spec_fields.h, the same as `triax submit`), in order: (path, value).
  std::vector<std::pair<std::string, std::string>> sets;
  // ParaView snapshots (client/report/vtk.h) to this folder; empty: none unless the spec
  // sets sampling.snapshot_strain_interval (then they go to out_dir/snapshots).
  std::string snapshots_dir;
};

// Exit code: 0 completed, 1 failed or cancelled, 2 bad input.
int RunLocal(const RunLocalArgs& args);

}  // namespace triax::client

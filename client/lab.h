// `triax lab ...`: calibration and benchmark commands that run the engine in-process, with
// no daemon. Each prints a human table, or with --json one message of triax/v1/lab.proto
// (LabClump, LabCollision, LabBench) by the one JSON convention (triax/v1/json.h).
#pragma once

#include <cstdint>
#include <string>

namespace triax::client {

struct LabClumpArgs {
  bool json = false;
};
int RunLabClump(const LabClumpArgs& args);

struct LabCollideArgs {
  std::string with = "clump";  // clump | wall | sphere
  double en = 0.79;
  double speed_m_s = 0.5;
  std::string law = "force";             // force | overlap
  std::string effective_mass = "clump";  // clump | sphere (YADE)
  double dt_factor = 0.1;
  bool json = false;
};
int RunLabCollide(const LabCollideArgs& args);

struct LabBenchArgs {
  int clumps = 7500;
  int threads = 2;
  int64_t steps = 2000;
  double skin_factor = 0.3;
  double near_fraction = -1.0;  // < 0: the engine's default (neighbor_list.h)
  bool float_geometry = false;  // ContactGeometryKernelFloat (pair_kernel.h)
  bool hertz_mindlin = false;   // the packing compacted and stepped under Hertz-Mindlin
  double pressure_pa = 100e3;
  std::string cache_dir = "";    // empty: $XDG_CACHE_HOME/triax or ~/.cache/triax
  std::string export_path = "";  // write the packing as text (for YADE: bench/yade_bench.py)
  // write PREFIX.data and PREFIX.vars for LIGGGHTS (bench/liggghts_compare.sh)
  std::string export_liggghts = "";
  bool json = false;
};
int RunLabBench(const LabBenchArgs& args);

}  // namespace triax::client

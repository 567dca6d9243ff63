// `triax analyze KIND --campaign ID [--json] [--plot FILE.png|FILE.svg]`: one of the study's
// analyses, computed by the daemon (rpc Analyze, analysis.proto), printed as tables (or one
// JSON object) and drawn with gnuplot.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "client/remote.h"

namespace triax::client {

struct AnalyzeArgs {
  std::string kind;                    // compaction, csl, rattlers, rve, speed-accuracy, stability
  std::vector<std::string> campaigns;  // the first is the request's campaign_id, then more
  std::vector<std::string> jobs;       // job_ids: jobs by id, with the campaigns' or alone
  std::string reference;               // rve, speed-accuracy: the reference job id
  double grid_step = 0.0;              // rve, speed-accuracy: Eq. 4 grid step (0: the reference's)
  double grid_eps_max = 0.0;     // rve, speed-accuracy: grid end (0: the reference's stop strain)
  double split_pressure_pa = 0;  // csl, rattlers: [Pa], 0 = 40 kPa
  int max_curve_points = 0;      // rattlers: per job, 0 = 200
  bool json = false;
  std::string plot;  // FILE.png or FILE.svg; empty: no chart
  std::string size;  // WIDTHxHEIGHT in pixels; empty: 640x480 per panel
};

// The analyses: (command name, one-line help).
const std::vector<std::pair<std::string, std::string>>& AnalysisCommands();

// Exit codes: 0; 1 for an RPC error (printed as "triax: CODE: message"); 2 for bad flags or
// a failed chart.
int RunAnalyze(const RemoteOptions& o, const AnalyzeArgs& a);

}  // namespace triax::client

#include "client/analyze.h"

#include <grpcpp/grpcpp.h>

#include <cstdio>
#include <filesystem>

#include "analysis/study.h"
#include "client/report/chart.h"
#include "client/report/print.h"

namespace triax::client {

const std::vector<std::pair<std::string, std::string>>& AnalysisCommands() {
  static const std::vector<std::pair<std::string, std::string>> kCommands = {
      {"compaction", "e_0 against phi_comp per P_c (figure 5), beside the study's Table 2"},
      {"csl", "critical p, e, e_WOR per job; CSL fits below / from 40 kPa (figure 6)"},
      {"rattlers", "rattler proportion against eps_ax (figure 7); Z_crit against it (figure 8)"},
      {"rve", "Eq. 4 RMS errors of q and eps_V, and time cost, against N (figures 3, 4)"},
      {"speed-accuracy", "errors against the reference job against wall time; Pareto fronts"},
      {"stability", "where runs fail and why, over time-step factor x e_n x servo gain"},
  };
  return kCommands;
}

int RunAnalyze(const RemoteOptions& o, const AnalyzeArgs& a) {
  v1::AnalyzeRequest req;
  if (!a.campaigns.empty()) req.set_campaign_id(a.campaigns.front());
  for (size_t i = 1; i < a.campaigns.size(); ++i) req.add_more_campaign_ids(a.campaigns[i]);
  for (const std::string& j : a.jobs) req.add_job_ids(j);
  if (a.campaigns.empty() && a.jobs.empty()) {
    std::fprintf(stderr, "triax: analyze %s: give --campaign ID or --job ID (or both)\n",
                 a.kind.c_str());
    return 2;
  }
  req.set_kind(analysis::ParseAnalysisKind(a.kind));
  req.set_reference_job_id(a.reference);
  req.set_grid_step(a.grid_step);
  req.set_grid_eps_max(a.grid_eps_max);
  req.set_split_pressure_pa(a.split_pressure_pa);
  req.set_max_curve_points(a.max_curve_points);
  ChartOptions chart;
  chart.output = a.plot;
  if (!a.plot.empty()) {
    // Check the chart flags before asking the daemon for anything.
    const std::string ext = std::filesystem::path(a.plot).extension().string();
    if (ext != ".png" && ext != ".svg") {
      std::fprintf(stderr, "triax: --plot: '%s' must end in .png or .svg\n", a.plot.c_str());
      return 2;
    }
    if (!a.size.empty()) {
      if (Status st = ParseSize(a.size, &chart); !st.ok()) {
        std::fprintf(stderr, "triax: %s\n", st.message().c_str());
        return 2;
      }
    }
  }
  auto stub = MakeStub(o);
  grpc::ClientContext ctx;
  PrepareContext(&ctx, o, 300);
  v1::AnalysisReport report;
  grpc::Status st = stub->Analyze(&ctx, req, &report);
  if (!st.ok()) return PrintError(st);
  if (a.json)
    std::printf("%s\n", ReportJson(report).c_str());
  else
    std::fputs(ReportText(report).c_str(), stdout);
  if (!a.plot.empty()) {
    if (Status cs = RenderCharts(report, chart); !cs.ok()) {
      std::fprintf(stderr, "triax: %s\n", cs.message().c_str());
      return 2;
    }
    if (!a.json) std::printf("\nchart: %s\n", a.plot.c_str());
  }
  return 0;
}

}  // namespace triax::client

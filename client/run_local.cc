#include "client/run_local.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <stop_token>

#include "client/report/progress.h"
#include "client/report/vtk.h"
#include "client/spec_input.h"
#include "triax/v1/json.h"
#include "triaxial/report.h"
#include "triaxial/runner.h"

namespace triax::client {
namespace {

std::stop_source* g_stop = nullptr;
extern "C" void OnSignal(int) {
  if (g_stop) g_stop->request_stop();
}

}  // namespace

int RunLocal(const RunLocalArgs& a) {
  auto loaded = LoadJobSpec(a.spec_path, a.sets);
  if (!loaded.ok()) {
    spdlog::error("{}", loaded.status().message());
    return 2;
  }
  v1::JobSpec spec = std::move(*loaded);
  spec = protocol::WithDefaults(spec);
  if (!a.snapshots_dir.empty() && spec.sampling().snapshot_strain_interval() == 0.0)
    spec.mutable_sampling()->set_snapshot_strain_interval(spec.shear().stop_strain() / 10.0);
  if (Status s = protocol::ValidateJobSpec(spec); !s.ok()) {
    spdlog::error("{}", s.message());
    return 2;
  }
  std::error_code ec;
  std::filesystem::create_directories(a.out_dir, ec);
  std::ofstream csv(a.out_dir + "/samples.csv");
  if (!csv) {
    spdlog::error("out: cannot write {}/samples.csv: {}", a.out_dir, std::strerror(errno));
    return 2;
  }
  csv << protocol::SampleCsvHeader() << "\n";

  const bool tty = isatty(STDERR_FILENO) != 0;
  ProgressTracker progress(spec);
  protocol::RunCallbacks cb;
  cb.checkpoint_interval_s = 0.0;
  std::optional<VtkSeries> vtk;
  if (spec.sampling().snapshot_strain_interval() > 0.0)
    vtk.emplace(a.snapshots_dir.empty() ? a.out_dir + "/snapshots" : a.snapshots_dir);
  int vtk_errors = 0;
  cb.on_snapshot = [&](const v1::ParticleSnapshot& p) {
    if (!vtk) return;
    if (Status s = vtk->Add(p); !s.ok() && vtk_errors++ == 0) spdlog::error("{}", s.message());
  };
  cb.on_sample = [&](const v1::Sample& s) {
    csv << protocol::SampleCsvRow(s) << "\n";
    if (a.quiet) return;
    progress.Add(s);
    if (tty)
      fmt::print(stderr, "\r{}\033[K", progress.Line(TerminalWidth(STDERR_FILENO)));
    else
      fmt::print(stderr, "{}\n", progress.Record());
  };

  std::stop_source stop;
  g_stop = &stop;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  const protocol::JobOutcome o = protocol::RunTriaxialTest(spec, cb, stop.get_token());
  g_stop = nullptr;
  if (tty && !a.quiet) fmt::print(stderr, "\n");
  csv.close();
  // result.json: the Job message, as `triax show --json` prints a stored one.
  v1::Job job;
  job.set_state(o.state);
  *job.mutable_spec() = spec;
  if (o.state == v1::JOB_STATE_COMPLETED) *job.mutable_result() = o.result;
  job.set_failure_reason(o.reason);
  job.set_error(o.message);
  job.set_progress(o.state == v1::JOB_STATE_COMPLETED ? 1.0 : progress.progress());
  const char* state = o.state == v1::JOB_STATE_COMPLETED   ? "COMPLETED"
                      : o.state == v1::JOB_STATE_CANCELLED ? "CANCELLED"
                                                           : "FAILED";
  {
    std::ofstream rj(a.out_dir + "/result.json");
    rj << v1::ToJson(job) << "\n";
    if (!rj) {
      spdlog::error("out: cannot write {}/result.json: {}", a.out_dir, std::strerror(errno));
      return 2;
    }
  }
  if (a.json) fmt::print("{}\n", protocol::ResultToJson(o.result));
  if (vtk && !a.quiet)
    fmt::print(
        stderr, "wrote {} snapshot files and {}\n", vtk->files().size(),
        (a.snapshots_dir.empty() ? a.out_dir + "/snapshots" : a.snapshots_dir) + "/snapshots.pvd");
  if (vtk_errors > 0) return 2;
  if (o.state != v1::JOB_STATE_COMPLETED) {
    spdlog::error("{}: {} ({})", state, o.message, v1::FailureReason_Name(o.reason));
    return 1;
  }
  if (!a.json) {
    const auto& r = o.result;
    fmt::print(
        "completed: e0 {:.4f}  q_peak {:.1f} Pa at eps_ax {:.3f}  q_crit {:.1f} Pa  p_crit {:.1f} "
        "Pa  "
        "M {:.3f}  e_crit {:.4f}  e_WOR {:.4f}  Z {:.3f}  rattlers {:.1f}%\n",
        r.e0(), r.q_peak_pa(), r.eps_ax_peak(), r.q_crit_pa(), r.p_crit_pa(), r.m_crit(),
        r.e_crit(), r.e_wor_crit(), r.z_crit(), 100 * r.rattler_fraction_crit());
    fmt::print(
        "  {} steps (dt {:.3e} s), wall time {:.1f} s (compaction {:.1f} s); wrote {}/samples.csv, "
        "{}/result.json\n",
        r.steps(), r.dt_s(), r.wall_time_s(), r.compaction().wall_time_s(), a.out_dir, a.out_dir);
  }
  return 0;
}

}  // namespace triax::client

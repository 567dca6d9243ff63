#include "client/run_local.h"

#include <fmt/format.h>
#include <google/protobuf/util/json_util.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <stop_token>

#include "client/report/vtk.h"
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
  v1::JobSpec spec;
  if (!a.spec_path.empty()) {
    std::ifstream f(a.spec_path);
    if (!f) {
      spdlog::error("spec: cannot open {}", a.spec_path);
      return 2;
    }
    std::stringstream ss;
    ss << f.rdbuf();
    auto st = google::protobuf::util::JsonStringToMessage(ss.str(), &spec);
    if (!st.ok()) {
      spdlog::error("spec: {} is not a valid JobSpec: {}", a.spec_path, st.ToString());
      return 2;
    }
  }
  if (a.n) spec.set_num_clumps(*a.n);
  if (a.pc_pa) spec.set_confining_pressure_pa(*a.pc_pa);
  if (a.phi_comp_deg) spec.mutable_compaction()->set_friction_deg(*a.phi_comp_deg);
  if (a.target_e0) spec.mutable_compaction()->set_target_e0(*a.target_e0);
  if (a.inertial_number) spec.mutable_shear()->set_inertial_number(*a.inertial_number);
  if (a.stop_strain) spec.mutable_shear()->set_stop_strain(*a.stop_strain);
  if (a.seed) spec.set_seed(*a.seed);
  if (a.threads) spec.mutable_numerics()->set_threads(*a.threads);
  if (a.snapshot_strain_interval)
    spec.mutable_sampling()->set_snapshot_strain_interval(*a.snapshot_strain_interval);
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
    spdlog::error("out: cannot write {}/samples.csv", a.out_dir);
    return 2;
  }
  csv << protocol::SampleCsvHeader() << "\n";

  const bool tty = isatty(STDERR_FILENO) != 0;
  const double stop_strain = spec.shear().stop_strain();
  const double pc = spec.confining_pressure_pa();
  double shear_wall0 = -1.0;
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
    std::string line;
    if (s.phase() == v1::PHASE_COMPACTION) {
      line = fmt::format("compaction  step {:>9}  P_w/P_c {:7.4f}  e {:.4f}  u_F {:.2e}  Z {:.2f}",
                         s.step(), s.p_pa() / pc, s.e(), s.unbalanced(), s.z());
    } else {
      if (shear_wall0 < 0) shear_wall0 = s.wall_time_s();
      const double frac = std::min(1.0, s.eps_ax() / stop_strain);
      const double el = s.wall_time_s() - shear_wall0;
      const std::string eta = frac > 0.002 ? fmt::format("{:.0f} s", el * (1 - frac) / frac) : "?";
      const int bar = static_cast<int>(frac * 20);
      line = fmt::format(
          "shear [{:<20}] eps_ax {:.4f}  q {:9.1f} Pa  eps_v {:+.4f}  rattlers {:5}  ETA {}",
          std::string(bar, '#'), s.eps_ax(), s.q_pa(), s.eps_v(), s.rattlers(), eta);
    }
    if (tty) {
      fmt::print(stderr, "\r{:<110}", line);
    } else {
      fmt::print(stderr, "{}\n", line);
    }
  };

  std::stop_source stop;
  g_stop = &stop;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  const protocol::JobOutcome o = protocol::RunTriaxialTest(spec, cb, stop.get_token());
  g_stop = nullptr;
  if (tty && !a.quiet) fmt::print(stderr, "\n");
  csv.close();
  const std::string result = protocol::ResultToJson(o.result);
  const char* state = o.state == v1::JOB_STATE_COMPLETED   ? "COMPLETED"
                      : o.state == v1::JOB_STATE_CANCELLED ? "CANCELLED"
                                                           : "FAILED";
  {
    std::ofstream rj(a.out_dir + "/result.json");
    rj << fmt::format(
        "{{\"state\":\"{}\",\"failure_reason\":\"{}\",\"error\":\"{}\",\"result\":{}}}\n", state,
        v1::FailureReason_Name(o.reason), o.message, result);
  }
  if (a.json) fmt::print("{}\n", result);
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

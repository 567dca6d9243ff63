// `triax watch ID`: the job's samples as they come, with a progress bar (phase, eps_ax, q,
// eps_V, rattlers, ETA) on a terminal, or one line per sample otherwise. Exit 0 when the
// job completes, 1 when it fails or is cancelled (the reason is printed).
#include <grpcpp/grpcpp.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <iostream>

#include "client/remote.h"

namespace triax::client {
namespace {

std::string Eta(double s) {
  if (s < 0) return "--";
  char buf[32];
  if (s < 60)
    std::snprintf(buf, sizeof buf, "%.0fs", s);
  else if (s < 3600)
    std::snprintf(buf, sizeof buf, "%.0fm%02.0fs", std::floor(s / 60), std::fmod(s, 60));
  else
    std::snprintf(buf, sizeof buf, "%.0fh%02.0fm", std::floor(s / 3600), std::fmod(s / 60, 60));
  return buf;
}

}  // namespace

int RunWatch(const RemoteOptions& o, const WatchArgs& a) {
  auto stub = MakeStub(o);
  grpc::ClientContext ctx;
  PrepareContext(&ctx, o, 0);
  v1::WatchJobRequest req;
  req.set_id(a.id);
  req.set_from_seq(a.from_seq);
  auto reader = stub->WatchJob(&ctx, req);
  const bool tty = !a.lines && isatty(STDOUT_FILENO);
  v1::WatchEvent ev;
  v1::Job job;
  int n = 1;
  double stop_strain = 0.8;
  while (reader->Read(&ev)) {
    if (ev.has_job()) {
      job = ev.job();
      n = std::max(1, job.spec().num_clumps());
      stop_strain = job.spec().shear().stop_strain() > 0 ? job.spec().shear().stop_strain() : 0.8;
      if (!tty) std::printf("job %s %s\n", job.id().c_str(), StateName(job.state()).c_str());
      continue;
    }
    const v1::Sample& s = ev.sample();
    const bool shear = s.phase() == v1::PHASE_SHEAR;
    const double progress = shear ? std::min(1.0, s.eps_ax() / stop_strain) : 0.0;
    const double eta = progress > 0.01 ? s.wall_time_s() * (1 - progress) / progress : -1;
    const double rat = 100.0 * static_cast<double>(s.rattlers()) / n;
    if (tty) {
      constexpr int kWidth = 30;
      const int fill = static_cast<int>(progress * kWidth);
      std::string bar(fill, '#');
      bar += std::string(kWidth - fill, '.');
      std::printf(
          "\r[%s] %3.0f%% %-10s eps_ax=%.4f q=%.4g kPa eps_V=%+.4f rattlers=%lld (%.1f%%) ETA %s  "
          " ",
          bar.c_str(), 100 * progress, PhaseName(s.phase()).c_str(), s.eps_ax(), s.q_pa() / 1e3,
          s.eps_v(), static_cast<long long>(s.rattlers()), rat, Eta(eta).c_str());
      std::fflush(stdout);
    } else {
      std::printf(
          "seq=%lld phase=%s eps_ax=%.6f q_kpa=%.6g eps_v=%.6f rattlers=%lld progress=%.3f "
          "eta_s=%.1f\n",
          static_cast<long long>(s.seq()), PhaseName(s.phase()).c_str(), s.eps_ax(), s.q_pa() / 1e3,
          s.eps_v(), static_cast<long long>(s.rattlers()), progress, eta);
    }
  }
  grpc::Status st = reader->Finish();
  if (tty) std::printf("\n");
  if (!st.ok()) return PrintError(st);
  std::printf("%s %s", job.id().c_str(), StateName(job.state()).c_str());
  if (job.state() == v1::JOB_STATE_FAILED)
    std::printf(" (%s): %s", ReasonName(job.failure_reason()).c_str(), job.error().c_str());
  if (job.state() == v1::JOB_STATE_COMPLETED)
    std::printf(": q_crit=%.4g kPa e_crit=%.4f e0=%.4f", job.result().q_crit_pa() / 1e3,
                job.result().e_crit(), job.result().e0());
  std::printf("\n");
  return job.state() == v1::JOB_STATE_COMPLETED ? 0 : 1;
}

}  // namespace triax::client

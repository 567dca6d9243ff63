// `triax watch ID`: the job's stored samples after --from-seq, then live ones, with a
// progress bar fitted to the terminal (phase, its own progress and ETA, eps_ax, q, eps_V,
// rattlers) on a terminal, or one line per sample otherwise; then the final state. On an
// ended job it prints the history and the final state and returns. Exit 0 when the job
// completed, 1 when it failed or was cancelled (the reason is printed).
#include <grpcpp/grpcpp.h>
#include <unistd.h>

#include <cstdio>
#include <optional>

#include "client/remote.h"
#include "client/report/progress.h"

namespace triax::client {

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
  std::optional<ProgressTracker> progress;
  bool drawn = false;
  while (reader->Read(&ev)) {
    if (ev.has_job()) {
      job = ev.job();
      if (!progress) progress.emplace(job.spec());
      if (!tty) std::printf("job %s %s\n", job.id().c_str(), StateName(job.state()).c_str());
      std::fflush(stdout);
      continue;
    }
    if (!progress) progress.emplace(v1::JobSpec());
    progress->Add(ev.sample());
    if (tty) {
      // Redrawn in place; never as wide as the terminal, so it never wraps.
      std::printf("\r%s\033[K", progress->Line(TerminalWidth(STDOUT_FILENO)).c_str());
      drawn = true;
    } else {
      std::printf("%s\n", progress->Record().c_str());
    }
    std::fflush(stdout);
  }
  grpc::Status st = reader->Finish();
  if (drawn) std::printf("\n");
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

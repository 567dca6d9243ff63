// triax-worker: the standalone worker run on cluster nodes (see remote_worker.h).
// CLI11 is confined to this file.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>

#include "worker/remote_worker.h"

int main(int argc, char** argv) {
  CLI::App app{
      "triax-worker: runs one triaxd job on this node (started by the cluster scheduler; the "
      "credential comes from $TRIAX_WORKER_CREDENTIAL or --credential-file, never argv)"};
  triax::worker::RemoteWorkerArgs a;
  std::string log_level = "info";
  app.add_option("--daemon", a.daemon, "triaxd's address as the nodes reach it (host:port)")
      ->required();
  app.add_option("--job", a.job_id, "the job id")->required();
  app.add_option("--generation", a.generation, "the attempt number given by the daemon")
      ->required()
      ->check(CLI::Range(1LL, 1LL << 40));
  app.add_option("--credential-file", a.credential_file,
                 "file holding the attempt's credential (mode 0600); default: "
                 "$TRIAX_WORKER_CREDENTIAL");
  app.add_option("--ca-file", a.ca_file, "PEM root certificates: connect with TLS");
  app.add_option("--reconnect-timeout", a.reconnect_timeout_s,
                 "seconds to keep retrying while the daemon cannot be reached")
      ->check(CLI::Range(1.0, 86400.0))
      ->capture_default_str();
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  spdlog::set_default_logger(spdlog::stderr_color_mt("triax-worker"));
  spdlog::set_level(spdlog::level::from_str(log_level));
  return triax::worker::RunRemoteWorker(a);
}

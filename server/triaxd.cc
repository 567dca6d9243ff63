// triaxd: the triax daemon. Flags (CLI11) -> store, job service, gRPC server; loopback by
// default; SIGTERM/SIGINT stop taking jobs, stop the running ones at a checkpoint (they
// resume on the next start) and exit 0.
//
// Signals are blocked in every thread and taken synchronously by the main thread (sigwait).
#include <fcntl.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <condition_variable>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <sstream>
#include <thread>

#include "server/http/http_server.h"
#include "server/jobs/campaign_archive.h"
#include "server/jobs/job_service.h"
#include "server/jobs/runner_fns.h"
#include "server/jobs/slurm_executor.h"
#include "server/rpc/auth.h"
#include "server/rpc/triax_service.h"
#include "server/rpc/worker_service.h"
#include "server/store/sqlite_store.h"

namespace {

std::string DefaultDbPath() {
  std::filesystem::path base;
  if (const char* x = std::getenv("XDG_DATA_HOME"); x && *x)
    base = x;
  else if (const char* h = std::getenv("HOME"); h && *h)
    base = std::filesystem::path(h) / ".local/share";
  else
    base = ".";
  return (base / "triax" / "triax.db").string();
}

bool ReadFile(const std::string& path, std::string* out) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return false;
  std::ostringstream ss;
  ss << f.rdbuf();
  *out = ss.str();
  return true;
}

std::string Trim(std::string s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "triaxd: the triax daemon (a queue of triaxial DEM jobs, stored in SQLite, served over "
      "gRPC)"};
  std::string listen = "127.0.0.1:50051";
  std::string db = DefaultDbPath();
  const int cores = std::max(1u, std::thread::hardware_concurrency());
  int workers = 0;
  int threads_per_job = 1;
  double checkpoint_interval_s = 60;
  std::string token_file, tls_cert, tls_key, port_file, log_level = "info";
  int64_t max_queue = 10000;
  int max_request_bytes = 4 << 20;
  int max_clumps = 200000;
  int sample_batch = 64;
  double flush_interval_s = 0.2;
  int watcher_buffer = 256;
  app.add_option("--listen", listen,
                 "address:port to serve on; 127.0.0.1:0 picks a free port. Anything but loopback "
                 "needs --token-file")
      ->capture_default_str();
  app.add_option("--db", db, "SQLite database file (created with its directory if missing)")
      ->capture_default_str();
  app.add_option("--workers", workers,
                 "K: jobs run at once (default: cores / threads-per-job, at least 1)")
      ->check(CLI::Range(0, 1024));
  app.add_option("--threads-per-job", threads_per_job,
                 "T: engine threads of a job whose spec leaves numerics.threads unset")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  app.add_option("--checkpoint-interval", checkpoint_interval_s,
                 "wall seconds between checkpoints of a running job; <= 0: never")
      ->capture_default_str();
  app.add_option("--token-file", token_file,
                 "file holding the bearer token every call must carry (metadata "
                 "'authorization: Bearer TOKEN'); required off loopback")
      ->check(CLI::ExistingFile);
  app.add_option("--tls-cert", tls_cert, "PEM certificate chain: serve TLS (with --tls-key)")
      ->check(CLI::ExistingFile);
  app.add_option("--tls-key", tls_key, "PEM private key (with --tls-cert)")
      ->check(CLI::ExistingFile);
  app.add_option("--max-queue", max_queue, "queued jobs at most; more get RESOURCE_EXHAUSTED")
      ->check(CLI::Range(int64_t{1}, int64_t{10'000'000}))
      ->capture_default_str();
  app.add_option("--max-request-bytes", max_request_bytes,
                 "largest request message; larger ones get RESOURCE_EXHAUSTED")
      ->check(CLI::Range(1024, 1 << 30))
      ->capture_default_str();
  app.add_option("--max-clumps", max_clumps,
                 "job size limit: num_clumps above it get RESOURCE_EXHAUSTED")
      ->check(CLI::Range(1, 200000))
      ->capture_default_str();
  app.add_option("--sample-batch", sample_batch, "samples per store transaction, at most")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  app.add_option("--flush-interval", flush_interval_s,
                 "longest a sample waits for its commit [s]; what a kill -9 can lose (resume "
                 "re-creates it)")
      ->check(CLI::Range(0.0, 60.0))
      ->capture_default_str();
  app.add_option("--watcher-buffer", watcher_buffer,
                 "samples queued per watcher; a slower watcher catches up from the store")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  // --executor slurm (deploy/slurm/README.md).
  std::string executor = "local", slurm_template_file, slurm_daemon_address;
  triax::server::SlurmCommandOptions slurm_cmd;
  slurm_cmd.cpus_per_task = 0;
  triax::server::SlurmOptions slurm;
  app.add_option("--executor", executor,
                 "who runs the jobs: local (this daemon's worker threads) or slurm (one sbatch "
                 "job per job, running triax-worker on a node; --workers does not apply)")
      ->check(CLI::IsMember({"local", "slurm"}))
      ->capture_default_str();
  app.add_option("--slurm-partition", slurm_cmd.partition,
                 "sbatch --partition (default: the "
                 "cluster's default partition)");
  app.add_option("--slurm-cpus-per-job", slurm_cmd.cpus_per_task,
                 "sbatch --cpus-per-task (default: --threads-per-job)")
      ->check(CLI::Range(0, 1024));
  app.add_option("--slurm-time-limit", slurm_cmd.time_limit,
                 "sbatch --time, e.g. 1-00:00:00 (a job past it resumes from its checkpoint in "
                 "a new Slurm job)");
  app.add_option("--slurm-sbatch-arg", slurm_cmd.extra,
                 "one more sbatch argument, e.g. --slurm-sbatch-arg=--account=geo (repeatable)");
  app.add_option("--slurm-output", slurm_cmd.output,
                 "sbatch --output pattern for the worker logs, a path valid on the nodes "
                 "(default: Slurm's slurm-%j.out in triaxd's working directory)");
  app.add_option("--slurm-worker", slurm.worker_command,
                 "the worker command on the nodes (path of triax-worker there)")
      ->capture_default_str();
  app.add_option("--slurm-worker-args", slurm.worker_args,
                 "more worker arguments, e.g. '--ca-file /etc/triax/ca.pem' (no secrets: "
                 "the batch script is visible to the job's user)");
  app.add_option("--slurm-daemon-address", slurm_daemon_address,
                 "host:port the workers dial (default: the --listen host, or this machine's "
                 "hostname for 0.0.0.0 / [::], with the bound port)");
  app.add_option("--slurm-template", slurm_template_file,
                 "batch script template (default: the built-in one, as in "
                 "deploy/slurm/sbatch.template)")
      ->check(CLI::ExistingFile);
  app.add_option("--slurm-max-jobs", slurm.max_jobs, "Slurm jobs submitted at once, at most")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  app.add_option("--slurm-max-resubmits", slurm.max_resubmits,
                 "lost attempts (killed worker, lost node, time limit, preemption) resubmitted "
                 "from the last checkpoint before the job fails WORKER_LOST")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  app.add_option("--slurm-poll-interval", slurm.poll_interval_s, "seconds between squeue passes")
      ->check(CLI::Range(0.05, 3600.0))
      ->capture_default_str();
  app.add_option("--slurm-heartbeat-interval", slurm.heartbeat_interval_s,
                 "seconds between a worker's heartbeats")
      ->check(CLI::Range(0.05, 3600.0))
      ->capture_default_str();
  app.add_option("--slurm-heartbeat-timeout", slurm.heartbeat_timeout_s,
                 "a running worker silent this long is lost (scancelled and resubmitted)")
      ->check(CLI::Range(0.1, 86400.0))
      ->capture_default_str();
  app.add_option("--port-file", port_file, "write the bound port to this file once listening");
  std::string http_listen, http_port_file;
  app.add_option("--http-listen", http_listen,
                 "address:port of the browser view (jobs, live charts, campaigns; off when "
                 "empty); same rules as --listen: anything but loopback needs --token-file, "
                 "TLS with --tls-cert/--tls-key");
  app.add_option("--http-port-file", http_port_file,
                 "write the browser view's bound port to this file once listening");
  std::vector<std::string> import_files;
  app.add_option("--import", import_files,
                 "store the campaign archives FILE... (`triax campaign export`) in --db and exit "
                 "without serving; a campaign's unfinished jobs run when triaxd next starts on it")
      ->check(CLI::ExistingFile);
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  // Logs go to stderr; stdout carries only the "listening on HOST:PORT" line.
  spdlog::set_default_logger(spdlog::stderr_color_mt("triaxd"));
  spdlog::set_level(spdlog::level::from_str(log_level));
  if (workers == 0) workers = std::max(1, cores / threads_per_job);
  if (tls_cert.empty() != tls_key.empty()) {
    std::cerr << "triaxd: --tls-cert and --tls-key go together\n";
    return 2;
  }
  std::string token;
  if (!token_file.empty()) {
    if (!ReadFile(token_file, &token) || Trim(token).empty()) {
      std::cerr << "triaxd: cannot read a token from " << token_file << "\n";
      return 2;
    }
    token = Trim(token);
    struct stat st {};
    if (stat(token_file.c_str(), &st) == 0 && (st.st_mode & 077) != 0)
      spdlog::warn("token file {} is readable by group or others (mode {:04o}): chmod 600 it",
                   token_file, st.st_mode & 07777);
  }
  if (!triax::server::IsLoopbackAddress(listen) && token.empty()) {
    std::cerr << "triaxd: refusing to listen on " << listen
              << " without --token-file (only loopback addresses may go without a token)\n";
    return 2;
  }

  if (!http_listen.empty() && !triax::server::IsLoopbackAddress(http_listen) && token.empty()) {
    std::cerr << "triaxd: refusing to serve the browser view on " << http_listen
              << " without --token-file (only loopback addresses may go without a token)\n";
    return 2;
  }

  // Block the stop signals in every thread created from here on; main takes them below.
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGTERM);
  sigaddset(&sigs, SIGINT);
  pthread_sigmask(SIG_BLOCK, &sigs, nullptr);

  std::error_code ec;
  if (auto dir = std::filesystem::path(db).parent_path(); !dir.empty())
    std::filesystem::create_directories(dir, ec);
  // One daemon per database: two would run the same jobs.
  const std::string lock_path = db + ".lock";
  const int lock_fd = open(lock_path.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0600);
  if (lock_fd < 0 || flock(lock_fd, LOCK_EX | LOCK_NB) != 0) {
    std::cerr << "triaxd: " << db << " is in use by another triaxd (cannot lock " << lock_path
              << ")\n";
    return 1;
  }
  auto store = triax::server::SqliteStore::Open(db);
  if (!store.ok()) {
    std::cerr << "triaxd: " << store.status().ToString() << " (" << db << ")\n";
    return 1;
  }

  if (!import_files.empty()) {
    // Under the lock: no daemon runs on this database meanwhile. Each file is one transaction.
    const auto runner = triax::server::ProtocolRunner();
    // The jobs it queues run on this daemon: its --threads-per-job and --max-clumps bound them.
    const triax::server::JobBounds bounds{threads_per_job, max_clumps};
    for (const std::string& f : import_files) {
      std::string text;
      if (!ReadFile(f, &text)) {
        std::cerr << "triaxd: cannot read " << f << "\n";
        return 1;
      }
      auto archive = triax::server::ParseCampaignArchive(text);
      auto sum = archive.ok()
                     ? triax::server::ImportCampaignArchive(store->get(), runner, *archive, bounds)
                     : triax::Result<triax::server::ImportSummary>(archive.status());
      if (!sum.ok()) {
        std::cerr << "triaxd: " << f << ": " << sum.status().ToString() << "\n";
        return 1;
      }
      std::cout << "imported campaign " << sum->campaign_id << " (" << sum->campaign_name
                << ") from " << f << ": " << sum->completed << " completed, " << sum->failed
                << " failed, " << sum->cancelled << " cancelled, " << sum->queued << " to run, "
                << sum->samples << " samples\n";
    }
    return 0;
  }

  triax::server::ServiceOptions opt;
  opt.worker.workers = workers;
  opt.worker.checkpoint_interval_s = checkpoint_interval_s;
  opt.worker.sample_batch = sample_batch;
  opt.worker.flush_interval_s = flush_interval_s;
  opt.threads_per_job = threads_per_job;
  opt.max_queue = max_queue;
  opt.max_clumps = max_clumps;
  opt.watcher_buffer = static_cast<size_t>(watcher_buffer);
  opt.database_name = std::filesystem::path(db).filename().string();
  triax::server::ExecutorFactory factory;
  triax::server::SlurmExecutor* slurm_executor = nullptr;
  if (executor == "slurm") {
    if (!slurm_template_file.empty() && !ReadFile(slurm_template_file, &slurm.script_template)) {
      std::cerr << "triaxd: cannot read --slurm-template " << slurm_template_file << "\n";
      return 2;
    }
    if (slurm_cmd.cpus_per_task == 0) slurm_cmd.cpus_per_task = threads_per_job;
    slurm.checkpoint_interval_s = checkpoint_interval_s;
    slurm.sample_batch = sample_batch;
    slurm.flush_interval_s = flush_interval_s;
    factory = [&](triax::server::Store* st, triax::server::JobQueue* q,
                  triax::server::ProgressHub* hub) {
      auto ex = std::make_unique<triax::server::SlurmExecutor>(
          st, q, hub, std::make_unique<triax::server::CommandSlurmClient>(slurm_cmd), slurm);
      slurm_executor = ex.get();
      return ex;
    };
  }
  triax::server::JobService jobs(store->get(), triax::server::ProtocolRunner(), opt, factory);
  triax::server::TriaxServiceImpl service(&jobs, token);
  std::unique_ptr<triax::server::TriaxWorkerServiceImpl> worker_service;
  if (slurm_executor)
    worker_service = std::make_unique<triax::server::TriaxWorkerServiceImpl>(slurm_executor);

  std::shared_ptr<grpc::ServerCredentials> creds;
  if (!tls_cert.empty()) {
    grpc::SslServerCredentialsOptions ssl;
    grpc::SslServerCredentialsOptions::PemKeyCertPair pair;
    if (!ReadFile(tls_key, &pair.private_key) || !ReadFile(tls_cert, &pair.cert_chain)) {
      std::cerr << "triaxd: cannot read the TLS key or certificate\n";
      return 2;
    }
    ssl.pem_key_cert_pairs.push_back(pair);
    creds = grpc::SslServerCredentials(ssl);
  } else {
    if (!triax::server::IsLoopbackAddress(listen))
      spdlog::warn("serving {} without TLS: the token travels in clear text", listen);
    creds = grpc::InsecureServerCredentials();
  }
  grpc::EnableDefaultHealthCheckService(true);
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(listen, creds, &port);
  builder.SetMaxReceiveMessageSize(max_request_bytes);
  builder.RegisterService(&service);
  if (worker_service) builder.RegisterService(worker_service.get());
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server || port == 0) {
    std::cerr << "triaxd: cannot listen on " << listen << "\n";
    return 1;
  }
  const std::string host = listen.substr(0, listen.rfind(':'));
  if (slurm_executor) {
    std::string addr = slurm_daemon_address;
    if (addr.empty()) {
      std::string h = host;
      if (h == "0.0.0.0" || h == "[::]" || h.empty()) {
        char name[256] = {0};
        gethostname(name, sizeof name - 1);
        h = name;
      }
      addr = h + ":" + std::to_string(port);
    }
    slurm_executor->SetDaemonAddress(addr);
    spdlog::info("executor slurm: workers dial {}, worker command '{}', {} CPU(s) per job", addr,
                 slurm.worker_command, slurm_cmd.cpus_per_task);
  }
  if (triax::Status st = jobs.Start(); !st.ok()) {
    std::cerr << "triaxd: recovery failed: " << st.ToString() << "\n";
    server->Shutdown();
    return 1;
  }
  // Health: NOT_SERVING while the database's disk is full; a probe write each interval
  // notices when it has room again (the store then takes writes by itself).
  std::jthread health([&server, sqlite = store->get()](std::stop_token stop) {
    std::mutex mu;
    std::condition_variable_any cv;
    bool serving = true;
    while (!stop.stop_requested()) {
      if (sqlite->DiskIsFull()) (void)sqlite->ProbeWrite();
      const bool ok = !sqlite->DiskIsFull();
      if (ok != serving) {
        serving = ok;
        server->GetHealthCheckService()->SetServingStatus(ok);
        spdlog::warn("health: {}", ok ? "SERVING (the database's disk has room again)"
                                      : "NOT_SERVING (the database's disk is full)");
      }
      std::unique_lock lock(mu);
      cv.wait_for(lock, stop, std::chrono::milliseconds(500), [] { return false; });
    }
  });
  std::unique_ptr<triax::server::HttpServer> http;
  if (!http_listen.empty()) {
    if (!triax::server::IsLoopbackAddress(http_listen) && tls_cert.empty())
      spdlog::warn("http: serving {} without TLS: the token travels in clear text", http_listen);
    http = std::make_unique<triax::server::HttpServer>(
        &jobs, triax::server::HttpOptions{http_listen, token, tls_cert, tls_key});
    if (triax::Status st = http->Start(); !st.ok()) {
      std::cerr << "triaxd: " << st.message() << "\n";
      jobs.Shutdown();
      server->Shutdown();
      return 1;
    }
    if (!http_port_file.empty()) {
      const std::string tmp = http_port_file + ".tmp";
      { std::ofstream(tmp) << http->port() << "\n"; }
      std::filesystem::rename(tmp, http_port_file, ec);
    }
  }
  std::cout << "listening on " << host << ":" << port << std::endl;
  if (!port_file.empty()) {
    const std::string tmp = port_file + ".tmp";
    { std::ofstream(tmp) << port << "\n"; }
    std::filesystem::rename(tmp, port_file, ec);
  }
  spdlog::info("triaxd {} serving {}:{} ({}), db {}, {} {} x {} thread(s), checkpoint every {} s",
               opt.version, host, port, tls_cert.empty() ? "plaintext" : "TLS", db,
               slurm_executor ? slurm.max_jobs : workers,
               slurm_executor ? "Slurm job(s) at most" : "worker(s)", threads_per_job,
               checkpoint_interval_s);

  int sig = 0;
  sigwait(&sigs, &sig);
  spdlog::info(
      "signal {}: stopping (running jobs resume on the next start); a second signal exits at once",
      sig);
  std::thread([sigs] {
    int again = 0;
    sigwait(&sigs, &again);
    std::_Exit(130);  // what is committed stays; the next start resumes from it
  }).detach();
  health.request_stop();
  health.join();
  if (http) http->Stop();  // its live pages end first
  jobs.Shutdown();
  server->Shutdown(std::chrono::system_clock::now() +
                   std::chrono::milliseconds(500));  // then watchers are cancelled
  server->Wait();
  spdlog::info("stopped");
  return 0;
}

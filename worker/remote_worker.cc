#include "worker/remote_worker.h"

#include <grpcpp/grpcpp.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <climits>
#include <condition_variable>
#include <cstdlib>
#include <deque>
#include <fstream>
#include <mutex>
#include <optional>
#include <sstream>
#include <stop_token>
#include <thread>

#include "triax/v1/worker.grpc.pb.h"
#include "triaxial/runner.h"

namespace triax::worker {
namespace {

using Clock = std::chrono::steady_clock;

std::string Trim(std::string s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r\n") - b + 1);
}

// The credential: a 0600 file, or the environment variable (removed from the environment
// once read, so that child processes do not inherit it).
bool ReadCredential(const std::string& file, std::string* out) {
  if (!file.empty()) {
    struct stat st {};
    if (stat(file.c_str(), &st) != 0) {
      spdlog::error("--credential-file: cannot read {}", file);
      return false;
    }
    if ((st.st_mode & 077) != 0) {
      spdlog::error("--credential-file: {} is readable by others (mode {:o}); chmod 600 it", file,
                    st.st_mode & 0777);
      return false;
    }
    std::ifstream f(file);
    std::stringstream ss;
    ss << f.rdbuf();
    *out = Trim(ss.str());
  } else if (const char* e = std::getenv("TRIAX_WORKER_CREDENTIAL")) {
    *out = Trim(e);
    unsetenv("TRIAX_WORKER_CREDENTIAL");
  }
  if (out->empty()) {
    spdlog::error("no credential: set TRIAX_WORKER_CREDENTIAL or give --credential-file");
    return false;
  }
  return true;
}

bool Retryable(grpc::StatusCode c) {
  // CANCELLED: the daemon shutting down cancels the calls in flight (the worker never
  // cancels its own).
  return c == grpc::StatusCode::UNAVAILABLE || c == grpc::StatusCode::DEADLINE_EXCEEDED ||
         c == grpc::StatusCode::CANCELLED || c == grpc::StatusCode::INTERNAL ||
         c == grpc::StatusCode::UNKNOWN || c == grpc::StatusCode::ABORTED;
}

// The daemon connection: every call retried while retryable, for reconnect_timeout_s.
class Link {
 public:
  Link(const RemoteWorkerArgs& a, std::string credential) : a_(a) {
    grpc::ChannelArguments ch;
    ch.SetMaxReceiveMessageSize(INT_MAX);  // the checkpoint comes in one FetchJob answer
    ch.SetMaxSendMessageSize(64 << 20);
    std::shared_ptr<grpc::ChannelCredentials> creds;
    if (!a.ca_file.empty()) {
      grpc::SslCredentialsOptions ssl;
      std::ifstream f(a.ca_file);
      std::stringstream ss;
      ss << f.rdbuf();
      ssl.pem_root_certs = ss.str();
      creds = grpc::SslCredentials(ssl);
    } else {
      creds = grpc::InsecureChannelCredentials();
    }
    stub_ = v1::TriaxWorker::NewStub(grpc::CreateCustomChannel(a.daemon, creds, ch));
    auth_.set_job_id(a.job_id);
    auth_.set_generation(a.generation);
    auth_.set_credential(std::move(credential));
  }
  const v1::WorkerAuth& auth() const { return auth_; }

  template <typename Req, typename Resp, typename Fn>
  grpc::Status Call(const char* what, Fn fn, const Req& req, Resp* resp) {
    Clock::time_point first_failure{};
    double backoff_s = 0.2;
    for (;;) {
      grpc::ClientContext ctx;
      ctx.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::milliseconds(static_cast<int64_t>(a_.rpc_timeout_s * 1000)));
      grpc::Status st = (stub_.get()->*fn)(&ctx, req, resp);
      if (st.ok() || !Retryable(st.error_code())) return st;
      const auto now = Clock::now();
      if (first_failure == Clock::time_point{}) first_failure = now;
      if (now - first_failure > std::chrono::duration<double>(a_.reconnect_timeout_s)) {
        spdlog::error("{}: the daemon stayed unreachable for {:.0f} s: {}", what,
                      a_.reconnect_timeout_s, st.error_message());
        return st;
      }
      spdlog::warn("{}: {} ({}); retrying in {:.1f} s", what, st.error_message(),
                   static_cast<int>(st.error_code()), backoff_s);
      std::this_thread::sleep_for(std::chrono::duration<double>(backoff_s));
      backoff_s = std::min(5.0, backoff_s * 2);
    }
  }

  v1::TriaxWorker::Stub* stub() { return stub_.get(); }

 private:
  const RemoteWorkerArgs& a_;
  std::unique_ptr<v1::TriaxWorker::Stub> stub_;
  v1::WorkerAuth auth_;
};

struct PendingCheckpoint {
  std::string bytes;
  int64_t next_seq = 0;
};

// Sends what the runner produces, in order, on its own thread: sample batches, checkpoints
// (with the samples before them), heartbeats, and last the outcome or a final checkpoint.
class Sender {
 public:
  Sender(Link* link, const v1::FetchJobResponse& job, std::stop_source* stop)
      : link_(link),
        stored_(job.num_samples()),
        batch_(std::max(1, job.sample_batch())),
        flush_(std::chrono::duration<double>(std::max(0.01, job.flush_interval_s()))),
        heartbeat_(std::chrono::duration<double>(std::max(0.1, job.heartbeat_interval_s()))),
        chunk_(std::max<int64_t>(4096, job.checkpoint_chunk_bytes())),
        stop_(stop) {
    thread_ = std::thread([this] { Loop(); });
  }
  ~Sender() { Close(); }

  void Add(const v1::Sample& s) {  // runner thread
    last_seq_ = s.seq();
    if (s.seq() < stored_) return;  // the daemon has it (a resume repeats them)
    std::lock_guard lock(mu_);
    if (samples_.empty()) oldest_ = Clock::now();
    samples_.push_back(s);
    cv_.notify_one();
  }
  void Checkpoint(const std::string& bytes, int64_t next_seq) {  // runner thread
    std::lock_guard lock(mu_);
    ck_ = PendingCheckpoint{bytes, next_seq};  // a newer one supersedes one not yet sent
    cv_.notify_one();
  }
  // The outcome; the sender sends it after everything before it, then ends.
  void Finish(v1::FinishRequest fin) {
    std::lock_guard lock(mu_);
    fin_ = std::move(fin);
    cv_.notify_one();
  }
  // Sends what is pending (a checkpoint included) and ends.
  void Close() {
    {
      std::lock_guard lock(mu_);
      closing_ = true;
    }
    cv_.notify_one();
    if (thread_.joinable()) thread_.join();
  }
  // REQUIRES: Close(). OK, or the call that failed for good.
  grpc::Status error() const { return error_; }
  bool outcome_stored() const { return outcome_stored_; }
  int64_t emitted() const { return last_seq_ + 1; }

 private:
  void Loop() {
    std::unique_lock lock(mu_);
    Clock::time_point last_call = Clock::now();
    for (;;) {
      auto ready = [&] {
        return closing_ || fin_ || ck_ || static_cast<int>(samples_.size()) >= batch_ ||
               (!samples_.empty() && Clock::now() - oldest_ >= flush_) ||
               Clock::now() - last_call >= heartbeat_;
      };
      const auto wake = std::min(samples_.empty() ? Clock::time_point::max() : oldest_ + flush_,
                                 last_call + heartbeat_);
      cv_.wait_until(lock, wake, ready);
      if (!ready()) continue;
      grpc::Status st;
      if (ck_) {
        PendingCheckpoint ck = std::move(*ck_);
        ck_.reset();
        std::vector<v1::Sample> s(samples_.begin(), samples_.end());
        samples_.clear();
        lock.unlock();
        st = UploadCheckpoint(ck, s);
        lock.lock();
      } else if (fin_) {
        v1::FinishRequest fin = std::move(*fin_);
        fin_.reset();
        *fin.mutable_auth() = link_->auth();
        for (auto& x : samples_) *fin.add_samples() = std::move(x);
        samples_.clear();
        lock.unlock();
        v1::FinishResponse resp;
        st = link_->Call("Finish", &v1::TriaxWorker::Stub::Finish, fin, &resp);
        lock.lock();
        if (st.ok())
          outcome_stored_ = true;
        else
          Fail(st);
        return;
      } else if (!samples_.empty()) {
        v1::PushSamplesRequest req;
        *req.mutable_auth() = link_->auth();
        const size_t n = std::min(samples_.size(), static_cast<size_t>(batch_));
        for (size_t i = 0; i < n; ++i) *req.add_samples() = std::move(samples_[i]);
        samples_.erase(samples_.begin(), samples_.begin() + static_cast<std::ptrdiff_t>(n));
        if (!samples_.empty()) oldest_ = Clock::now();
        lock.unlock();
        v1::PushSamplesResponse resp;
        st = link_->Call("PushSamples", &v1::TriaxWorker::Stub::PushSamples, req, &resp);
        lock.lock();
      } else if (closing_) {
        return;
      } else {
        v1::HeartbeatRequest hb;
        *hb.mutable_auth() = link_->auth();
        hb.set_emitted_seq(last_seq_);
        lock.unlock();
        v1::HeartbeatResponse resp;
        st = link_->Call("Heartbeat", &v1::TriaxWorker::Stub::Heartbeat, hb, &resp);
        lock.lock();
      }
      last_call = Clock::now();
      if (!st.ok()) {
        Fail(st);
        return;
      }
    }
  }

  grpc::Status UploadCheckpoint(const PendingCheckpoint& ck, const std::vector<v1::Sample>& s) {
    const int64_t total = static_cast<int64_t>(ck.bytes.size());
    grpc::Status st;
    for (int restart = 0; restart < 3; ++restart) {
      for (int64_t off = 0; off < total || (total == 0 && off == 0);) {
        v1::SaveCheckpointRequest req;
        *req.mutable_auth() = link_->auth();
        req.set_next_seq(ck.next_seq);
        req.set_total_bytes(total);
        req.set_offset(off);
        const int64_t len = std::min(chunk_, total - off);
        req.set_data(ck.bytes.substr(static_cast<size_t>(off), static_cast<size_t>(len)));
        if (off + len == total)
          for (const auto& x : s) *req.add_samples() = x;
        v1::SaveCheckpointResponse resp;
        st = link_->Call("SaveCheckpoint", &v1::TriaxWorker::Stub::SaveCheckpoint, req, &resp);
        if (!st.ok()) break;
        off += len;
        if (total == 0) break;
      }
      if (st.ok()) {
        spdlog::debug("checkpoint at seq {} stored ({} bytes)", ck.next_seq, total);
        return st;
      }
      if (st.error_code() != grpc::StatusCode::FAILED_PRECONDITION ||
          st.error_message().find("restart it") == std::string::npos)
        return st;
      spdlog::warn("checkpoint upload: {}; starting it again", st.error_message());
    }
    return st;
  }

  // REQUIRES: mu_ held.
  void Fail(const grpc::Status& st) {
    error_ = st;
    if (st.error_code() == grpc::StatusCode::FAILED_PRECONDITION)
      spdlog::warn("the daemon ended this attempt: {}; stopping", st.error_message());
    else
      spdlog::error("cannot reach the daemon ({}): {}; stopping", static_cast<int>(st.error_code()),
                    st.error_message());
    stop_->request_stop();
  }

  Link* link_;
  const int64_t stored_;
  const int batch_;
  const std::chrono::duration<double> flush_, heartbeat_;
  const int64_t chunk_;
  std::stop_source* stop_;
  int64_t last_seq_ = -1;  // runner thread

  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<v1::Sample> samples_;        // GUARDED_BY(mu_)
  Clock::time_point oldest_;              // GUARDED_BY(mu_)
  std::optional<PendingCheckpoint> ck_;   // GUARDED_BY(mu_)
  std::optional<v1::FinishRequest> fin_;  // GUARDED_BY(mu_)
  bool closing_ = false;                  // GUARDED_BY(mu_)
  grpc::Status error_;                    // GUARDED_BY(mu_) until Close()
  bool outcome_stored_ = false;           // GUARDED_BY(mu_) until Close()
  std::thread thread_;
};

std::stop_source g_stop;  // stopped by the signal thread
std::atomic<bool> g_signalled{false};

std::string HostName() {
  char buf[256] = {0};
  if (gethostname(buf, sizeof buf - 1) != 0) return "?";
  return buf;
}

}  // namespace

int RunRemoteWorker(const RemoteWorkerArgs& a) {
  std::string credential;
  if (!ReadCredential(a.credential_file, &credential)) return 2;

  // SIGTERM/SIGINT are taken by a thread of ours (sigwait), which stops the runner.
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGTERM);
  sigaddset(&sigs, SIGINT);
  pthread_sigmask(SIG_BLOCK, &sigs, nullptr);
  std::stop_source& stop = g_stop;
  std::thread([sigs] {
    int sig = 0;
    sigwait(&sigs, &sig);
    g_signalled = true;
    spdlog::warn("signal {}: stopping at the next step; the checkpoint goes to the daemon", sig);
    g_stop.request_stop();
  }).detach();

  Link link(a, std::move(credential));
  v1::FetchJobRequest fr;
  *fr.mutable_auth() = link.auth();
  fr.set_host(HostName());
  v1::FetchJobResponse job;
  grpc::Status st = link.Call("FetchJob", &v1::TriaxWorker::Stub::FetchJob, fr, &job);
  if (!st.ok()) {
    if (st.error_code() == grpc::StatusCode::FAILED_PRECONDITION) {
      spdlog::warn("job {}: {}; nothing to do", a.job_id, st.error_message());
      return 0;
    }
    spdlog::error("job {}: FetchJob failed: {}", a.job_id, st.error_message());
    return st.error_code() == grpc::StatusCode::PERMISSION_DENIED ? 3 : 1;
  }
  spdlog::info(
      "job {} attempt {}: N={}, P_c={} Pa, {} thread(s), {}", a.job_id, a.generation,
      job.spec().num_clumps(), job.spec().confining_pressure_pa(), job.spec().numerics().threads(),
      job.checkpoint().empty() ? std::string("from the start")
                               : "resuming at seq " + std::to_string(job.checkpoint_next_seq()));

  protocol::JobOutcome out;
  {
    Sender sender(&link, job, &stop);
    protocol::RunCallbacks cb;
    cb.on_sample = [&](const v1::Sample& s) { sender.Add(s); };
    cb.on_checkpoint = [&](const std::string& bytes, int64_t next_seq) {
      sender.Checkpoint(bytes, next_seq);
    };
    cb.checkpoint_interval_s = job.checkpoint_interval_s();
    // Snapshots are rare (<= 102 a job) and ~1 MB at N = 7,500: sent at once from the runner
    // thread, as the local executor stores them. A failure costs the snapshot, not the job.
    cb.on_snapshot = [&](const v1::ParticleSnapshot& p) {
      v1::PutSnapshotRequest req;
      *req.mutable_auth() = link.auth();
      *req.mutable_snapshot() = p;
      v1::PutSnapshotResponse resp;
      grpc::Status ps = link.Call("PutSnapshot", &v1::TriaxWorker::Stub::PutSnapshot, req, &resp);
      if (!ps.ok())
        spdlog::warn("job {}: snapshot at seq {} not stored: {}", a.job_id, p.seq(),
                     ps.error_message());
    };
    if (!job.checkpoint().empty()) {
      out = protocol::ResumeTriaxialTest(job.checkpoint(), cb, stop.get_token(), &job.spec());
      if (out.state == v1::JOB_STATE_FAILED && out.reason == v1::FAILURE_REASON_INTERNAL &&
          sender.emitted() == 0 && !stop.stop_requested()) {
        spdlog::warn("resume failed ({}); running from the start", out.message);
        out = protocol::RunTriaxialTest(job.spec(), cb, stop.get_token());
      }
    } else {
      out = protocol::RunTriaxialTest(job.spec(), cb, stop.get_token());
    }
    if (out.state == v1::JOB_STATE_COMPLETED || out.state == v1::JOB_STATE_FAILED) {
      v1::FinishRequest fin;
      fin.set_state(out.state);
      fin.set_reason(out.reason);
      fin.set_message(out.message);
      if (out.state == v1::JOB_STATE_COMPLETED) *fin.mutable_result() = out.result;
      sender.Finish(std::move(fin));
    }
    sender.Close();
    st = sender.error();
    if (sender.outcome_stored()) {
      spdlog::info("job {}: {} stored", a.job_id, v1::JobState_Name(out.state));
      return 0;
    }
  }
  if (st.error_code() == grpc::StatusCode::FAILED_PRECONDITION) return 0;  // cancelled/superseded
  if (st.error_code() == grpc::StatusCode::PERMISSION_DENIED) return 3;
  if (g_signalled) spdlog::warn("job {}: stopped by a signal; the daemon resubmits it", a.job_id);
  return 1;
}

}  // namespace triax::worker

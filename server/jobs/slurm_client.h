// SlurmClient: the three things SlurmExecutor asks of Slurm (submit, query, cancel), behind
// an interface so tests can fake the scheduler. CommandSlurmClient runs the real commands
// (sbatch --parsable, squeue, scancel) with a timeout; they find the cluster as any Slurm
// client does (/etc/slurm/slurm.conf, or $SLURM_CONF).
//
// Thread safety: CommandSlurmClient may be called from many threads at once.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "core/status.h"

namespace triax::server {

struct SbatchRequest {
  std::string job_name;          // --job-name
  std::string script;            // the batch script, given to sbatch on stdin
  std::vector<std::string> env;  // extra KEY=VALUE in sbatch's environment (exported to the job)
};

enum class SlurmJobState {
  kPending,  // PENDING, CONFIGURING, REQUEUED, RESIZING, SUSPENDED: not running, will or may
  kRunning,  // RUNNING, COMPLETING
  kEnded,    // COMPLETED, FAILED, CANCELLED, TIMEOUT, PREEMPTED, NODE_FAIL, OUT_OF_MEMORY, ...
};

struct SlurmJobInfo {
  SlurmJobState state = SlurmJobState::kPending;
  std::string raw;  // Slurm's word for it, e.g. "TIMEOUT" (for logs and failure messages)
};

// Maps squeue's %T word to a state.
SlurmJobState ParseSlurmState(const std::string& word);

class SlurmClient {
 public:
  virtual ~SlurmClient() = default;
  // The Slurm job id.
  virtual Result<std::string> Submit(const SbatchRequest& req) = 0;
  // The state of each id Slurm still knows; ids it does not know (never, or purged after
  // MinJobAge) are absent from the map.
  virtual Result<std::map<std::string, SlurmJobInfo>> Query(
      const std::vector<std::string>& ids) = 0;
  virtual Status Cancel(const std::string& slurm_id) = 0;
};

struct SlurmCommandOptions {
  std::string sbatch = "sbatch";
  std::string squeue = "squeue";
  std::string scancel = "scancel";
  std::string partition;           // --partition; empty: the cluster's default
  int cpus_per_task = 1;           // --cpus-per-task (= the job's engine threads)
  std::string time_limit;          // --time, Slurm's format (e.g. 2-00:00:00); empty: default
  std::vector<std::string> extra;  // more sbatch arguments, e.g. --account=X --qos=Y
  std::string output;              // --output pattern (a path on the nodes); empty: Slurm's default
  double timeout_s = 30.0;         // a command running longer is killed (Unavailable)
};

class CommandSlurmClient final : public SlurmClient {
 public:
  explicit CommandSlurmClient(SlurmCommandOptions opt) : opt_(std::move(opt)) {}
  Result<std::string> Submit(const SbatchRequest& req) override;
  Result<std::map<std::string, SlurmJobInfo>> Query(const std::vector<std::string>& ids) override;
  Status Cancel(const std::string& slurm_id) override;

 private:
  SlurmCommandOptions opt_;
};

// Runs argv[0] (looked up in PATH) with `stdin_text` on its stdin and `extra_env` added to
// this process's environment; collects stdout and stderr. Unavailable when it cannot start
// or runs past `timeout_s` (it is then killed). Exposed for tests.
struct ProcessResult {
  int exit_code = -1;  // 128 + signal when killed by one
  std::string out, err;
};
Result<ProcessResult> RunProcess(const std::vector<std::string>& argv,
                                 const std::vector<std::string>& extra_env,
                                 const std::string& stdin_text, double timeout_s);

}  // namespace triax::server

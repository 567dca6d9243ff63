// triax-worker: the standalone worker a cluster scheduler runs (one per Slurm job). It
// fetches its job (spec, last checkpoint) from triaxd's TriaxWorker service, runs it with
// protocol::RunTriaxialTest / ResumeTriaxialTest, and streams the samples (batched), the
// checkpoints (chunked) and the outcome back; a Heartbeat goes out whenever nothing else
// has for heartbeat_interval_s. It keeps no state that matters: a killed worker's job is
// resubmitted by the daemon and resumes from the last checkpoint the daemon stored.
//
// Calls that fail with UNAVAILABLE, DEADLINE_EXCEEDED, CANCELLED, INTERNAL, UNKNOWN or
// ABORTED (the daemon restarting, the network) are retried with backoff (0.2 s doubling to 5 s) for
// at most reconnect_timeout_s, while the runner goes on; then the worker gives up. A refusal
// (FAILED_PRECONDITION: the job was cancelled or the attempt superseded; PERMISSION_DENIED)
// stops the runner at once and nothing more is sent.
//
// SIGTERM/SIGINT (scancel, time limit, preemption): the runner stops at a step boundary, the
// worker uploads that checkpoint with the samples before it, and exits 1 without an
// outcome; the daemon resubmits the job, which continues from there.
#pragma once

#include <string>

namespace triax::worker {

struct RemoteWorkerArgs {
  std::string daemon;  // host:port of triaxd
  std::string job_id;
  long long generation = 0;     // the attempt, from the batch script
  std::string credential_file;  // a 0600 file; empty: $TRIAX_WORKER_CREDENTIAL
  std::string ca_file;          // PEM roots: TLS to the daemon; empty: plaintext
  double reconnect_timeout_s = 600.0;
  double rpc_timeout_s = 60.0;
};

// Exit code: 0 the outcome was stored (or the daemon said the job had ended: nothing to
// do); 1 stopped by a signal (checkpoint stored) or gave up reaching the daemon; 2 bad
// arguments or no credential; 3 the daemon refused the credential.
int RunRemoteWorker(const RemoteWorkerArgs& args);

}  // namespace triax::worker

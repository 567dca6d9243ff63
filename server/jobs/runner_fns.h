// The runner functions the service calls, injected so tests can use fakes. triaxd binds
// them to triax::protocol's WithDefaults / ValidateJobSpec / RunTriaxialTest /
// ResumeTriaxialTest (runner.h); the service depends only on those declarations.
#pragma once

#include <functional>
#include <stop_token>
#include <string>

#include "core/status.h"
#include "triaxial/runner.h"

namespace triax::server {

struct RunnerFns {
  std::function<v1::JobSpec(const v1::JobSpec&)> with_defaults;
  std::function<Status(const v1::JobSpec&)> validate;
  std::function<protocol::JobOutcome(const v1::JobSpec&, const protocol::RunCallbacks&,
                                     std::stop_token)>
      run;
  // (checkpoint bytes, the job's stored spec, ...): a checkpoint of another spec than the
  // job's is refused as a corrupt one (FAILED, INTERNAL), and the job restarts.
  std::function<protocol::JobOutcome(const std::string&, const v1::JobSpec&,
                                     const protocol::RunCallbacks&, std::stop_token)>
      resume;
};

// The real runner (triax_protocol).
RunnerFns ProtocolRunner();

// The daemon's bounds on a job that runs here (--threads-per-job, --max-clumps).
struct JobBounds {
  int threads_per_job = 1;
  int max_clumps = 200000;
};

// SubmitJob's whole validation of a spec that will run on this daemon: the service's fields
// (priority in [-1000, 1000], campaign_id empty unless given), numerics.threads filled with
// and bounded by threads_per_job, the runner's WithDefaults + validate, num_clumps within
// max_clumps. Returns the resolved spec (campaign_id set to `campaign_id`), InvalidArgument
// naming every bad field, or ResourceExhausted past max_clumps. Used by SubmitJob,
// SubmitCampaign and `triaxd --import` for the jobs it queues.
Result<v1::JobSpec> ResolveJobSpec(const RunnerFns& runner, const JobBounds& bounds,
                                   const v1::JobSpec& in, const std::string& campaign_id);

}  // namespace triax::server

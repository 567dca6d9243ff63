#include "server/jobs/runner_fns.h"

#include <string>
#include <vector>

namespace triax::server {

RunnerFns ProtocolRunner() {
  RunnerFns f;
  f.with_defaults = [](const v1::JobSpec& s) { return protocol::WithDefaults(s); };
  f.validate = [](const v1::JobSpec& s) { return protocol::ValidateJobSpec(s); };
  f.run = [](const v1::JobSpec& s, const protocol::RunCallbacks& cb, std::stop_token st) {
    return protocol::RunTriaxialTest(s, cb, st);
  };
  f.resume = [](const std::string& ck, const v1::JobSpec& spec, const protocol::RunCallbacks& cb,
                std::stop_token st) { return protocol::ResumeTriaxialTest(ck, cb, st, &spec); };
  return f;
}

Result<v1::JobSpec> ResolveJobSpec(const RunnerFns& runner, const JobBounds& bounds,
                                   const v1::JobSpec& in, const std::string& campaign_id) {
  constexpr int32_t kMaxPriority = 1000;
  // Service-level fields first, then the runner's own validation.
  std::vector<FieldViolation> bad;
  // (name: the runner's validation checks it, once.)
  if (in.priority() < -kMaxPriority || in.priority() > kMaxPriority)
    bad.push_back({"priority", std::to_string(in.priority()) + " is outside [-1000, 1000]"});
  if (campaign_id.empty() && !in.campaign_id().empty())
    bad.push_back({"campaign_id", "must be empty (set by the daemon)"});
  v1::JobSpec spec = in;
  spec.set_campaign_id(campaign_id);
  if (!spec.numerics().has_threads()) spec.mutable_numerics()->set_threads(bounds.threads_per_job);
  if (spec.numerics().threads() > bounds.threads_per_job && spec.numerics().threads() <= 64) {
    // Each job gets at most T threads (--threads-per-job): K workers x T fill the machine.
    // (Past 64 the runner's own range check below names it.)
    bad.push_back({"numerics.threads", std::to_string(spec.numerics().threads()) +
                                           " is outside [1, " +
                                           std::to_string(bounds.threads_per_job) +
                                           "] (this daemon's --threads-per-job)"});
  }
  spec = runner.with_defaults(spec);
  if (Status st = runner.validate(spec); !st.ok()) {
    if (st.code() != StatusCode::kInvalidArgument) return st;
    if (st.violations().empty()) return st;  // (ValidateJobSpec names every field)
    bad.insert(bad.end(), st.violations().begin(), st.violations().end());
  }
  if (!bad.empty()) return Status::InvalidFields(std::move(bad));
  if (spec.num_clumps() > bounds.max_clumps) {
    return Status::ResourceExhausted("num_clumps: " + std::to_string(spec.num_clumps()) +
                                     " exceeds this daemon's job size limit of " +
                                     std::to_string(bounds.max_clumps));
  }
  return spec;
}

}  // namespace triax::server

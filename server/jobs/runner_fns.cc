#include "server/jobs/runner_fns.h"

namespace triax::server {

RunnerFns ProtocolRunner() {
  RunnerFns f;
  f.with_defaults = [](const v1::JobSpec& s) { return protocol::WithDefaults(s); };
  f.validate = [](const v1::JobSpec& s) { return protocol::ValidateJobSpec(s); };
  f.run = [](const v1::JobSpec& s, const protocol::RunCallbacks& cb, std::stop_token st) {
    return protocol::RunTriaxialTest(s, cb, st);
  };
  f.resume = [](const std::string& ck, const protocol::RunCallbacks& cb, std::stop_token st) {
    return protocol::ResumeTriaxialTest(ck, cb, st);
  };
  return f;
}

}  // namespace triax::server

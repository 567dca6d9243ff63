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
  std::function<protocol::JobOutcome(const std::string&, const protocol::RunCallbacks&,
                                     std::stop_token)>
      resume;
};

// The real runner (triax_protocol).
RunnerFns ProtocolRunner();

}  // namespace triax::server

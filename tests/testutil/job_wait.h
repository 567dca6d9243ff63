// Polling a daemon for a job over gRPC, shared by the e2e fixtures.
#pragma once

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <thread>

#include "triax/v1/triax.grpc.pb.h"

namespace triax::testutil {

// The job as the daemon has it now; an empty Job (and *out, if given, the status) when
// GetJob fails.
inline v1::Job GetJob(v1::Triax::Stub& stub, const std::string& id, grpc::Status* out = nullptr) {
  grpc::ClientContext ctx;
  v1::GetJobRequest req;
  req.set_id(id);
  v1::Job j;
  grpc::Status st = stub.GetJob(&ctx, req, &j);
  if (out) *out = st;
  return j;
}

// Polls every 20 ms until the job is COMPLETED, FAILED or CANCELLED; after `limit` it adds
// a failure naming the job and its last state, and returns that state. expect_ok: every
// GetJob of the poll must succeed (a failure is recorded, the poll goes on).
inline v1::Job WaitFinalJob(v1::Triax::Stub& stub, const std::string& id,
                            std::chrono::milliseconds limit, bool expect_ok = false) {
  const auto end = std::chrono::steady_clock::now() + limit;
  v1::Job j;
  while (std::chrono::steady_clock::now() < end) {
    grpc::Status st;
    j = GetJob(stub, id, &st);
    if (expect_ok) {
      EXPECT_TRUE(st.ok()) << id << ": " << st.error_message();
    }
    if (j.state() >= v1::JOB_STATE_COMPLETED) return j;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ADD_FAILURE() << "job " << id << " did not finish: " << v1::JobState_Name(j.state());
  return j;
}

}  // namespace triax::testutil

// RunTriaxialTest: one drained triaxial test, from a JobSpec to a JobOutcome (SPEC §3-§4).
// The entry point shared by the daemon's worker pool, `triax run --local` and the
// standalone worker. Knows nothing of storage or networking: samples, checkpoints and the
// outcome leave through the caller's callbacks.
//
// Thread safety: a run uses only its own objects; many runs may go on at once on different
// threads. `stop` may be requested from any thread.
#pragma once

#include <cstdint>
#include <functional>
#include <stop_token>
#include <string>

#include "core/status.h"
#include "triax/v1/triax.pb.h"

namespace triax::protocol {

// Fills every unset field of `spec` with the study's default (the values in triax.proto).
v1::JobSpec WithDefaults(const v1::JobSpec& spec);

// Checks every field of a spec (after WithDefaults) and returns InvalidArgument carrying
// every violation as data (Status::violations(): {"field.path", "value is outside [lo, hi]"},
// in field order; the message their "field: description"s joined by "; "), or OK.
// Runs nothing and changes nothing.
Status ValidateJobSpec(const v1::JobSpec& spec);

struct JobOutcome {
  v1::JobState state = v1::JOB_STATE_UNSPECIFIED;  // COMPLETED, FAILED or CANCELLED
  v1::FailureReason reason = v1::FAILURE_REASON_UNSPECIFIED;
  std::string message;   // why it failed, for people
  v1::JobResult result;  // filled when COMPLETED (partially otherwise)
};

struct RunCallbacks {
  // Each sample as it is taken, in seq order. Must not block for long (the caller buffers).
  std::function<void(const v1::Sample&)> on_sample;
  // A checkpoint: opaque bytes from which ResumeTriaxialTest continues bit-identically;
  // next_seq is the seq of the first sample the resumed run will emit. Samples with
  // seq >= next_seq already delivered will be delivered again (same values).
  std::function<void(const std::string& bytes, int64_t next_seq)> on_checkpoint;
  double checkpoint_interval_s = 60.0;  // wall time between checkpoints; <= 0: never
  // A particle snapshot (sampling.snapshot_strain_interval set; particles.h), right after
  // the sample of the same seq and before any checkpoint taken there: a resumed run
  // delivers again the snapshots of the samples it repeats (same values). May be empty.
  std::function<void(const v1::ParticleSnapshot&)> on_snapshot;
  // Asked when a stop is seen: whether to hand over a checkpoint before returning CANCELLED
  // (a daemon shutdown resumes from it) or not (a cancel: the job ends and its checkpoint
  // is deleted, so encoding one only delays the end). Empty: always.
  std::function<bool()> checkpoint_on_stop;
};

// Runs the test. REQUIRES: ValidateJobSpec(WithDefaults(spec)).ok() (else it returns FAILED
// with the validation message). Returns CANCELLED when `stop` is requested: polled every
// step and during the set-up (generation polls it every 1,024 clumps; the engine's
// Initialize is one call, ~0.3 s at 200,000 clumps). Before returning it calls
// on_checkpoint with the state at that step boundary, so a resume continues exactly,
// unless no step was taken yet (nothing to save) or checkpoint_on_stop says no. FAILED
// with a reason on any engine or protocol failure, COMPLETED with the summary otherwise.
// Never throws.
JobOutcome RunTriaxialTest(const v1::JobSpec& spec, const RunCallbacks& callbacks,
                           std::stop_token stop = {});

// Continues a run from a checkpoint produced by on_checkpoint. A corrupt checkpoint gives
// FAILED with reason INTERNAL and a message saying so (the caller may restart from zero).
// With `expected` (the job's stored spec), a checkpoint whose own spec is not that one
// (after WithDefaults on both) is refused the same way: a checkpoint carries the spec it
// runs, so another job's checkpoint in this job's row would otherwise run the other job.
JobOutcome ResumeTriaxialTest(const std::string& checkpoint, const RunCallbacks& callbacks,
                              std::stop_token stop = {}, const v1::JobSpec* expected = nullptr);

}  // namespace triax::protocol

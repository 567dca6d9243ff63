// The one progress estimate of a triaxial test, from its samples, per phase: what `triax
// watch` and `run --local` draw, and what the daemon reports as Job.progress / Job.eta_s
// (list, show, the browser) and folds into a campaign's progress. Messages only: no engine,
// no contact law (the service and the CLI both use it).
//
// Compaction: half for the pressure reached (p / P_c, up to 1), half for the settling that
// follows (u_F from its largest value once p > 0.9 P_c down to compaction.unbalanced_max, on
// a log scale); never going backwards. Shear: eps_ax / shear.stop_strain. Each phase's ETA
// extrapolates its own rate from the wall time at which the phase started (the last sample
// of the previous phase, or the first sample seen): compaction time is never counted at
// shear's rate.
//
// Thread safety: none (one estimator per job or watcher).
#pragma once

#include <span>

#include "triax/v1/triax.pb.h"

namespace triax::protocol {

class ProgressEstimator {
 public:
  // The share of a test's wall time counted for compaction in JobFraction while it lasts
  // (docs/results.md: compaction took 8-30 % of the study's tests).
  static constexpr double kCompactionShare = 0.2;

  // `spec`: the job's resolved spec (P_c, compaction.unbalanced_max, shear.stop_strain);
  // unset fields take the study's defaults.
  explicit ProgressEstimator(const v1::JobSpec& spec);

  // The next sample, in seq order.
  void Add(const v1::Sample& s);
  void AddAll(std::span<const v1::Sample> samples) {
    for (const v1::Sample& s : samples) Add(s);
  }

  bool any() const { return any_; }
  const v1::Sample& last() const { return last_; }
  // The phase of the last sample (UNSPECIFIED before any).
  v1::Phase phase() const { return phase_; }
  // The current phase's progress in [0, 1]; 0 before any sample.
  double progress() const { return progress_; }
  // Seconds left in the current phase; < 0 when unknown (less than 2 % done, or no time has
  // passed in the phase yet), 0 once the phase is done.
  double eta_s() const;
  // The whole test's fraction done, for a campaign's progress: kCompactionShare x the
  // compaction progress while compacting; in shear the wall time so far over itself plus
  // the shear's ETA (kCompactionShare while that ETA is unknown).
  double JobFraction() const;

 private:
  double pc_pa_, unbalanced_max_, stop_strain_;
  v1::Sample last_;
  bool any_ = false;
  v1::Phase phase_ = v1::PHASE_UNSPECIFIED;
  double phase_wall0_ = 0;  // wall time at which the current phase started [s]
  double u_max_seen_ = 0;   // largest u_F of compaction after p first passed 0.9 P_c
  double progress_ = 0;
};

}  // namespace triax::protocol

// The one progress estimate of a triaxial test, from its samples: what `triax watch` and `run
// --local` draw, and what the daemon reports as Job.progress / Job.eta_s (list, show, the
// browser) and folds into a campaign's progress. Messages only: no engine, no contact law
// (the service and the CLI both use it).
//
// One progress over the whole test, never going backwards: compaction fills the first
// kCompactionShare of it, shear the rest. Within compaction, half for the pressure reached
// (p / P_c, up to 1), half for the settling that follows (u_F from its largest value once
// p > 0.9 P_c down to compaction.unbalanced_max, on a log scale); within shear, eps_ax /
// shear.stop_strain. (It used to be one progress per phase: 100 % at the end of compaction,
// then back to 0 % for shear.)
//
// The ETA is the whole test's time left. In shear: the shear's own rate, from the wall time
// at which shear started (the last compaction sample, or the first sample seen), so that
// compaction time is never counted at shear's rate. In compaction, whose end does not tell
// how long shear takes: the test's wall time so far at the rate of the whole progress
// (that is, compaction counted as kCompactionShare of the test), never 0 before the test
// ends (a compaction near its gate once showed "97 %, ETA 0 s").
//
// Thread safety: none (one estimator per job or watcher).
#pragma once

#include <span>

#include "triax/v1/triax.pb.h"

namespace triax::protocol {

class ProgressEstimator {
 public:
  // The share of the whole progress that compaction fills (docs/results.md: compaction took
  // 8-30 % of the study's tests' wall time).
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
  // The whole test's progress in [0, 1], never decreasing; 0 before any sample.
  double progress() const { return progress_; }
  // The current phase's own progress in [0, 1] (compaction: the pressure and settling
  // halves; shear: eps_ax / stop strain).
  double phase_progress() const { return phase_progress_; }
  // Seconds left in the whole test; < 0 when unknown (less than 2 % done, or no time has
  // passed yet), 0 once shear is done.
  double eta_s() const;
  // What the estimator was made with: the compaction's targets, for a progress line.
  double pc_pa() const { return pc_pa_; }
  double unbalanced_max() const { return unbalanced_max_; }

 private:
  double pc_pa_, unbalanced_max_, stop_strain_;
  v1::Sample last_;
  bool any_ = false;
  v1::Phase phase_ = v1::PHASE_UNSPECIFIED;
  double phase_wall0_ = 0;  // wall time at which the current phase started [s]
  double u_max_seen_ = 0;   // largest u_F of compaction after p first passed 0.9 P_c
  double phase_progress_ = 0;
  double progress_ = 0;
};

}  // namespace triax::protocol

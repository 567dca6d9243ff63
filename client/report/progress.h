// Progress of one triaxial test from its samples, per phase, for `triax watch` and `triax run
// --local`: a bar that fits the terminal, the phase's progress and the phase's ETA.
//
// Compaction: half for the pressure reached (p / P_c, up to 1), half for the settling that
// follows (u_F from its largest value down to compaction.unbalanced_max, on a log scale);
// never shown going backwards. Shear: eps_ax / shear.stop_strain. Each phase's ETA
// extrapolates its own rate, from the wall time at which the phase started: compaction time
// is never counted at shear's rate. A watcher joining late (--from-seq) starts the clock at
// its first sample.
//
// Thread safety: none (one tracker per watcher).
#pragma once

#include <string>

#include "triax/v1/triax.pb.h"

namespace triax::client {

class ProgressTracker {
 public:
  // `spec`: the job's resolved spec (P_c, unbalanced_max, stop_strain, N); unset fields take
  // the study's defaults.
  explicit ProgressTracker(const v1::JobSpec& spec);

  void Add(const v1::Sample& s);

  // The current phase's progress in [0, 1]; 0 before any sample.
  double progress() const { return progress_; }
  // Seconds left in the current phase; < 0 when unknown (too little progress yet).
  double eta_s() const;
  // One line of at most width - 1 characters (a full-width line wraps on some terminals):
  // bar, percent, phase, eps_ax, q, eps_V, rattlers and ETA; the bar shrinks first, then the
  // least important fields are dropped.
  std::string Line(int width) const;
  // One line per sample for pipes and --lines: seq, phase, eps_ax, q, eps_v, rattlers,
  // progress, eta_s (key=value).
  std::string Record() const;

 private:
  double pc_pa_, unbalanced_max_, stop_strain_;
  int n_;
  v1::Sample last_;
  bool any_ = false;
  v1::Phase phase_ = v1::PHASE_UNSPECIFIED;
  double phase_wall0_ = 0;  // wall time at which the current phase started [s]
  double u_max_seen_ = 0;   // largest u_F of compaction after P_c was first reached
  double progress_ = 0;
};

// "12s", "3m05s", "1h02m"; "--" when s < 0.
std::string FormatEta(double s);

// The terminal's width in columns: $COLUMNS if a positive number, else the TIOCGWINSZ of
// `fd`, else 80.
int TerminalWidth(int fd);

}  // namespace triax::client

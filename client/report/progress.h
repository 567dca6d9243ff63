// Progress of one triaxial test from its samples, for `triax watch` and `triax run --local`: a
// bar that fits the terminal, the whole test's progress and ETA, and what the phase is
// about (compaction: p against P_c, u_F against its gate; shear: eps_ax, q, eps_V). The
// estimate itself is protocol::ProgressEstimator (src/triaxial/progress.h), the same one the
// daemon reports in Job.progress / Job.eta_s, so `list`, `show` and `watch` agree. A watcher
// joining late (--from-seq) starts the phase clock at its first sample.
//
// Thread safety: none (one tracker per watcher).
#pragma once

#include <string>

#include "triax/v1/triax.pb.h"
#include "triaxial/progress.h"

namespace triax::client {

class ProgressTracker {
 public:
  // `spec`: the job's resolved spec (P_c, unbalanced_max, stop_strain, N); unset fields take
  // the study's defaults.
  explicit ProgressTracker(const v1::JobSpec& spec);

  void Add(const v1::Sample& s) { est_.Add(s); }

  // The whole test's progress in [0, 1]; 0 before any sample.
  double progress() const { return est_.progress(); }
  // Seconds left in the whole test; < 0 when unknown (too little progress yet).
  double eta_s() const { return est_.eta_s(); }
  // One line of at most width - 1 characters (a full-width line wraps on some terminals):
  // bar, percent, phase, then in compaction p/P_c, u_F/gate, ETA, e; in shear eps_ax, ETA,
  // q, eps_V, rattlers; the bar shrinks first, then the least important fields are dropped.
  std::string Line(int width) const;
  // One line per sample for pipes and --lines: seq, phase, eps_ax, q, eps_v, rattlers,
  // p_kpa, u_f, progress, eta_s (key=value).
  std::string Record() const;

 private:
  protocol::ProgressEstimator est_;
  int n_;
};

// "12s", "3m05s", "1h02m"; "--" when s < 0.
std::string FormatEta(double s);

// The terminal's width in columns: $COLUMNS if a positive number, else the TIOCGWINSZ of
// `fd`, else 80.
int TerminalWidth(int fd);

}  // namespace triax::client

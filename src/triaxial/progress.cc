#include "triaxial/progress.h"

#include <algorithm>
#include <cmath>

namespace triax::protocol {

ProgressEstimator::ProgressEstimator(const v1::JobSpec& spec)
    : pc_pa_(spec.has_confining_pressure_pa() ? spec.confining_pressure_pa() : 100e3),
      unbalanced_max_(spec.compaction().has_unbalanced_max() ? spec.compaction().unbalanced_max()
                                                             : 1e-2),
      stop_strain_(spec.shear().has_stop_strain() ? spec.shear().stop_strain() : 0.8) {}

void ProgressEstimator::Add(const v1::Sample& s) {
  if (!any_ || s.phase() != phase_) {
    // A new phase: its clock starts at the last sample of the previous one (or here).
    phase_wall0_ = any_ ? last_.wall_time_s() : s.wall_time_s();
    phase_ = s.phase();
    phase_progress_ = 0;
    u_max_seen_ = 0;
  }
  any_ = true;
  last_ = s;
  double f = 0;
  if (s.phase() == v1::PHASE_SHEAR) {
    f = stop_strain_ > 0 ? s.eps_ax() / stop_strain_ : 0;
  } else if (s.phase() == v1::PHASE_COMPACTION) {
    const double fp = pc_pa_ > 0 ? std::clamp(s.p_pa() / pc_pa_, 0.0, 1.0) : 0.0;
    double fu = 0;
    if (fp > 0.9) {
      u_max_seen_ = std::max(u_max_seen_, s.unbalanced());
      if (s.unbalanced() <= unbalanced_max_)
        fu = 1;
      else if (u_max_seen_ > unbalanced_max_ && s.unbalanced() > 0)
        fu = std::log(u_max_seen_ / s.unbalanced()) / std::log(u_max_seen_ / unbalanced_max_);
    }
    f = 0.5 * fp + 0.5 * std::clamp(fu, 0.0, 1.0);
  }
  phase_progress_ = std::max(phase_progress_, std::clamp(f, 0.0, 1.0));
  double whole = 0;
  if (phase_ == v1::PHASE_SHEAR)
    whole = kCompactionShare + (1 - kCompactionShare) * phase_progress_;
  else if (phase_ == v1::PHASE_COMPACTION)
    whole = kCompactionShare * phase_progress_;
  progress_ = std::max(progress_, whole);
}

double ProgressEstimator::eta_s() const {
  if (!any_ || progress_ < 0.02) return -1;
  if (progress_ >= 1) return 0;
  if (phase_ == v1::PHASE_SHEAR && phase_progress_ >= 0.02) {
    const double elapsed = last_.wall_time_s() - phase_wall0_;
    if (elapsed > 0) return elapsed * (1 - phase_progress_) / phase_progress_;
  }
  // Compaction, or shear before its own rate is known: the whole test's rate.
  const double elapsed = last_.wall_time_s();
  if (elapsed <= 0) return -1;
  return elapsed * (1 - progress_) / progress_;
}

}  // namespace triax::protocol

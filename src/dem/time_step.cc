#include "dem/time_step.h"

#include <cmath>

namespace triax::dem {

TimeStepInfo CriticalTimeStep(const ContactStiffness& c, double factor) {
  const double w_t2 = c.k_max_n_per_m / c.m_eff_kg;
  const double w_r2 = c.k_max_n_per_m * c.arm_m * c.arm_m / c.i_eff_kgm2;
  const double damping = std::sqrt(1.0 + c.xi * c.xi) - c.xi;
  TimeStepInfo info;
  info.dt_crit_translation_s = 2.0 / std::sqrt(w_t2) * damping;
  info.dt_crit_rotation_s = 2.0 / std::sqrt(w_r2) * damping;
  info.dt_crit_s = 2.0 / std::sqrt(w_t2 + w_r2) * damping;
  const double xi_p = kPackingDampingContacts / std::sqrt(kPackingStiffnessContacts) * c.xi;
  info.dt_crit_packing_s = 2.0 / std::sqrt(kPackingStiffnessContacts * (w_t2 + w_r2)) *
                           (std::sqrt(1.0 + xi_p * xi_p) - xi_p);
  info.factor = factor;
  info.dt_s = factor * info.dt_crit_s;
  return info;
}

TimeStepInfo MinTimeStep(const TimeStepInfo& a, const TimeStepInfo& b) {
  TimeStepInfo m = a.dt_crit_s <= b.dt_crit_s ? a : b;
  m.dt_crit_translation_s = std::fmin(a.dt_crit_translation_s, b.dt_crit_translation_s);
  m.dt_crit_rotation_s = std::fmin(a.dt_crit_rotation_s, b.dt_crit_rotation_s);
  m.dt_crit_packing_s = std::fmin(a.dt_crit_packing_s, b.dt_crit_packing_s);
  return m;
}

}  // namespace triax::dem

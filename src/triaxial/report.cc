#include "triaxial/report.h"

#include <fmt/format.h>

namespace triax::protocol {
namespace {

std::string PhaseJson(const v1::PhaseSummary& p) {
  return fmt::format("{{\"steps\":{},\"wall_time_s\":{:.6g},\"simulated_time_s\":{:.9g}}}",
                     p.steps(), p.wall_time_s(), p.simulated_time_s());
}

}  // namespace

const char* PhaseName(v1::Phase p) {
  switch (p) {
    case v1::PHASE_COMPACTION:
      return "compaction";
    case v1::PHASE_SHEAR:
      return "shear";
    default:
      return "unspecified";
  }
}

std::string ResultToJson(const v1::JobResult& r) {
  return fmt::format(
      "{{\"e0\":{:.9g},\"dt_s\":{:.9g},\"dt_crit_s\":{:.9g},\"q_peak_pa\":{:.9g},\"eps_ax_peak\":{:"
      ".9g},"
      "\"q_crit_pa\":{:.9g},\"p_crit_pa\":{:.9g},\"m_crit\":{:.9g},\"e_crit\":{:.9g},"
      "\"e_wor_crit\":{:.9g},\"z_crit\":{:.9g},\"z_m_crit\":{:.9g},\"rattler_fraction_crit\":{:.9g}"
      ","
      "\"steps\":{},\"wall_time_s\":{:.6g},\"compaction_friction_deg\":{:.9g},"
      "\"max_wall_speed_m_s\":{:.9g},\"dt_crit_packing_s\":{:.9g},\"compaction\":{},"
      "\"shear\":{}}}",
      r.e0(), r.dt_s(), r.dt_crit_s(), r.q_peak_pa(), r.eps_ax_peak(), r.q_crit_pa(), r.p_crit_pa(),
      r.m_crit(), r.e_crit(), r.e_wor_crit(), r.z_crit(), r.z_m_crit(), r.rattler_fraction_crit(),
      r.steps(), r.wall_time_s(), r.compaction_friction_deg(), r.max_wall_speed_m_s(),
      r.dt_crit_packing_s(), PhaseJson(r.compaction()), PhaseJson(r.shear()));
}

std::string SampleCsvHeader() {
  return "phase,step,time_s,eps_ax,q_pa,p_pa,eps_v,e,e_wor,rattlers,z,z_m,unbalanced,sigma_x_pa,"
         "sigma_y_pa,sigma_z_pa,wall_time_s";
}

std::string SampleCsvRow(const v1::Sample& s) {
  return fmt::format(
      "{},{},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{},{:.9g},{:.9g},{:.6g},"
      "{:.9g},{:.9g},{:.9g},{:.4f}",
      PhaseName(s.phase()), s.step(), s.time_s(), s.eps_ax(), s.q_pa(), s.p_pa(), s.eps_v(), s.e(),
      s.e_wor(), s.rattlers(), s.z(), s.z_m(), s.unbalanced(), s.sigma_x_pa(), s.sigma_y_pa(),
      s.sigma_z_pa(), s.wall_time_s());
}

std::string SampleToJson(const v1::Sample& s) {
  return fmt::format(
      "{{\"seq\":{},\"phase\":\"{}\",\"step\":{},\"time_s\":{:.9g},\"eps_ax\":{:.9g},\"q_pa\":{:."
      "9g},"
      "\"p_pa\":{:.9g},\"eps_v\":{:.9g},\"e\":{:.9g},\"e_wor\":{:.9g},\"rattlers\":{},\"z\":{:.9g},"
      "\"z_m\":{:.9g},\"unbalanced\":{:.6g},\"sigma_x_pa\":{:.9g},\"sigma_y_pa\":{:.9g},"
      "\"sigma_z_pa\":{:.9g},\"wall_time_s\":{:.4f}}}",
      s.seq(), PhaseName(s.phase()), s.step(), s.time_s(), s.eps_ax(), s.q_pa(), s.p_pa(),
      s.eps_v(), s.e(), s.e_wor(), s.rattlers(), s.z(), s.z_m(), s.unbalanced(), s.sigma_x_pa(),
      s.sigma_y_pa(), s.sigma_z_pa(), s.wall_time_s());
}

}  // namespace triax::protocol

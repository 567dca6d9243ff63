// `triax show ID [--json]`: one job: state, error, spec, progress and result.
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <cstdio>
#include <vector>

#include "client/remote.h"
#include "client/report/print.h"
#include "client/report/table.h"

namespace triax::client {
namespace {

// One job, a field per line, named by its proto path (client/report/table.h): SI units, as
// in JSON, CSV and SQL. progress and eta_s are the current phase's (phase), as `watch` shows.
const std::vector<Column> kSpecFields = {
    {"spec.num_clumps"},
    {"spec.confining_pressure_pa"},
    {"spec.seed"},
    {"num_samples"},
    {"last_sample.phase"},
    {"progress", Column::Format::kPercent},
    {"eta_s", Column::Format::kDuration},
    {"spec.shear.critical_strain_min"},
    {"spec.shear.critical_strain_max"},
    {"spec.compaction.servo_memory"},
};
const std::vector<Column> kResultFields = {
    {"result.e0"},          {"result.q_peak_pa"},
    {"result.eps_ax_peak"}, {"result.q_crit_pa"},
    {"result.p_crit_pa"},   {"result.m_crit"},
    {"result.e_crit"},      {"result.e_wor_crit"},
    {"result.z_crit"},      {"result.rattler_fraction_crit"},
    {"result.steps"},       {"result.wall_time_s"},
    {"result.dt_s"},        {"result.bounding_fraction"},
};

}  // namespace

int RunShow(const RemoteOptions& o, const ShowArgs& a) {
  auto stub = MakeStub(o);
  grpc::ClientContext ctx;
  PrepareContext(&ctx, o);
  v1::GetJobRequest req;
  req.set_id(a.id);
  v1::Job j;
  grpc::Status st = stub->GetJob(&ctx, req, &j);
  if (!st.ok()) return PrintError(st);
  if (a.json) {
    std::printf("%s\n", JobToJson(j).c_str());
    return 0;
  }
  std::vector<Column> fields = {{"id"}, {"spec.name"}, {"state"}};
  if (j.state() == v1::JOB_STATE_FAILED)
    fields.insert(fields.end(), {{"failure_reason"}, {"error"}});
  fields.insert(fields.end(), kSpecFields.begin(), kSpecFields.end());
  if (j.state() == v1::JOB_STATE_COMPLETED)
    fields.insert(fields.end(), kResultFields.begin(), kResultFields.end());
  size_t width = 0;
  for (const Column& c : fields)
    width = std::max(width, ColumnHeader(v1::Job::descriptor(), c.path).size());
  for (const Column& c : fields) {
    const std::string h = ColumnHeader(v1::Job::descriptor(), c.path);
    std::printf("%s%s  %s\n", h.c_str(), std::string(width - h.size(), ' ').c_str(),
                ColumnCell(j, c).c_str());
  }
  if (j.state() == v1::JOB_STATE_COMPLETED)
    std::printf(
        "(the *_crit values are means over eps_ax in [shear.critical_strain_min, "
        "shear.critical_strain_max])\n");
  return 0;
}

}  // namespace triax::client

// `triax show ID [--json]`: one job: state, error, spec, progress and result, then the
// resolved spec's protocol grouped by section with units.
#include <fmt/format.h>
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "client/remote.h"
#include "client/report/print.h"
#include "client/report/table.h"

namespace triax::client {
namespace {

// One job, a field per line, named by its proto path (client/report/table.h): SI units, as
// in JSON, CSV and SQL. progress and eta_s are the whole test's, as `watch` shows.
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

// The unit a field's name ends in (the proto's naming rule: SI, the unit last).
std::string UnitOf(const std::string& name) {
  auto ends = [&](const char* s) {
    const std::string x = s;
    return name.size() > x.size() && name.compare(name.size() - x.size(), x.size(), x) == 0;
  };
  if (ends("_pa")) return "Pa";
  if (ends("_n_per_m")) return "N/m";
  if (ends("_deg") || name.find("_deg_") != std::string::npos) return "deg";  // friction_deg_min
  if (ends("_m_s2")) return "m/s^2";
  if (ends("_m_s")) return "m/s";
  if (ends("_s")) return "s";
  if (ends("_m")) return "m";
  return "";
}

// Every field set in one group of the spec (a sub-message, nested ones by their dotted
// path), as (path from the spec, value with its unit).
void SetFields(const google::protobuf::Message& m, const std::string& path,
               std::vector<std::pair<std::string, std::string>>* out, const v1::Job& j) {
  const auto* d = m.GetDescriptor();
  const auto* r = m.GetReflection();
  for (int i = 0; i < d->field_count(); ++i) {
    const auto* f = d->field(i);
    if (f->is_repeated()) continue;
    if (!r->HasField(m, f)) continue;  // unset optional (or a proto3 scalar at its zero)
    const std::string p = path + "." + f->name();
    if (f->cpp_type() == google::protobuf::FieldDescriptor::CPPTYPE_MESSAGE) {
      SetFields(r->GetMessage(m, f), p, out, j);
      continue;
    }
    std::string v = ColumnCell(j, {"spec." + p});
    const std::string unit = UnitOf(f->name());
    if (!unit.empty()) v += " " + unit;
    if (unit == "Pa") {
      const double pa = r->GetDouble(m, f);
      v += fmt::format(" ({:g} kPa)", pa / 1e3);
    }
    out->emplace_back(p, v);
  }
}

// The resolved spec's protocol, a group per sub-message of the spec (compaction, shear,
// material, numerics, sampling, limits, gravity, size), every field the job runs with:
// the ones the user set and the defaults filled in at submit (WithDefaults).
void PrintProtocol(const v1::Job& j) {
  const v1::JobSpec& s = j.spec();
  const auto* d = s.GetDescriptor();
  const auto* r = s.GetReflection();
  std::printf("protocol (the resolved spec: what was set and the defaults it runs with)\n");
  for (int i = 0; i < d->field_count(); ++i) {
    const auto* f = d->field(i);
    if (f->cpp_type() != google::protobuf::FieldDescriptor::CPPTYPE_MESSAGE || f->is_repeated())
      continue;
    if (!r->HasField(s, f)) continue;
    std::vector<std::pair<std::string, std::string>> rows;
    SetFields(r->GetMessage(s, f), f->name(), &rows, j);
    if (rows.empty()) continue;
    std::printf("  %s\n", f->name().c_str());
    size_t width = 0;
    for (const auto& [k, v] : rows) width = std::max(width, k.size() - f->name().size() - 1);
    for (const auto& [k, v] : rows) {
      const std::string name = k.substr(f->name().size() + 1);
      std::printf("    %s%s  %s\n", name.c_str(), std::string(width - name.size(), ' ').c_str(),
                  v.c_str());
    }
  }
}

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
  PrintProtocol(j);
  if (j.state() == v1::JOB_STATE_COMPLETED)
    std::printf(
        "(the *_crit values are means over eps_ax in [shear.critical_strain_min, "
        "shear.critical_strain_max])\n");
  return 0;
}

}  // namespace triax::client

// Plain-text forms of results and samples shared by `triax run --local`, the daemon's
// export and `show --json`: JSON with snake_case keys and SI units (numbers as numbers, unlike
// protobuf's JSON mapping which quotes 64-bit integers), and CSV rows.
#pragma once

#include <string>

#include "triax/v1/triax.pb.h"

namespace triax::protocol {

// One JSON object: the JobResult fields by their proto names, phases as nested objects.
std::string ResultToJson(const v1::JobResult& r);
// One JSON object for a sample, keys as the CSV header.
std::string SampleToJson(const v1::Sample& s);
// The CSV header (no newline): phase,step,time_s,eps_ax,q_pa,p_pa,eps_v,e,e_wor,rattlers,z,
// z_m,unbalanced,sigma_x_pa,sigma_y_pa,sigma_z_pa,wall_time_s
std::string SampleCsvHeader();
// One CSV row (no newline); phase as "compaction" or "shear".
std::string SampleCsvRow(const v1::Sample& s);
const char* PhaseName(v1::Phase p);

}  // namespace triax::protocol

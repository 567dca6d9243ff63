// Plain-text forms of results and samples shared by `triax run --local`, `triax export` and
// the daemon: JSON by the one convention of triax/v1/json.h (protobuf's printer), and the
// one CSV writer of samples. Both are derived from the messages' descriptors: a field added
// to Sample is a new CSV column and JSON key without a change here.
//
// CSV: one column per Sample field, in field-number order, named as the field (`seq, phase,
// step, time_s, eps_ax, q_pa, p_pa, eps_v, e, e_wor, rattlers, z, z_m, unbalanced,
// sigma_x_pa, sigma_y_pa, sigma_z_pa, p_contact_pa, q_contact_pa, rattler_volume_fraction,
// wall_time_s`); integers in decimal, doubles with 17
// significant digits (they read back bit for bit), enums by their proto name (`PHASE_SHEAR`,
// as in the JSON), an undefined value (an unset optional field: e_wor during early
// compaction) empty.
//
// Thread safety: pure functions.
#pragma once

#include <string>

#include "triax/v1/json.h"
#include "triax/v1/triax.pb.h"

namespace triax::protocol {

// One JSON object of the result (v1::ToJson).
std::string ResultToJson(const v1::JobResult& r);
// The CSV header (no newline).
std::string SampleCsvHeader();
// One CSV row (no newline).
std::string SampleCsvRow(const v1::Sample& s);
// "compaction" or "shear" (for people: progress lines).
const char* PhaseName(v1::Phase p);

}  // namespace triax::protocol

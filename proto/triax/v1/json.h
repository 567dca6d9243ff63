// The one JSON convention of triax: every `--json` output and JSON file (jobs, campaigns,
// results, samples, analyses, `run --local`'s result.json, the `lab` commands (lab.proto),
// the browser view's feeds, the store's `jobs.spec_json`) is
// protobuf's JSON mapping printed with these options:
//   - keys are the proto field names (snake_case: `confining_pressure_pa`, not lowerCamel);
//   - fields at their default value are printed too (0, "", false, the *_UNSPECIFIED enum),
//     except unset `optional` fields and unset messages, which are left out;
//   - enums by their full proto name (`JOB_STATE_COMPLETED`, `PHASE_SHEAR`);
//   - times are int64 milliseconds since the Unix epoch (`created_unix_ms`);
//   - 64-bit integers (int64/uint64: seq, step, rattlers, steps, seed, *_unix_ms) are JSON
//     strings ("42"), as the mapping requires (a double cannot hold every 64-bit value);
//     32-bit integers and doubles are numbers. pandas: `pd.read_json` converts such columns
//     to int64 by itself; after `pd.json_normalize`, use `pd.to_numeric(df[col])`.
//
// Thread safety: pure functions.
#pragma once

#include <google/protobuf/message.h>
#include <google/protobuf/util/json_util.h>

#include <string>

namespace triax::v1 {

google::protobuf::util::JsonPrintOptions JsonOptions();
// One JSON object, no newline.
std::string ToJson(const google::protobuf::Message& m);

// Reads protobuf JSON into *m (cleared first; unknown keys refused). Returns "" or the
// error naming the field: protobuf's own message for a value of the wrong type
// ("(compaction.friction_deg): invalid value ..."), and for a number no double can hold
// (`1e999`), which protobuf's tokenizer refuses before it knows the field, the key path as
// written in the text: "confining_pressure_pa: 1e999 is outside the range of a double",
// "axes[0].values[1]: ...".
std::string FromJson(const std::string& text, google::protobuf::Message* m);

// The key path ("compaction.friction_deg", "axes[0].values[1]") and the token of the first
// number in `text` that overflows a double; false when there is none (or the text stops
// being JSON before one).
bool FindOverflowingNumber(const std::string& text, std::string* path, std::string* token);

}  // namespace triax::v1

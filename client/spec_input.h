// A JobSpec from the command line, for `triax submit` and `triax run --local`: an optional
// protobuf-JSON file, then the spec flags (spec_fields.h: one flag per field, the same in
// both commands) in the order given. The spec is built as a message by reflection.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "core/status.h"
#include "triax/v1/triax.pb.h"

namespace triax::client {

// (field path, value text) of each spec flag given, in order.
using SpecSettings = std::vector<std::pair<std::string, std::string>>;

// The whole file. InvalidArgument "cannot read PATH: <strerror>" when it cannot be read.
Result<std::string> ReadTextFile(const std::string& path);

// `file` (empty: none) parsed as JSON (unknown keys refused), then `sets` applied.
// InvalidArgument naming the file, or the flag (its first alias if it has one: `--seed`,
// `--pressure`).
Result<v1::JobSpec> LoadJobSpec(const std::string& file, const SpecSettings& sets);

}  // namespace triax::client

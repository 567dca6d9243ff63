// The settable fields of a JobSpec, found by reflection over its descriptor: one vocabulary
// for `triax submit`, `triax run --local` and `triax campaign submit --set/--axis`, and the
// sweep axes of campaigns. Adding a scalar field to JobSpec (or to one of its sub-messages)
// adds its flag everywhere.
//
// The rule: a field's path is its proto field names joined by dots
// (`shear.inertial_number`); its flag is the path with '.' and '_' replaced by '-'
// (`--shear-inertial-number`). A few short aliases of the study's knobs (`--clumps`,
// `--pressure`, ...) are listed once, in spec_fields.cc, and mean the same in every command.
// `campaign_id` is set by the daemon and has no flag. Sweepable fields are an explicit
// allow-list (SweepableFields), two of them composite (material.restitution, servo_gain).
//
// Values are parsed by the field's type: integers exactly (no fraction, no overflow), doubles,
// booleans (true/false), enums by name (case-insensitive, with or without the type prefix:
// `overlap_end`, `RESTITUTION_LAW_OVERLAP_END`); a pressure field (name ending in `_pa`)
// takes a unit suffix (ParsePressure). The request is built as a message: a value is never
// pasted into JSON or any other text.
//
// Thread safety: pure functions (the table is built once, thread-safely).
#pragma once

#include <google/protobuf/descriptor.h>

#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "triax/v1/triax.pb.h"

namespace triax::protocol {

struct SpecField {
  std::string path;                  // "shear.inertial_number"
  std::string flag;                  // "shear-inertial-number" (no leading dashes)
  std::vector<std::string> aliases;  // "inertial-number"
  // The messages to descend into from JobSpec, then the field itself.
  std::vector<const google::protobuf::FieldDescriptor*> parents;
  const google::protobuf::FieldDescriptor* field = nullptr;
  bool pressure = false;  // a pressure [Pa]: accepts unit suffixes
  std::string help;       // "JobSpec.shear.inertial_number (double)"
};

// Every settable scalar field, in descriptor order (depth first).
const std::vector<SpecField>& SpecFields();
// By path (`shear.inertial_number`), flag (`shear-inertial-number`, dashes optional) or
// alias (`inertial-number`). nullptr when none.
const SpecField* FindSpecField(std::string_view name);

// Sets one field from text. InvalidArgument naming the field when the name is unknown (with
// the closest names) or the value does not parse as the field's type.
Status SetSpecField(v1::JobSpec* spec, std::string_view name, std::string_view value);
// Sets one numeric field (a sweep value). InvalidArgument for a non-numeric field, a
// fraction or out-of-range value for an integer field.
Status SetSpecNumber(v1::JobSpec* spec, const SpecField& f, double value);

// The value of a numeric field (0 for a non-numeric one; an unset field reads its default).
double GetSpecNumber(const v1::JobSpec& spec, const SpecField& f);

// A pressure in Pa: a number with an optional unit, `Pa`, `kPa` or `MPa` (case-insensitive,
// spaces allowed before it): "100kPa" = 1e5, "0.4MPa" = 4e5, "1e5Pa" = "1e5" = 1e5. A bare
// number is Pa, but only from 1 kPa: "100" is refused with a hint (100kPa, or 100Pa if meant),
// so that `--pressure 100` cannot run at 100 Pa unnoticed. InvalidArgument naming `what`
// otherwise.
Result<double> ParsePressure(std::string_view text, std::string_view what = "pressure");
// The rule for a pressure given without a unit (a bare number on the command line, a number
// in a JSON file's *_pa field): refused, with the hint, when 0 < |pa| < 1 kPa.
inline constexpr double kBarePressureMinPa = 1000.0;
Status CheckBarePressure(double pa, std::string_view what);
// The same rule in a JSON file (a JobSpec or a SubmitCampaignRequest) as on the command line:
// every *_pa key (and a pressure axis's "values") takes a number of Pa, at least 1 kPa unless
// 0, or a string with a unit ("250Pa", "40kPa"), which is replaced by its number in Pa. The
// text is left as it is when nothing was converted. InvalidArgument naming the key's path.
Status ApplyPressureUnitsInJson(std::string* json);
// One rule for a JSON file and the flags: ApplyPressureUnitsInJson, then, over the keys of
// messages of type `d` (a JobSpec, a SubmitCampaignRequest): an enum value takes the flags'
// spellings ("hertz-mindlin", "HERTZ_MINDLIN" as "CONTACT_MODEL_HERTZ_MINDLIN"), a camelCase
// key (protobuf's json_name, "frictionDeg") is refused naming the proto name, and so is a
// trailing comma ("line L: ..."). InvalidArgument naming the key's path.
Status ApplySpecRulesInJson(std::string* json, const google::protobuf::Descriptor* d);

// The sweep axes' field names (SweepAxis.field), an explicit allow-list: paths of
// SpecFields, plus material.restitution (e_n of both contact types, min = max = the value)
// and servo_gain (compaction's and shear's).
const std::vector<std::string>& SweepableFields();
// The spec paths a sweep field sets (one, or several for the composite ones); empty when
// `name` is not sweepable. Accepts the field's flag and aliases too.
std::vector<const SpecField*> SweepTargets(std::string_view name);
// The canonical sweep name of `name` (its path), or "" when not sweepable.
std::string SweepFieldName(std::string_view name);

// The closest few of `candidates` to `word` (edit distance), for "did you mean" hints;
// empty when none is close.
std::vector<std::string> Closest(std::string_view word, const std::vector<std::string>& candidates,
                                 size_t max = 3);

}  // namespace triax::protocol

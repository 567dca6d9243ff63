#include "triaxial/spec_fields.h"

#include <fmt/format.h>
#include <google/protobuf/struct.pb.h>
#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <map>

namespace triax::protocol {
namespace {

using google::protobuf::Descriptor;
using google::protobuf::FieldDescriptor;
using google::protobuf::Message;
using google::protobuf::Reflection;

// Short names of the study's knobs, the same in every command (and the flags of the CLI
// before one vocabulary: `--clumps`/`--n`, `--pressure`/`--pc`).
const std::map<std::string, std::vector<std::string>>& Aliases() {
  static const auto* kAliases = new std::map<std::string, std::vector<std::string>>{
      {"num_clumps", {"clumps", "n"}},
      {"confining_pressure_pa", {"pressure", "pc"}},
      {"compaction.friction_deg", {"phi-comp"}},
      {"compaction.target_e0", {"target-e0"}},
      {"shear.inertial_number", {"inertial-number"}},
      {"shear.stop_strain", {"stop-strain"}},
      {"numerics.threads", {"threads"}},
      {"sampling.snapshot_strain_interval", {"snapshot-interval"}},
      {"gravity_m_s2.z", {"gravity"}},
  };
  return *kAliases;
}

std::string Lower(std::string_view s);

// An enum value by the flags' rule: its full name or the name without the type's prefix, in
// any case, '-' for '_' ("hertz-mindlin", "HERTZ_MINDLIN", "CONTACT_MODEL_HERTZ_MINDLIN").
// Null when none matches; *names then lists the short names (UNSPECIFIED left out).
const google::protobuf::EnumValueDescriptor* MatchEnumValue(
    const google::protobuf::EnumDescriptor* e, std::string_view value, std::string* names) {
  std::string want = Lower(value);
  std::replace(want.begin(), want.end(), '-', '_');
  // The type prefix: RESTITUTION_LAW_ of RESTITUTION_LAW_FORCE_END.
  const std::string prefix = Lower(e->value(0)->name().substr(
      0, e->value(0)->name().size() - std::string_view("UNSPECIFIED").size()));
  for (int i = 0; i < e->value_count(); ++i) {
    const std::string full = Lower(e->value(i)->name());
    const std::string shortname = full.rfind(prefix, 0) == 0 ? full.substr(prefix.size()) : full;
    if (want == full || want == shortname) return e->value(i);
    if (i > 0) *names += (names->empty() ? "" : ", ") + shortname;
  }
  return nullptr;
}

std::string Lower(std::string_view s) {
  std::string o(s);
  for (char& c : o) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return o;
}

std::string Kebab(std::string_view path) {
  std::string o(path);
  std::replace(o.begin(), o.end(), '.', '-');
  std::replace(o.begin(), o.end(), '_', '-');
  return o;
}

void Collect(const Descriptor* d, const std::string& prefix,
             std::vector<const FieldDescriptor*>& parents, std::vector<SpecField>& out) {
  for (int i = 0; i < d->field_count(); ++i) {
    const FieldDescriptor* f = d->field(i);
    if (f->is_repeated()) continue;
    const std::string path = prefix + f->name();
    if (f->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE) {
      parents.push_back(f);
      Collect(f->message_type(), path + ".", parents, out);
      parents.pop_back();
      continue;
    }
    if (path == "campaign_id") continue;  // set by the daemon
    SpecField s;
    s.path = path;
    s.flag = Kebab(path);
    if (auto it = Aliases().find(path); it != Aliases().end()) s.aliases = it->second;
    s.parents = parents;
    s.field = f;
    s.pressure = f->cpp_type() == FieldDescriptor::CPPTYPE_DOUBLE && path.size() > 3 &&
                 path.compare(path.size() - 3, 3, "_pa") == 0;
    std::string type = f->cpp_type() == FieldDescriptor::CPPTYPE_ENUM
                           ? std::string(f->enum_type()->name())
                           : std::string(f->type_name());
    s.help =
        fmt::format("JobSpec.{} ({}{})", path, type, s.pressure ? " [Pa]; 100kPa, 0.4MPa" : "");
    out.push_back(std::move(s));
  }
}

Message* Leaf(v1::JobSpec* spec, const SpecField& f) {
  Message* m = spec;
  for (const FieldDescriptor* p : f.parents) m = m->GetReflection()->MutableMessage(m, p);
  return m;
}

bool ParseDouble(std::string_view t, double* out) {
  const std::string s(t);
  if (s.empty() || std::isspace(static_cast<unsigned char>(s.front()))) return false;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

template <typename T>
bool ParseInt(std::string_view t, T* out) {
  const char* b = t.data();
  const char* e = t.data() + t.size();
  if (b != e && *b == '+') ++b;
  auto [p, ec] = std::from_chars(b, e, *out);
  return b != e && ec == std::errc() && p == e;
}

size_t EditDistance(std::string_view a, std::string_view b) {
  std::vector<size_t> d(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) d[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t prev = d[0];
    d[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t cur = d[j];
      d[j] = std::min({d[j] + 1, d[j - 1] + 1, prev + (a[i - 1] == b[j - 1] ? 0 : 1)});
      prev = cur;
    }
  }
  return d[b.size()];
}

std::vector<std::string> AllNames() {
  std::vector<std::string> names;
  for (const SpecField& f : SpecFields()) {
    names.push_back(f.path);
    for (const auto& a : f.aliases) names.push_back(a);
  }
  return names;
}

Status SetNumberOn(v1::JobSpec* spec, const SpecField& f, double v);
Status SetFieldOn(v1::JobSpec* spec, std::string_view name, std::string_view value);

}  // namespace

const std::vector<SpecField>& SpecFields() {
  static const auto* kFields = [] {
    auto* out = new std::vector<SpecField>;
    std::vector<const FieldDescriptor*> parents;
    Collect(v1::JobSpec::descriptor(), "", parents, *out);
    return out;
  }();
  return *kFields;
}

const SpecField* FindSpecField(std::string_view name) {
  while (!name.empty() && name.front() == '-') name.remove_prefix(1);
  const std::string k = Kebab(name);
  for (const SpecField& f : SpecFields()) {
    if (f.path == name || f.flag == k) return &f;
    for (const auto& a : f.aliases)
      if (a == k) return &f;
  }
  return nullptr;
}

Result<double> ParsePressure(std::string_view text, std::string_view what) {
  std::string_view t = text;
  while (!t.empty() && std::isspace(static_cast<unsigned char>(t.back()))) t.remove_suffix(1);
  double scale = 1.0;
  const std::string low = Lower(t);
  size_t unit = low.size();
  if (low.size() >= 3 && low.compare(low.size() - 3, 3, "mpa") == 0) {
    scale = 1e6;
    unit = low.size() - 3;
  } else if (low.size() >= 3 && low.compare(low.size() - 3, 3, "kpa") == 0) {
    scale = 1e3;
    unit = low.size() - 3;
  } else if (low.size() >= 2 && low.compare(low.size() - 2, 2, "pa") == 0) {
    unit = low.size() - 2;
  }
  std::string_view num = t.substr(0, unit);
  while (!num.empty() && std::isspace(static_cast<unsigned char>(num.back()))) num.remove_suffix(1);
  double v = 0;
  if (!ParseDouble(num, &v))
    return Status::InvalidField(
        std::string(what),
        fmt::format(
            "'{}' is not a pressure (a number in Pa, or with a unit: 100kPa, 0.4MPa, 1e5Pa)",
            text));
  if (unit == low.size()) TRIAX_RETURN_IF_ERROR(CheckBarePressure(v, what));
  return v * scale;
}

Status CheckBarePressure(double pa, std::string_view what) {
  if (pa != 0.0 && std::fabs(pa) < kBarePressureMinPa)
    return Status::InvalidField(
        std::string(what),
        fmt::format("{:g} has no unit and would be {:g} Pa; write {:g}kPa, or {:g}Pa if Pa is "
                    "meant (a bare number is Pa only from {:g} Pa)",
                    pa, pa, pa, pa, kBarePressureMinPa));
  return Status::Ok();
}

double GetSpecNumber(const v1::JobSpec& spec, const SpecField& f) {
  const Message* m = &spec;
  for (const FieldDescriptor* p : f.parents) m = &m->GetReflection()->GetMessage(*m, p);
  const Reflection* r = m->GetReflection();
  switch (f.field->cpp_type()) {
    case FieldDescriptor::CPPTYPE_DOUBLE:
      return r->GetDouble(*m, f.field);
    case FieldDescriptor::CPPTYPE_FLOAT:
      return r->GetFloat(*m, f.field);
    case FieldDescriptor::CPPTYPE_INT32:
      return r->GetInt32(*m, f.field);
    case FieldDescriptor::CPPTYPE_INT64:
      return static_cast<double>(r->GetInt64(*m, f.field));
    case FieldDescriptor::CPPTYPE_UINT32:
      return r->GetUInt32(*m, f.field);
    case FieldDescriptor::CPPTYPE_UINT64:
      return static_cast<double>(r->GetUInt64(*m, f.field));
    case FieldDescriptor::CPPTYPE_ENUM:
      return r->GetEnumValue(*m, f.field);
    default:
      return 0;
  }
}

Status SetSpecNumber(v1::JobSpec* out, const SpecField& f, double v) {
  // On a copy: a refused value must not even leave an empty sub-message behind.
  v1::JobSpec copy = *out;
  Status st = SetNumberOn(&copy, f, v);
  if (st.ok()) *out = std::move(copy);
  return st;
}

Status SetSpecField(v1::JobSpec* out, std::string_view name, std::string_view value) {
  v1::JobSpec copy = *out;
  Status st = SetFieldOn(&copy, name, value);
  if (st.ok()) *out = std::move(copy);
  return st;
}

namespace {

Status SetNumberOn(v1::JobSpec* spec, const SpecField& f, double v) {
  Message* m = Leaf(spec, f);
  const Reflection* r = m->GetReflection();
  const FieldDescriptor* fd = f.field;
  auto whole = [&](double lo, double hi) -> Status {
    if (!std::isfinite(v) || v != std::floor(v) || v < lo || v > hi)
      return Status::InvalidField(f.path,
                                  fmt::format("{} is not a whole number in [{}, {}]", v, lo, hi));
    return Status::Ok();
  };
  switch (fd->cpp_type()) {
    case FieldDescriptor::CPPTYPE_DOUBLE:
      if (!std::isfinite(v))
        return Status::InvalidField(f.path, fmt::format("{} is not finite", v));
      r->SetDouble(m, fd, v);
      return Status::Ok();
    case FieldDescriptor::CPPTYPE_FLOAT:
      r->SetFloat(m, fd, static_cast<float>(v));
      return Status::Ok();
    case FieldDescriptor::CPPTYPE_INT32:
      TRIAX_RETURN_IF_ERROR(
          whole(std::numeric_limits<int32_t>::min(), std::numeric_limits<int32_t>::max()));
      r->SetInt32(m, fd, static_cast<int32_t>(v));
      return Status::Ok();
    case FieldDescriptor::CPPTYPE_INT64:
      TRIAX_RETURN_IF_ERROR(whole(-9.007199254740992e15, 9.007199254740992e15));
      r->SetInt64(m, fd, static_cast<int64_t>(v));
      return Status::Ok();
    case FieldDescriptor::CPPTYPE_UINT32:
      TRIAX_RETURN_IF_ERROR(whole(0, std::numeric_limits<uint32_t>::max()));
      r->SetUInt32(m, fd, static_cast<uint32_t>(v));
      return Status::Ok();
    case FieldDescriptor::CPPTYPE_UINT64:
      TRIAX_RETURN_IF_ERROR(whole(0, 9.007199254740992e15));
      r->SetUInt64(m, fd, static_cast<uint64_t>(v));
      return Status::Ok();
    case FieldDescriptor::CPPTYPE_ENUM: {  // by number: a campaign axis of enum values
      TRIAX_RETURN_IF_ERROR(
          whole(std::numeric_limits<int32_t>::min(), std::numeric_limits<int32_t>::max()));
      const auto* e = fd->enum_type();
      if (!e->FindValueByNumber(static_cast<int>(v))) {
        std::string known;
        for (int i = 0; i < e->value_count(); ++i)
          known +=
              fmt::format("{}{} ({})", i ? ", " : "", e->value(i)->number(), e->value(i)->name());
        return Status::InvalidField(f.path, fmt::format("{} is not one of {}", v, known));
      }
      r->SetEnumValue(m, fd, static_cast<int>(v));
      return Status::Ok();
    }
    default:
      return Status::InvalidField(f.path, "not a numeric field");
  }
}

Status SetFieldOn(v1::JobSpec* spec, std::string_view name, std::string_view value) {
  const SpecField* f = FindSpecField(name);
  if (!f) {
    std::string hint;
    const auto close = Closest(name, AllNames());
    if (!close.empty()) {
      hint = "; did you mean ";
      for (size_t i = 0; i < close.size(); ++i) hint += (i ? ", " : "") + close[i];
      hint += "?";
    }
    return Status::InvalidField(std::string(name), "not a field of JobSpec" + hint);
  }
  Message* m = Leaf(spec, *f);
  const Reflection* r = m->GetReflection();
  const FieldDescriptor* fd = f->field;
  auto bad = [&](std::string_view expected) {
    return Status::InvalidField(f->path,
                                fmt::format("'{}' is not {}", std::string(value), expected));
  };
  switch (fd->cpp_type()) {
    case FieldDescriptor::CPPTYPE_STRING:
      r->SetString(m, fd, std::string(value));
      return Status::Ok();
    case FieldDescriptor::CPPTYPE_BOOL: {
      const std::string v = Lower(value);
      if (v != "true" && v != "false" && v != "1" && v != "0") return bad("true or false");
      r->SetBool(m, fd, v == "true" || v == "1");
      return Status::Ok();
    }
    case FieldDescriptor::CPPTYPE_ENUM: {
      std::string names;
      const auto* ev = MatchEnumValue(fd->enum_type(), value, &names);
      if (!ev) return bad("one of " + names);
      r->SetEnumValue(m, fd, ev->number());
      return Status::Ok();
    }
    case FieldDescriptor::CPPTYPE_INT32: {
      int32_t v;
      if (!ParseInt(value, &v)) return bad("a whole number in [-2147483648, 2147483647]");
      r->SetInt32(m, fd, v);
      return Status::Ok();
    }
    case FieldDescriptor::CPPTYPE_INT64: {
      int64_t v;
      if (!ParseInt(value, &v))
        return bad("a whole number in [-9223372036854775808, 9223372036854775807]");
      r->SetInt64(m, fd, v);
      return Status::Ok();
    }
    case FieldDescriptor::CPPTYPE_UINT32: {
      uint32_t v;
      if (!ParseInt(value, &v)) return bad("a whole number in [0, 4294967295]");
      r->SetUInt32(m, fd, v);
      return Status::Ok();
    }
    case FieldDescriptor::CPPTYPE_UINT64: {
      uint64_t v;
      if (!ParseInt(value, &v)) return bad("a whole number in [0, 18446744073709551615]");
      r->SetUInt64(m, fd, v);
      return Status::Ok();
    }
    case FieldDescriptor::CPPTYPE_DOUBLE:
    case FieldDescriptor::CPPTYPE_FLOAT: {
      double v = 0;
      if (f->pressure) {
        auto p = ParsePressure(value, f->path);
        if (!p.ok()) return p.status();
        v = *p;
      } else if (!ParseDouble(value, &v)) {
        return bad("a number");
      }
      if (fd->cpp_type() == FieldDescriptor::CPPTYPE_FLOAT)
        r->SetFloat(m, fd, static_cast<float>(v));
      else
        r->SetDouble(m, fd, v);
      return Status::Ok();
    }
    default:
      return bad("settable");
  }
}

}  // namespace

const std::vector<std::string>& SweepableFields() {
  static const std::vector<std::string> kFields = {"confining_pressure_pa",
                                                   "num_clumps",
                                                   "seed",
                                                   "compaction.friction_deg",
                                                   "compaction.target_e0",
                                                   "compaction.max_wall_speed_m_s",
                                                   "compaction.servo_gain",
                                                   "compaction.unbalanced_max",
                                                   "compaction.bounding_fraction",
                                                   "compaction.servo_memory",
                                                   "compaction.pressure_tolerance",
                                                   "shear.servo_gain",
                                                   "shear.inertial_number",
                                                   "numerics.time_step_factor",
                                                   "numerics.skin_factor",
                                                   "numerics.contact_precision",
                                                   "gravity_m_s2.z",
                                                   "sampling.strain_interval",
                                                   "material.restitution",
                                                   "servo_gain"};
  return kFields;
}

std::vector<const SpecField*> SweepTargets(std::string_view name) {
  std::vector<std::string> paths;
  if (name == "material.restitution" || name == "material-restitution") {
    paths = {"material.particle_particle.restitution_min",
             "material.particle_particle.restitution_max", "material.particle_wall.restitution_min",
             "material.particle_wall.restitution_max"};
  } else if (name == "servo_gain" || name == "servo-gain") {
    paths = {"compaction.servo_gain", "shear.servo_gain"};
  } else {
    const SpecField* f = FindSpecField(name);
    if (!f) return {};
    if (std::find(SweepableFields().begin(), SweepableFields().end(), f->path) ==
        SweepableFields().end())
      return {};
    paths = {f->path};
  }
  std::vector<const SpecField*> out;
  for (const auto& p : paths) out.push_back(FindSpecField(p));
  return out;
}

std::string SweepFieldName(std::string_view name) {
  if (name == "material.restitution" || name == "material-restitution")
    return "material.restitution";
  if (name == "servo_gain" || name == "servo-gain") return "servo_gain";
  auto t = SweepTargets(name);
  return t.size() == 1 ? t[0]->path : "";
}

std::vector<std::string> Closest(std::string_view word, const std::vector<std::string>& candidates,
                                 size_t max) {
  while (!word.empty() && word.front() == '-') word.remove_prefix(1);
  const std::string w = Kebab(Lower(word));
  std::vector<std::pair<size_t, std::string>> scored;
  for (const auto& c : candidates) {
    std::string_view cv = c;
    while (!cv.empty() && cv.front() == '-') cv.remove_prefix(1);
    const size_t d = EditDistance(w, Kebab(Lower(cv)));
    const bool prefix = w.size() >= 3 && Kebab(Lower(cv)).rfind(w, 0) == 0;
    if (d <= std::max<size_t>(2, w.size() / 3) || prefix) scored.emplace_back(prefix ? 0 : d, c);
  }
  std::stable_sort(scored.begin(), scored.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<std::string> out;
  for (const auto& [d, c] : scored) {
    if (out.size() >= max) break;
    if (std::find(out.begin(), out.end(), c) == out.end()) out.push_back(c);
  }
  return out;
}

namespace {

// A key naming a pressure in Pa: a *_pa field by its proto name or its JSON (camelCase) name.
bool IsPressureKey(const std::string& k) {
  return (k.size() > 3 && k.compare(k.size() - 3, 3, "_pa") == 0) ||
         (k.size() > 2 && k.compare(k.size() - 2, 2, "Pa") == 0);
}

// Applies the pressure rule to one value of a pressure key; sets *changed when a string
// became a number.
Status PressureValue(google::protobuf::Value* v, const std::string& path, bool* changed) {
  if (v->kind_case() == google::protobuf::Value::kNumberValue)
    return CheckBarePressure(v->number_value(), path);
  if (v->kind_case() == google::protobuf::Value::kStringValue) {
    auto p = ParsePressure(v->string_value(), path);
    if (!p.ok()) return p.status();
    v->set_number_value(*p);
    *changed = true;
  }
  return Status::Ok();  // anything else: the message parser says what is wrong
}

Status WalkPressures(google::protobuf::Value* v, const std::string& path, bool* changed,
                     bool* big_number);

Status WalkStruct(google::protobuf::Struct* st, const std::string& path, bool* changed,
                  bool* big_number) {
  auto& fields = *st->mutable_fields();
  // A sweep axis {"field": "confining_pressure_pa", "values": [...]}: its values are
  // pressures too.
  bool pressure_axis = false;
  if (auto f = fields.find("field");
      f != fields.end() && f->second.kind_case() == google::protobuf::Value::kStringValue) {
    const SpecField* sf = FindSpecField(f->second.string_value());
    pressure_axis = (sf && sf->pressure) || IsPressureKey(f->second.string_value());
  }
  for (auto& [key, value] : fields) {
    const std::string where = path.empty() ? key : path + "." + key;
    if (IsPressureKey(key) || (pressure_axis && key == "values")) {
      if (value.kind_case() == google::protobuf::Value::kListValue) {
        auto* list = value.mutable_list_value();
        for (int i = 0; i < list->values_size(); ++i)
          TRIAX_RETURN_IF_ERROR(
              PressureValue(list->mutable_values(i), fmt::format("{}[{}]", where, i), changed));
      } else {
        TRIAX_RETURN_IF_ERROR(PressureValue(&value, where, changed));
      }
      continue;
    }
    TRIAX_RETURN_IF_ERROR(WalkPressures(&value, where, changed, big_number));
  }
  return Status::Ok();
}

Status WalkPressures(google::protobuf::Value* v, const std::string& path, bool* changed,
                     bool* big_number) {
  switch (v->kind_case()) {
    case google::protobuf::Value::kStructValue:
      return WalkStruct(v->mutable_struct_value(), path, changed, big_number);
    case google::protobuf::Value::kListValue: {
      auto* list = v->mutable_list_value();
      for (int i = 0; i < list->values_size(); ++i)
        TRIAX_RETURN_IF_ERROR(WalkPressures(list->mutable_values(i), fmt::format("{}[{}]", path, i),
                                            changed, big_number));
      return Status::Ok();
    }
    case google::protobuf::Value::kNumberValue:
      if (std::fabs(v->number_value()) >= 9007199254740992.0) *big_number = true;  // 2^53
      return Status::Ok();
    default:
      return Status::Ok();
  }
}

}  // namespace

Status ApplyPressureUnitsInJson(std::string* json) {
  google::protobuf::Struct root;
  google::protobuf::util::JsonParseOptions opts;
  if (!google::protobuf::util::JsonStringToMessage(*json, &root, opts).ok())
    return Status::Ok();  // not a JSON object: the message parser reports it
  bool changed = false, big_number = false;
  TRIAX_RETURN_IF_ERROR(WalkStruct(&root, "", &changed, &big_number));
  if (!changed) return Status::Ok();  // the text as written (64-bit integers exact)
  if (big_number)
    return Status::InvalidArgument(
        "a number of 2^53 or more beside a pressure with a unit: write 64-bit integers (seed) "
        "as strings, \"12345678901234567890\"");
  std::string out;
  if (!google::protobuf::util::MessageToJsonString(root, &out).ok())
    return Status::Internal("cannot print the JSON back");
  *json = std::move(out);
  return Status::Ok();
}

namespace {

// A comma before '}' or ']', outside strings: "line L: ...", or "".
std::string TrailingComma(const std::string& text) {
  bool in_string = false, escaped = false;
  int line = 1, comma_line = 0;
  bool after_comma = false;
  for (char ch : text) {
    if (ch == '\n') ++line;
    if (in_string) {
      if (escaped)
        escaped = false;
      else if (ch == '\\')
        escaped = true;
      else if (ch == '"')
        in_string = false;
      continue;
    }
    if (std::isspace(static_cast<unsigned char>(ch))) continue;
    if ((ch == '}' || ch == ']') && after_comma)
      return fmt::format("line {}: a trailing comma before '{}' (JSON allows none)", comma_line,
                         ch);
    after_comma = ch == ',';
    if (after_comma) comma_line = line;
    if (ch == '"') in_string = true;
  }
  return "";
}

Status WalkSpecValue(google::protobuf::Value* v, const FieldDescriptor* f, const std::string& path,
                     bool* changed);

Status WalkSpecStruct(google::protobuf::Struct* st, const Descriptor* d, const std::string& path,
                      bool* changed) {
  for (auto& [key, value] : *st->mutable_fields()) {
    const std::string where = path.empty() ? key : path + "." + key;
    const FieldDescriptor* f = d->FindFieldByName(key);
    if (!f) {
      // protobuf's JSON parser also takes the camelCase json_name ("frictionDeg"): the flags,
      // `--set`, the outputs and the docs all spell a field by its proto name, and so must a
      // file.
      for (int i = 0; i < d->field_count() && !f; ++i)
        if (d->field(i)->json_name() == key) f = d->field(i);
      if (f)
        return Status::InvalidArgument(fmt::format(
            "{}: not a field name; write {} (fields are spelled by their proto names, as the "
            "flags and every output spell them; protobuf's JSON printers write them with "
            "preserve_proto_field_names)",
            where, path.empty() ? f->name() : path + "." + f->name()));
      continue;  // unknown: the message parser names it
    }
    TRIAX_RETURN_IF_ERROR(WalkSpecValue(&value, f, where, changed));
  }
  return Status::Ok();
}

Status WalkSpecValue(google::protobuf::Value* v, const FieldDescriptor* f, const std::string& path,
                     bool* changed) {
  if (v->kind_case() == google::protobuf::Value::kListValue && f->is_repeated()) {
    auto* list = v->mutable_list_value();
    for (int i = 0; i < list->values_size(); ++i)
      TRIAX_RETURN_IF_ERROR(
          WalkSpecValue(list->mutable_values(i), f, fmt::format("{}[{}]", path, i), changed));
    return Status::Ok();
  }
  if (f->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE &&
      v->kind_case() == google::protobuf::Value::kStructValue &&
      f->message_type()->file()->package() != "google.protobuf")
    return WalkSpecStruct(v->mutable_struct_value(), f->message_type(), path, changed);
  if (f->cpp_type() == FieldDescriptor::CPPTYPE_ENUM &&
      v->kind_case() == google::protobuf::Value::kStringValue) {
    std::string names;
    const auto* ev = MatchEnumValue(f->enum_type(), v->string_value(), &names);
    // None: the message parser names the field (and a campaign file's "mode": "cross" is
    // read by the CLI's own rule for it).
    if (ev && ev->name() != v->string_value()) {
      v->set_string_value(ev->name());
      *changed = true;
    }
  }
  return Status::Ok();
}

}  // namespace

Status ApplySpecRulesInJson(std::string* json, const Descriptor* d) {
  if (std::string tc = TrailingComma(*json); !tc.empty()) return Status::InvalidArgument(tc);
  TRIAX_RETURN_IF_ERROR(ApplyPressureUnitsInJson(json));
  google::protobuf::Struct root;
  if (!google::protobuf::util::JsonStringToMessage(*json, &root).ok())
    return Status::Ok();  // not a JSON object: the message parser reports it
  bool changed = false, big_number = false;
  TRIAX_RETURN_IF_ERROR(WalkSpecStruct(&root, d, "", &changed));
  if (!changed) return Status::Ok();
  google::protobuf::Value whole;
  *whole.mutable_struct_value() = root;
  bool ignored = false;
  TRIAX_RETURN_IF_ERROR(WalkPressures(&whole, "", &ignored, &big_number));
  if (big_number)
    return Status::InvalidArgument(
        "a number of 2^53 or more beside an enum value by its short name: write 64-bit "
        "integers (seed) as strings, \"12345678901234567890\"");
  std::string out;
  if (!google::protobuf::util::MessageToJsonString(root, &out).ok())
    return Status::Internal("cannot print the JSON back");
  *json = std::move(out);
  return Status::Ok();
}

}  // namespace triax::protocol

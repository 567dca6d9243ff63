#include "triaxial/report.h"

#include <fmt/format.h>

namespace triax::protocol {

using google::protobuf::FieldDescriptor;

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

std::string ResultToJson(const v1::JobResult& r) { return v1::ToJson(r); }

std::string SampleCsvHeader() {
  const auto* d = v1::Sample::descriptor();
  std::string h;
  for (int i = 0; i < d->field_count(); ++i) {
    if (i) h += ',';
    h += d->field(i)->name();
  }
  return h;
}

std::string SampleCsvRow(const v1::Sample& s) {
  const auto* d = v1::Sample::descriptor();
  const auto* r = s.GetReflection();
  std::string row;
  for (int i = 0; i < d->field_count(); ++i) {
    const FieldDescriptor* f = d->field(i);
    if (i) row += ',';
    if (f->has_presence() && !r->HasField(s, f)) continue;  // undefined: empty
    switch (f->cpp_type()) {
      case FieldDescriptor::CPPTYPE_INT32:
        row += std::to_string(r->GetInt32(s, f));
        break;
      case FieldDescriptor::CPPTYPE_INT64:
        row += std::to_string(r->GetInt64(s, f));
        break;
      case FieldDescriptor::CPPTYPE_UINT32:
        row += std::to_string(r->GetUInt32(s, f));
        break;
      case FieldDescriptor::CPPTYPE_UINT64:
        row += std::to_string(r->GetUInt64(s, f));
        break;
      case FieldDescriptor::CPPTYPE_DOUBLE:
        row += fmt::format("{:.17g}", r->GetDouble(s, f));
        break;
      case FieldDescriptor::CPPTYPE_FLOAT:
        row += fmt::format("{:.9g}", r->GetFloat(s, f));
        break;
      case FieldDescriptor::CPPTYPE_BOOL:
        row += r->GetBool(s, f) ? "true" : "false";
        break;
      case FieldDescriptor::CPPTYPE_ENUM:
        row += r->GetEnum(s, f)->name();
        break;
      default:
        break;  // Sample has no strings or messages
    }
  }
  return row;
}

}  // namespace triax::protocol

// NonFiniteFields: the double and float fields of a message (nested messages and repeated
// fields included) that hold NaN or an infinity, by path ("compaction.wall_time_s",
// "box_lo_m[2]"). What a stored result or sample must not carry: the engine never emits
// one (src/dem: "no NaN leaves the engine"), so one in an archive or a database is forged
// or corrupt, and the analyses and charts would turn it into gnuplot's "undefined
// variable: nan". Used by `triaxd --import` (refuses it) and the analyses (leave it out).
//
// Thread safety: pure function.
#pragma once

#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>

#include <cmath>
#include <string>
#include <vector>

namespace triax::v1 {

// Appends the paths of the non-finite fields of `m` (prefix + field name) to *out, at most
// `max` in all; returns whether any was found.
inline bool NonFiniteFields(const google::protobuf::Message& m, std::vector<std::string>* out,
                            const std::string& prefix = "", size_t max = 8) {
  using google::protobuf::FieldDescriptor;
  const auto* refl = m.GetReflection();
  std::vector<const FieldDescriptor*> fields;
  refl->ListFields(m, &fields);  // set fields only (an unset optional is not a value)
  bool found = false;
  for (const FieldDescriptor* f : fields) {
    if (out->size() >= max) return true;
    const std::string path = prefix + f->name();
    auto bad = [&](double v, int i) {
      if (std::isfinite(v)) return;
      found = true;
      if (out->size() < max) out->push_back(i < 0 ? path : path + "[" + std::to_string(i) + "]");
    };
    switch (f->cpp_type()) {
      case FieldDescriptor::CPPTYPE_DOUBLE:
        if (f->is_repeated()) {
          for (int i = 0; i < refl->FieldSize(m, f); ++i) bad(refl->GetRepeatedDouble(m, f, i), i);
        } else {
          bad(refl->GetDouble(m, f), -1);
        }
        break;
      case FieldDescriptor::CPPTYPE_FLOAT:
        if (f->is_repeated()) {
          for (int i = 0; i < refl->FieldSize(m, f); ++i) bad(refl->GetRepeatedFloat(m, f, i), i);
        } else {
          bad(refl->GetFloat(m, f), -1);
        }
        break;
      case FieldDescriptor::CPPTYPE_MESSAGE:
        if (f->is_repeated()) {
          for (int i = 0; i < refl->FieldSize(m, f); ++i)
            found |= NonFiniteFields(refl->GetRepeatedMessage(m, f, i), out,
                                     path + "[" + std::to_string(i) + "].", max);
        } else {
          found |= NonFiniteFields(refl->GetMessage(m, f), out, path + ".", max);
        }
        break;
      default:
        break;
    }
  }
  return found;
}

// The first non-finite field's path, or "" when every number is finite.
inline std::string FirstNonFiniteField(const google::protobuf::Message& m) {
  std::vector<std::string> out;
  NonFiniteFields(m, &out, "", 1);
  return out.empty() ? "" : out.front();
}

}  // namespace triax::v1

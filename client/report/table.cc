#include "client/report/table.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <sstream>

#include "client/report/print.h"
#include "client/report/progress.h"

namespace triax::client {
namespace {

using google::protobuf::Descriptor;
using google::protobuf::FieldDescriptor;
using google::protobuf::Message;

std::vector<std::string> Split(const std::string& path) {
  std::vector<std::string> parts;
  std::stringstream ss(path);
  std::string p;
  while (std::getline(ss, p, '.')) parts.push_back(p);
  return parts;
}

// The fields along `path` from `d`; empty when a part names no field (or a non-message one
// comes before the end).
std::vector<const FieldDescriptor*> Resolve(const Descriptor* d, const std::string& path) {
  std::vector<const FieldDescriptor*> out;
  for (const std::string& part : Split(path)) {
    if (!d) return {};
    const FieldDescriptor* f = d->FindFieldByName(part);
    if (!f || f->is_repeated()) return {};
    out.push_back(f);
    d = f->message_type();
  }
  return out;
}

// "JOB_STATE_RUNNING" -> "RUNNING": the value name without its enum type's prefix
// (JobState -> JOB_STATE_).
std::string EnumShort(const google::protobuf::EnumValueDescriptor* v) {
  std::string prefix;
  for (char c : v->type()->name()) {
    if (std::isupper(static_cast<unsigned char>(c)) && !prefix.empty()) prefix += '_';
    prefix += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  }
  prefix += '_';
  const std::string& n = v->name();
  return n.rfind(prefix, 0) == 0 ? n.substr(prefix.size()) : n;
}

bool Numeric(const std::string& s) {
  if (s == "-" || s == "--") return true;
  if (s.empty()) return false;
  char* end = nullptr;
  (void)std::strtod(s.c_str(), &end);
  return end && (*end == '\0' || (*end == '%' && end[1] == '\0'));
}

}  // namespace

std::string ColumnHeader(const Descriptor* d, const std::string& path) {
  const auto fields = Resolve(d, path);
  if (fields.empty()) {
    std::fprintf(stderr, "internal error: %s has no field %s\n", d->full_name().c_str(),
                 path.c_str());
    std::abort();
  }
  std::string h;
  for (size_t i = fields.size() > 1 ? 1 : 0; i < fields.size(); ++i)
    h += (h.empty() ? "" : ".") + fields[i]->name();
  return h;
}

std::string ColumnCell(const Message& m, const Column& c) {
  const auto fields = Resolve(m.GetDescriptor(), c.path);
  if (fields.empty()) return "?";
  const Message* at = &m;
  for (size_t i = 0; i + 1 < fields.size(); ++i) {
    if (!at->GetReflection()->HasField(*at, fields[i])) return "-";
    at = &at->GetReflection()->GetMessage(*at, fields[i]);
  }
  const FieldDescriptor* f = fields.back();
  const auto* r = at->GetReflection();
  if (f->has_presence() && !r->HasField(*at, f)) return "-";
  auto number = [&]() -> double {
    switch (f->cpp_type()) {
      case FieldDescriptor::CPPTYPE_INT32:
        return r->GetInt32(*at, f);
      case FieldDescriptor::CPPTYPE_INT64:
        return static_cast<double>(r->GetInt64(*at, f));
      case FieldDescriptor::CPPTYPE_UINT32:
        return r->GetUInt32(*at, f);
      case FieldDescriptor::CPPTYPE_UINT64:
        return static_cast<double>(r->GetUInt64(*at, f));
      case FieldDescriptor::CPPTYPE_DOUBLE:
        return r->GetDouble(*at, f);
      case FieldDescriptor::CPPTYPE_FLOAT:
        return r->GetFloat(*at, f);
      default:
        return 0;
    }
  };
  switch (c.format) {
    case Column::Format::kPercent:
      return fmt::format("{:.1f}%", 100 * number());
    case Column::Format::kDuration:
      return FormatEta(number());
    case Column::Format::kClock: {
      const double ms = number();
      if (ms <= 0) return "--";
      const std::time_t t = static_cast<std::time_t>(ms / 1000);
      std::tm tm{};
      localtime_r(&t, &tm);
      char buf[32];
      std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", &tm);
      return buf;
    }
    case Column::Format::kAuto:
      break;
  }
  switch (f->cpp_type()) {
    case FieldDescriptor::CPPTYPE_STRING:
      return Printable(r->GetString(*at, f));
    case FieldDescriptor::CPPTYPE_ENUM: {
      const auto* v = r->GetEnum(*at, f);
      return v->number() == 0 ? "-" : EnumShort(v);
    }
    case FieldDescriptor::CPPTYPE_BOOL:
      return r->GetBool(*at, f) ? "true" : "false";
    case FieldDescriptor::CPPTYPE_INT32:
      return std::to_string(r->GetInt32(*at, f));
    case FieldDescriptor::CPPTYPE_INT64:
      return std::to_string(r->GetInt64(*at, f));
    case FieldDescriptor::CPPTYPE_UINT32:
      return std::to_string(r->GetUInt32(*at, f));
    case FieldDescriptor::CPPTYPE_UINT64:
      return std::to_string(r->GetUInt64(*at, f));
    case FieldDescriptor::CPPTYPE_DOUBLE:
    case FieldDescriptor::CPPTYPE_FLOAT:
      return fmt::format("{:.6g}", number());
    default:
      return "?";
  }
}

std::string TableText(const std::vector<std::string>& header,
                      const std::vector<std::vector<std::string>>& rows) {
  std::vector<size_t> w(header.size());
  std::vector<bool> right(header.size(), !rows.empty());
  for (size_t i = 0; i < header.size(); ++i) w[i] = header[i].size();
  for (const auto& r : rows)
    for (size_t i = 0; i < r.size() && i < w.size(); ++i) {
      w[i] = std::max(w[i], r[i].size());
      if (!Numeric(r[i])) right[i] = false;
    }
  std::string out;
  auto line = [&](const std::vector<std::string>& r) {
    std::string l;
    for (size_t i = 0; i < r.size() && i < w.size(); ++i) {
      const std::string pad(w[i] - r[i].size(), ' ');
      if (i) l += "  ";
      l += right[i] ? pad + r[i] : r[i] + pad;
    }
    while (!l.empty() && l.back() == ' ') l.pop_back();
    out += l;
    out += '\n';
  };
  line(header);
  for (const auto& r : rows) line(r);
  return out;
}

std::string MessageTable(const Descriptor* d, const std::vector<Column>& columns,
                         const std::vector<const Message*>& rows) {
  std::vector<std::string> header;
  for (const Column& c : columns) header.push_back(ColumnHeader(d, c.path));
  std::vector<std::vector<std::string>> cells;
  for (const Message* m : rows) {
    std::vector<std::string> row;
    for (const Column& c : columns) row.push_back(ColumnCell(*m, c));
    cells.push_back(std::move(row));
  }
  return TableText(header, cells);
}

}  // namespace triax::client

#include "client/report/print.h"

#include <fmt/format.h>
#include <google/protobuf/struct.pb.h>
#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <vector>

#include "analysis/study.h"
#include "triax/v1/json.h"

namespace triax::client {
namespace {

std::string Cell(const v1::AnalysisRow& row, int i) {
  if (i >= row.cells_size()) return "-";
  const auto& c = row.cells(i);
  switch (c.kind_case()) {
    case v1::AnalysisValue::kNumber:
      return fmt::format("{:.6g}", c.number());
    case v1::AnalysisValue::kText:
      return c.text().empty() ? "-" : Printable(c.text());
    default:
      return "-";
  }
}

// Columns padded to their widest cell; numbers right-aligned, text left-aligned.
void Table(const std::vector<std::string>& header,
           const std::vector<std::vector<std::string>>& rows, const std::vector<bool>& numeric,
           std::string* out) {
  std::vector<size_t> w(header.size());
  for (size_t i = 0; i < header.size(); ++i) w[i] = header[i].size();
  for (const auto& r : rows)
    for (size_t i = 0; i < r.size() && i < w.size(); ++i) w[i] = std::max(w[i], r[i].size());
  auto line = [&](const std::vector<std::string>& cells) {
    std::string l;
    for (size_t i = 0; i < w.size(); ++i) {
      const std::string& c = i < cells.size() ? cells[i] : std::string("-");
      const std::string pad(w[i] - std::min(w[i], c.size()), ' ');
      l += (i ? "  " : "") + (numeric[i] ? pad + c : c + pad);
    }
    while (!l.empty() && l.back() == ' ') l.pop_back();
    *out += l + "\n";
  };
  line(header);
  for (const auto& r : rows) line(r);
}

google::protobuf::Value Str(const std::string& s) {
  google::protobuf::Value v;
  v.set_string_value(s);
  return v;
}
google::protobuf::Value Num(double d) {
  google::protobuf::Value v;
  if (std::isfinite(d))
    v.set_number_value(d);
  else
    v.set_null_value(google::protobuf::NULL_VALUE);
  return v;
}
google::protobuf::Value Bool(bool b) {
  google::protobuf::Value v;
  v.set_bool_value(b);
  return v;
}

// The code point of the Unicode bidirectional control that starts at s[i] (UTF-8), or 0.
// They reorder the text after them on the terminal (and in most viewers): a name holding
// U+202E (RIGHT-TO-LEFT OVERRIDE) prints "job-evil" as "live-boj", U+2066..U+2069 isolate
// what follows. U+061C ALM; U+200E/U+200F LRM/RLM; U+202A..U+202E embeddings and overrides;
// U+2066..U+2069 isolates; U+2028/U+2029 line and paragraph separators (a line break).
unsigned BidiControl(std::string_view s, size_t i) {
  const auto b = [&](size_t k) { return static_cast<unsigned char>(s[k]); };
  if (b(i) == 0xd8 && i + 1 < s.size() && b(i + 1) == 0x9c) return 0x061c;
  if (b(i) != 0xe2 || i + 2 >= s.size()) return 0;
  const unsigned cp = 0x2000u | ((b(i + 1) & 0x3fu) << 6) | (b(i + 2) & 0x3fu);
  if ((b(i + 1) & 0xc0) != 0x80 || (b(i + 2) & 0xc0) != 0x80) return 0;
  const bool bidi = cp == 0x200e || cp == 0x200f || (cp >= 0x2028 && cp <= 0x202e) ||
                    (cp >= 0x2066 && cp <= 0x2069);
  return bidi ? cp : 0;
}

}  // namespace

std::string Printable(std::string_view s) {
  std::string o;
  o.reserve(s.size());
  for (size_t i = 0; i < s.size(); ++i) {
    const auto u = static_cast<unsigned char>(s[i]);
    if (u == '\n') {
      o += "\\n";
    } else if (u == '\r') {
      o += "\\r";
    } else if (u == '\t') {
      o += "\\t";
    } else if (u < 0x20 || u == 0x7f) {
      o += fmt::format("\\x{:02x}", u);
    } else if (u == 0xc2 && i + 1 < s.size() && static_cast<unsigned char>(s[i + 1]) >= 0x80 &&
               static_cast<unsigned char>(s[i + 1]) <= 0x9f) {
      o += fmt::format("\\u{:04x}", static_cast<unsigned char>(s[++i]));
    } else if (const unsigned cp = BidiControl(s, i)) {
      o += fmt::format("\\u{:04x}", cp);
      i += cp == 0x061c ? 1 : 2;
    } else {
      o += s[i];
    }
  }
  return o;
}

std::string ReportText(const v1::AnalysisReport& r) {
  std::string out = fmt::format("{} of campaign {}: {}\n", analysis::AnalysisKindName(r.kind()),
                                Printable(r.campaign_id()), Printable(r.title()));
  for (const auto& t : r.tables()) {
    out += fmt::format("\n{} ({}, {} rows)\n", Printable(t.title()), Printable(t.name()),
                       t.rows_size());
    if (t.bulk()) {
      out += "  (curves: see --json or --plot)\n";
      continue;
    }
    if (t.rows_size() == 0) continue;
    std::vector<std::string> header;
    std::vector<bool> numeric(t.columns_size(), true);
    for (int i = 0; i < t.columns_size(); ++i) {
      const auto& c = t.columns(i);
      header.push_back(
          Printable(c.unit().empty() ? c.name() : fmt::format("{} [{}]", c.name(), c.unit())));
    }
    std::vector<std::vector<std::string>> rows;
    for (const auto& row : t.rows()) {
      std::vector<std::string> cells;
      for (int i = 0; i < t.columns_size(); ++i) {
        cells.push_back(Cell(row, i));
        if (i < row.cells_size() && row.cells(i).kind_case() == v1::AnalysisValue::kText)
          numeric[i] = false;
      }
      rows.push_back(std::move(cells));
    }
    Table(header, rows, numeric, &out);
  }
  if (!r.fits().empty()) {
    out += "\nline fits y = slope x + intercept\n";
    std::vector<std::vector<std::string>> rows;
    for (const auto& f : r.fits()) {
      if (!f.ok()) {
        rows.push_back({Printable(f.name()), Printable(f.x_column()), Printable(f.y_column()), "-",
                        "-", "-", "-", std::to_string(f.n()), "-"});
        continue;
      }
      rows.push_back(
          {Printable(f.name()), Printable(f.x_column()), Printable(f.y_column()),
           fmt::format("{:+.5g}", f.slope()), f.n() > 2 ? fmt::format("{:.2g}", f.slope_se()) : "-",
           fmt::format("{:.5g}", f.intercept()), fmt::format("{:.3f}", f.r2()),
           std::to_string(f.n()), fmt::format("[{:.4g}, {:.4g}]", f.x_min(), f.x_max())});
    }
    Table({"fit", "x", "y", "slope", "slope_se", "intercept", "R2", "n", "x range"}, rows,
          {false, false, false, true, true, true, true, true, false}, &out);
  }
  if (!r.notes().empty()) {
    out += "\n";
    for (const auto& n : r.notes()) out += "note: " + Printable(n) + "\n";
  }
  return out;
}

std::string ReportJson(const v1::AnalysisReport& r) {
  google::protobuf::Struct root;
  auto& f = *root.mutable_fields();
  f["campaign_id"] = Str(r.campaign_id());
  f["kind"] = Str(analysis::AnalysisKindName(r.kind()));
  f["title"] = Str(r.title());
  auto* tables = f["tables"].mutable_list_value();
  for (const auto& t : r.tables()) {
    google::protobuf::Value tv;
    auto& tf = *tv.mutable_struct_value()->mutable_fields();
    tf["name"] = Str(t.name());
    tf["title"] = Str(t.title());
    tf["bulk"] = Bool(t.bulk());
    auto* cols = tf["columns"].mutable_list_value();
    for (const auto& c : t.columns()) {
      google::protobuf::Value cv;
      auto& cf = *cv.mutable_struct_value()->mutable_fields();
      cf["name"] = Str(c.name());
      cf["unit"] = Str(c.unit());
      cf["description"] = Str(c.description());
      if (!c.symbol().empty()) cf["symbol"] = Str(c.symbol());
      *cols->add_values() = std::move(cv);
    }
    auto* rows = tf["rows"].mutable_list_value();
    for (const auto& row : t.rows()) {
      google::protobuf::Value rv;
      auto& rf = *rv.mutable_struct_value()->mutable_fields();
      for (int i = 0; i < t.columns_size(); ++i) {
        google::protobuf::Value cell;
        if (i < row.cells_size() && row.cells(i).kind_case() == v1::AnalysisValue::kNumber)
          cell = Num(row.cells(i).number());
        else if (i < row.cells_size() && row.cells(i).kind_case() == v1::AnalysisValue::kText)
          cell = Str(row.cells(i).text());
        else
          cell.set_null_value(google::protobuf::NULL_VALUE);
        rf[t.columns(i).name()] = std::move(cell);
      }
      *rows->add_values() = std::move(rv);
    }
    *tables->add_values() = std::move(tv);
  }
  auto* fits = f["fits"].mutable_list_value();
  for (const auto& x : r.fits()) {
    google::protobuf::Value fv;
    auto& ff = *fv.mutable_struct_value()->mutable_fields();
    ff["name"] = Str(x.name());
    ff["table"] = Str(x.table());
    ff["x_column"] = Str(x.x_column());
    ff["y_column"] = Str(x.y_column());
    ff["ok"] = Bool(x.ok());
    ff["slope"] = Num(x.slope());
    ff["slope_se"] = Num(x.slope_se());
    ff["intercept"] = Num(x.intercept());
    ff["r2"] = Num(x.r2());
    ff["n"] = Num(x.n());
    ff["x_min"] = Num(x.x_min());
    ff["x_max"] = Num(x.x_max());
    *fits->add_values() = std::move(fv);
  }
  auto* notes = f["notes"].mutable_list_value();
  for (const auto& n : r.notes()) *notes->add_values() = Str(n);
  std::string out;
  (void)google::protobuf::util::MessageToJsonString(root, &out, v1::JsonOptions());
  return out;
}

}  // namespace triax::client

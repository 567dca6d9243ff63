// The CLI's text tables (`list`, `show`, `campaign list`, `campaign show`) from the proto
// descriptors, as the CSV writer (src/triaxial/report.cc) does: a column is a path of fields
// of the row's message ("spec.confining_pressure_pa", "last_sample.phase"), its header the
// path's field names from the descriptor (without the first message's name when the path
// has more than one: "confining_pressure_pa", "shear.critical_strain_min", "phase"), so a
// column name is spelled once, in the .proto, and is the name JSON, CSV and SQL use. Values
// in SI as stored; enums by their value name without the type's prefix (RUNNING, SHEAR).
//
// Thread safety: pure functions.
#pragma once

#include <google/protobuf/message.h>

#include <string>
#include <vector>

namespace triax::client {

struct Column {
  enum class Format {
    kAuto,      // by type: text (escaped, client/report/print.h), enum, %d, %.6g, true/false
    kPercent,   // a fraction as "42.0%"
    kDuration,  // seconds as FormatEta ("3m05s", "--" when < 0)
    kClock,     // Unix milliseconds as local "YYYY-MM-DD HH:MM:SS" ("--" when <= 0)
  };
  std::string path;
  Format format = Format::kAuto;
};

// The header of `path` in messages of type `d`; aborts (a programming error) when the path
// names no field.
std::string ColumnHeader(const google::protobuf::Descriptor* d, const std::string& path);
// The cell of `path` in `m`: "-" for an unset optional field or message and for an enum's
// UNSPECIFIED value.
std::string ColumnCell(const google::protobuf::Message& m, const Column& c);

// Aligned columns, two spaces apart; a column is right-aligned when every cell of it below
// the header is a number (or "-", "--"), else left-aligned. Each line ends with "\n", with
// no trailing spaces.
std::string TableText(const std::vector<std::string>& header,
                      const std::vector<std::vector<std::string>>& rows);

// The table of `columns` over `rows` (all of one message type `d`).
std::string MessageTable(const google::protobuf::Descriptor* d, const std::vector<Column>& columns,
                         const std::vector<const google::protobuf::Message*>& rows);

}  // namespace triax::client

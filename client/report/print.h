// An analysis report (v1::AnalysisReport) as text tables or as one JSON object, for the
// `triax analyze` commands. One code path for every analysis.
//
// Thread safety: pure functions.
#pragma once

#include <string>
#include <string_view>

#include "triax/v1/analysis.pb.h"

namespace triax::client {

// The title, each table (bulk tables by their size only), the fits and the notes, as
// aligned columns with "name [unit]" headers; numbers %.6g, missing cells "-".
std::string ReportText(const v1::AnalysisReport& report);

// A stored string (a job or campaign name, an error, a table cell) made safe to print on a
// terminal: every control character is escaped, so a name cannot move the cursor, retitle
// the window or recolour the text. \n \r \t as such; other C0 characters and DEL as \xHH;
// the C1 controls U+0080..U+009F (0x9b is CSI on some terminals) as \u00HH; the Unicode
// bidirectional controls (U+061C, U+200E, U+200F, U+202A..U+202E, U+2066..U+2069) and the
// line/paragraph separators U+2028, U+2029 as \uHHHH, so a name cannot reorder what is
// printed after it. Everything else, other UTF-8 included, is unchanged.
std::string Printable(std::string_view s);

// {"campaign_id", "kind", "title", "tables": [{"name", "title", "bulk", "columns":
// [{"name", "unit", "description"}], "rows": [{COLUMN: value, ...}]}], "fits": [{"name",
// "table", "x_column", "y_column", "ok", "slope", "intercept", "r2", "n", "x_min",
// "x_max"}], "notes": [...]}: rows keyed by column name, missing cells null. Charts are
// rendering hints and are left out.
std::string ReportJson(const v1::AnalysisReport& report);

}  // namespace triax::client

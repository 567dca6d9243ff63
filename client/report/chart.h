// Charts of an analysis report (v1::AnalysisReport, proto/triax/v1/analysis.proto) with
// gnuplot (Debian's gnuplot-nox): every AnalysisChart becomes one panel (or one per value of
// its panel_column) of a single PNG or SVG, axes labelled with the columns' names and units,
// one series per distinct value of series_column (times the y columns), the highlighted rows
// (the Pareto front) as a series of their own, fits drawn over their x range.
// Text is drawn without gnuplot's enhanced markup, so names appear exactly as written.
//
// Thread safety: pure functions, except RenderCharts, which runs gnuplot in a temporary
// directory of its own.
#pragma once

#include <string>

#include "core/status.h"
#include "triax/v1/analysis.pb.h"

namespace triax::client {

struct ChartOptions {
  std::string output;  // FILE.png or FILE.svg
  int width_px = 0;    // 0: 640 per panel column
  int height_px = 0;   // 0: 480 per panel row
};

// The gnuplot script, data inline (datablocks). InvalidArgument for an output that is not
// .png/.svg, a size out of [100, 10000], a chart naming a table or column the report lacks
// (or a text column as an axis), or a report with no chart.
Result<std::string> GnuplotScript(const v1::AnalysisReport& report, const ChartOptions& opt);

// Runs gnuplot on the script (RunGnuplot, client/report/gnuplot.h: no shell, stored strings
// only as quoted text, the temporary directory removed on every path). The errors of
// GnuplotScript or of RunGnuplot.
Status RenderCharts(const v1::AnalysisReport& report, const ChartOptions& opt);

// "640x480" -> (640, 480). InvalidArgument naming --size otherwise.
Status ParseSize(const std::string& text, ChartOptions* opt);

}  // namespace triax::client

#include "client/report/chart.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <vector>

#include "client/report/gnuplot.h"

namespace triax::client {
namespace {

constexpr int kPanelWidthPx = 860;  // the key sits right of the plot
constexpr int kPanelHeightPx = 480;
const int kPointTypes[] = {7, 5, 9, 11, 13, 15, 1, 2, 3, 4, 6, 8};

std::string Quote(const std::string& s) { return GnuplotQuote(s); }

std::optional<double> Number(const v1::AnalysisRow& row, int col) {
  if (col < 0 || col >= row.cells_size()) return std::nullopt;
  const auto& c = row.cells(col);
  if (c.kind_case() != v1::AnalysisValue::kNumber || !std::isfinite(c.number()))
    return std::nullopt;
  return c.number();
}

// The cell as a grouping key (numbers as %g).
std::string Key(const v1::AnalysisRow& row, int col) {
  if (col < 0 || col >= row.cells_size()) return "";
  const auto& c = row.cells(col);
  if (c.kind_case() == v1::AnalysisValue::kNumber) return fmt::format("{:g}", c.number());
  if (c.kind_case() == v1::AnalysisValue::kText) return c.text();
  return "";
}

// The column's symbol (how a reader writes it), else its name.
const std::string& Shown(const v1::AnalysisColumn& c) {
  return c.symbol().empty() ? c.name() : c.symbol();
}

std::string Label(const v1::AnalysisColumn& c) {
  return c.unit().empty() ? Shown(c) : fmt::format("{} [{}]", Shown(c), c.unit());
}

// "symbol = value unit" for a numeric grouping column, the value itself for a text one.
std::string GroupTitle(const v1::AnalysisColumn& c, const std::string& key, bool numeric) {
  if (!numeric) return key.empty() ? "(none)" : key;
  if (c.unit().empty() || c.unit() == "-") return fmt::format("{} = {}", Shown(c), key);
  return fmt::format("{} = {} {}", Shown(c), key, c.unit());
}

struct TableView {
  const v1::AnalysisTable* t = nullptr;
  std::map<std::string, int> col;
};

// Column index of `name` in the chart's table; optional columns may be empty (-1).
Result<int> Column(const TableView& v, const v1::AnalysisChart& c, const std::string& name,
                   const char* field, bool numeric, bool optional) {
  if (name.empty()) {
    if (optional) return -1;
    return Status::InvalidArgument(fmt::format("chart {}: {} is empty", c.name(), field));
  }
  auto it = v.col.find(name);
  if (it == v.col.end())
    return Status::InvalidArgument(fmt::format("chart {}: {} '{}' is not a column of table {}",
                                               c.name(), field, name, v.t->name()));
  if (numeric) {
    for (const auto& r : v.t->rows())
      if (it->second < r.cells_size() &&
          r.cells(it->second).kind_case() == v1::AnalysisValue::kText)
        return Status::InvalidArgument(
            fmt::format("chart {}: {} '{}' holds text, not numbers", c.name(), field, name));
  }
  return it->second;
}

bool IsNumericColumn(const v1::AnalysisTable& t, int col) {
  for (const auto& r : t.rows())
    if (col < r.cells_size() && r.cells(col).kind_case() == v1::AnalysisValue::kText) return false;
  return true;
}

// Distinct keys of a column in order of first appearance; numbers sorted ascending.
std::vector<std::string> Distinct(const v1::AnalysisTable& t, const std::vector<int>& rows,
                                  int col) {
  std::vector<std::string> keys;
  if (col < 0) return {""};
  for (int i : rows) {
    std::string k = Key(t.rows(i), col);
    if (std::find(keys.begin(), keys.end(), k) == keys.end()) keys.push_back(k);
  }
  if (IsNumericColumn(t, col)) {
    std::stable_sort(keys.begin(), keys.end(), [](const std::string& a, const std::string& b) {
      if (a.empty() || b.empty()) return !a.empty() && b.empty();
      return std::stod(a) < std::stod(b);
    });
  }
  return keys;
}

struct Builder {
  std::ostringstream data;   // datablocks
  std::ostringstream plots;  // panels
  int blocks = 0;
  int panels = 0;
  size_t longest_key = 0;  // characters of the longest legend entry (the panels widen for it)

  // Writes points (x, y) grouped in curves (a blank line between curves) as a datablock;
  // returns its name, or "" when it has no valid point.
  std::string Block(const std::vector<std::vector<std::pair<double, double>>>& curves,
                    const std::vector<std::vector<double>>* errors = nullptr) {
    size_t n = 0;
    for (const auto& c : curves) n += c.size();
    if (n == 0) return "";
    const std::string name = fmt::format("$d{}", ++blocks);
    data << name << " << EOD\n";
    bool first = true;
    for (size_t ci = 0; ci < curves.size(); ++ci) {
      const auto& c = curves[ci];
      if (c.empty()) continue;
      if (!first) data << "\n";
      first = false;
      for (size_t i = 0; i < c.size(); ++i) {
        data << fmt::format("{:.10g} {:.10g}", c[i].first, c[i].second);
        if (errors) data << fmt::format(" {:.10g}", (*errors)[ci][i]);
        data << "\n";
      }
    }
    data << "EOD\n";
    return name;
  }
};

const char* StyleText(v1::ChartStyle s) {
  switch (s) {
    case v1::CHART_STYLE_LINES:
      return "lines lw 1.5";
    case v1::CHART_STYLE_LINES_POINTS:
      return "linespoints lw 1.5";
    case v1::CHART_STYLE_POINTS:
    case v1::CHART_STYLE_UNSPECIFIED:
    default:
      return "points";
  }
}

// The smallest of 1, 2 or 5 x 10^k that is >= raw (> 0).
double NiceTickStep(double raw) {
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * mag >= raw * (1 - 1e-3)) return m * mag;  // 0.8 / 4 is 0.2000000191 in the data
  return 10.0 * mag;
}

// Line colours by series index (gnuplot's own 8 repeat from the ninth series on): 16
// distinct ones, the first ten Tableau's.
constexpr const char* kLineColours[] = {
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
    "#bcbd22", "#7f7f7f", "#000080", "#a0522d", "#008080", "#c71585", "#556b2f", "#000000"};

Status Panel(const v1::AnalysisReport& report, const v1::AnalysisChart& c, const TableView& v,
             const std::vector<int>& rows, const std::string& title_suffix, Builder* b) {
  const v1::AnalysisTable& t = *v.t;
  auto xc = Column(v, c, c.x_column(), "x_column", true, false);
  if (!xc.ok()) return xc.status();
  if (c.y_columns().empty())
    return Status::InvalidArgument(fmt::format("chart {}: y_columns is empty", c.name()));
  std::vector<int> ys;
  for (const auto& y : c.y_columns()) {
    auto yc = Column(v, c, y, "y_columns", true, false);
    if (!yc.ok()) return yc.status();
    ys.push_back(*yc);
  }
  auto sc = Column(v, c, c.series_column(), "series_column", false, true);
  if (!sc.ok()) return sc.status();
  auto cc = Column(v, c, c.curve_column(), "curve_column", false, true);
  if (!cc.ok()) return cc.status();
  auto hc = Column(v, c, c.highlight_column(), "highlight_column", true, true);
  if (!hc.ok()) return hc.status();
  auto ec = Column(v, c, c.y_error_column(), "y_error_column", true, true);
  if (!ec.ok()) return ec.status();
  auto dc = Column(v, c, c.dash_column(), "dash_column", false, true);
  if (!dc.ok()) return dc.status();
  const bool lines =
      c.style() == v1::CHART_STYLE_LINES || c.style() == v1::CHART_STYLE_LINES_POINTS;
  double x_lo = std::numeric_limits<double>::infinity(), x_hi = -x_lo;  // the panel's x range
  double y_lo = x_lo, y_hi = -x_lo;                                     // and y range
  auto valid = [&](std::optional<double> x, std::optional<double> y) {
    const bool ok = x && y && (!c.x_log() || *x > 0) && (!c.y_log() || *y > 0);
    if (ok) x_lo = std::min(x_lo, *x), x_hi = std::max(x_hi, *x);
    if (ok) y_lo = std::min(y_lo, *y), y_hi = std::max(y_hi, *y);
    return ok;
  };

  std::vector<std::string> clauses;
  // Series over the whole table, not this panel's rows: a series keeps its colour and point
  // type in every panel (a panel without it skips its index).
  std::vector<int> all_rows(static_cast<size_t>(t.rows_size()));
  for (int i = 0; i < t.rows_size(); ++i) all_rows[static_cast<size_t>(i)] = i;
  const std::vector<std::string> series = Distinct(t, all_rows, *sc);
  const bool series_numeric = *sc >= 0 && IsNumericColumn(t, *sc);
  // Dash values over the whole table too (a value keeps its dash type in every panel); one
  // value only: no dashes, as without the column.
  std::vector<std::string> dashes = Distinct(t, all_rows, *dc);
  const bool dashed = *dc >= 0 && dashes.size() > 1;
  if (!dashed) dashes = {""};
  const bool dash_numeric = *dc >= 0 && IsNumericColumn(t, *dc);
  const size_t n_pt = sizeof kPointTypes / sizeof kPointTypes[0];
  int index = 0;
  for (size_t yi = 0; yi < ys.size(); ++yi) {
    for (const std::string& s : series) {
      bool titled = false;
      for (size_t di = 0; di < dashes.size(); ++di) {
        std::vector<std::string> curve_keys;
        std::map<std::string, std::vector<std::pair<double, double>>> curves;
        std::map<std::string, std::vector<double>> bars;  // error half-widths, 0 when missing
        for (int i : rows) {
          const auto& row = t.rows(i);
          if (*sc >= 0 && Key(row, *sc) != s) continue;
          if (dashed && Key(row, *dc) != dashes[di]) continue;
          const auto x = Number(row, *xc), y = Number(row, ys[yi]);
          if (!valid(x, y)) continue;
          const std::string ck = *cc >= 0 ? Key(row, *cc) : "";
          if (!curves.count(ck)) curve_keys.push_back(ck);
          curves[ck].emplace_back(*x, *y);
          if (*ec >= 0) bars[ck].push_back(Number(row, *ec).value_or(0.0));
        }
        std::vector<std::vector<std::pair<double, double>>> ordered;
        std::vector<std::vector<double>> ordered_bars;
        for (const auto& k : curve_keys) {
          auto pts = curves[k];
          if (lines && *cc < 0 && *ec < 0) std::stable_sort(pts.begin(), pts.end());
          ordered.push_back(std::move(pts));
          ordered_bars.push_back(bars[k]);
        }
        const std::string block = b->Block(ordered, *ec >= 0 ? &ordered_bars : nullptr);
        const int colour = index + 1;
        // Dashed: the point type and dash type follow the dash value, the colour the series.
        const int pt = kPointTypes[(dashed ? di : static_cast<size_t>(index)) % n_pt];
        const int dt = dashed ? static_cast<int>(di) + 1 : 1;
        if (di + 1 == dashes.size()) ++index;
        if (block.empty()) continue;
        std::string title;
        const std::string yname = Shown(t.columns(ys[yi]));
        if (*sc >= 0) {
          title = GroupTitle(t.columns(*sc), s, series_numeric);
          if (ys.size() > 1) title = yname + ", " + title;
        } else {
          title = yname;
        }
        const std::string titling = titled ? "notitle" : "title " + Quote(title);
        if (!titled) b->longest_key = std::max(b->longest_key, title.size());
        titled = true;
        if (*ec >= 0)
          clauses.push_back(fmt::format("{} using 1:2:3 with {} lc {} pt {} dt {} {}", block,
                                        lines ? "yerrorlines lw 1.5" : "yerrorbars", colour, pt, dt,
                                        titling));
        else
          clauses.push_back(fmt::format("{} using 1:2 with {} lc {} pt {} dt {} {}", block,
                                        StyleText(c.style()), colour, pt, dt, titling));
      }
    }
  }
  if (dashed) {
    // One legend entry per dash value, in black.
    const bool points =
        c.style() == v1::CHART_STYLE_POINTS || c.style() == v1::CHART_STYLE_UNSPECIFIED;
    for (size_t di = 0; di < dashes.size(); ++di)
      clauses.push_back(fmt::format("NaN with {} lc rgb 'black' pt {} dt {} title {}",
                                    points ? "points" : StyleText(c.style()),
                                    kPointTypes[di % n_pt], di + 1,
                                    Quote(GroupTitle(t.columns(*dc), dashes[di], dash_numeric))));
  }
  if (*hc >= 0) {
    std::vector<std::pair<double, double>> front;
    for (int i : rows) {
      const auto& row = t.rows(i);
      const auto h = Number(row, *hc);
      const auto x = Number(row, *xc), y = Number(row, ys[0]);
      if (h && *h != 0.0 && valid(x, y)) front.emplace_back(*x, *y);
    }
    std::stable_sort(front.begin(), front.end());
    const std::string block = b->Block({front});
    if (!block.empty())
      clauses.push_back(fmt::format(
          "{} using 1:2 with linespoints lw 2 dt 2 lc rgb 'black' pt 6 ps 2 title {}", block,
          Quote(c.highlight_title().empty() ? c.highlight_column() : c.highlight_title())));
  }
  std::map<int, int> fits_of_colour;
  for (const std::string& name : c.fits()) {
    const v1::AnalysisFit* fit = nullptr;
    for (const auto& f : report.fits())
      if (f.name() == name) fit = &f;
    if (!fit)
      return Status::InvalidArgument(
          fmt::format("chart {}: fit '{}' is not in the report", c.name(), name));
    if (!fit->ok()) continue;
    if (!std::isfinite(fit->slope()) || !std::isfinite(fit->intercept()) ||
        !std::isfinite(fit->x_min()) || !std::isfinite(fit->x_max())) {
      // gnuplot reads "nan" as an undefined variable and draws nothing at all.
      std::fprintf(stderr, "triax: chart %s: fit %s is not finite: not drawn\n",
                   GnuplotQuote(c.name()).c_str(), GnuplotQuote(fit->name()).c_str());
      continue;
    }
    // A fit of one of the y columns (no series split) takes that series' colour; the fits
    // of one colour alternate solid and dashed.
    int colour = ++index;
    if (*sc < 0) {
      for (size_t yi = 0; yi < ys.size(); ++yi)
        if (c.y_columns(static_cast<int>(yi)) == fit->y_column()) colour = static_cast<int>(yi) + 1;
    }
    const int dash = 1 + fits_of_colour[colour]++ % 2;
    clauses.push_back(fmt::format(
        "(x >= {:.10g} && x <= {:.10g}) ? ({:.10g} * x + {:.10g}) : 1/0 with lines lw 2 lc {} "
        "dt {} title {}",
        fit->x_min(), fit->x_max(), fit->slope(), fit->intercept(), colour, dash,
        Quote(fit->slope_se() > 0
                  ? fmt::format("fit {}: slope {:+.3g} ± {:.2g}, R² {:.3f}", fit->name(),
                                fit->slope(), fit->slope_se(), fit->r2())
                  : fmt::format("fit {}: slope {:+.4g}", fit->name(), fit->slope()))));
  }

  for (double yr : c.y_reference_lines())
    if (std::isfinite(yr))
      clauses.push_back(fmt::format("{:.10g} with lines lw 1 dt 3 lc rgb 'gray40' notitle", yr));

  auto& p = b->plots;
  ++b->panels;
  p << "set title " << Quote(c.title() + title_suffix) << "\n";
  p << "set xlabel " << Quote(Label(t.columns(*xc))) << "\n";
  std::string ylabel = c.y_label();
  if (ylabel.empty()) {
    if (ys.size() == 1) {
      ylabel = Label(t.columns(ys[0]));
    } else {
      for (int y : ys) {
        if (!ylabel.empty()) ylabel += ", ";
        ylabel += Label(t.columns(y));
      }
    }
  }
  p << "set ylabel " << Quote(ylabel) << "\n";
  p << "unset logscale\n";
  if (c.x_log()) p << "set logscale x\n";
  if (c.y_log()) p << "set logscale y\n";
  p << "unset label\nset autoscale\n";
  // The offsets pad every side, and gnuplot then extends the range to a tick: data that start
  // at or near 0 and never go below it (eps_ax, a rattler fraction) got an axis from -0.1 or
  // -0.05. Such an axis starts at 0.
  auto from_zero = [](double lo, double hi) {
    return std::isfinite(lo) && std::isfinite(hi) && lo >= 0 && lo <= 0.5 * (hi - lo);
  };
  if (!c.x_log() && from_zero(x_lo, x_hi)) p << "set xrange [0:*]\n";
  if (!c.y_log() && from_zero(y_lo, y_hi)) p << "set yrange [0:*]\n";
  // At most ~5 x ticks of 1, 2 or 5 x 10^k: gnuplot's own choice runs the labels of a narrow
  // panel together ("0.020.040.06").
  if (!c.x_log() && std::isfinite(x_lo) && x_hi > x_lo)
    p << fmt::format("set xtics {:.6g}\n", NiceTickStep((x_hi - x_lo) / 4.0));
  else
    p << "set xtics autofreq\n";
  bool has_data = false;
  for (const auto& cl : clauses)
    if (cl[0] == '$') has_data = true;
  if (!has_data) {
    // gnuplot refuses a plot with no valid point: draw an empty, labelled frame instead.
    p << "set label 1 'no data' at graph 0.5, 0.5 center\n"
      << "set xrange [0:1]\nset yrange [0:1]\nunset logscale\n"
      << "plot 2 notitle\n";
    return Status::Ok();
  }
  p << "plot ";
  for (size_t i = 0; i < clauses.size(); ++i) p << (i ? ", \\\n     " : "") << clauses[i];
  p << "\n";
  return Status::Ok();
}

}  // namespace

Status ParseSize(const std::string& text, ChartOptions* opt) {
  int w = 0, h = 0;
  char x = 0, extra = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X'))
    return Status::InvalidArgument(fmt::format("--size: '{}' is not WIDTHxHEIGHT", text));
  opt->width_px = w;
  opt->height_px = h;
  return Status::Ok();
}

Result<std::string> GnuplotScript(const v1::AnalysisReport& report, const ChartOptions& opt) {
  const std::string ext = std::filesystem::path(opt.output).extension().string();
  if (ext != ".png" && ext != ".svg")
    return Status::InvalidArgument(
        fmt::format("--plot: '{}' must end in .png or .svg", opt.output));
  for (int v : {opt.width_px, opt.height_px})
    if (v != 0 && (v < 100 || v > 10000))
      return Status::InvalidArgument(fmt::format("--size: {} px is outside [100, 10000]", v));
  if (report.charts().empty()) return Status::InvalidArgument("--plot: the report has no chart");

  Builder b;
  for (const auto& c : report.charts()) {
    TableView v;
    for (const auto& t : report.tables())
      if (t.name() == c.table()) v.t = &t;
    if (!v.t)
      return Status::InvalidArgument(
          fmt::format("chart {}: table '{}' is not in the report", c.name(), c.table()));
    for (int i = 0; i < v.t->columns_size(); ++i) v.col[v.t->columns(i).name()] = i;
    std::vector<int> all(v.t->rows_size());
    for (int i = 0; i < v.t->rows_size(); ++i) all[i] = i;
    auto pc = Column(v, c, c.panel_column(), "panel_column", false, true);
    if (!pc.ok()) return pc.status();
    if (*pc < 0 || all.empty()) {
      TRIAX_RETURN_IF_ERROR(Panel(report, c, v, all, "", &b));
      continue;
    }
    const bool numeric = IsNumericColumn(*v.t, *pc);
    for (const std::string& k : Distinct(*v.t, all, *pc)) {
      std::vector<int> rows;
      for (int i : all)
        if (Key(v.t->rows(i), *pc) == k) rows.push_back(i);
      std::string value = GroupTitle(v.t->columns(*pc), k, numeric);
      if (!numeric) value = Shown(v.t->columns(*pc)) + " = " + k;
      TRIAX_RETURN_IF_ERROR(Panel(report, c, v, rows, " (" + value + ")", &b));
    }
  }
  const int cols = b.panels == 1 ? 1 : 2;
  const int rows = (b.panels + cols - 1) / cols;
  // A lone panel gets more room.
  const double grow = b.panels == 1 ? 1.25 : 1.0;
  // The key sits right of each plot: entries longer than ~50 characters (settings that differ
  // in several fields) would squeeze the plot to a strip, so the panel widens ~6 px a
  // character past that.
  const int key_px = b.longest_key > 50 ? static_cast<int>(b.longest_key - 50) * 6 : 0;
  const int w =
      opt.width_px > 0 ? opt.width_px : static_cast<int>(cols * (kPanelWidthPx + key_px) * grow);
  const int h = opt.height_px > 0 ? opt.height_px : static_cast<int>(rows * kPanelHeightPx * grow);
  std::ostringstream g;
  if (ext == ".png")
    g << fmt::format("set terminal pngcairo size {},{} noenhanced font ',10'\n", w, h);
  else
    g << fmt::format("set terminal svg size {},{} dynamic noenhanced font ',10'\n", w, h);
  g << "set output " << Quote(opt.output) << "\n"
    << "set encoding utf8\nset grid\nset key outside right top vertical Left reverse\n"
    << "set samples 400\n";
  const int n_colours = static_cast<int>(sizeof kLineColours / sizeof kLineColours[0]);
  for (int i = 0; i < n_colours; ++i)
    g << fmt::format("set linetype {} lc rgb '{}'\n", i + 1, kLineColours[i]);
  g << fmt::format("set linetype cycle {}\n", n_colours)
    << "set offsets graph 0.02, graph 0.02, graph 0.05, graph 0.05\n"
    << b.data.str();
  std::string title = report.title();
  if (!report.campaign_id().empty()) title = "campaign " + report.campaign_id() + ": " + title;
  g << fmt::format("set multiplot layout {},{} title {}\n", rows, cols, Quote(title))
    << b.plots.str() << "unset multiplot\nset output\n";
  return g.str();
}

Status RenderCharts(const v1::AnalysisReport& report, const ChartOptions& opt) {
  auto script = GnuplotScript(report, opt);
  if (!script.ok()) return script.status();
  return RunGnuplot(*script, opt.output, "--plot");
}

}  // namespace triax::client

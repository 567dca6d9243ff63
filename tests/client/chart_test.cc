// Charts and printing of analysis reports (client/report): real gnuplot output checked for
// a valid PNG of the requested size and an SVG holding each expected series; the text and
// JSON forms of a report; bad chart descriptions refused with the field named.
#include "client/report/chart.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <tuple>

#include "analysis/study.h"
#include "client/report/print.h"

namespace triax::client {
namespace {

std::string ReadFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

uint32_t BigEndian32(const std::string& s, size_t at) {
  uint32_t v = 0;
  for (size_t i = 0; i < 4; ++i) v = (v << 8) | static_cast<unsigned char>(s[at + i]);
  return v;
}

// A speed-accuracy-like report: two knobs (two series), a Pareto column, plus a CSL-like
// panel with two y columns and a fit.
v1::AnalysisReport SampleReport() {
  v1::AnalysisReport r;
  r.set_campaign_id("c-chart");
  r.set_kind(v1::ANALYSIS_KIND_SPEED_ACCURACY);
  r.set_title("test report");
  auto* t = r.add_tables();
  t->set_name("runs");
  for (auto [n, u] : {std::pair{"job", ""},
                      {"knob", ""},
                      {"wall_time", "s"},
                      {"q_err", "%"},
                      {"front", "-"},
                      {"log10_p", "-"},
                      {"e", "-"},
                      {"e_wor", "-"}}) {
    auto* c = t->add_columns();
    c->set_name(n);
    c->set_unit(u);
  }
  struct Row {
    const char *job, *knob;
    double wall, err, front, lp, e, ew;
  };
  const Row rows[] = {{"j1", "I_n", 1.0, 30, 1, 3.0, 0.60, 0.70},
                      {"j2", "I_n", 2.0, 40, 0, 3.5, 0.61, 0.68},
                      {"j3", "dt factor", 4.0, 5, 1, 4.0, 0.62, 0.66},
                      {"j4", "dt factor", 8.0, 10, 0, 4.5, 0.63, 0.64}};
  for (const Row& x : rows) {
    auto* row = t->add_rows();
    row->add_cells()->set_text(x.job);
    row->add_cells()->set_text(x.knob);
    for (double v : {x.wall, x.err, x.front, x.lp, x.e, x.ew}) row->add_cells()->set_number(v);
  }
  auto* c = r.add_charts();
  c->set_name("pareto");
  c->set_title("error against time");
  c->set_table("runs");
  c->set_x_column("wall_time");
  c->add_y_columns("q_err");
  c->set_x_log(true);
  c->set_series_column("knob");
  c->set_highlight_column("front");
  c->set_highlight_title("Pareto front");
  auto* f = r.add_fits();
  f->set_name("e line");
  f->set_ok(true);
  f->set_slope(0.02);
  f->set_intercept(0.54);
  f->set_x_min(3.0);
  f->set_x_max(4.5);
  auto* c2 = r.add_charts();
  c2->set_name("csl");
  c2->set_title("void ratios");
  c2->set_table("runs");
  c2->set_x_column("log10_p");
  c2->add_y_columns("e");
  c2->add_y_columns("e_wor");
  c2->add_fits("e line");
  return r;
}

std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + "/chart_test_" + name;
}

TEST(ChartTest, PngHasTheSignatureAndTheRequestedSize) {
  ChartOptions opt;
  opt.output = TempPath("a.png");
  opt.width_px = 900;
  opt.height_px = 500;
  std::filesystem::remove(opt.output);
  Status st = RenderCharts(SampleReport(), opt);
  ASSERT_TRUE(st.ok()) << st.message();
  const std::string png = ReadFile(opt.output);
  ASSERT_GT(png.size(), 33u);
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(png.substr(12, 4), "IHDR");
  EXPECT_EQ(BigEndian32(png, 16), 900u);
  EXPECT_EQ(BigEndian32(png, 20), 500u);
}

TEST(ChartTest, SvgHoldsEverySeriesTheFrontAndTheFit) {
  ChartOptions opt;
  opt.output = TempPath("a.svg");
  std::filesystem::remove(opt.output);
  Status st = RenderCharts(SampleReport(), opt);
  ASSERT_TRUE(st.ok()) << st.message();
  const std::string svg = ReadFile(opt.output);
  EXPECT_EQ(svg.rfind("<?xml", 0), 0u) << svg.substr(0, 80);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  // Default size: two panels side by side, 860 x 480 each (the key right of each plot).
  EXPECT_NE(svg.find("width=\"1720\""), std::string::npos);
  for (const char* title :
       {"I_n", "dt factor", "Pareto front", "e", "e_wor", "fit e line: slope +0.02",
        "wall_time [s]", "q_err [%]", "error against time", "void ratios"}) {
    EXPECT_NE(svg.find(std::string(">") + title + "<"), std::string::npos) << title;
  }
}

// Figure 7's layout: a colour per P_c, a dash type per phi_comp, labels from the columns'
// symbols.
TEST(ChartTest, DashColumnGivesEachValueADashTypeAndOneLegendEntry) {
  v1::AnalysisReport r;
  r.set_title("dashes");
  auto* t = r.add_tables();
  t->set_name("curves");
  for (auto [n, u, sym] : {std::tuple{"job", "", ""},
                           {"p_c", "kPa", "P_c"},
                           {"phi_comp", "deg", "φ_comp"},
                           {"eps_ax", "-", "ε_ax"},
                           {"rattlers", "-", ""}}) {
    auto* c = t->add_columns();
    c->set_name(n);
    c->set_unit(u);
    c->set_symbol(sym);
  }
  int k = 0;
  for (double pc : {0.25, 100.0})
    for (double phi : {0.01, 27.0}) {
      ++k;
      for (double e : {0.0, 0.4, 0.8}) {
        auto* row = t->add_rows();
        row->add_cells()->set_text(std::to_string(k).insert(0, 1, 'j'));
        for (double v : {pc, phi, e, 0.1 * k + e}) row->add_cells()->set_number(v);
      }
    }
  auto* c = r.add_charts();
  c->set_name("f7");
  c->set_title("rattlers");
  c->set_table("curves");
  c->set_x_column("eps_ax");
  c->add_y_columns("rattlers");
  c->set_style(v1::CHART_STYLE_LINES);
  c->set_series_column("p_c");
  c->set_curve_column("job");
  c->set_dash_column("phi_comp");
  ChartOptions opt;
  opt.output = TempPath("dash.svg");
  auto g = GnuplotScript(r, opt);
  ASSERT_TRUE(g.ok()) << g.status().message();
  auto count = [&](const std::string& needle) {
    size_t n = 0;
    for (size_t at = g->find(needle); at != std::string::npos; at = g->find(needle, at + 1)) ++n;
    return n;
  };
  EXPECT_NE(g->find("set xlabel 'ε_ax [-]'"), std::string::npos) << *g;
  EXPECT_EQ(count("title 'P_c = 0.25 kPa'"), 1u);  // one legend entry per colour ...
  EXPECT_EQ(count("title 'P_c = 100 kPa'"), 1u);
  EXPECT_EQ(count("lc 1 pt 7 dt 1 title"), 1u);    // ... on its first (solid) curve
  EXPECT_EQ(count("lc 1 pt 5 dt 2 notitle"), 1u);  // 27 deg at 0.25 kPa: dashed, no entry
  EXPECT_EQ(count("lc 2 pt 5 dt 2 notitle"), 1u);
  // ... and one black entry per dash value.
  EXPECT_EQ(count("lc rgb 'black' pt 7 dt 1 title 'φ_comp = 0.01 deg'"), 1u);
  EXPECT_EQ(count("lc rgb 'black' pt 5 dt 2 title 'φ_comp = 27 deg'"), 1u);
  // One dash value only: no dashes, no extra entries.
  for (auto& row : *r.mutable_tables(0)->mutable_rows()) row.mutable_cells(2)->set_number(5.0);
  g = GnuplotScript(r, opt);
  ASSERT_TRUE(g.ok());
  EXPECT_EQ(g->find("dt 2"), std::string::npos);
  EXPECT_EQ(g->find("'black'"), std::string::npos);
  Status st = RenderCharts(r, opt);
  EXPECT_TRUE(st.ok()) << st.message();
}

TEST(ChartTest, TheScriptGroupsSeriesAndPanels) {
  v1::AnalysisReport r = SampleReport();
  ChartOptions opt;
  opt.output = TempPath("b.svg");
  auto plain = GnuplotScript(r, opt);
  ASSERT_TRUE(plain.ok()) << plain.status().message();
  EXPECT_NE(plain->find("set multiplot layout 1,2"), std::string::npos);
  // The Pareto block holds the two front rows, sorted by x.
  EXPECT_NE(plain->find("1 30\n4 5\nEOD"), std::string::npos) << *plain;
  // Series of the first chart: one block per knob, in order of appearance.
  EXPECT_NE(plain->find("1 30\n2 40\nEOD"), std::string::npos);
  EXPECT_NE(plain->find("4 5\n8 10\nEOD"), std::string::npos);
  // A panel per value of a column: two knobs -> two panels of the first chart.
  r.mutable_charts(0)->set_panel_column("knob");
  auto script = GnuplotScript(r, opt);
  ASSERT_TRUE(script.ok()) << script.status().message();
  EXPECT_NE(script->find("set multiplot layout 2,2"), std::string::npos);  // 3 panels
  EXPECT_NE(script->find("error against time (knob = I_n)"), std::string::npos);
  EXPECT_NE(script->find("error against time (knob = dt factor)"), std::string::npos);
  EXPECT_NE(script->find("set logscale x"), std::string::npos);
  // A panel per job, coloured by knob: each panel holds one knob only, yet each knob keeps
  // one colour in every panel (the stability map's outcomes must not swap colours between
  // its gain panels).
  r.mutable_charts(0)->set_panel_column("job");
  auto by_front = GnuplotScript(r, opt);
  ASSERT_TRUE(by_front.ok()) << by_front.status().message();
  auto colour_of = [&](const std::string& title) {
    std::set<std::string> colours;
    for (size_t at = by_front->find("title '" + title + "'"); at != std::string::npos;
         at = by_front->find("title '" + title + "'", at + 1)) {
      const size_t lc = by_front->rfind(" lc ", at);
      colours.insert(by_front->substr(lc, by_front->find(" pt ", lc) - lc));
    }
    return colours;
  };
  const auto in = colour_of("I_n"), dt = colour_of("dt factor");
  EXPECT_EQ(in.size(), 1u) << *by_front;  // the same colour in both of its panels
  EXPECT_EQ(dt.size(), 1u) << *by_front;
  EXPECT_NE(in, dt);
  // A legend entry of 100 characters (a setting that differs in several fields) widens the
  // panels instead of squeezing the plot: ~6 px a character past 50.
  auto width = [](const std::string& g) {
    const size_t at = g.find(" size ") + 6;
    return std::stoi(g.substr(at, g.find(',', at) - at));
  };
  r.mutable_charts(0)->clear_panel_column();
  for (auto& row : *r.mutable_tables(0)->mutable_rows())
    if (row.cells(1).text() == "I_n") row.mutable_cells(1)->set_text(std::string(100, 'k'));
  auto wide = GnuplotScript(r, opt);
  ASSERT_TRUE(wide.ok()) << wide.status().message();
  EXPECT_EQ(width(*wide), width(*plain) + 2 * 50 * 6) << *wide;
}

TEST(ChartTest, SixteenColoursAndAtMostFiveXTicksOfOneTwoOrFive) {
  v1::AnalysisReport r = SampleReport();
  ChartOptions opt;
  opt.output = TempPath("ticks.svg");
  auto script = GnuplotScript(r, opt);
  ASSERT_TRUE(script.ok()) << script.status().message();
  // Series 9 to 16 get colours of their own, not gnuplot's first eight again.
  EXPECT_NE(script->find("set linetype 9 lc rgb '#bcbd22'"), std::string::npos) << *script;
  EXPECT_NE(script->find("set linetype cycle 16"), std::string::npos);
  // The CSL-like panel's x runs 3.0..4.5: (1.5 / 4 = 0.375 ->) a tick every 0.5; the log-x
  // panel keeps gnuplot's own ticks.
  EXPECT_NE(script->find("set xtics 0.5\n"), std::string::npos) << *script;
  EXPECT_NE(script->find("set xtics autofreq\n"), std::string::npos);
  // A narrow range (rattler fractions 0..0.1): 0.05, not gnuplot's 0.01 or 0.02.
  for (auto& row : *r.mutable_tables(0)->mutable_rows())
    row.mutable_cells(5)->set_number(row.cells(5).number() / 45.0);
  auto narrow = GnuplotScript(r, opt);
  ASSERT_TRUE(narrow.ok());
  EXPECT_NE(narrow->find("set xtics 0.01\n"), std::string::npos) << *narrow;  // 0.0667..0.1
  // A range a hair over a round one (eps_ax 0..0.8000000763 from the engine): still 0.2.
  for (auto& row : *r.mutable_tables(0)->mutable_rows())
    row.mutable_cells(5)->set_number(row.cells(5).number() * 45.0 / 1.5 * 0.8000000763 - 2.4);
  auto round = GnuplotScript(r, opt);
  ASSERT_TRUE(round.ok());
  EXPECT_NE(round->find("set xtics 0.2\n"), std::string::npos) << *round;
}

// Axes of data that never go below 0 and start at or near it (eps_ax, rattler fractions)
// start at 0: the offsets and gnuplot's rounding to a tick used to draw them from -0.1 and
// -0.05. Data away from 0 (void ratios) or below it (eps_V) keep their autoscaled range.
TEST(ChartTest, NonNegativeAxesNearZeroStartAtZero) {
  v1::AnalysisReport r;
  r.set_title("rattlers");
  auto* t = r.add_tables();
  t->set_name("curve");
  for (const char* n : {"eps_ax", "rattlers", "e", "eps_v"}) t->add_columns()->set_name(n);
  for (double x : {0.0, 0.2, 0.4, 0.8}) {
    auto* row = t->add_rows();
    for (double v : {x, 0.02 + 0.1 * x, 0.6 + 0.05 * x, -0.01 + 0.05 * x})
      row->add_cells()->set_number(v);
  }
  auto chart = [&](const char* name, const char* y) {
    auto* c = r.add_charts();
    c->set_name(name);
    c->set_title(name);
    c->set_table("curve");
    c->set_x_column("eps_ax");
    c->add_y_columns(y);
    c->set_style(v1::CHART_STYLE_LINES);
  };
  chart("rattlers", "rattlers");
  chart("void ratio", "e");
  chart("volume", "eps_v");
  ChartOptions opt;
  opt.output = TempPath("zero.svg");
  auto script = GnuplotScript(r, opt);
  ASSERT_TRUE(script.ok()) << script.status().message();
  auto panel = [&](const std::string& title) {
    const size_t at = script->find("set title '" + title + "'");
    EXPECT_NE(at, std::string::npos) << title;
    const size_t end = script->find("\nplot ", at);
    return script->substr(at, end - at);
  };
  EXPECT_NE(panel("rattlers").find("set xrange [0:*]"), std::string::npos) << panel("rattlers");
  EXPECT_NE(panel("rattlers").find("set yrange [0:*]"), std::string::npos) << panel("rattlers");
  EXPECT_NE(panel("void ratio").find("set xrange [0:*]"), std::string::npos);
  EXPECT_EQ(panel("void ratio").find("set yrange"), std::string::npos) << panel("void ratio");
  EXPECT_EQ(panel("volume").find("set yrange"), std::string::npos) << panel("volume");
  // gnuplot takes it.
  ASSERT_TRUE(RenderCharts(r, opt).ok());
  EXPECT_NE(ReadFile(opt.output).find("<svg"), std::string::npos);
}

TEST(ChartTest, BadChartsAndOptionsAreRefusedNamingTheField) {
  ChartOptions opt;
  opt.output = TempPath("c.svg");
  v1::AnalysisReport r = SampleReport();
  r.mutable_charts(0)->set_x_column("nope");
  auto s = GnuplotScript(r, opt);
  EXPECT_EQ(s.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.status().message().find("x_column 'nope'"), std::string::npos);
  r = SampleReport();
  r.mutable_charts(0)->set_x_column("knob");  // text
  s = GnuplotScript(r, opt);
  EXPECT_NE(s.status().message().find("holds text"), std::string::npos);
  r = SampleReport();
  r.mutable_charts(0)->set_table("missing");
  EXPECT_FALSE(GnuplotScript(r, opt).ok());
  r = SampleReport();
  r.mutable_charts(1)->add_fits("no such fit");
  EXPECT_FALSE(GnuplotScript(r, opt).ok());
  opt.output = TempPath("c.pdf");
  s = GnuplotScript(SampleReport(), opt);
  EXPECT_NE(s.status().message().find("--plot"), std::string::npos);
  opt.output = TempPath("c.png");
  opt.width_px = 50;
  s = GnuplotScript(SampleReport(), opt);
  EXPECT_NE(s.status().message().find("--size"), std::string::npos);
  ChartOptions size;
  EXPECT_TRUE(ParseSize("800x600", &size).ok());
  EXPECT_EQ(size.width_px, 800);
  EXPECT_EQ(size.height_px, 600);
  EXPECT_FALSE(ParseSize("800", &size).ok());
  EXPECT_FALSE(ParseSize("800x600x2", &size).ok());
}

// Issue 30 item 6: a non-finite fit or reference line reached gnuplot as "nan" ("undefined
// variable: nan": no chart at all). It is not drawn; the rest of the chart is.
TEST(ChartTest, NonFiniteFitsAndReferenceLinesAreNotDrawn) {
  v1::AnalysisReport r = SampleReport();
  ASSERT_GT(r.fits_size(), 0);
  r.mutable_fits(0)->set_slope(std::nan(""));
  r.mutable_charts(0)->add_y_reference_lines(INFINITY);
  r.mutable_charts(0)->add_y_reference_lines(2.5);
  ChartOptions opt;
  opt.output = TempPath("nan.svg");
  auto script = GnuplotScript(r, opt);
  ASSERT_TRUE(script.ok()) << script.status().message();
  EXPECT_EQ(script->find("(nan * x"), std::string::npos) << *script;
  EXPECT_EQ(script->find("inf with lines"), std::string::npos) << *script;
  EXPECT_EQ(script->find("slope +nan"), std::string::npos) << *script;
  EXPECT_NE(script->find("2.5 with lines"), std::string::npos);
  if (std::system("command -v gnuplot >/dev/null 2>&1") == 0) {
    Status st = RenderCharts(r, opt);
    EXPECT_TRUE(st.ok()) << st.message();
  }
}

TEST(ChartTest, AnEmptyReportStillDrawsLabelledFrames) {
  // A campaign with no completed job yet: the analysis gives tables without rows.
  std::vector<analysis::StudyJob> jobs(1);
  jobs[0].job.set_id("j-q");
  jobs[0].job.set_state(v1::JOB_STATE_QUEUED);
  v1::AnalyzeRequest req;
  req.set_campaign_id("c");
  req.set_kind(v1::ANALYSIS_KIND_CSL);
  auto r = analysis::Analyze(req, jobs);
  ASSERT_TRUE(r.ok());
  ChartOptions opt;
  opt.output = TempPath("empty.png");
  Status st = RenderCharts(*r, opt);
  EXPECT_TRUE(st.ok()) << st.message();
  EXPECT_TRUE(std::filesystem::exists(opt.output));
}

TEST(PrintTest, TextAndJsonCarryTablesFitsAndNotes) {
  v1::AnalysisReport r = SampleReport();
  r.add_notes("2 jobs left out");
  auto* bulk = r.add_tables();
  bulk->set_name("curves");
  bulk->set_bulk(true);
  bulk->add_columns()->set_name("x");
  bulk->add_rows()->add_cells()->set_number(1);
  r.mutable_tables(0)->mutable_rows(1)->mutable_cells(3)->Clear();  // a missing cell
  const std::string text = ReportText(r);
  EXPECT_NE(text.find("wall_time [s]"), std::string::npos);
  EXPECT_NE(text.find("dt factor"), std::string::npos);
  EXPECT_NE(text.find("note: 2 jobs left out"), std::string::npos);
  EXPECT_NE(text.find("e line"), std::string::npos);
  EXPECT_NE(text.find("+0.02"), std::string::npos);
  EXPECT_NE(text.find("(curves, 1 rows)"), std::string::npos);
  EXPECT_NE(text.find("see --json or --plot"), std::string::npos);
  const std::string json = ReportJson(r);
  EXPECT_NE(json.find("\"kind\":\"speed-accuracy\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"knob\":\"dt factor\""), std::string::npos);
  EXPECT_NE(json.find("\"q_err\":null"), std::string::npos);
  EXPECT_NE(json.find("\"wall_time\":8"), std::string::npos);
  EXPECT_NE(json.find("\"slope\":0.02"), std::string::npos);
  EXPECT_NE(json.find("\"notes\":[\"2 jobs left out\"]"), std::string::npos);
}

}  // namespace
}  // namespace triax::client

// gnuplot scripts from hostile stored strings (client/report/gnuplot.h, job_chart.h,
// chart.h): job names, ids, titles and column names holding backquotes, newlines, quotes,
// `system(`, `!` and @macros are drawn as text and run nothing; output paths with a quote
// work, an unwritable one is reported with its cause; no temporary file survives a failure.
#include "client/report/gnuplot.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <vector>

#include "client/report/chart.h"
#include "client/report/job_chart.h"

namespace triax::client {
namespace {

namespace fs = std::filesystem;

std::string ReadFile(const fs::path& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

bool HaveGnuplot() { return std::system("command -v gnuplot >/dev/null 2>&1") == 0; }

class GnuplotTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        fs::path(::testing::TempDir()) /
        ("gnuplot_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "marks");
    fs::create_directories(dir_ / "tmp");
    // RunGnuplot's temporary directories go here, so the test sees every one of them.
    setenv("TMPDIR", (dir_ / "tmp").c_str(), 1);
  }
  void TearDown() override { unsetenv("TMPDIR"); }

  // Names that run `touch MARKS/<tag>` if any part of them is taken as code.
  std::vector<std::string> HostileNames() const {
    const std::string m = (dir_ / "marks").string();
    return {
        "x `touch " + m + "/bq` y",
        "a\nsystem('touch " + m + "/nl')\nb",
        "a\r\n!touch " + m + "/bang\n",
        "q' . system('touch " + m + "/sq') . '",
        "d\" . system(\"touch " + m + "/dq\") . \"",
        "@mac `touch " + m + "/mac` @",
        "s\\' . system('touch " + m + "/bs') . '\\",
        "{/Symbol e}_x^2 & <b> \x1b]0;t\x07\x1b[31mRED",
    };
  }

  void ExpectNothingRan() const {
    for (const auto& e : fs::directory_iterator(dir_ / "marks"))
      ADD_FAILURE() << "a stored string ran a command: " << e.path();
  }
  void ExpectNoTemporaryLeft() const {
    for (const auto& e : fs::directory_iterator(dir_ / "tmp"))
      ADD_FAILURE() << "temporary file left behind: " << e.path();
  }

  fs::path dir_;
};

v1::Job JobNamed(const std::string& id, const std::string& name) {
  v1::Job j;
  j.set_id(id);
  j.mutable_spec()->set_name(name);
  j.mutable_spec()->set_num_clumps(30);
  j.mutable_spec()->set_confining_pressure_pa(1e5);
  return j;
}

v1::GetSamplesResponse SomeSamples() {
  v1::GetSamplesResponse r;
  for (int i = 0; i < 5; ++i) {
    auto* s = r.add_samples();
    s->set_seq(i);
    s->set_phase(i < 2 ? v1::PHASE_COMPACTION : v1::PHASE_SHEAR);
    s->set_eps_ax(0.01 * i);
    s->set_q_pa(1e4 * i);
    s->set_p_pa(1e5 + 3e3 * i);
    s->set_eps_v(-0.001 * i);
    s->set_e(0.6 + 0.01 * i);
    s->set_e_wor(0.7 + 0.01 * i);
    s->set_rattlers(i);
  }
  return r;
}

TEST(GnuplotQuoteTest, DoublesQuotesAndBlanksControlCharacters) {
  EXPECT_EQ(GnuplotQuote("plain"), "'plain'");
  EXPECT_EQ(GnuplotQuote("it's"), "'it''s'");
  EXPECT_EQ(GnuplotQuote("a\nb\rc\td\x1b"
                         "e\x7f"),
            "'a b c d e '");
  EXPECT_EQ(GnuplotQuote("`x` \"y\" \\ @z"), "'`x` \"y\" \\ @z'");
  EXPECT_EQ(GnuplotQuote(std::string("n\0ul", 4)), "'n ul'");
}

TEST_F(GnuplotTest, HostileJobNamesAreDrawnAsTextAndRunNothing) {
  if (!HaveGnuplot()) GTEST_SKIP() << "gnuplot is not installed";
  int k = 0;
  for (const std::string& name : HostileNames()) {
    SCOPED_TRACE(name);
    const std::string out = (dir_ / ("job" + std::to_string(k++) + ".svg")).string();
    auto script = JobPlotScript(JobNamed("j-`touch " + (dir_ / "marks").string() + "/id`'", name),
                                SomeSamples(), out);
    ASSERT_TRUE(script.ok()) << script.status().message();
    Status st = RunGnuplot(*script, out, "-o");
    ASSERT_TRUE(st.ok()) << st.message();
    EXPECT_GT(fs::file_size(out), 1000u);
  }
  // The name is in the page title as written (up to XML escaping).
  const std::string svg = ReadFile(dir_ / "job0.svg");
  EXPECT_NE(svg.find("x `touch "), std::string::npos);
  ExpectNothingRan();
  ExpectNoTemporaryLeft();
}

TEST_F(GnuplotTest, HostileReportStringsAreDrawnAsTextAndRunNothing) {
  if (!HaveGnuplot()) GTEST_SKIP() << "gnuplot is not installed";
  int k = 0;
  for (const std::string& name : HostileNames()) {
    SCOPED_TRACE(name);
    v1::AnalysisReport r;
    r.set_campaign_id(name);
    r.set_title(name);
    auto* t = r.add_tables();
    t->set_name("t");
    for (const std::string& col : {std::string("x"), name, std::string("series")}) {
      auto* c = t->add_columns();
      c->set_name(col);
      c->set_unit(name);
    }
    for (int i = 0; i < 3; ++i) {
      auto* row = t->add_rows();
      row->add_cells()->set_number(i + 1);
      row->add_cells()->set_number(2.0 * i);
      row->add_cells()->set_text(i == 0 ? name : "other");
    }
    auto* c = r.add_charts();
    c->set_name(name);
    c->set_title(name);
    c->set_y_label(name);
    c->set_table("t");
    c->set_x_column("x");
    c->add_y_columns(name);
    c->set_series_column("series");
    c->set_panel_column("series");
    ChartOptions opt;
    opt.output = (dir_ / ("report" + std::to_string(k++) + ".svg")).string();
    Status st = RenderCharts(r, opt);
    ASSERT_TRUE(st.ok()) << st.message();
  }
  ExpectNothingRan();
  ExpectNoTemporaryLeft();
}

// The shear panels' eps_ax axes and the rattler fraction's start at 0, where their data
// start (not a tick below); the stress path's axes are autoscaled again.
TEST_F(GnuplotTest, ShearAxesAndTheRattlerFractionStartAtZero) {
  auto script = JobPlotScript(JobNamed("j-1", "n"), SomeSamples(), (dir_ / "z.png").string());
  ASSERT_TRUE(script.ok());
  const size_t x0 = script->find("set xrange [0:*]\n");
  const size_t q = script->find("title 'q'");
  const size_t r0 = script->find("set yrange [0:*]\nplot $shear using 1:6");
  const size_t path = script->find("title 'stress path'");
  ASSERT_NE(x0, std::string::npos) << *script;
  ASSERT_NE(r0, std::string::npos) << *script;
  EXPECT_LT(x0, q);
  EXPECT_NE(script->find("set autoscale\n", r0), std::string::npos);
  EXPECT_LT(script->find("set autoscale\n", r0), path);
  if (!HaveGnuplot()) GTEST_SKIP() << "gnuplot not installed";
  const std::string out = (dir_ / "z.png").string();
  ASSERT_TRUE(RunGnuplot(*script, out, "-o").ok());
}

// An unset e_WOR (every particle a rattler) is a gap in the e_WOR curve, not a drop to 0:
// the datablock holds NaN there, and gnuplot reads it as an undefined point ('u').
TEST_F(GnuplotTest, AnUndefinedEWorIsAGapNotAZero) {
  v1::GetSamplesResponse samples = SomeSamples();
  samples.mutable_samples(3)->clear_e_wor();  // the second shear sample
  auto script = JobPlotScript(JobNamed("j-1", "n"), samples, (dir_ / "c.png").string());
  ASSERT_TRUE(script.ok());
  const std::string block = script->substr(
      script->find("$shear << EOD\n"), script->find("EOD\n", script->find("$shear << EOD\n") + 14) -
                                           script->find("$shear << EOD\n") + 4);
  std::vector<std::vector<std::string>> rows;
  std::istringstream lines(block);
  std::string line;
  std::getline(lines, line);  // $shear << EOD
  while (std::getline(lines, line) && line != "EOD") {
    std::istringstream cells(line);
    rows.emplace_back(std::istream_iterator<std::string>(cells),
                      std::istream_iterator<std::string>());
  }
  ASSERT_EQ(rows.size(), 3u);  // the shear samples 2, 3, 4
  EXPECT_EQ(rows[0][4], "0.72");
  EXPECT_EQ(rows[1][4], "NaN");
  EXPECT_EQ(rows[2][4], "0.74");
  if (!HaveGnuplot()) GTEST_SKIP() << "gnuplot not installed";
  // gnuplot's own reading of that column: the NaN row is an undefined point.
  std::ofstream(dir_ / "t.gp") << block << "set table " << GnuplotQuote((dir_ / "t.txt").string())
                               << "\nplot $shear using 1:5 with lines\nunset table\n";
  ASSERT_EQ(std::system(("gnuplot " + (dir_ / "t.gp").string()).c_str()), 0);
  const std::string table = ReadFile(dir_ / "t.txt");
  EXPECT_NE(table.find("NaN  u"), std::string::npos) << table;
  EXPECT_EQ(table.find(" 0  i"), std::string::npos) << table;
}

TEST_F(GnuplotTest, OutputPathsWithQuotesWorkAndUnwritableOnesSayWhy) {
  if (!HaveGnuplot()) GTEST_SKIP() << "gnuplot is not installed";
  const std::string quoted = (dir_ / "it's \"a\" `x`.png").string();
  auto script = JobPlotScript(JobNamed("j-1", "n"), SomeSamples(), quoted);
  ASSERT_TRUE(script.ok());
  Status st = RunGnuplot(*script, quoted, "-o");
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_EQ(ReadFile(quoted).substr(1, 3), "PNG");

  const std::string missing = (dir_ / "nodir" / "x.png").string();
  script = JobPlotScript(JobNamed("j-1", "n"), SomeSamples(), missing);
  ASSERT_TRUE(script.ok());
  st = RunGnuplot(*script, missing, "-o");
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("-o: cannot write " + missing + ": No such file or directory"),
            std::string::npos)
      << st.message();
  EXPECT_FALSE(fs::exists(dir_ / "nodir"));
  EXPECT_FALSE(JobPlotScript(JobNamed("j-1", "n"), SomeSamples(), "x.pdf").ok());
  ExpectNoTemporaryLeft();
}

TEST_F(GnuplotTest, AFailingScriptReportsGnuplotsMessageAndLeavesNothing) {
  if (!HaveGnuplot()) GTEST_SKIP() << "gnuplot is not installed";
  const std::string out = (dir_ / "bad.svg").string();
  Status st = RunGnuplot("set terminal svg\nset output '" + out + "'\nplot no_such_function(x)\n",
                         out, "-o");
  EXPECT_EQ(st.code(), StatusCode::kInternal);
  EXPECT_NE(st.message().find("no_such_function"), std::string::npos) << st.message();
  EXPECT_FALSE(fs::exists(out));  // not left half-written
  ExpectNoTemporaryLeft();
}

}  // namespace
}  // namespace triax::client

namespace triax::client {
namespace {

// `triax plot` of a job still compacting (no shear sample) or queued (no sample): gnuplot
// said "x range is invalid" and failed; now the empty panels say why and the chart is drawn
// with what exists (issue 29, item 8).
TEST_F(GnuplotTest, AJobWithoutShearSamplesIsDrawnWithEmptyPanelsThatSaySo) {
  v1::GetSamplesResponse compaction = SomeSamples();
  while (compaction.samples_size() > 2) compaction.mutable_samples()->RemoveLast();
  const std::string out = (dir_ / "compaction.png").string();
  auto script = JobPlotScript(JobNamed("j-1", "n"), compaction, out);
  ASSERT_TRUE(script.ok());
  EXPECT_NE(script->find("'no shear samples yet'"), std::string::npos);
  EXPECT_EQ(script->find("plot $shear"), std::string::npos) << *script;
  EXPECT_NE(script->find("plot $all"), std::string::npos);  // the stress path exists
  const std::string none_out = (dir_ / "none.png").string();
  auto none = JobPlotScript(JobNamed("j-2", "n"), v1::GetSamplesResponse(), none_out);
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none->find("plot $all"), std::string::npos);
  EXPECT_NE(none->find("'no samples yet'"), std::string::npos);
  if (!HaveGnuplot()) GTEST_SKIP() << "gnuplot not installed";
  for (const auto& [s, o] : {std::pair{*script, out}, std::pair{*none, none_out}}) {
    Status st = RunGnuplot(s, o, "-o");
    ASSERT_TRUE(st.ok()) << st.message();
    EXPECT_GT(std::filesystem::file_size(o), 1000u) << o;
  }
}

}  // namespace
}  // namespace triax::client

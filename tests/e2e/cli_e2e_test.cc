// The `triax` CLI against a real triaxd (ephemeral port, temporary database): a late `watch`
// of an ended job, usage errors, pressure units, the one flag vocabulary of submit / run
// --local / campaign --set, --json outputs read back by pandas, CSV from export and from run
// --local, and the SQL view job_summary. Specs are tiny (N 30, I_n 5e-3, stop strain 0.05).
// Every CLI call runs under `timeout` so a hang fails the test instead of blocking it.
#include <google/protobuf/util/json_util.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include "testutil/job_wait.h"
#include "testutil/triaxd_process.h"
#include "triax/v1/json.h"
#include "triax/v1/lab.pb.h"
#include "triax/v1/triax.grpc.pb.h"

namespace triax {
namespace {

using namespace std::chrono_literals;
using testutil::RunCommand;
using testutil::TriaxdProcess;

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ::testing::TempDir() + "/cli_e2e_" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    db_ = dir_ + "/triax.db";
  }

  void StartDaemon() {
    daemon_ = TriaxdProcess::Start(TRIAXD_PATH,
                                   {"--listen", "127.0.0.1:0", "--db", db_, "--workers", "1",
                                    "--checkpoint-interval", "0.2", "--flush-interval", "0.05"},
                                   dir_ + "/triaxd.log");
    ASSERT_TRUE(daemon_) << "triaxd did not start; log: "
                         << testutil::ReadFile(dir_ + "/triaxd.log");
    stub_ = v1::Triax::NewStub(
        grpc::CreateChannel(daemon_->address(), grpc::InsecureChannelCredentials()));
  }

  // `triax ARGS` (stdout and stderr), killed after 30 s (rc 124).
  std::string Cli(const std::string& args, int* rc) {
    std::string server = daemon_ ? " --server " + daemon_->address() : "";
    auto r = RunCommand("timeout 30 " + std::string(TRIAX_CLI_PATH) + server + " " + args);
    *rc = r.rc;
    return r.out;
  }

  static v1::JobSpec Tiny() {
    v1::JobSpec s;
    s.set_num_clumps(30);
    s.mutable_shear()->set_inertial_number(5e-3);
    s.mutable_shear()->set_stop_strain(0.05);
    return s;
  }

  std::string Submit(const v1::JobSpec& spec) {
    grpc::ClientContext ctx;
    v1::SubmitJobRequest req;
    *req.mutable_spec() = spec;
    v1::SubmitJobResponse resp;
    grpc::Status st = stub_->SubmitJob(&ctx, req, &resp);
    EXPECT_TRUE(st.ok()) << st.error_message();
    return resp.id();
  }

  v1::Job WaitFinal(const std::string& id) { return testutil::WaitFinalJob(*stub_, id, 60s); }

  // The seq= values of `watch --lines` output, in order.
  static std::vector<int> Seqs(const std::string& out) {
    std::vector<int> seqs;
    std::regex re("seq=([0-9]+)");
    for (auto it = std::sregex_iterator(out.begin(), out.end(), re); it != std::sregex_iterator();
         ++it)
      seqs.push_back(std::stoi((*it)[1]));
    return seqs;
  }

  std::string dir_, db_;
  std::unique_ptr<TriaxdProcess> daemon_;
  std::unique_ptr<v1::Triax::Stub> stub_;
};

// SPEC §7: a late watcher gets the history first. Before the fix, `watch` of an ended job
// printed nothing and never returned (the server corked its first write).
TEST_F(CliTest, WatchOfAnEndedJobPrintsTheHistoryTheFinalStateAndExits) {
  StartDaemon();
  const std::string id = Submit(Tiny());
  const v1::Job j = WaitFinal(id);
  ASSERT_EQ(j.state(), v1::JOB_STATE_COMPLETED) << j.error();
  ASSERT_GT(j.num_samples(), 5);
  int rc;
  std::string out = Cli("watch " + id + " --lines", &rc);
  EXPECT_EQ(rc, 0) << out;
  std::vector<int> seqs = Seqs(out);
  ASSERT_EQ(static_cast<int64_t>(seqs.size()), j.num_samples()) << out;
  for (size_t i = 0; i < seqs.size(); ++i) EXPECT_EQ(seqs[i], static_cast<int>(i));
  EXPECT_NE(out.find(id + " COMPLETED"), std::string::npos) << out;

  out = Cli("watch " + id + " --lines --from-seq 3", &rc);
  EXPECT_EQ(rc, 0) << out;
  seqs = Seqs(out);
  ASSERT_EQ(static_cast<int64_t>(seqs.size()), j.num_samples() - 3) << out;
  EXPECT_EQ(seqs.front(), 3);
  EXPECT_NE(out.find(id + " COMPLETED"), std::string::npos) << out;

  // FAILED with no sample at all (a supercritical time step fails at once): the final state,
  // the reason, a non-zero exit.
  v1::JobSpec bad = Tiny();
  bad.mutable_numerics()->set_time_step_factor(2.0);
  const std::string fid = Submit(bad);
  const v1::Job f = WaitFinal(fid);
  ASSERT_EQ(f.state(), v1::JOB_STATE_FAILED);
  out = Cli("watch " + fid, &rc);
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find(fid + " FAILED"), std::string::npos) << out;
  EXPECT_NE(out.find("TIME_STEP_TOO_LARGE"), std::string::npos) << out;
}

TEST_F(CliTest, UsageErrorsExitTwoWithDidYouMean) {
  int rc;
  std::string out = Cli("campaign submit s1 --scael 0.1", &rc);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("did you mean --scale?"), std::string::npos) << out;
  out = Cli("sumbit", &rc);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("did you mean submit?"), std::string::npos) << out;
  out = Cli("submit --num-clumps", &rc);  // a flag without its value
  EXPECT_EQ(rc, 2) << out;
  out = Cli("submit " + dir_ + "/nosuch.json", &rc);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("cannot read " + dir_ + "/nosuch.json: No such file or directory"),
            std::string::npos)
      << out;
  {  // a number no double can hold: the field is named (protobuf's tokenizer does not)
    std::ofstream(dir_ + "/huge.json") << R"({"compaction": {"friction_deg": 1e999}})";
    std::ofstream(dir_ + "/hugecamp.json")
        << R"({"base": {"num_clumps": 30}, "axes": [{"field": "seed", "values": [1, 1e999]}]})";
  }
  out = Cli("submit " + dir_ + "/huge.json", &rc);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("huge.json is not a valid job spec: compaction.friction_deg: 1e999 is "
                     "outside the range of a double"),
            std::string::npos)
      << out;
  out = Cli("campaign submit " + dir_ + "/hugecamp.json", &rc);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("axes[0].values[1]: 1e999 is outside"), std::string::npos) << out;
  out = Cli("submit --pressure 100psi", &rc);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("--pressure: '100psi' is not a pressure"), std::string::npos) << out;
  out = Cli("list --state finished", &rc);
  EXPECT_EQ(rc, 2) << out;
}

// One vocabulary: the same flags in submit and run --local (a rule from the proto's field
// paths, plus the aliases), pressures with units, --set built as a message.
TEST_F(CliTest, OneFlagVocabularyPressureUnitsAndNoJsonInjection) {
  StartDaemon();
  int rc;
  const std::string flags =
      "--num-clumps 30 --pressure 0.25kPa --compaction-friction-deg 27 --inertial-number 5e-3 "
      "--shear-stop-strain 0.05 --seed 7";
  std::string out = Cli("submit " + flags, &rc);
  ASSERT_EQ(rc, 0) << out;
  const std::string id = out.substr(0, out.find('\n'));
  const v1::Job j = WaitFinal(id);
  EXPECT_EQ(j.spec().num_clumps(), 30);
  EXPECT_DOUBLE_EQ(j.spec().confining_pressure_pa(), 250.0);
  EXPECT_DOUBLE_EQ(j.spec().compaction().friction_deg(), 27.0);
  EXPECT_EQ(j.spec().seed(), 7u);
  for (const char* p : {"100kPa", "1e5Pa", "0.4MPa", "250Pa"}) {
    out = Cli(std::string("submit --clumps 30 --stop-strain 0.05 --priority -5 --pc ") + p, &rc);
    ASSERT_EQ(rc, 0) << out;
  }
  // A bare number below 1 kPa is refused with the hint, on the command line and in a JSON
  // file alike (issue 29, item 2); nothing stored.
  out = Cli("submit --clumps 30 --pressure 100", &rc);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("100 has no unit and would be 100 Pa; write 100kPa, or 100Pa"),
            std::string::npos)
      << out;
  std::ofstream(dir_ + "/bare.json") << R"({"num_clumps": 30, "confining_pressure_pa": 100})";
  out = Cli("submit " + dir_ + "/bare.json", &rc);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("confining_pressure_pa: 100 has no unit"), std::string::npos) << out;
  std::ofstream(dir_ + "/units.json")
      << R"({"num_clumps": 30, "confining_pressure_pa": "0.4MPa", "priority": -5})";
  out = Cli("submit " + dir_ + "/units.json", &rc);
  ASSERT_EQ(rc, 0) << out;
  const std::string units_id = out.substr(0, out.find('\n'));
  grpc::ClientContext ctx;
  v1::ListJobsResponse list;
  ASSERT_TRUE(stub_->ListJobs(&ctx, v1::ListJobsRequest(), &list).ok());
  ASSERT_EQ(list.jobs_size(), 6);
  EXPECT_DOUBLE_EQ(list.jobs(1).spec().confining_pressure_pa(), 1e5);
  EXPECT_DOUBLE_EQ(list.jobs(2).spec().confining_pressure_pa(), 1e5);
  EXPECT_DOUBLE_EQ(list.jobs(3).spec().confining_pressure_pa(), 4e5);
  EXPECT_DOUBLE_EQ(list.jobs(4).spec().confining_pressure_pa(), 250);  // written 250Pa
  EXPECT_EQ(list.jobs(5).id(), units_id);
  EXPECT_DOUBLE_EQ(list.jobs(5).spec().confining_pressure_pa(), 4e5);  // "0.4MPa" in JSON
  Cli("cancel " + list.jobs(5).id(), &rc);
  Cli("cancel " + list.jobs(4).id(), &rc);
  Cli("cancel " + list.jobs(3).id(), &rc);

  // run --local takes the very same flags; its CSV is export's CSV (same columns, 17
  // digits, same phase names, e_wor empty while undefined).
  out = Cli("run --local --quiet " + flags + " --out " + dir_ + "/local", &rc);
  ASSERT_EQ(rc, 0) << out;
  const std::string local = testutil::ReadFile(dir_ + "/local/samples.csv");
  out = Cli("export " + id + " --format csv", &rc);
  ASSERT_EQ(rc, 0) << out;
  auto first_line = [](const std::string& t) { return t.substr(0, t.find('\n')); };
  EXPECT_EQ(first_line(local), first_line(out));
  EXPECT_EQ(first_line(local).rfind("seq,phase,step,", 0), 0u);
  auto column = [](const std::string& csv, int col) {  // one column, wall time left out
    std::vector<std::string> v;
    std::stringstream ss(csv);
    std::string line;
    while (std::getline(ss, line)) {
      std::stringstream ls(line);
      std::string cell;
      for (int i = 0; i <= col; ++i) std::getline(ls, cell, ',');
      v.push_back(cell);
    }
    return v;
  };
  for (int col : {0, 1, 2, 4, 5, 9})  // seq, phase, step, eps_ax, q_pa, e_wor
    EXPECT_EQ(column(local, col), column(out, col)) << "column " << col;
  EXPECT_NE(out.find("\n1,PHASE_COMPACTION,2000,"), std::string::npos) << out.substr(0, 400);
  EXPECT_NE(out.find(",PHASE_SHEAR,"), std::string::npos);
  const auto e_wor = column(out, 9);
  EXPECT_EQ(e_wor[1], "");  // the cloud: every particle a rattler
  EXPECT_NE(e_wor.back(), "");

  // --set: the value is a field of the message, whatever it holds (issue 10).
  {
    std::ofstream(dir_ + "/camp.json")
        << R"({"name":"c","base":{"num_clumps":30,"shear":{"inertial_number":0.005,)"
        << R"("stop_strain":0.05}},"axes":[{"field":"seed","values":[1,2]}],"mode":"cross"})";
  }
  out = Cli("campaign submit " + dir_ +
                "/camp.json -q --set 'name=a\",\"campaign_id\":\"c-1' "
                "--set 'name=x\",\"priority\":\"7' "
                "--set phi-comp=13 --axis confining_pressure_pa=40kPa,0.1MPa",
            &rc);
  ASSERT_EQ(rc, 0) << out;
  const std::string cid = out.substr(out.find("c-"), 14);
  grpc::ClientContext ctx2;
  v1::ListJobsRequest lr;
  lr.set_campaign_id(cid);
  v1::ListJobsResponse cj;
  ASSERT_TRUE(stub_->ListJobs(&ctx2, lr, &cj).ok());
  ASSERT_EQ(cj.jobs_size(), 4);
  for (const v1::Job& cjob : cj.jobs()) {
    EXPECT_EQ(cjob.spec().campaign_id(), cid);
    // Pasted into JSON, the second --set would have set priority 7 (protobuf's JSON reads
    // "7" as an int32); as a message field, it is only a (replaced) name.
    EXPECT_EQ(cjob.spec().priority(), 0) << cjob.spec().name();
    EXPECT_DOUBLE_EQ(cjob.spec().compaction().friction_deg(), 13.0);
  }
  EXPECT_DOUBLE_EQ(cj.jobs(0).spec().confining_pressure_pa(), 40e3);
  EXPECT_DOUBLE_EQ(cj.jobs(3).spec().confining_pressure_pa(), 1e5);
  // campaign show: the swept fields are columns, headed by their proto paths.
  out = Cli("campaign show " + cid, &rc);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("id  "), std::string::npos) << out;
  for (const char* h : {"confining_pressure_pa", "seed", "e0", "q_crit_pa", "e_crit", "40000"})
    EXPECT_NE(out.find(h), std::string::npos) << h << " in\n" << out;
  out = Cli("campaign cancel " + cid, &rc);
  {
    std::ofstream(dir_ + "/badmode.json")
        << R"({"base":{"num_clumps":30},"axes":[{"field":"seed","values":[1]}],"mode":"zigzag"})";
  }
  out = Cli("campaign submit " + dir_ + "/badmode.json", &rc);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("cross, one-at-a-time"), std::string::npos) << out;
  out = Cli("campaign submit " + dir_ + "/camp.json --axis shear.stop_strain=0.1", &rc);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("not sweepable"), std::string::npos) << out;
}

// `triax list`: newest first, --limit N the N newest, P_c in kPa, rows within 80 columns
// (a long name cut with "…"); short id prefixes wherever an id is taken, an ambiguous one
// refused naming the candidates (issue 29, item 6).
TEST_F(CliTest, ListNewestFirstWithin80ColumnsAndShortIdPrefixes) {
  StartDaemon();
  std::vector<std::string> ids;
  const std::vector<std::string> names = {"first", "second", "third", std::string(100, 'n')};
  for (const std::string& name : names) {
    v1::JobSpec s = Tiny();
    s.set_name(name);
    s.set_confining_pressure_pa(40e3);
    ids.push_back(Submit(s));
  }
  for (const auto& id : ids) WaitFinal(id);
  auto list = RunCommand("COLUMNS=80 timeout 30 " + std::string(TRIAX_CLI_PATH) + " --server " +
                         daemon_->address() + " list --limit 3");
  ASSERT_EQ(list.rc, 0) << list.out;
  std::vector<std::string> lines;
  {
    std::istringstream in(list.out);
    for (std::string l; std::getline(in, l);) lines.push_back(l);
  }
  ASSERT_EQ(lines.size(), 4u) << list.out;  // the header and the three newest
  EXPECT_EQ(lines[1].rfind(ids[3], 0), 0u) << list.out;
  EXPECT_EQ(lines[2].rfind(ids[2], 0), 0u) << list.out;
  EXPECT_EQ(lines[3].rfind(ids[1], 0), 0u) << list.out;
  for (const std::string& l : lines) {
    int columns = 0;
    for (unsigned char c : l) columns += (c & 0xC0) != 0x80;
    EXPECT_LE(columns, 80) << l;
  }
  EXPECT_NE(lines[1].find("nnn…"), std::string::npos) << lines[1];
  EXPECT_NE(lines[2].find(" 40 "), std::string::npos) << lines[2];  // kPa
  EXPECT_NE(lines[2].find("third"), std::string::npos) << lines[2];
  // The shortest prefix of ids[0] that no other id shares.
  size_t n = 3;
  auto shared = [&](size_t k) {
    for (size_t i = 1; i < ids.size(); ++i)
      if (ids[i].compare(0, k, ids[0], 0, k) == 0) return true;
    return false;
  };
  while (shared(n)) ++n;
  const std::string prefix = ids[0].substr(0, n);
  int rc;
  std::string out = Cli("show " + prefix, &rc);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find(ids[0]), std::string::npos) << out;
  out = Cli("export " + ids[0].substr(2, n - 2) + " --format csv", &rc);  // without the j-
  EXPECT_EQ(rc, 0) << out;
  EXPECT_EQ(out.rfind("seq,phase,step,", 0), 0u) << out.substr(0, 200);
  out = Cli("show j-", &rc);
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("j- is ambiguous: 4 jobs start with it"), std::string::npos) << out;
  out = Cli("show j-zzzz", &rc);
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("NOT_FOUND: no job id starts with j-zzzz"), std::string::npos) << out;
}

// No daemon at the address: one sentence naming it and how to start one, not gRPC's
// address dump (issue 29, item 9).
TEST_F(CliTest, NoDaemonSaysSoWithTheAddress) {
  int rc;
  for (const char* cmd : {"list", "show j-000000000000", "info"}) {
    std::string out = Cli(std::string("--server 127.0.0.1:1 ") + cmd, &rc);
    EXPECT_EQ(rc, 1) << cmd << ": " << out;
    EXPECT_NE(out.find("cannot reach triaxd at 127.0.0.1:1 \u2014 is it running? (`triaxd &`"),
              std::string::npos)
        << cmd << ": " << out;
    EXPECT_EQ(out.find("ipv4:"), std::string::npos) << out;
  }
}

// Every --json output by the one convention, read by pandas as numbers; and the SQL view
// job_summary with the three queries of server/store/schema.md, by sqlite3 and by pandas.
TEST_F(CliTest, JsonOutputsAndTheSqlViewReadByPandasAndSqlite) {
  if (RunCommand("/usr/bin/python3 -c 'import pandas'").rc != 0)
    GTEST_SKIP() << "python3-pandas is not installed (deploy/install-deps.sh installs it)";
  StartDaemon();
  const std::string id = Submit(Tiny());
  ASSERT_EQ(WaitFinal(id).state(), v1::JOB_STATE_COMPLETED);
  v1::SubmitCampaignRequest creq;
  creq.set_name("two");
  *creq.mutable_base() = Tiny();
  creq.add_axes()->set_field("confining_pressure_pa");
  creq.mutable_axes(0)->add_values(50e3);
  creq.mutable_axes(0)->add_values(100e3);
  v1::SubmitCampaignResponse cresp;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(stub_->SubmitCampaign(&ctx, creq, &cresp).ok());
  }
  for (const std::string& j : cresp.job_ids()) WaitFinal(j);
  int rc;
  std::string out =
      Cli("run --local --quiet --clumps 30 --inertial-number 5e-3 --stop-strain 0.05 "
          "--out " +
              dir_ + "/local",
          &rc);
  ASSERT_EQ(rc, 0) << out;
  // Each output to a file, then one python run over all of them (pandas loads in ~1 s).
  std::string args;
  int n = 0;
  for (const std::string& cmd : std::vector<std::string>{
           "show " + id + " --json", "list --json", "info --json",
           "export " + id + " --format json", "campaign list --json",
           "list --state completed --json", "campaign show " + cresp.id() + " --json",
           "analyze compaction --campaign " + cresp.id() + " --json", "lab clump --json",
           "lab collide --with wall --json",
           "lab bench --clumps 30 --steps 20 --cache-dir " + dir_ + "/cache --json", "LOCAL"}) {
    // LOCAL: run --local's result.json (a Job, as show --json prints one).
    out = cmd == "LOCAL" ? testutil::ReadFile(dir_ + "/local/result.json") : Cli(cmd, &rc);
    ASSERT_EQ(rc, 0) << cmd << ": " << out;
    if (cmd.rfind("lab ", 0) == 0) {
      // Exactly one message of lab.proto (unknown keys refused), by the one convention.
      // (stderr is merged here: lab bench says on it that it builds its packing.)
      const size_t at = out.rfind("\n{", out.size() - 2) == std::string::npos
                            ? 0
                            : out.rfind("\n{", out.size() - 2) + 1;
      const std::string line = out.substr(at, out.find('\n', at) - at);
      v1::LabClump clump;
      v1::LabCollision collision;
      v1::LabBench bench;
      google::protobuf::Message* m = &bench;
      if (cmd.rfind("lab clump", 0) == 0) m = &clump;
      if (cmd.rfind("lab collide", 0) == 0) m = &collision;
      EXPECT_EQ(v1::FromJson(line, m), "") << cmd << ": " << line;
      EXPECT_EQ(v1::ToJson(*m), line) << cmd;  // printed by ToJson, nothing hand-written
      out = line;
      if (m == &clump) {
        EXPECT_EQ(clump.template_(), "tetrahedral");
        EXPECT_NEAR(clump.volume_m3(), 3.3298e-7, 1e-11);
        EXPECT_EQ(clump.principal_moments_kgm2_size(), 3);
      } else if (m == &collision) {
        EXPECT_EQ(collision.with(), "wall");
        EXPECT_NEAR(collision.en_measured(), collision.en_target(), 0.01);
      } else {
        EXPECT_EQ(bench.clumps(), 30);
        EXPECT_EQ(bench.steps(), 20);
        EXPECT_NE(line.find("\"steps\":\"20\""), std::string::npos) << line;  // int64: a string
        EXPECT_GT(bench.sphere_steps_per_s(), 0);
      }
    }
    const std::string f = dir_ + "/out" + std::to_string(n++) + ".json";
    std::ofstream(f) << out;
    args += " " + f + " '" + cmd + "'";
  }
  const std::string py = R"(
import json, sys, traceback, pandas as pd

def check(path):
    d = json.load(open(path))
    if isinstance(d, dict) and 'samples' in d:
        df = pd.read_json(json.dumps(d['samples']), orient='records')
        assert str(df['seq'].dtype) == 'int64', df.dtypes
        assert str(df['q_pa'].dtype) == 'float64', df.dtypes
        assert df['phase'].iloc[-1] == 'PHASE_SHEAR'
        assert df['e_wor'].isna().iloc[0] and not df['e_wor'].isna().iloc[-1]
        d = d['job']
    if isinstance(d, dict) and 'tables' in d:
        for t in d['tables']:
            if t['bulk'] or not t['rows']:
                continue
            df = pd.DataFrame(t['rows'])
            nums = [c['name'] for c in t['columns'] if c['unit'] != '' and c['name'] in df]
            assert nums and all(pd.api.types.is_numeric_dtype(df[c]) for c in nums), df.dtypes
        return
    if isinstance(d, dict) and 'campaign' in d:
        assert d['campaign']['state'].startswith('CAMPAIGN_STATE_'), d['campaign']
        assert pd.to_numeric(pd.Series([d['campaign']['created_unix_ms']])).dtype == 'int64'
        d = d['jobs']
    if isinstance(d, dict) and 'sphere_steps_per_s' in d:  # lab bench
        df = pd.json_normalize([d])
        assert pd.to_numeric(df['steps']).dtype == 'int64' and df['clumps'].dtype == 'int64'
        assert df['sphere_steps_per_s'].dtype == 'float64'
        return
    if isinstance(d, dict) and ('en_measured' in d or 'template' in d):  # lab collide, clump
        df = pd.json_normalize([d])
        key = 'en_measured' if 'en_measured' in d else 'volume_m3'
        assert df[key].dtype == 'float64', df.dtypes
        return
    rows = d if isinstance(d, list) else [d]
    df = pd.json_normalize(rows)
    if 'state' in df and 'num_samples' not in df:  # campaigns
        assert all(s.startswith('CAMPAIGN_STATE_') for s in df['state']), df['state']
        assert pd.to_numeric(df['created_unix_ms']).dtype == 'int64'
        assert df['total'].dtype == 'int64'
    elif 'state' in df:
        assert all(s.startswith('JOB_STATE_') for s in df['state']), df['state']
        assert pd.to_numeric(df['created_unix_ms']).dtype == 'int64'
        assert df['spec.num_clumps'].dtype == 'int64'
        done = df[df['state'] == 'JOB_STATE_COMPLETED']
        assert len(done) >= 1 and (pd.to_numeric(done['result.steps']) > 0).all()
        assert (done['result.q_crit_pa'] > 0).all()

failed = 0
for path, cmd in zip(sys.argv[1::2], sys.argv[2::2]):
    try:
        check(path)
    except Exception:
        failed += 1
        print("FAILED:", cmd); traceback.print_exc()
sys.exit(1 if failed else 0)
)";
  std::ofstream(dir_ + "/check.py") << py;
  auto r = RunCommand("/usr/bin/python3 " + dir_ + "/check.py" + args);
  EXPECT_EQ(r.rc, 0) << r.out;

  // The three queries of schema.md, as written there (this test extracts them).
  const std::string doc = testutil::ReadFile(TRIAX_SOURCE_DIR "/server/store/schema.md");
  std::vector<std::string> queries;
  for (size_t at = doc.find("```sql"); at != std::string::npos; at = doc.find("```sql", at)) {
    at += 6;
    queries.push_back(doc.substr(at, doc.find("```", at) - at));
  }
  ASSERT_EQ(queries.size(), 3u);
  std::string qfiles;
  for (size_t i = 0; i < queries.size(); ++i) {
    const std::string f = dir_ + "/q" + std::to_string(i) + ".sql";
    std::ofstream(f) << queries[i];
    qfiles += " " + f;
    auto q = RunCommand("sqlite3 -readonly -csv " + db_ + " < " + f);
    EXPECT_EQ(q.rc, 0) << queries[i] << q.out;
    EXPECT_NE(q.out.find(id), std::string::npos) << queries[i] << "\n" << q.out;
  }
  std::ofstream(dir_ + "/q.py") << "import sqlite3, sys, pandas as pd\n"
                                   "con = sqlite3.connect('file:' + sys.argv[1] + '?mode=ro', "
                                   "uri=True)\n"
                                   "for f in sys.argv[2:]:\n"
                                   "    df = pd.read_sql_query(open(f).read(), con)\n"
                                   "    assert len(df) >= 1, (f, df)\n"
                                   "    print(df.to_csv(index=False))\n";
  r = RunCommand("/usr/bin/python3 " + dir_ + "/q.py " + db_ + qfiles);
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), 'j') > 0 && r.out.find(id) != std::string::npos,
            true)
      << r.out;
}

}  // namespace
}  // namespace triax

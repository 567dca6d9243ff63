// SqliteStore: schema and migration, job records, batched samples (idempotent repeats, no
// gaps), checkpoints committed with their samples, final states, persistence across reopen.
#include "server/store/sqlite_store.h"

#include <gtest/gtest.h>
#include <openssl/evp.h>
#include <sqlite3.h>
#include <sys/stat.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "testutil/service_fakes.h"

namespace triax::server {
namespace {

class SqliteStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = ::testing::TempDir() + "/store_test_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".db";
    std::filesystem::remove(path_);
    Reopen();
  }
  void Reopen() {
    store_.reset();
    auto s = SqliteStore::Open(path_);
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    store_ = std::move(*s);
  }
  JobRecord NewJob(const std::string& id, int priority = 0) {
    JobRecord r;
    r.id = id;
    r.spec.set_name("job " + id);
    r.spec.set_num_clumps(20);
    r.spec.set_priority(priority);
    r.created_unix_ms = 1000;
    EXPECT_TRUE(store_->CreateJob(&r).ok());
    return r;
  }
  std::vector<v1::Sample> Samples(int64_t from, int64_t to) {
    std::vector<v1::Sample> v;
    for (int64_t i = from; i < to; ++i) v.push_back(testutil::FakeSample(1, i, 100));
    return v;
  }
  // Runs SQL on the file directly, as an operator (or an attacker) with the file would.
  void Sql(const std::string& sql) {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
    char* err = nullptr;
    EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err), SQLITE_OK)
        << sql << ": " << (err ? err : "");
    sqlite3_free(err);
    sqlite3_close(db);
  }
  int64_t SqlInt(const std::string& sql) {
    sqlite3* db = nullptr;
    EXPECT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
    sqlite3_stmt* s = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr), SQLITE_OK) << sql;
    int64_t v = -1;
    if (sqlite3_step(s) == SQLITE_ROW) v = sqlite3_column_int64(s, 0);
    sqlite3_finalize(s);
    sqlite3_close(db);
    return v;
  }
  std::string path_;
  std::unique_ptr<SqliteStore> store_;
};

TEST_F(SqliteStoreTest, CreateGetAndPersistAcrossReopen) {
  JobRecord r = NewJob("a");
  EXPECT_GT(r.order, 0);
  Reopen();
  auto got = store_->GetJob("a");
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(got->state, v1::JOB_STATE_QUEUED);
  EXPECT_EQ(got->spec.name(), "job a");
  EXPECT_EQ(got->spec.num_clumps(), 20);
  EXPECT_EQ(store_->GetJob("nope").status().code(), StatusCode::kNotFound);
  JobRecord dup;
  dup.id = "a";
  EXPECT_EQ(store_->CreateJob(&dup).code(), StatusCode::kAlreadyExists);
}

TEST_F(SqliteStoreTest, WalModeAndSchemaVersion) {
  NewJob("a");
  EXPECT_TRUE(std::filesystem::exists(path_ + "-wal"));
  // Reopening an up-to-date database runs no migration and keeps the data.
  Reopen();
  EXPECT_TRUE(store_->GetJob("a").ok());
}

TEST_F(SqliteStoreTest, ListFiltersAndPages) {
  for (const char* id : {"j0", "j1", "j2", "j3", "j4"}) NewJob(id);
  ASSERT_TRUE(store_->FinishJob("j1", {}, {v1::JOB_STATE_CANCELLED, {}, "x", {}, 5}).ok());
  JobFilter f;
  f.limit = 2;
  auto p1 = store_->ListJobs(f);
  ASSERT_TRUE(p1.ok());
  ASSERT_EQ(p1->size(), 2u);
  EXPECT_EQ((*p1)[0].id, "j0");
  f.after_order = (*p1)[1].order;
  auto p2 = store_->ListJobs(f);
  ASSERT_EQ(p2->size(), 2u);
  EXPECT_EQ((*p2)[0].id, "j2");
  JobFilter q;
  q.state = v1::JOB_STATE_CANCELLED;
  auto c = store_->ListJobs(q);
  ASSERT_EQ(c->size(), 1u);
  EXPECT_EQ((*c)[0].id, "j1");
  auto un = store_->UnfinishedJobs();
  EXPECT_EQ(un->size(), 4u);
  EXPECT_EQ(*store_->CountJobs(v1::JOB_STATE_QUEUED), 4);
}

TEST_F(SqliteStoreTest, SamplesAreIdempotentAndGapFree) {
  NewJob("a");
  auto s = Samples(0, 10);
  ASSERT_TRUE(store_->AppendSamples("a", s).ok());
  // A resumed run repeats 5..9 and goes on: the repeats are ignored.
  auto again = Samples(5, 15);
  ASSERT_TRUE(store_->AppendSamples("a", again).ok());
  auto all = store_->GetSamples("a", 0, 1000);
  ASSERT_TRUE(all.ok());
  ASSERT_EQ(all->size(), 15u);
  for (int i = 0; i < 15; ++i) {
    EXPECT_EQ((*all)[i].seq(), i);
    EXPECT_EQ((*all)[i].q_pa(), testutil::FakeSample(1, i, 100).q_pa());
    EXPECT_EQ((*all)[i].phase(), testutil::FakeSample(1, i, 100).phase());
  }
  // A gap is refused and changes nothing.
  auto gap = Samples(20, 22);
  EXPECT_EQ(store_->AppendSamples("a", gap).code(), StatusCode::kDataLoss);
  EXPECT_EQ(store_->GetJob("a")->num_samples, 15);
  EXPECT_EQ(store_->GetJob("a")->last_sample->seq(), 14);
  EXPECT_EQ(store_->GetSamples("a", 10, 3)->size(), 3u);
  EXPECT_EQ(store_->AppendSamples("nope", s).code(), StatusCode::kNotFound);
}

TEST_F(SqliteStoreTest, CheckpointCommitsItsSamples) {
  NewJob("a");
  EXPECT_FALSE(store_->LoadCheckpoint("a")->has_value());
  auto s = Samples(0, 8);
  ASSERT_TRUE(store_->SaveCheckpoint("a", s, {"bytes-8", 8}).ok());
  ASSERT_TRUE(store_->SaveCheckpoint("a", {}, {"bytes-8b", 8}).ok());
  Reopen();
  auto ck = store_->LoadCheckpoint("a");
  ASSERT_TRUE(ck.ok() && ck->has_value());
  EXPECT_EQ((*ck)->bytes, "bytes-8b");
  EXPECT_EQ((*ck)->next_seq, 8);
  EXPECT_EQ(store_->GetJob("a")->num_samples, 8);
}

TEST_F(SqliteStoreTest, AFinishedJobKeepsNoCheckpoint) {
  for (const char* id : {"done", "failed", "cancelled", "running"}) {
    NewJob(id);
    ASSERT_TRUE(store_->SaveCheckpoint(id, Samples(0, 4), {std::string(1000, 'x'), 4}).ok());
  }
  ASSERT_TRUE(
      store_->FinishJob("done", {}, {v1::JOB_STATE_COMPLETED, {}, "", v1::JobResult(), 9}).ok());
  ASSERT_TRUE(
      store_
          ->FinishJob("failed", {}, {v1::JOB_STATE_FAILED, v1::FAILURE_REASON_INTERNAL, "x", {}, 9})
          .ok());
  ASSERT_TRUE(
      store_->FinishJob("cancelled", {}, {v1::JOB_STATE_CANCELLED, {}, "cancelled", {}, 9}).ok());
  EXPECT_EQ(SqlInt("SELECT COUNT(*) FROM checkpoints"), 1);  // only the unfinished job's
  for (const char* id : {"done", "failed", "cancelled"}) {
    EXPECT_FALSE(store_->LoadCheckpoint(id)->has_value()) << id;
    // A late checkpoint (a Slurm worker's upload after a cancel) does not bring it back.
    EXPECT_EQ(store_->SaveCheckpoint(id, {}, {"late", 4}).code(), StatusCode::kFailedPrecondition);
    EXPECT_EQ(store_->GetJob(id)->num_samples, 4) << id;  // the samples stay
  }
  EXPECT_EQ(SqlInt("SELECT COUNT(*) FROM checkpoints"), 1);
  EXPECT_TRUE(store_->LoadCheckpoint("running")->has_value());
}

TEST_F(SqliteStoreTest, ACheckpointIsBoundToItsJobAndSpec) {
  NewJob("a");
  NewJob("b");
  ASSERT_TRUE(store_->SaveCheckpoint("a", Samples(0, 4), {"state of a", 4}).ok());
  ASSERT_TRUE(store_->SaveCheckpoint("b", Samples(0, 4), {"state of b", 4}).ok());
  store_.reset();
  // The whole row of a copied over b's: b has no usable checkpoint (it restarts), a keeps its.
  Sql("INSERT OR REPLACE INTO checkpoints(job_order, next_seq, data, saved_unix_ms, job_id, "
      "binding) SELECT (SELECT job_order FROM jobs WHERE id = 'b'), next_seq, data, "
      "saved_unix_ms, job_id, binding FROM checkpoints "
      "WHERE job_order = (SELECT job_order FROM jobs WHERE id = 'a')");
  Reopen();
  EXPECT_FALSE(store_->LoadCheckpoint("b")->has_value());
  ASSERT_TRUE(store_->LoadCheckpoint("a")->has_value());
  EXPECT_EQ((*store_->LoadCheckpoint("a"))->bytes, "state of a");

  // Only the bytes of a copied into b's (fresh) row.
  ASSERT_TRUE(store_->SaveCheckpoint("b", {}, {"state of b", 4}).ok());
  EXPECT_EQ((*store_->LoadCheckpoint("b"))->bytes, "state of b");
  store_.reset();
  Sql("UPDATE checkpoints SET data = 'state of a' "
      "WHERE job_order = (SELECT job_order FROM jobs WHERE id = 'b')");
  Reopen();
  EXPECT_FALSE(store_->LoadCheckpoint("b")->has_value());

  // The job's spec changed under its checkpoint (another spec's state): ignored too.
  ASSERT_TRUE(store_->SaveCheckpoint("b", {}, {"state of b", 4}).ok());
  store_.reset();
  {
    v1::JobSpec other;
    other.set_num_clumps(21);
    const std::string blob = other.SerializeAsString();
    std::string hex;
    for (unsigned char c : blob) {
      char h[3];
      std::snprintf(h, sizeof h, "%02x", c);
      hex += h;
    }
    Sql("UPDATE jobs SET spec = x'" + hex + "' WHERE id = 'b'");
  }
  Reopen();
  EXPECT_FALSE(store_->LoadCheckpoint("b")->has_value());
  EXPECT_TRUE(store_->LoadCheckpoint("a")->has_value());
}

// The binding of schema 4-6 as anyone with the database file can compute it: SHA-256 over
// the length-prefixed job id, stored spec, next_seq and bytes (sqlite_store.cc).
std::string Sha256Binding(const std::string& id, const std::string& spec, int64_t next_seq,
                          const std::string& data) {
  EVP_MD_CTX* ctx = EVP_MD_CTX_new();
  EVP_DigestInit_ex(ctx, EVP_sha256(), nullptr);
  auto add = [&](const std::string& part) {
    const uint64_t n = part.size();
    EVP_DigestUpdate(ctx, &n, sizeof n);
    EVP_DigestUpdate(ctx, part.data(), part.size());
  };
  add(id);
  add(spec);
  EVP_DigestUpdate(ctx, &next_seq, sizeof next_seq);
  add(data);
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  EVP_DigestFinal_ex(ctx, md, &n);
  EVP_MD_CTX_free(ctx);
  return std::string(reinterpret_cast<const char*>(md), n);
}

std::string Hex(const std::string& b) {
  std::string hex;
  for (unsigned char c : b) {
    char h[3];
    std::snprintf(h, sizeof h, "%02x", c);
    hex += h;
  }
  return hex;
}

// Issue 30 item 8: copying another job's checkpoint into a row and recomputing the SHA-256
// binding made it this job's; the binding is now a MAC under a key in `DB.key` (0600).
TEST_F(SqliteStoreTest, ARecomputedBindingIsNotAcceptedWithoutTheKey) {
  NewJob("a");
  JobRecord b = NewJob("b");
  ASSERT_TRUE(store_->SaveCheckpoint("a", Samples(0, 4), {"state of a", 4}).ok());
  ASSERT_TRUE(store_->SaveCheckpoint("b", Samples(0, 4), {"state of b", 4}).ok());
  struct stat st {};
  ASSERT_EQ(stat((path_ + ".key").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  EXPECT_EQ(st.st_size, 32);
  store_.reset();
  const std::string spec_b = b.spec.SerializeAsString();
  Sql("UPDATE checkpoints SET data = 'state of a', binding = x'" +
      Hex(Sha256Binding("b", spec_b, 4, "state of a")) +
      "' WHERE job_order = (SELECT job_order FROM jobs WHERE id = 'b')");
  Reopen();
  EXPECT_FALSE(store_->LoadCheckpoint("b")->has_value()) << "a recomputed binding was accepted";
  ASSERT_TRUE(store_->LoadCheckpoint("a")->has_value());
  // Another database's key does not bind this one's rows either: a new key (the file
  // deleted) makes every stored checkpoint unusable, and the jobs restart.
  store_.reset();
  std::filesystem::remove(path_ + ".key");
  Reopen();
  EXPECT_FALSE(store_->LoadCheckpoint("a")->has_value());
  // A key file that is not 32 bytes is refused, not replaced.
  store_.reset();
  { std::ofstream(path_ + ".key") << "short"; }
  auto bad = SqliteStore::Open(path_);
  EXPECT_EQ(bad.status().code(), StatusCode::kDataLoss);
  std::filesystem::remove(path_ + ".key");
  Reopen();
}

// Migration 7: a row whose SHA-256 binding holds is bound anew with the MAC (a running job
// keeps its checkpoint across the upgrade); one whose binding does not is dropped.
TEST_F(SqliteStoreTest, MigrationSevenRebindsTheCheckpointsWithTheMac) {
  JobRecord a = NewJob("a");
  NewJob("b");
  ASSERT_TRUE(store_->SaveCheckpoint("a", Samples(0, 4), {"state of a", 4}).ok());
  ASSERT_TRUE(store_->SaveCheckpoint("b", Samples(0, 4), {"state of b", 4}).ok());
  store_.reset();
  Sql("UPDATE checkpoints SET binding = x'" +
      Hex(Sha256Binding("a", a.spec.SerializeAsString(), 4, "state of a")) +
      "' WHERE job_id = 'a'; UPDATE checkpoints SET binding = x'00' WHERE job_id = 'b';"
      "PRAGMA user_version=6;");
  Reopen();
  EXPECT_EQ(SqlInt("PRAGMA user_version"), SqliteStore::kSchemaVersion);
  auto ck = store_->LoadCheckpoint("a");
  ASSERT_TRUE(ck.ok() && ck->has_value());
  EXPECT_EQ((*ck)->bytes, "state of a");
  EXPECT_EQ(SqlInt("SELECT COUNT(*) FROM checkpoints"), 1);
}

TEST_F(SqliteStoreTest, MigrationFourDropsFinishedJobsCheckpointsAndBindsTheRest) {
  NewJob("done");
  NewJob("running");
  ASSERT_TRUE(store_->SaveCheckpoint("running", Samples(0, 3), {"run state", 3}).ok());
  ASSERT_TRUE(
      store_->FinishJob("done", {}, {v1::JOB_STATE_COMPLETED, {}, "", v1::JobResult(), 9}).ok());
  store_.reset();
  // Back to schema 3, with the leftover checkpoint an old daemon kept for the finished job.
  Sql("DROP VIEW job_summary; ALTER TABLE jobs DROP COLUMN spec_json;"
      "ALTER TABLE checkpoints DROP COLUMN job_id; ALTER TABLE checkpoints DROP COLUMN binding;"
      "DROP TABLE write_probe; DROP TABLE snapshots;"
      "INSERT INTO checkpoints(job_order, next_seq, data, saved_unix_ms) "
      "SELECT job_order, 0, zeroblob(100000), 1 FROM jobs WHERE id = 'done';"
      "PRAGMA user_version=3;");
  EXPECT_EQ(SqlInt("SELECT COUNT(*) FROM checkpoints"), 2);
  Reopen();
  EXPECT_EQ(SqlInt("PRAGMA user_version"), SqliteStore::kSchemaVersion);
  EXPECT_EQ(SqlInt("SELECT COUNT(*) FROM checkpoints"), 1);
  auto ck = store_->LoadCheckpoint("running");
  ASSERT_TRUE(ck.ok() && ck->has_value());
  EXPECT_EQ((*ck)->bytes, "run state");
  EXPECT_EQ((*ck)->next_seq, 3);
}

TEST_F(SqliteStoreTest, AFullDiskIsResourceExhaustedAndPasses) {
  NewJob("a");
  ASSERT_TRUE(store_->MarkRunning("a", 1).ok());
  EXPECT_FALSE(store_->DiskIsFull());
  ASSERT_TRUE(store_->TEST_LimitPages(0).ok());  // SQLITE_FULL from here, as on a full disk
  const std::string big(64 * 1024, 'c');
  Status st = store_->SaveCheckpoint("a", Samples(0, 200), {big, 200});
  EXPECT_EQ(st.code(), StatusCode::kResourceExhausted) << st.ToString();
  EXPECT_NE(st.message().find("disk holding the database is full"), std::string::npos);
  EXPECT_TRUE(store_->DiskIsFull());
  JobRecord r;
  r.id = "b";
  r.spec.set_name(std::string(150, 'n'));
  st = Status::Ok();
  for (int i = 0; i < 50 && st.ok(); ++i) {  // small rows may fit the last page's slack
    r.id = std::to_string(i);
    r.id.insert(r.id.begin(), 'b');
    st = store_->CreateJob(&r);
  }
  EXPECT_EQ(st.code(), StatusCode::kResourceExhausted) << st.ToString();
  // Nothing of the refused transaction is stored.
  EXPECT_EQ(store_->GetJob("a")->num_samples, 0);
  EXPECT_FALSE(store_->LoadCheckpoint("a")->has_value());
  // Room again: the very next write goes through (the error did not stick), health clears.
  ASSERT_TRUE(store_->TEST_LimitPages(1 << 30).ok());
  ASSERT_TRUE(store_->ProbeWrite().ok());
  EXPECT_FALSE(store_->DiskIsFull());
  ASSERT_TRUE(store_->SaveCheckpoint("a", Samples(0, 200), {big, 200}).ok());
  EXPECT_EQ(store_->GetJob("a")->num_samples, 200);
  ASSERT_TRUE(
      store_->FinishJob("a", {}, {v1::JOB_STATE_COMPLETED, {}, "", v1::JobResult(), 9}).ok());
}

TEST_F(SqliteStoreTest, ANewDatabaseIsOwnerOnly) {
  NewJob("a");
  for (const std::string& f : {path_, path_ + "-wal", path_ + "-shm"}) {
    struct stat st {};
    ASSERT_EQ(stat(f.c_str(), &st), 0) << f;
    EXPECT_EQ(st.st_mode & 0777, 0600u) << f;
  }
}

TEST_F(SqliteStoreTest, RunningThenFinishedWithResult) {
  NewJob("a");
  ASSERT_TRUE(store_->MarkRunning("a", 2000).ok());
  ASSERT_TRUE(store_->MarkRunning("a", 3000).ok());  // a resume: started stays, attempts grows
  auto r = store_->GetJob("a");
  EXPECT_EQ(r->state, v1::JOB_STATE_RUNNING);
  EXPECT_EQ(r->started_unix_ms, 2000);
  EXPECT_EQ(r->attempts, 2);
  FinalState fin;
  fin.state = v1::JOB_STATE_COMPLETED;
  fin.result = v1::JobResult();
  fin.result->set_q_crit_pa(42e3);
  fin.finished_unix_ms = 4000;
  auto tail = Samples(0, 3);
  ASSERT_TRUE(store_->FinishJob("a", tail, fin).ok());
  Reopen();
  r = store_->GetJob("a");
  EXPECT_EQ(r->state, v1::JOB_STATE_COMPLETED);
  ASSERT_TRUE(r->result.has_value());
  EXPECT_EQ(r->result->q_crit_pa(), 42e3);
  EXPECT_EQ(r->num_samples, 3);
  EXPECT_EQ(store_->FinishJob("a", {}, fin).code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(store_->MarkRunning("a", 1).code(), StatusCode::kFailedPrecondition);
}

CampaignRecord NewCampaign(const std::string& id, int64_t t = 5000) {
  CampaignRecord c;
  c.id = id;
  c.name = "camp " + id;
  c.description = "2 axes";
  c.request.set_preset("s2");
  c.request.set_scale(0.1);
  c.created_unix_ms = t;
  return c;
}

std::vector<JobRecord> CampaignJobs(const std::string& cid, const std::vector<std::string>& ids) {
  std::vector<JobRecord> v;
  for (const std::string& id : ids) {
    JobRecord r;
    r.id = id;
    r.spec.set_campaign_id(cid);
    r.spec.set_num_clumps(20);
    r.created_unix_ms = 5000;
    v.push_back(r);
  }
  return v;
}

TEST_F(SqliteStoreTest, CampaignAndItsJobsAreStoredTogetherOrNotAtAll) {
  NewJob("lone");
  CampaignRecord c = NewCampaign("c1");
  auto jobs = CampaignJobs("c1", {"j1", "j2", "j3"});
  ASSERT_TRUE(store_->CreateCampaign(&c, &jobs).ok());
  EXPECT_GT(c.order, 0);
  EXPECT_EQ(c.num_jobs, 3);
  EXPECT_LT(jobs[0].order, jobs[2].order);
  Reopen();
  auto got = store_->GetCampaign("c1");
  ASSERT_TRUE(got.ok()) << got.status().ToString();
  EXPECT_EQ(got->name, "camp c1");
  EXPECT_EQ(got->description, "2 axes");
  EXPECT_EQ(got->request.preset(), "s2");
  EXPECT_EQ(got->request.scale(), 0.1);
  EXPECT_EQ(got->num_jobs, 3);
  EXPECT_FALSE(got->cancel_requested);
  JobFilter f;
  f.campaign_id = "c1";
  EXPECT_EQ(store_->ListJobs(f)->size(), 3u);

  // A job id that exists already ("j2") makes the whole campaign fail: nothing of it stored.
  CampaignRecord c2 = NewCampaign("c2");
  auto jobs2 = CampaignJobs("c2", {"k1", "j2", "k3"});
  EXPECT_EQ(store_->CreateCampaign(&c2, &jobs2).code(), StatusCode::kAlreadyExists);
  EXPECT_EQ(store_->GetCampaign("c2").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(store_->GetJob("k1").status().code(), StatusCode::kNotFound);
  f.campaign_id = "c2";
  EXPECT_EQ(store_->ListJobs(f)->size(), 0u);
  // A duplicate campaign id too.
  CampaignRecord c3 = NewCampaign("c1");
  auto jobs3 = CampaignJobs("c1", {"m1"});
  EXPECT_EQ(store_->CreateCampaign(&c3, &jobs3).code(), StatusCode::kAlreadyExists);
  EXPECT_EQ(store_->GetJob("m1").status().code(), StatusCode::kNotFound);
  // The store still takes writes after the refused ones.
  NewJob("after");
  EXPECT_TRUE(store_->GetJob("after").ok());
}

TEST_F(SqliteStoreTest, CampaignCountsListAndCancelFlag) {
  for (const char* id : {"c1", "c2", "c3"}) {
    CampaignRecord c = NewCampaign(id);
    auto jobs =
        CampaignJobs(id, {std::string(id) + "-a", std::string(id) + "-b", std::string(id) + "-c"});
    ASSERT_TRUE(store_->CreateCampaign(&c, &jobs).ok());
  }
  ASSERT_TRUE(store_->MarkRunning("c2-a", 7000).ok());
  ASSERT_TRUE(store_->MarkRunning("c2-b", 6000).ok());
  FinalState done{v1::JOB_STATE_COMPLETED, v1::FAILURE_REASON_UNSPECIFIED, "", {}, 9000};
  ASSERT_TRUE(store_->FinishJob("c2-b", {}, done).ok());
  FinalState failed{v1::JOB_STATE_FAILED, v1::FAILURE_REASON_NON_FINITE, "boom", {}, 9500};
  ASSERT_TRUE(store_->FinishJob("c2-c", {}, failed).ok());
  auto n = store_->CountCampaignJobs("c2");
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(n->by_state[v1::JOB_STATE_RUNNING], 1);
  EXPECT_EQ(n->by_state[v1::JOB_STATE_COMPLETED], 1);
  EXPECT_EQ(n->by_state[v1::JOB_STATE_FAILED], 1);
  EXPECT_EQ(n->by_state[v1::JOB_STATE_QUEUED], 0);
  EXPECT_EQ(n->first_started_unix_ms, 6000);
  EXPECT_EQ(n->last_finished_unix_ms, 9500);
  auto q = store_->CountCampaignJobs("c1");
  ASSERT_TRUE(q.ok());
  EXPECT_EQ(q->by_state[v1::JOB_STATE_QUEUED], 3);
  EXPECT_EQ(q->first_started_unix_ms, 0);
  EXPECT_EQ(store_->CountCampaignJobs("zz").status().code(), StatusCode::kNotFound);

  auto page1 = store_->ListCampaigns(0, 2);
  ASSERT_TRUE(page1.ok());
  ASSERT_EQ(page1->size(), 2u);
  EXPECT_EQ((*page1)[0].id, "c1");
  EXPECT_EQ((*page1)[1].id, "c2");
  auto page2 = store_->ListCampaigns(page1->back().order, 2);
  ASSERT_TRUE(page2.ok());
  ASSERT_EQ(page2->size(), 1u);
  EXPECT_EQ((*page2)[0].id, "c3");

  ASSERT_TRUE(store_->MarkCampaignCancelled("c3").ok());
  EXPECT_EQ(store_->MarkCampaignCancelled("zz").code(), StatusCode::kNotFound);
  Reopen();
  EXPECT_TRUE(store_->GetCampaign("c3")->cancel_requested);
  EXPECT_FALSE(store_->GetCampaign("c1")->cancel_requested);
}

TEST_F(SqliteStoreTest, MigratesAVersionOneDatabaseKeepingItsJobs) {
  NewJob("old");
  store_.reset();
  {  // Turn the file back into schema version 1 (no campaign columns), as an old daemon left it.
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
    for (const char* sql :
         {"DROP VIEW job_summary", "ALTER TABLE jobs DROP COLUMN spec_json",
          "ALTER TABLE campaigns DROP COLUMN description",
          "ALTER TABLE campaigns DROP COLUMN num_jobs",
          "ALTER TABLE campaigns DROP COLUMN cancel_requested", "DROP TABLE executor_runs",
          "ALTER TABLE checkpoints DROP COLUMN job_id",
          "ALTER TABLE checkpoints DROP COLUMN binding", "DROP TABLE write_probe",
          "DROP TABLE snapshots", "PRAGMA user_version=1"}) {
      ASSERT_EQ(sqlite3_exec(db, sql, nullptr, nullptr, nullptr), SQLITE_OK) << sql;
    }
    sqlite3_close(db);
  }
  Reopen();
  EXPECT_TRUE(store_->GetJob("old").ok());
  CampaignRecord c = NewCampaign("c1");
  auto jobs = CampaignJobs("c1", {"j1"});
  ASSERT_TRUE(store_->CreateCampaign(&c, &jobs).ok());
  EXPECT_EQ(store_->GetCampaign("c1")->num_jobs, 1);
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
    sqlite3_stmt* s = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(db, "PRAGMA user_version", -1, &s, nullptr), SQLITE_OK);
    ASSERT_EQ(sqlite3_step(s), SQLITE_ROW);
    EXPECT_EQ(sqlite3_column_int(s, 0), SqliteStore::kSchemaVersion);
    sqlite3_finalize(s);
    sqlite3_close(db);
  }
}

// Schema 6: the resolved spec as JSON text and the job_summary view, filled by the migration
// for the rows an older daemon stored, and written with every new job.
TEST_F(SqliteStoreTest, SpecJsonAndJobSummaryAlsoForRowsMigratedFromVersionFive) {
  NewJob("old");
  FinalState fin;
  fin.state = v1::JOB_STATE_COMPLETED;
  fin.result = v1::JobResult();
  fin.result->set_e0(0.61);
  fin.result->set_e_crit(0.7);
  fin.result->set_steps(1234);
  fin.finished_unix_ms = 5;
  ASSERT_TRUE(store_->MarkRunning("old", 2).ok());
  ASSERT_TRUE(store_->FinishJob("old", {}, fin).ok());
  store_.reset();
  auto query = [&](const char* sql) {
    sqlite3* db = nullptr;
    EXPECT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
    sqlite3_stmt* s = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db, sql, -1, &s, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
    std::vector<std::string> rows;
    while (s && sqlite3_step(s) == SQLITE_ROW) {
      std::string row;
      for (int i = 0; i < sqlite3_column_count(s); ++i) {
        const unsigned char* t = sqlite3_column_text(s, i);
        if (i) row += '|';
        row += t ? reinterpret_cast<const char*>(t) : "NULL";
      }
      rows.push_back(row);
    }
    sqlite3_finalize(s);
    sqlite3_close(db);
    return rows;
  };
  {  // Back to version 5, as a daemon before spec_json left it.
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
    for (const char* sql : {"DROP VIEW job_summary", "ALTER TABLE jobs DROP COLUMN spec_json",
                            "PRAGMA user_version=5"})
      ASSERT_EQ(sqlite3_exec(db, sql, nullptr, nullptr, nullptr), SQLITE_OK) << sql;
    sqlite3_close(db);
  }
  Reopen();
  NewJob("new");
  store_.reset();
  EXPECT_EQ(query("SELECT id, json_extract(spec_json, '$.num_clumps'), "
                  "json_extract(spec_json, '$.name') FROM jobs ORDER BY job_order"),
            (std::vector<std::string>{"old|20|job old", "new|20|job new"}));
  EXPECT_EQ(query("SELECT id, state, num_clumps, e0, e_crit, steps FROM job_summary "
                  "ORDER BY id"),
            (std::vector<std::string>{"new|JOB_STATE_QUEUED|20|NULL|NULL|NULL",
                                      "old|JOB_STATE_COMPLETED|20|0.61|0.7|1234"}));
}

TEST_F(SqliteStoreTest, RefusesAFileThatIsNotADatabase) {
  store_.reset();
  const std::string bad = ::testing::TempDir() + "/not_a_db.db";
  {
    std::ofstream(bad)
        << "this is not sqlite, just some text that is long enough to be a header.....";
  }
  auto s = SqliteStore::Open(bad);
  EXPECT_FALSE(s.ok());
}

}  // namespace
}  // namespace triax::server

// SqliteStore: the Store in one SQLite file (WAL, synchronous=FULL), schema in schema.md.
//
// Thread safety: one connection guarded by mu_; every method locks it, so calls from many
// threads are serialised. Writes use BEGIN IMMEDIATE ... COMMIT, rolled back on any error.
// A failed write sticks (bg_error_): later writes return it until the store is reopened;
// except a full disk (SQLITE_FULL): that write returns ResourceExhausted naming the disk,
// DiskIsFull() turns true, and every later write tries again; the first one that commits
// (or ProbeWrite) turns it false.
#pragma once

#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "server/store/store.h"

struct sqlite3;
struct sqlite3_stmt;

namespace triax::server {

class SqliteStore final : public Store {
 public:
  // Opens (creating if needed) the database at `path` and migrates it to the current
  // schema. Unavailable when the file cannot be opened; DataLoss when it is not a triax
  // database or comes from a newer version.
  static Result<std::unique_ptr<SqliteStore>> Open(const std::string& path);
  ~SqliteStore() override;

  // Current schema version (PRAGMA user_version).
  static constexpr int kSchemaVersion = 8;

  Status CreateJob(JobRecord* rec) override;
  Result<JobRecord> GetJob(const std::string& id) override;
  Result<std::vector<JobRecord>> ListJobs(const JobFilter& f) override;
  Result<std::vector<JobRecord>> UnfinishedJobs() override;
  Result<int64_t> CountJobs(v1::JobState state) override;
  Status MarkRunning(const std::string& id, int64_t now_unix_ms) override;
  Status AppendSamples(const std::string& id, std::span<const v1::Sample> samples) override;
  Status SaveCheckpoint(const std::string& id, std::span<const v1::Sample> samples,
                        const Checkpoint& ck) override;
  Result<std::optional<Checkpoint>> LoadCheckpoint(const std::string& id) override;
  Status FinishJob(const std::string& id, std::span<const v1::Sample> samples,
                   const FinalState& fin) override;
  Result<std::vector<v1::Sample>> GetSamples(const std::string& id, int64_t from_seq,
                                             int32_t limit) override;
  Status CreateCampaign(CampaignRecord* c, std::vector<JobRecord>* jobs) override;
  Status ImportCampaign(CampaignRecord* c, std::vector<ImportedJob>* jobs) override;
  Result<CampaignRecord> GetCampaign(const std::string& id) override;
  Result<std::vector<CampaignRecord>> ListCampaigns(int64_t after_order, int32_t limit) override;
  Result<CampaignCounts> CountCampaignJobs(const std::string& id) override;
  Status MarkCampaignCancelled(const std::string& id) override;
  Result<std::optional<ExecutorRecord>> GetExecutorRecord(const std::string& id) override;
  Status PutExecutorRecord(const std::string& id, const ExecutorRecord& rec) override;
  Status PutSnapshot(const std::string& id, const v1::ParticleSnapshot& p) override;
  Result<std::vector<v1::SnapshotInfo>> ListSnapshots(const std::string& id) override;
  Result<v1::ParticleSnapshot> GetSnapshot(const std::string& id, int64_t seq) override;

  // True from a write that found the disk full until a write commits again (health).
  bool DiskIsFull() const { return disk_full_.load(); }
  // Whether the disk has room again: ResourceExhausted while the database's file system has
  // under 256 KiB free or rewriting the one row of write_probe (a page or two of WAL) fails
  // with SQLITE_FULL; else Ok, and DiskIsFull() turns false.
  Status ProbeWrite();

  // Tests only: caps the database at its current size plus `extra_pages` pages (PRAGMA
  // max_page_count), so that growing it fails with SQLITE_FULL as on a full disk; a large
  // value lifts the cap.
  Status TEST_LimitPages(int64_t extra_pages);

 private:
  explicit SqliteStore(sqlite3* db) : db_(db) {}
  Status Migrate();
  Status AddSampleColumnsV8();             // migration 8: the samples' new columns, those missing
  Status BindCheckpoints();                // migration 4; REQUIRES: mu_ held (or in Open)
  Status MacCheckpoints();                 // migration 7; REQUIRES: mu_ held (or in Open)
  Status Exec(const char* sql);            // REQUIRES: mu_ held (or in Open)
  sqlite3_stmt* Prepare(const char* sql);  // cached; REQUIRES: mu_ held
  Status Error(const char* what);          // REQUIRES: mu_ held
  Status Begin();                          // REQUIRES: mu_ held
  Status Commit();                         // REQUIRES: mu_ held
  void Rollback();                         // REQUIRES: mu_ held
  Status WriteGuard();                     // REQUIRES: mu_ held
  Status Fail(Status s);                   // rollback + sticky; REQUIRES: mu_ held
  Status DiskFull();                       // sets disk_full_; the ResourceExhausted status
  void Written();                          // a write committed: clears disk_full_
  Result<int64_t> OrderOf(const std::string& id, v1::JobState* state);       // REQUIRES: mu_ held
  Status InsertSamples(int64_t order, std::span<const v1::Sample> samples);  // REQUIRES: mu_ held
  Status InsertJob(JobRecord* rec);                                          // REQUIRES: mu_ held
  Status InsertCampaign(CampaignRecord* c, int32_t num_jobs);                // REQUIRES: mu_ held
  Status InsertResult(int64_t order, const v1::JobResult& res);              // REQUIRES: mu_ held
  Result<std::vector<JobRecord>> QueryJobs(const std::string& where, const JobFilter& f);

  std::mutex mu_;
  sqlite3* db_;                                 // GUARDED_BY(mu_)
  std::map<std::string, sqlite3_stmt*> stmts_;  // GUARDED_BY(mu_)
  Status bg_error_;                             // GUARDED_BY(mu_): sticky write error
  std::atomic<bool> disk_full_{false};
  std::string path_;
  std::string key_;  // the checkpoint MAC key (`path_.key`; random for an in-memory database)
};

}  // namespace triax::server

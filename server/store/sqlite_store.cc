#include "server/store/sqlite_store.h"

#include <fcntl.h>
#include <openssl/core_names.h>
#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/params.h>
#include <openssl/rand.h>
#include <spdlog/spdlog.h>
#include <sqlite3.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>
#include <zlib.h>

#include <chrono>
#include <filesystem>
#include <tuple>
#include <vector>

#include "triax/v1/json.h"

namespace triax::server {
namespace {

// Migrations: kMigrations[i] takes the schema from version i to i+1. Only ever append.
const char* const kMigrations[] = {
    R"sql(
CREATE TABLE campaigns(
  id TEXT PRIMARY KEY,
  name TEXT NOT NULL,
  spec BLOB,
  created_unix_ms INTEGER NOT NULL);
CREATE TABLE jobs(
  job_order INTEGER PRIMARY KEY AUTOINCREMENT,
  id TEXT NOT NULL UNIQUE,
  state INTEGER NOT NULL,
  priority INTEGER NOT NULL,
  campaign_id TEXT NOT NULL DEFAULT '',
  name TEXT NOT NULL DEFAULT '',
  spec BLOB NOT NULL,
  created_unix_ms INTEGER NOT NULL,
  started_unix_ms INTEGER NOT NULL DEFAULT 0,
  finished_unix_ms INTEGER NOT NULL DEFAULT 0,
  attempts INTEGER NOT NULL DEFAULT 0,
  failure_reason INTEGER NOT NULL DEFAULT 0,
  error TEXT NOT NULL DEFAULT '',
  num_samples INTEGER NOT NULL DEFAULT 0);
CREATE INDEX jobs_by_state ON jobs(state, job_order);
CREATE INDEX jobs_by_campaign ON jobs(campaign_id, job_order);
CREATE TABLE samples(
  job_order INTEGER NOT NULL REFERENCES jobs(job_order),
  seq INTEGER NOT NULL,
  phase INTEGER NOT NULL,
  step INTEGER NOT NULL,
  time_s REAL, eps_ax REAL, q_pa REAL, p_pa REAL, eps_v REAL, e REAL, e_wor REAL,
  rattlers INTEGER, z REAL, z_m REAL, unbalanced REAL,
  sigma_x_pa REAL, sigma_y_pa REAL, sigma_z_pa REAL, wall_time_s REAL,
  PRIMARY KEY(job_order, seq)) WITHOUT ROWID;
CREATE TABLE checkpoints(
  job_order INTEGER PRIMARY KEY REFERENCES jobs(job_order),
  next_seq INTEGER NOT NULL,
  data BLOB NOT NULL,
  saved_unix_ms INTEGER NOT NULL);
CREATE TABLE results(
  job_order INTEGER PRIMARY KEY REFERENCES jobs(job_order),
  e0 REAL, q_peak_pa REAL, q_crit_pa REAL, p_crit_pa REAL, m_crit REAL, e_crit REAL,
  e_wor_crit REAL, z_crit REAL, z_m_crit REAL, rattler_fraction_crit REAL,
  steps INTEGER, wall_time_s REAL,
  data BLOB NOT NULL);
)sql",
    // 2: campaigns become stored objects (what was submitted, its job count, a durable
    // cancel flag); listed in creation order (rowid).
    R"sql(
ALTER TABLE campaigns ADD COLUMN description TEXT NOT NULL DEFAULT '';
ALTER TABLE campaigns ADD COLUMN num_jobs INTEGER NOT NULL DEFAULT 0;
ALTER TABLE campaigns ADD COLUMN cancel_requested INTEGER NOT NULL DEFAULT 0;
)sql",
    // 3: executor records (--executor slurm): one row per job handed to a remote executor.
    R"sql(
CREATE TABLE executor_runs(
  job_order INTEGER PRIMARY KEY REFERENCES jobs(job_order),
  external_id TEXT NOT NULL DEFAULT '',
  generation INTEGER NOT NULL,
  credential_hash BLOB NOT NULL,
  resubmits INTEGER NOT NULL DEFAULT 0,
  submitted_unix_ms INTEGER NOT NULL);
)sql",
    // 4: a checkpoint is bound to its job (CheckpointBinding; filled for existing rows by
    // BindCheckpoints) and lives only while the job is unfinished; write_probe: one row
    // ProbeWrite rewrites to learn whether the disk has room again.
    R"sql(
ALTER TABLE checkpoints ADD COLUMN job_id TEXT NOT NULL DEFAULT '';
ALTER TABLE checkpoints ADD COLUMN binding BLOB NOT NULL DEFAULT x'';
DELETE FROM checkpoints WHERE job_order IN (SELECT job_order FROM jobs WHERE state NOT IN (1, 2));
CREATE TABLE write_probe(id INTEGER PRIMARY KEY, unix_ms INTEGER NOT NULL);
)sql",
    // 5: particle snapshots (issue 14): zlib-compressed ParticleSnapshot messages, at most
    // Store::kMaxSnapshotsPerJob per job; a rowid table (large rows).
    R"sql(
CREATE TABLE snapshots(
  job_order INTEGER NOT NULL REFERENCES jobs(job_order),
  seq INTEGER NOT NULL,
  kind INTEGER NOT NULL,
  step INTEGER NOT NULL,
  time_s REAL NOT NULL,
  eps_ax REAL NOT NULL,
  num_spheres INTEGER NOT NULL,
  num_contacts INTEGER NOT NULL,
  raw_bytes INTEGER NOT NULL,
  data BLOB NOT NULL,
  UNIQUE(job_order, seq));
)sql",
    // 6: the resolved spec also as JSON text (json_extract reaches every field), filled for
    // the existing rows by triax_spec_json (registered on the connection, see Open), and the
    // documented view job_summary (schema.md).
    R"sql(
ALTER TABLE jobs ADD COLUMN spec_json TEXT NOT NULL DEFAULT '{}';
UPDATE jobs SET spec_json = triax_spec_json(spec);
CREATE VIEW job_summary AS
SELECT j.id AS id,
       CASE j.state WHEN 1 THEN 'JOB_STATE_QUEUED' WHEN 2 THEN 'JOB_STATE_RUNNING'
                    WHEN 3 THEN 'JOB_STATE_COMPLETED' WHEN 4 THEN 'JOB_STATE_FAILED'
                    WHEN 5 THEN 'JOB_STATE_CANCELLED' ELSE 'JOB_STATE_UNSPECIFIED' END AS state,
       j.campaign_id AS campaign_id,
       j.name AS name,
       json_extract(j.spec_json, '$.num_clumps') AS num_clumps,
       json_extract(j.spec_json, '$.confining_pressure_pa') AS confining_pressure_pa,
       json_extract(j.spec_json, '$.compaction.friction_deg') AS compaction_friction_deg,
       json_extract(j.spec_json, '$.shear.inertial_number') AS shear_inertial_number,
       CAST(json_extract(j.spec_json, '$.seed') AS INTEGER) AS seed,
       r.e0 AS e0,
       r.q_peak_pa AS q_peak_pa,
       r.q_crit_pa AS q_crit_pa,
       r.p_crit_pa AS p_crit_pa,
       r.e_crit AS e_crit,
       r.e_wor_crit AS e_wor_crit,
       r.rattler_fraction_crit AS rattler_fraction_crit,
       r.steps AS steps,
       r.wall_time_s AS wall_time_s
FROM jobs j LEFT JOIN results r USING (job_order);
)sql",
    // 7: checkpoint bindings become HMAC-SHA256 under the database's key (`DB.key`):
    // MacCheckpoints rebinds the rows whose SHA-256 binding holds and drops the others.
    R"sql(
SELECT 1;
)sql",
    // 8: the contact stress and the rattlers' volume share in the samples (NULL before):
    // AddSampleColumnsV8, which adds those of the columns the table lacks.
    R"sql(
SELECT 1;
)sql",
};
static_assert(sizeof(kMigrations) / sizeof(kMigrations[0]) == SqliteStore::kSchemaVersion);

// ProbeWrite reports a full disk while its file system has less than this free [bytes].
constexpr uint64_t kProbeFreeBytes = 256 * 1024;

constexpr char kJobColumns[] =
    "job_order, id, state, spec, created_unix_ms, started_unix_ms, finished_unix_ms, attempts, "
    "failure_reason, error, num_samples, "
    "(SELECT data FROM results r WHERE r.job_order = jobs.job_order)";

constexpr char kSampleColumns[] =
    "seq, phase, step, time_s, eps_ax, q_pa, p_pa, eps_v, e, e_wor, rattlers, z, z_m, "
    "unbalanced, sigma_x_pa, sigma_y_pa, sigma_z_pa, wall_time_s, p_contact_pa, q_contact_pa, "
    "rattler_volume_fraction";

int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// Resets a cached statement when the scope ends.
struct Reset {
  sqlite3_stmt* s;
  ~Reset() {
    if (s) {
      sqlite3_reset(s);
      sqlite3_clear_bindings(s);
    }
  }
};

std::string Blob(sqlite3_stmt* s, int col) {
  const void* p = sqlite3_column_blob(s, col);
  const int n = sqlite3_column_bytes(s, col);
  return p ? std::string(static_cast<const char*>(p), n) : std::string();
}

std::string Text(sqlite3_stmt* s, int col) {
  const unsigned char* p = sqlite3_column_text(s, col);
  return p ? std::string(reinterpret_cast<const char*>(p)) : std::string();
}

void BindBlob(sqlite3_stmt* s, int i, const std::string& b) {
  sqlite3_bind_blob(s, i, b.data(), static_cast<int>(b.size()), SQLITE_TRANSIENT);
}
void BindText(sqlite3_stmt* s, int i, const std::string& t) {
  sqlite3_bind_text(s, i, t.data(), static_cast<int>(t.size()), SQLITE_TRANSIENT);
}

// The binding of schema versions 4 to 6: SHA-256 (32 raw bytes) over the job id, the job's
// stored (resolved) spec, next_seq and the checkpoint bytes, each length-prefixed. Anyone
// who can write the database can recompute it (issue 30 item 8), so since version 7 it is
// only read once, by the migration that replaces it with CheckpointMac.
std::string LegacyCheckpointBinding(const std::string& job_id, const std::string& spec_blob,
                                    int64_t next_seq, const std::string& data) {
  EVP_MD_CTX* ctx = EVP_MD_CTX_new();
  EVP_DigestInit_ex(ctx, EVP_sha256(), nullptr);
  auto add = [&](const std::string& part) {
    const uint64_t n = part.size();
    EVP_DigestUpdate(ctx, &n, sizeof n);
    EVP_DigestUpdate(ctx, part.data(), part.size());
  };
  add(job_id);
  add(spec_blob);
  EVP_DigestUpdate(ctx, &next_seq, sizeof next_seq);
  add(data);
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  EVP_DigestFinal_ex(ctx, md, &n);
  EVP_MD_CTX_free(ctx);
  return std::string(reinterpret_cast<const char*>(md), n);
}

// What binds a checkpoint to its job (schema version 7): HMAC-SHA256 under the database's
// key (SqliteStore::Open: `DB.key`, 32 random bytes, 0600) over the same length-prefixed
// job id, stored spec, next_seq and checkpoint bytes. A checkpoint row, or its bytes alone,
// copied to another job no longer matches, and without the key no binding can be made for
// a row edited in the database.
std::string CheckpointMac(const std::string& key, const std::string& job_id,
                          const std::string& spec_blob, int64_t next_seq, const std::string& data) {
  EVP_MAC* mac = EVP_MAC_fetch(nullptr, "HMAC", nullptr);
  EVP_MAC_CTX* ctx = mac ? EVP_MAC_CTX_new(mac) : nullptr;
  char digest[] = "SHA256";
  OSSL_PARAM params[] = {OSSL_PARAM_construct_utf8_string("digest", digest, 0),
                         OSSL_PARAM_construct_end()};
  std::string out;
  if (ctx && EVP_MAC_init(ctx, reinterpret_cast<const unsigned char*>(key.data()), key.size(),
                          params) == 1) {
    auto put = [&](const void* p, size_t n) {
      EVP_MAC_update(ctx, static_cast<const unsigned char*>(p), n);
    };
    auto add = [&](const std::string& part) {
      const uint64_t n = part.size();
      put(&n, sizeof n);
      put(part.data(), part.size());
    };
    add(job_id);
    add(spec_blob);
    put(&next_seq, sizeof next_seq);
    add(data);
    unsigned char md[EVP_MAX_MD_SIZE];
    size_t n = 0;
    if (EVP_MAC_final(ctx, md, &n, sizeof md) == 1)
      out.assign(reinterpret_cast<const char*>(md), n);
  }
  EVP_MAC_CTX_free(ctx);
  EVP_MAC_free(mac);
  // No MAC (an OpenSSL failure): a binding that matches nothing, so no checkpoint is used.
  return out.empty() ? std::string("\x00no-mac", 7) : out;
}

bool ConstantTimeEqual(const std::string& a, const std::string& b) {
  return a.size() == b.size() && CRYPTO_memcmp(a.data(), b.data(), a.size()) == 0;
}

// The checkpoint key of the database at `path` (`path.key`): read, or made (32 bytes from
// the OS's CSPRNG, created 0600 with O_EXCL) when missing. A key that is not 32 bytes is
// refused (DataLoss) rather than replaced: replacing it would silently invalidate every
// checkpoint; deleting the file does that on purpose (the jobs then restart).
Result<std::string> LoadOrCreateKey(const std::string& path) {
  for (int attempt = 0; attempt < 2; ++attempt) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
    if (fd >= 0) {
      struct stat st {};
      if (::fstat(fd, &st) == 0 && (st.st_mode & 077) != 0)
        spdlog::warn(
            "store: checkpoint key {} is readable by group or others (mode {:04o}): "
            "chmod 600 it",
            path, st.st_mode & 07777);
      char buf[64];
      ssize_t n = ::read(fd, buf, sizeof buf);
      ::close(fd);
      if (n != 32)
        return Status::DataLoss("the checkpoint key " + path +
                                " is not 32 bytes (delete it to make a new one; stored "
                                "checkpoints are then ignored and their jobs restart)");
      return std::string(buf, 32);
    }
    if (errno != ENOENT) return Status::Unavailable("cannot read the checkpoint key " + path);
    unsigned char key[32];
    if (RAND_bytes(key, sizeof key) != 1)
      return Status::Internal("no random bytes for the checkpoint key");
    const int w = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOFOLLOW, 0600);
    if (w < 0) {
      if (errno == EEXIST) continue;  // made meanwhile: read it
      return Status::Unavailable("cannot create the checkpoint key " + path);
    }
    const bool ok =
        ::write(w, key, sizeof key) == static_cast<ssize_t>(sizeof key) && ::fsync(w) == 0;
    ::close(w);
    if (!ok) {
      ::unlink(path.c_str());
      return Status::Unavailable("cannot write the checkpoint key " + path);
    }
    return std::string(reinterpret_cast<const char*>(key), sizeof key);
  }
  return Status::Unavailable("cannot read the checkpoint key " + path);
}

void SpecJsonFunction(sqlite3_context* ctx, int, sqlite3_value** argv) {
  v1::JobSpec spec;
  const void* data = sqlite3_value_blob(argv[0]);
  const int n = sqlite3_value_bytes(argv[0]);
  if (n > 0 && !spec.ParseFromArray(data, n)) {
    sqlite3_result_error(ctx, "triax_spec_json: not a serialized triax.v1.JobSpec", -1);
    return;
  }
  const std::string json = v1::ToJson(spec);
  sqlite3_result_text(ctx, json.c_str(), static_cast<int>(json.size()), SQLITE_TRANSIENT);
}

v1::Sample ReadSample(sqlite3_stmt* s, int c) {
  v1::Sample x;
  x.set_seq(sqlite3_column_int64(s, c + 0));
  x.set_phase(static_cast<v1::Phase>(sqlite3_column_int(s, c + 1)));
  x.set_step(sqlite3_column_int64(s, c + 2));
  x.set_time_s(sqlite3_column_double(s, c + 3));
  x.set_eps_ax(sqlite3_column_double(s, c + 4));
  x.set_q_pa(sqlite3_column_double(s, c + 5));
  x.set_p_pa(sqlite3_column_double(s, c + 6));
  x.set_eps_v(sqlite3_column_double(s, c + 7));
  x.set_e(sqlite3_column_double(s, c + 8));
  if (sqlite3_column_type(s, c + 9) != SQLITE_NULL) x.set_e_wor(sqlite3_column_double(s, c + 9));
  x.set_rattlers(sqlite3_column_int64(s, c + 10));
  x.set_z(sqlite3_column_double(s, c + 11));
  if (sqlite3_column_type(s, c + 12) != SQLITE_NULL) x.set_z_m(sqlite3_column_double(s, c + 12));
  x.set_unbalanced(sqlite3_column_double(s, c + 13));
  x.set_sigma_x_pa(sqlite3_column_double(s, c + 14));
  x.set_sigma_y_pa(sqlite3_column_double(s, c + 15));
  x.set_sigma_z_pa(sqlite3_column_double(s, c + 16));
  x.set_wall_time_s(sqlite3_column_double(s, c + 17));
  if (sqlite3_column_type(s, c + 18) != SQLITE_NULL)
    x.set_p_contact_pa(sqlite3_column_double(s, c + 18));
  if (sqlite3_column_type(s, c + 19) != SQLITE_NULL)
    x.set_q_contact_pa(sqlite3_column_double(s, c + 19));
  if (sqlite3_column_type(s, c + 20) != SQLITE_NULL)
    x.set_rattler_volume_fraction(sqlite3_column_double(s, c + 20));
  return x;
}

}  // namespace

Result<std::unique_ptr<SqliteStore>> SqliteStore::Open(const std::string& path) {
  // A new database is created 0600 (owner only); SQLite gives its -wal and -shm files the
  // database's mode. An existing file keeps the mode its owner gave it.
  if (path != ":memory:" && path.rfind("file:", 0) != 0) {
    if (const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600); fd >= 0)
      ::close(fd);
  }
  sqlite3* db = nullptr;
  const int rc =
      sqlite3_open_v2(path.c_str(), &db,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX, nullptr);
  if (rc != SQLITE_OK) {
    spdlog::error("store: cannot open {}: {}", path, db ? sqlite3_errmsg(db) : "out of memory");
    if (db) sqlite3_close(db);
    return Status::Unavailable("cannot open the database");
  }
  std::unique_ptr<SqliteStore> store(new SqliteStore(db));
  store->path_ = path;
  if (path != ":memory:" && path.rfind("file:", 0) != 0) {
    auto key = LoadOrCreateKey(path + ".key");
    if (!key.ok()) {
      spdlog::error("store: {}", key.status().message());
      return key.status();
    }
    store->key_ = std::move(*key);
  } else {  // a database that lives only in this process: a key that does too
    unsigned char k[32];
    if (RAND_bytes(k, sizeof k) != 1) return Status::Internal("no random bytes");
    store->key_.assign(reinterpret_cast<const char*>(k), sizeof k);
  }
  std::lock_guard lock(store->mu_);
  sqlite3_busy_timeout(db, 5000);
  TRIAX_RETURN_IF_ERROR(store->Exec("PRAGMA journal_mode=WAL"));
  TRIAX_RETURN_IF_ERROR(store->Exec("PRAGMA synchronous=FULL"));
  TRIAX_RETURN_IF_ERROR(store->Exec("PRAGMA foreign_keys=ON"));
  // triax_spec_json(BLOB): a serialized JobSpec as JSON text (migration 6 fills spec_json).
  if (sqlite3_create_function_v2(db, "triax_spec_json", 1, SQLITE_UTF8 | SQLITE_DETERMINISTIC,
                                 nullptr, SpecJsonFunction, nullptr, nullptr, nullptr) != SQLITE_OK)
    return Status::Internal("cannot register triax_spec_json");
  TRIAX_RETURN_IF_ERROR(store->Migrate());
  return store;
}

SqliteStore::~SqliteStore() {
  std::lock_guard lock(mu_);
  for (auto& [sql, s] : stmts_) sqlite3_finalize(s);
  sqlite3_close(db_);
}

Status SqliteStore::Exec(const char* sql) {
  char* err = nullptr;
  if (const int rc = sqlite3_exec(db_, sql, nullptr, nullptr, &err); rc != SQLITE_OK) {
    spdlog::error("store: {} failed: {}", std::string(sql).substr(0, 60), err ? err : "?");
    sqlite3_free(err);
    if ((rc & 0xff) == SQLITE_FULL) return DiskFull();
    return Status::Internal("database error");
  }
  return Status::Ok();
}

Status SqliteStore::DiskFull() {
  if (!disk_full_.exchange(true))
    spdlog::error("store: the disk holding {} is full: writes are refused until it has room",
                  path_);
  return Status::ResourceExhausted(
      "the disk holding the database is full: nothing was stored; free space on it (writes "
      "resume by themselves)");
}

void SqliteStore::Written() {
  if (disk_full_.exchange(false))
    spdlog::info("store: the disk holding {} has room again: writes resume", path_);
}

Status SqliteStore::ProbeWrite() {
  std::lock_guard lock(mu_);
  TRIAX_RETURN_IF_ERROR(WriteGuard());
  // Rewriting a row may fit in pages the file already has: ask the file system first.
  const std::string dir = std::filesystem::path(path_).parent_path().string();
  struct statvfs fs {};
  if (statvfs(dir.empty() ? "." : dir.c_str(), &fs) == 0 &&
      static_cast<uint64_t>(fs.f_bavail) * fs.f_frsize < kProbeFreeBytes)
    return DiskFull();
  sqlite3_stmt* s = Prepare("INSERT OR REPLACE INTO write_probe(id, unix_ms) VALUES(1, ?)");
  if (!s) return Fail(Error("prepare"));
  Reset r{s};
  sqlite3_bind_int64(s, 1, NowMs());
  if (sqlite3_step(s) != SQLITE_DONE) return Fail(Error("probe write"));  // autocommit
  Written();
  return Status::Ok();
}

Status SqliteStore::Migrate() {
  sqlite3_stmt* s = Prepare("PRAGMA user_version");
  if (!s) return Error("read schema version");
  Reset r{s};
  if (sqlite3_step(s) != SQLITE_ROW) return Error("read schema version");
  const int version = sqlite3_column_int(s, 0);
  if (version > kSchemaVersion) {
    spdlog::error("store: schema version {} is newer than this daemon's {}", version,
                  kSchemaVersion);
    return Status::DataLoss("the database comes from a newer triaxd");
  }
  for (int v = version; v < kSchemaVersion; ++v) {
    TRIAX_RETURN_IF_ERROR(Begin());
    Status st = Exec(kMigrations[v]);
    if (st.ok() && v + 1 == 4) st = BindCheckpoints();
    if (st.ok() && v + 1 == 7) st = MacCheckpoints();
    if (st.ok() && v + 1 == 8) st = AddSampleColumnsV8();
    if (st.ok()) st = Exec(("PRAGMA user_version=" + std::to_string(v + 1)).c_str());
    if (!st.ok()) {
      Rollback();
      return Status::DataLoss("schema migration failed (not a triax database?)");
    }
    TRIAX_RETURN_IF_ERROR(Commit());
    spdlog::info("store: migrated schema to version {}", v + 1);
  }
  return Status::Ok();
}

Status SqliteStore::AddSampleColumnsV8() {
  std::vector<std::string> have;
  sqlite3_stmt* q = nullptr;
  if (sqlite3_prepare_v2(db_, "PRAGMA table_info(samples)", -1, &q, nullptr) != SQLITE_OK)
    return Error("prepare");
  while (sqlite3_step(q) == SQLITE_ROW) have.push_back(Text(q, 1));
  sqlite3_finalize(q);
  for (const char* col : {"p_contact_pa", "q_contact_pa", "rattler_volume_fraction"})
    if (std::find(have.begin(), have.end(), col) == have.end())
      TRIAX_RETURN_IF_ERROR(
          Exec(("ALTER TABLE samples ADD COLUMN " + std::string(col) + " REAL").c_str()));
  return Status::Ok();
}

Status SqliteStore::BindCheckpoints() {
  // Not cached: runs once, during a migration.
  sqlite3_stmt* q = nullptr;
  if (sqlite3_prepare_v2(db_,
                         "SELECT c.job_order, j.id, j.spec, c.next_seq, c.data FROM checkpoints c "
                         "JOIN jobs j USING(job_order)",
                         -1, &q, nullptr) != SQLITE_OK)
    return Error("prepare");
  std::vector<std::tuple<int64_t, std::string, std::string>> rows;
  int rc;
  while ((rc = sqlite3_step(q)) == SQLITE_ROW) {
    const std::string id = Text(q, 1);
    rows.emplace_back(
        sqlite3_column_int64(q, 0), id,
        LegacyCheckpointBinding(id, Blob(q, 2), sqlite3_column_int64(q, 3), Blob(q, 4)));
  }
  sqlite3_finalize(q);
  if (rc != SQLITE_DONE) return Error("read checkpoints");
  sqlite3_stmt* u = nullptr;
  if (sqlite3_prepare_v2(db_, "UPDATE checkpoints SET job_id = ?, binding = ? WHERE job_order = ?",
                         -1, &u, nullptr) != SQLITE_OK)
    return Error("prepare");
  for (const auto& [order, id, binding] : rows) {
    BindText(u, 1, id);
    BindBlob(u, 2, binding);
    sqlite3_bind_int64(u, 3, order);
    rc = sqlite3_step(u);
    sqlite3_reset(u);
    if (rc != SQLITE_DONE) {
      sqlite3_finalize(u);
      return Error("bind checkpoint");
    }
  }
  sqlite3_finalize(u);
  return Status::Ok();
}

Status SqliteStore::MacCheckpoints() {
  // Not cached: runs once, during a migration. A row whose SHA-256 binding holds (its job,
  // its spec, its bytes) is bound anew with the MAC; any other is deleted (its job restarts).
  sqlite3_stmt* q = nullptr;
  if (sqlite3_prepare_v2(db_,
                         "SELECT c.job_order, j.id, j.spec, c.next_seq, c.data, c.job_id, "
                         "c.binding FROM checkpoints c JOIN jobs j USING(job_order)",
                         -1, &q, nullptr) != SQLITE_OK)
    return Error("prepare");
  std::vector<std::pair<int64_t, std::string>> rebind;
  std::vector<int64_t> drop;
  int rc;
  while ((rc = sqlite3_step(q)) == SQLITE_ROW) {
    const int64_t order = sqlite3_column_int64(q, 0);
    const std::string id = Text(q, 1), spec = Blob(q, 2), data = Blob(q, 4);
    const int64_t next_seq = sqlite3_column_int64(q, 3);
    if (Text(q, 5) == id && Blob(q, 6) == LegacyCheckpointBinding(id, spec, next_seq, data))
      rebind.emplace_back(order, CheckpointMac(key_, id, spec, next_seq, data));
    else
      drop.push_back(order);
  }
  sqlite3_finalize(q);
  if (rc != SQLITE_DONE) return Error("read checkpoints");
  sqlite3_stmt* u = nullptr;
  if (sqlite3_prepare_v2(db_, "UPDATE checkpoints SET binding = ? WHERE job_order = ?", -1, &u,
                         nullptr) != SQLITE_OK)
    return Error("prepare");
  for (const auto& [order, mac] : rebind) {
    BindBlob(u, 1, mac);
    sqlite3_bind_int64(u, 2, order);
    rc = sqlite3_step(u);
    sqlite3_reset(u);
    if (rc != SQLITE_DONE) {
      sqlite3_finalize(u);
      return Error("bind checkpoint");
    }
  }
  sqlite3_finalize(u);
  for (int64_t order : drop) {
    const std::string sql = "DELETE FROM checkpoints WHERE job_order = " + std::to_string(order);
    TRIAX_RETURN_IF_ERROR(Exec(sql.c_str()));
  }
  if (!drop.empty())
    spdlog::warn(
        "store: {} checkpoint(s) whose binding did not hold were dropped (their jobs "
        "restart)",
        drop.size());
  return Status::Ok();
}

Status SqliteStore::TEST_LimitPages(int64_t extra_pages) {
  std::lock_guard lock(mu_);
  sqlite3_stmt* s = Prepare("PRAGMA page_count");
  if (!s) return Error("prepare");
  int64_t pages;
  {
    Reset r{s};
    if (sqlite3_step(s) != SQLITE_ROW) return Error("page count");
    pages = sqlite3_column_int64(s, 0);
  }
  return Exec(("PRAGMA max_page_count = " + std::to_string(pages + extra_pages)).c_str());
}

sqlite3_stmt* SqliteStore::Prepare(const char* sql) {
  auto it = stmts_.find(sql);
  if (it != stmts_.end()) return it->second;
  sqlite3_stmt* s = nullptr;
  if (sqlite3_prepare_v3(db_, sql, -1, SQLITE_PREPARE_PERSISTENT, &s, nullptr) != SQLITE_OK) {
    spdlog::error("store: prepare failed: {}: {}", sqlite3_errmsg(db_), sql);
    return nullptr;
  }
  stmts_.emplace(sql, s);
  return s;
}

Status SqliteStore::Error(const char* what) {
  const int code = sqlite3_errcode(db_);
  spdlog::error("store: {}: {} ({})", what, sqlite3_errmsg(db_), code);
  if (code == SQLITE_BUSY || code == SQLITE_LOCKED) return Status::Unavailable("database busy");
  if (code == SQLITE_CORRUPT || code == SQLITE_NOTADB) return Status::DataLoss("database corrupt");
  if (code == SQLITE_FULL) return DiskFull();
  return Status::Internal("database error");
}

Status SqliteStore::Begin() { return Exec("BEGIN IMMEDIATE"); }
Status SqliteStore::Commit() {
  TRIAX_RETURN_IF_ERROR(Exec("COMMIT"));
  Written();
  return Status::Ok();
}
void SqliteStore::Rollback() {
  if (!sqlite3_get_autocommit(db_)) (void)Exec("ROLLBACK");
}
Status SqliteStore::WriteGuard() { return bg_error_; }
Status SqliteStore::Fail(Status s) {
  Rollback();
  // Domain errors (unknown id, wrong state, gap) are the caller's, and a full disk passes
  // (the transaction was rolled back whole; the next write tries again); others stick.
  if (s.code() != StatusCode::kNotFound && s.code() != StatusCode::kFailedPrecondition &&
      s.code() != StatusCode::kAlreadyExists && s.code() != StatusCode::kDataLoss &&
      s.code() != StatusCode::kResourceExhausted) {
    bg_error_ = s;
  }
  return s;
}

Result<int64_t> SqliteStore::OrderOf(const std::string& id, v1::JobState* state) {
  sqlite3_stmt* s = Prepare("SELECT job_order, state FROM jobs WHERE id = ?");
  if (!s) return Error("prepare");
  Reset r{s};
  BindText(s, 1, id);
  const int rc = sqlite3_step(s);
  if (rc == SQLITE_DONE) return Status::NotFound("no job with id \"" + id.substr(0, 64) + "\"");
  if (rc != SQLITE_ROW) return Error("find job");
  if (state) *state = static_cast<v1::JobState>(sqlite3_column_int(s, 1));
  return sqlite3_column_int64(s, 0);
}

Status SqliteStore::CreateJob(JobRecord* rec) {
  std::lock_guard lock(mu_);
  TRIAX_RETURN_IF_ERROR(WriteGuard());
  return InsertJob(rec);  // autocommit: one durable transaction
}

Status SqliteStore::InsertJob(JobRecord* rec) {
  sqlite3_stmt* s = Prepare(
      "INSERT INTO jobs(id, state, priority, campaign_id, name, spec, created_unix_ms, spec_json) "
      "VALUES(?, ?, ?, ?, ?, ?, ?, ?)");
  if (!s) return Fail(Error("prepare"));
  Reset r{s};
  BindText(s, 1, rec->id);
  sqlite3_bind_int(s, 2, static_cast<int>(rec->state));
  sqlite3_bind_int(s, 3, rec->spec.priority());
  BindText(s, 4, rec->spec.campaign_id());
  BindText(s, 5, rec->spec.name());
  BindBlob(s, 6, rec->spec.SerializeAsString());
  sqlite3_bind_int64(s, 7, rec->created_unix_ms);
  BindText(s, 8, v1::ToJson(rec->spec));
  const int rc = sqlite3_step(s);
  if (rc == SQLITE_CONSTRAINT) return Status(StatusCode::kAlreadyExists, "job id exists");
  if (rc != SQLITE_DONE) return Fail(Error("insert job"));
  rec->order = sqlite3_last_insert_rowid(db_);
  if (sqlite3_get_autocommit(db_)) Written();
  return Status::Ok();
}

Status SqliteStore::InsertCampaign(CampaignRecord* c, int32_t num_jobs) {
  sqlite3_stmt* s = Prepare(
      "INSERT INTO campaigns(id, name, spec, created_unix_ms, description, num_jobs, "
      "cancel_requested) VALUES(?, ?, ?, ?, ?, ?, ?)");
  if (!s) return Error("prepare");
  Reset r{s};
  BindText(s, 1, c->id);
  BindText(s, 2, c->name);
  BindBlob(s, 3, c->request.SerializeAsString());
  sqlite3_bind_int64(s, 4, c->created_unix_ms);
  BindText(s, 5, c->description);
  sqlite3_bind_int(s, 6, num_jobs);
  sqlite3_bind_int(s, 7, c->cancel_requested ? 1 : 0);
  const int rc = sqlite3_step(s);
  if (rc == SQLITE_CONSTRAINT) return Status(StatusCode::kAlreadyExists, "campaign id exists");
  if (rc != SQLITE_DONE) return Error("insert campaign");
  c->order = sqlite3_last_insert_rowid(db_);
  return Status::Ok();
}

Status SqliteStore::CreateCampaign(CampaignRecord* c, std::vector<JobRecord>* jobs) {
  std::lock_guard lock(mu_);
  TRIAX_RETURN_IF_ERROR(WriteGuard());
  TRIAX_RETURN_IF_ERROR(Begin());
  if (Status st = InsertCampaign(c, static_cast<int32_t>(jobs->size())); !st.ok()) {
    Rollback();
    return st.code() == StatusCode::kAlreadyExists ? st : Fail(st);
  }
  for (JobRecord& j : *jobs) {
    if (Status st = InsertJob(&j); !st.ok()) {
      Rollback();  // all or nothing
      return st;
    }
  }
  if (Status st = Commit(); !st.ok()) return Fail(st);
  c->num_jobs = static_cast<int32_t>(jobs->size());
  return Status::Ok();
}

Status SqliteStore::ImportCampaign(CampaignRecord* c, std::vector<ImportedJob>* jobs) {
  std::lock_guard lock(mu_);
  TRIAX_RETURN_IF_ERROR(WriteGuard());
  TRIAX_RETURN_IF_ERROR(Begin());
  // Any failure below rolls the whole import back: nothing of it stays.
  auto undo = [&](Status st) {
    Rollback();
    return st.code() == StatusCode::kAlreadyExists || st.code() == StatusCode::kDataLoss ? st
                                                                                         : Fail(st);
  };
  if (Status st = InsertCampaign(c, static_cast<int32_t>(jobs->size())); !st.ok()) return undo(st);
  sqlite3_stmt* u = Prepare(
      "UPDATE jobs SET started_unix_ms = ?, finished_unix_ms = ?, attempts = ?, "
      "failure_reason = ?, error = ? WHERE job_order = ?");
  if (!u) return undo(Error("prepare"));
  for (ImportedJob& j : *jobs) {
    if (Status st = InsertJob(&j.rec); !st.ok()) return undo(st);
    {
      Reset r{u};
      sqlite3_bind_int64(u, 1, j.rec.started_unix_ms);
      sqlite3_bind_int64(u, 2, j.rec.finished_unix_ms);
      sqlite3_bind_int(u, 3, j.rec.attempts);
      sqlite3_bind_int(u, 4, j.rec.failure_reason);
      BindText(u, 5, j.rec.error);
      sqlite3_bind_int64(u, 6, j.rec.order);
      if (sqlite3_step(u) != SQLITE_DONE) return undo(Error("import job"));
    }
    if (Status st = InsertSamples(j.rec.order, j.samples); !st.ok()) return undo(st);
    if (j.rec.result) {
      if (Status st = InsertResult(j.rec.order, *j.rec.result); !st.ok()) return undo(st);
    }
  }
  if (Status st = Commit(); !st.ok()) return Fail(st);
  c->num_jobs = static_cast<int32_t>(jobs->size());
  return Status::Ok();
}

namespace {
constexpr char kCampaignColumns[] =
    "rowid, id, name, spec, created_unix_ms, description, num_jobs, cancel_requested";

Result<CampaignRecord> ReadCampaign(sqlite3_stmt* s) {
  CampaignRecord c;
  c.order = sqlite3_column_int64(s, 0);
  c.id = Text(s, 1);
  c.name = Text(s, 2);
  if (!c.request.ParseFromString(Blob(s, 3)))
    return Status::DataLoss("stored campaign request is corrupt");
  c.created_unix_ms = sqlite3_column_int64(s, 4);
  c.description = Text(s, 5);
  c.num_jobs = sqlite3_column_int(s, 6);
  c.cancel_requested = sqlite3_column_int(s, 7) != 0;
  return c;
}
}  // namespace

Result<CampaignRecord> SqliteStore::GetCampaign(const std::string& id) {
  std::lock_guard lock(mu_);
  sqlite3_stmt* s =
      Prepare((std::string("SELECT ") + kCampaignColumns + " FROM campaigns WHERE id = ?").c_str());
  if (!s) return Error("prepare");
  Reset r{s};
  BindText(s, 1, id);
  const int rc = sqlite3_step(s);
  if (rc == SQLITE_DONE)
    return Status::NotFound("no campaign with id \"" + id.substr(0, 64) + "\"");
  if (rc != SQLITE_ROW) return Error("get campaign");
  return ReadCampaign(s);
}

Result<std::vector<CampaignRecord>> SqliteStore::ListCampaigns(int64_t after_order, int32_t limit) {
  std::lock_guard lock(mu_);
  sqlite3_stmt* s = Prepare((std::string("SELECT ") + kCampaignColumns +
                             " FROM campaigns WHERE rowid > ? ORDER BY rowid LIMIT ?")
                                .c_str());
  if (!s) return Error("prepare");
  Reset r{s};
  sqlite3_bind_int64(s, 1, after_order);
  sqlite3_bind_int(s, 2, limit);
  std::vector<CampaignRecord> out;
  int rc;
  while ((rc = sqlite3_step(s)) == SQLITE_ROW) {
    auto c = ReadCampaign(s);
    if (!c.ok()) return c.status();
    out.push_back(std::move(*c));
  }
  if (rc != SQLITE_DONE) return Error("list campaigns");
  return out;
}

Result<CampaignCounts> SqliteStore::CountCampaignJobs(const std::string& id) {
  std::lock_guard lock(mu_);
  sqlite3_stmt* e = Prepare("SELECT 1 FROM campaigns WHERE id = ?");
  if (!e) return Error("prepare");
  {
    Reset r{e};
    BindText(e, 1, id);
    const int rc = sqlite3_step(e);
    if (rc == SQLITE_DONE)
      return Status::NotFound("no campaign with id \"" + id.substr(0, 64) + "\"");
    if (rc != SQLITE_ROW) return Error("find campaign");
  }
  sqlite3_stmt* s = Prepare(
      "SELECT state, COUNT(*), MIN(NULLIF(started_unix_ms, 0)), MAX(finished_unix_ms) "
      "FROM jobs WHERE campaign_id = ? GROUP BY state");
  if (!s) return Error("prepare");
  Reset r{s};
  BindText(s, 1, id);
  CampaignCounts c;
  int rc;
  while ((rc = sqlite3_step(s)) == SQLITE_ROW) {
    const int state = sqlite3_column_int(s, 0);
    if (state > 0 && state < 6) c.by_state[state] = sqlite3_column_int(s, 1);
    if (sqlite3_column_type(s, 2) != SQLITE_NULL) {
      const int64_t t = sqlite3_column_int64(s, 2);
      if (c.first_started_unix_ms == 0 || t < c.first_started_unix_ms) c.first_started_unix_ms = t;
    }
    c.last_finished_unix_ms =
        std::max<int64_t>(c.last_finished_unix_ms, sqlite3_column_int64(s, 3));
  }
  if (rc != SQLITE_DONE) return Error("count campaign jobs");
  return c;
}

Status SqliteStore::MarkCampaignCancelled(const std::string& id) {
  std::lock_guard lock(mu_);
  TRIAX_RETURN_IF_ERROR(WriteGuard());
  sqlite3_stmt* s = Prepare("UPDATE campaigns SET cancel_requested = 1 WHERE id = ?");
  if (!s) return Fail(Error("prepare"));
  Reset r{s};
  BindText(s, 1, id);
  if (sqlite3_step(s) != SQLITE_DONE) return Fail(Error("cancel campaign"));
  if (sqlite3_changes(db_) == 0)
    return Status::NotFound("no campaign with id \"" + id.substr(0, 64) + "\"");
  return Status::Ok();
}

Result<std::vector<JobRecord>> SqliteStore::QueryJobs(const std::string& where,
                                                      const JobFilter& f) {
  const std::string sql = std::string("SELECT ") + kJobColumns + " FROM jobs WHERE " + where +
                          " ORDER BY job_order LIMIT ?4";
  sqlite3_stmt* s = Prepare(sql.c_str());
  if (!s) return Error("prepare");
  Reset r{s};
  sqlite3_bind_int(s, 1, static_cast<int>(f.state));
  BindText(s, 2, f.campaign_id);
  sqlite3_bind_int64(s, 3, f.after_order);
  sqlite3_bind_int(s, 4, f.limit);
  std::vector<JobRecord> out;
  int rc;
  while ((rc = sqlite3_step(s)) == SQLITE_ROW) {
    JobRecord j;
    j.order = sqlite3_column_int64(s, 0);
    j.id = Text(s, 1);
    j.state = static_cast<v1::JobState>(sqlite3_column_int(s, 2));
    if (!j.spec.ParseFromString(Blob(s, 3))) return Status::DataLoss("stored spec is corrupt");
    j.created_unix_ms = sqlite3_column_int64(s, 4);
    j.started_unix_ms = sqlite3_column_int64(s, 5);
    j.finished_unix_ms = sqlite3_column_int64(s, 6);
    j.attempts = sqlite3_column_int(s, 7);
    j.failure_reason = static_cast<v1::FailureReason>(sqlite3_column_int(s, 8));
    j.error = Text(s, 9);
    j.num_samples = sqlite3_column_int64(s, 10);
    if (sqlite3_column_type(s, 11) != SQLITE_NULL) {
      v1::JobResult res;
      if (!res.ParseFromString(Blob(s, 11))) return Status::DataLoss("stored result is corrupt");
      j.result = std::move(res);
    }
    out.push_back(std::move(j));
  }
  if (rc != SQLITE_DONE) return Error("list jobs");
  // Last samples, one indexed lookup each.
  for (JobRecord& j : out) {
    if (j.num_samples == 0) continue;
    sqlite3_stmt* q = Prepare(
        (std::string("SELECT ") + kSampleColumns + " FROM samples WHERE job_order = ? AND seq = ?")
            .c_str());
    if (!q) return Error("prepare");
    Reset rq{q};
    sqlite3_bind_int64(q, 1, j.order);
    sqlite3_bind_int64(q, 2, j.num_samples - 1);
    if (sqlite3_step(q) == SQLITE_ROW) j.last_sample = ReadSample(q, 0);
  }
  return out;
}

Result<JobRecord> SqliteStore::GetJob(const std::string& id) {
  std::lock_guard lock(mu_);
  sqlite3_stmt* s = Prepare("SELECT job_order FROM jobs WHERE id = ?");
  if (!s) return Error("prepare");
  int64_t order;
  {
    Reset r{s};
    BindText(s, 1, id);
    const int rc = sqlite3_step(s);
    if (rc == SQLITE_DONE) return Status::NotFound("no job with id \"" + id.substr(0, 64) + "\"");
    if (rc != SQLITE_ROW) return Error("get job");
    order = sqlite3_column_int64(s, 0);
  }
  JobFilter f;
  f.after_order = order - 1;
  f.limit = 1;
  auto jobs = QueryJobs("?1 = ?1 AND ?2 = ?2 AND job_order > ?3", f);
  if (!jobs.ok()) return jobs.status();
  if (jobs->empty()) return Status::NotFound("no job with id \"" + id.substr(0, 64) + "\"");
  return std::move(jobs->front());
}

Result<std::vector<JobRecord>> SqliteStore::ListJobs(const JobFilter& f) {
  std::lock_guard lock(mu_);
  return QueryJobs("(?1 = 0 OR state = ?1) AND (?2 = '' OR campaign_id = ?2) AND job_order > ?3",
                   f);
}

Result<std::vector<JobRecord>> SqliteStore::UnfinishedJobs() {
  std::lock_guard lock(mu_);
  JobFilter f;
  f.limit = 1 << 30;
  return QueryJobs("state IN (1, 2) AND ?1 = ?1 AND ?2 = ?2 AND job_order > ?3", f);
}

Result<int64_t> SqliteStore::CountJobs(v1::JobState state) {
  std::lock_guard lock(mu_);
  sqlite3_stmt* s = Prepare("SELECT COUNT(*) FROM jobs WHERE state = ?");
  if (!s) return Error("prepare");
  Reset r{s};
  sqlite3_bind_int(s, 1, static_cast<int>(state));
  if (sqlite3_step(s) != SQLITE_ROW) return Error("count jobs");
  return sqlite3_column_int64(s, 0);
}

Status SqliteStore::MarkRunning(const std::string& id, int64_t now_unix_ms) {
  std::lock_guard lock(mu_);
  TRIAX_RETURN_IF_ERROR(WriteGuard());
  v1::JobState state;
  auto order = OrderOf(id, &state);
  if (!order.ok()) return order.status();
  if (state != v1::JOB_STATE_QUEUED && state != v1::JOB_STATE_RUNNING)
    return Status::FailedPrecondition("job already finished");
  sqlite3_stmt* s = Prepare(
      "UPDATE jobs SET state = 2, attempts = attempts + 1, "
      "started_unix_ms = CASE WHEN started_unix_ms = 0 THEN ? ELSE started_unix_ms END "
      "WHERE job_order = ?");
  if (!s) return Fail(Error("prepare"));
  Reset r{s};
  sqlite3_bind_int64(s, 1, now_unix_ms);
  sqlite3_bind_int64(s, 2, *order);
  if (sqlite3_step(s) != SQLITE_DONE) return Fail(Error("mark running"));
  Written();
  return Status::Ok();
}

Status SqliteStore::InsertSamples(int64_t order, std::span<const v1::Sample> samples) {
  if (samples.empty()) return Status::Ok();
  sqlite3_stmt* n = Prepare("SELECT num_samples FROM jobs WHERE job_order = ?");
  if (!n) return Error("prepare");
  int64_t next;
  {
    Reset r{n};
    sqlite3_bind_int64(n, 1, order);
    if (sqlite3_step(n) != SQLITE_ROW) return Error("read sample count");
    next = sqlite3_column_int64(n, 0);
  }
  sqlite3_stmt* s = Prepare(
      "INSERT INTO samples(job_order, seq, phase, step, time_s, eps_ax, q_pa, p_pa, eps_v, e, "
      "e_wor, rattlers, z, z_m, unbalanced, sigma_x_pa, sigma_y_pa, sigma_z_pa, wall_time_s, "
      "p_contact_pa, q_contact_pa, rattler_volume_fraction) "
      "VALUES(?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
  if (!s) return Error("prepare");
  const int64_t before = next;
  for (const v1::Sample& x : samples) {
    if (x.seq() < next) continue;  // a resumed run repeats stored samples
    if (x.seq() > next) {
      spdlog::error("store: sample gap in job #{}: got seq {}, expected {}", order, x.seq(), next);
      return Status::DataLoss("sample sequence has a gap");
    }
    Reset r{s};
    sqlite3_bind_int64(s, 1, order);
    sqlite3_bind_int64(s, 2, x.seq());
    sqlite3_bind_int(s, 3, x.phase());
    sqlite3_bind_int64(s, 4, x.step());
    sqlite3_bind_double(s, 5, x.time_s());
    sqlite3_bind_double(s, 6, x.eps_ax());
    sqlite3_bind_double(s, 7, x.q_pa());
    sqlite3_bind_double(s, 8, x.p_pa());
    sqlite3_bind_double(s, 9, x.eps_v());
    sqlite3_bind_double(s, 10, x.e());
    // Undefined values (unset optional fields) are NULL.
    if (x.has_e_wor())
      sqlite3_bind_double(s, 11, x.e_wor());
    else
      sqlite3_bind_null(s, 11);
    sqlite3_bind_int64(s, 12, x.rattlers());
    sqlite3_bind_double(s, 13, x.z());
    if (x.has_z_m())
      sqlite3_bind_double(s, 14, x.z_m());
    else
      sqlite3_bind_null(s, 14);
    sqlite3_bind_double(s, 15, x.unbalanced());
    sqlite3_bind_double(s, 16, x.sigma_x_pa());
    sqlite3_bind_double(s, 17, x.sigma_y_pa());
    sqlite3_bind_double(s, 18, x.sigma_z_pa());
    sqlite3_bind_double(s, 19, x.wall_time_s());
    const auto bind_optional = [&](int i, bool has, double v) {
      if (has)
        sqlite3_bind_double(s, i, v);
      else
        sqlite3_bind_null(s, i);
    };
    bind_optional(20, x.has_p_contact_pa(), x.p_contact_pa());
    bind_optional(21, x.has_q_contact_pa(), x.q_contact_pa());
    bind_optional(22, x.has_rattler_volume_fraction(), x.rattler_volume_fraction());
    if (sqlite3_step(s) != SQLITE_DONE) return Error("insert sample");
    ++next;
  }
  if (next == before) return Status::Ok();
  sqlite3_stmt* u = Prepare("UPDATE jobs SET num_samples = ? WHERE job_order = ?");
  if (!u) return Error("prepare");
  Reset r{u};
  sqlite3_bind_int64(u, 1, next);
  sqlite3_bind_int64(u, 2, order);
  if (sqlite3_step(u) != SQLITE_DONE) return Error("update sample count");
  return Status::Ok();
}

Status SqliteStore::AppendSamples(const std::string& id, std::span<const v1::Sample> samples) {
  std::lock_guard lock(mu_);
  TRIAX_RETURN_IF_ERROR(WriteGuard());
  if (samples.empty()) return Status::Ok();
  auto order = OrderOf(id, nullptr);
  if (!order.ok()) return order.status();
  if (Status st = Begin(); !st.ok()) return Fail(st);
  if (Status st = InsertSamples(*order, samples); !st.ok()) return Fail(st);
  if (Status st = Commit(); !st.ok()) return Fail(st);
  return Status::Ok();
}

Status SqliteStore::SaveCheckpoint(const std::string& id, std::span<const v1::Sample> samples,
                                   const Checkpoint& ck) {
  std::lock_guard lock(mu_);
  TRIAX_RETURN_IF_ERROR(WriteGuard());
  v1::JobState state;
  auto order = OrderOf(id, &state);
  if (!order.ok()) return order.status();
  if (state != v1::JOB_STATE_QUEUED && state != v1::JOB_STATE_RUNNING)
    return Status::FailedPrecondition("job already finished");
  std::string binding;
  {
    sqlite3_stmt* q = Prepare("SELECT spec FROM jobs WHERE job_order = ?");
    if (!q) return Error("prepare");
    Reset r{q};
    sqlite3_bind_int64(q, 1, *order);
    if (sqlite3_step(q) != SQLITE_ROW) return Error("read spec");
    binding = CheckpointMac(key_, id, Blob(q, 0), ck.next_seq, ck.bytes);
  }
  if (Status st = Begin(); !st.ok()) return Fail(st);
  if (Status st = InsertSamples(*order, samples); !st.ok()) return Fail(st);
  sqlite3_stmt* s = Prepare(
      "INSERT OR REPLACE INTO checkpoints(job_order, next_seq, data, saved_unix_ms, job_id, "
      "binding) VALUES(?, ?, ?, ?, ?, ?)");
  if (!s) return Fail(Error("prepare"));
  {
    Reset r{s};
    sqlite3_bind_int64(s, 1, *order);
    sqlite3_bind_int64(s, 2, ck.next_seq);
    BindBlob(s, 3, ck.bytes);
    sqlite3_bind_int64(s, 4, NowMs());
    BindText(s, 5, id);
    BindBlob(s, 6, binding);
    if (sqlite3_step(s) != SQLITE_DONE) return Fail(Error("save checkpoint"));
  }
  if (Status st = Commit(); !st.ok()) return Fail(st);
  return Status::Ok();
}

Result<std::optional<Checkpoint>> SqliteStore::LoadCheckpoint(const std::string& id) {
  std::lock_guard lock(mu_);
  auto order = OrderOf(id, nullptr);
  if (!order.ok()) return order.status();
  sqlite3_stmt* s = Prepare(
      "SELECT c.next_seq, c.data, c.job_id, c.binding, j.spec FROM checkpoints c "
      "JOIN jobs j USING(job_order) WHERE c.job_order = ?");
  if (!s) return Error("prepare");
  Reset r{s};
  sqlite3_bind_int64(s, 1, *order);
  const int rc = sqlite3_step(s);
  if (rc == SQLITE_DONE) return std::optional<Checkpoint>();
  if (rc != SQLITE_ROW) return Error("load checkpoint");
  // A checkpoint of another job (or of another spec, or altered) is not this job's state:
  // ignore it, so the job restarts from the beginning as it does after a corrupt one.
  const int64_t next_seq = sqlite3_column_int64(s, 0);
  std::string data = Blob(s, 1);
  const std::string bound_id = Text(s, 2);
  if (bound_id != id) {
    spdlog::warn("store: job {}: ignoring a checkpoint bound to job '{}'", id,
                 bound_id.substr(0, 64));
    return std::optional<Checkpoint>();
  }
  if (!ConstantTimeEqual(Blob(s, 3), CheckpointMac(key_, id, Blob(s, 4), next_seq, data))) {
    spdlog::warn("store: job {}: ignoring a checkpoint that is not this job's (binding mismatch)",
                 id);
    return std::optional<Checkpoint>();
  }
  Checkpoint ck;
  ck.next_seq = next_seq;
  ck.bytes = std::move(data);
  return std::optional<Checkpoint>(std::move(ck));
}

Status SqliteStore::InsertResult(int64_t order, const v1::JobResult& res) {
  sqlite3_stmt* q = Prepare(
      "INSERT OR REPLACE INTO results(job_order, e0, q_peak_pa, q_crit_pa, p_crit_pa, m_crit, "
      "e_crit, e_wor_crit, z_crit, z_m_crit, rattler_fraction_crit, steps, wall_time_s, data) "
      "VALUES(?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
  if (!q) return Error("prepare");
  Reset r{q};
  sqlite3_bind_int64(q, 1, order);
  sqlite3_bind_double(q, 2, res.e0());
  sqlite3_bind_double(q, 3, res.q_peak_pa());
  sqlite3_bind_double(q, 4, res.q_crit_pa());
  sqlite3_bind_double(q, 5, res.p_crit_pa());
  sqlite3_bind_double(q, 6, res.m_crit());
  sqlite3_bind_double(q, 7, res.e_crit());
  sqlite3_bind_double(q, 8, res.e_wor_crit());
  sqlite3_bind_double(q, 9, res.z_crit());
  sqlite3_bind_double(q, 10, res.z_m_crit());
  sqlite3_bind_double(q, 11, res.rattler_fraction_crit());
  sqlite3_bind_int64(q, 12, res.steps());
  sqlite3_bind_double(q, 13, res.wall_time_s());
  BindBlob(q, 14, res.SerializeAsString());
  if (sqlite3_step(q) != SQLITE_DONE) return Error("store result");
  return Status::Ok();
}

Status SqliteStore::FinishJob(const std::string& id, std::span<const v1::Sample> samples,
                              const FinalState& fin) {
  std::lock_guard lock(mu_);
  TRIAX_RETURN_IF_ERROR(WriteGuard());
  v1::JobState state;
  auto order = OrderOf(id, &state);
  if (!order.ok()) return order.status();
  if (state != v1::JOB_STATE_QUEUED && state != v1::JOB_STATE_RUNNING)
    return Status::FailedPrecondition("job already finished");
  if (Status st = Begin(); !st.ok()) return Fail(st);
  if (Status st = InsertSamples(*order, samples); !st.ok()) return Fail(st);
  sqlite3_stmt* s = Prepare(
      "UPDATE jobs SET state = ?, failure_reason = ?, error = ?, finished_unix_ms = ? "
      "WHERE job_order = ?");
  if (!s) return Fail(Error("prepare"));
  {
    Reset r{s};
    sqlite3_bind_int(s, 1, fin.state);
    sqlite3_bind_int(s, 2, fin.reason);
    BindText(s, 3, fin.error);
    sqlite3_bind_int64(s, 4, fin.finished_unix_ms);
    sqlite3_bind_int64(s, 5, *order);
    if (sqlite3_step(s) != SQLITE_DONE) return Fail(Error("finish job"));
  }
  if (fin.result) {
    if (Status st = InsertResult(*order, *fin.result); !st.ok()) return Fail(st);
  }
  {
    // A final job is never resumed: its checkpoint goes with the transaction that ends it.
    sqlite3_stmt* d = Prepare("DELETE FROM checkpoints WHERE job_order = ?");
    if (!d) return Fail(Error("prepare"));
    Reset r{d};
    sqlite3_bind_int64(d, 1, *order);
    if (sqlite3_step(d) != SQLITE_DONE) return Fail(Error("delete checkpoint"));
  }
  if (Status st = Commit(); !st.ok()) return Fail(st);
  return Status::Ok();
}

Result<std::vector<v1::Sample>> SqliteStore::GetSamples(const std::string& id, int64_t from_seq,
                                                        int32_t limit) {
  std::lock_guard lock(mu_);
  auto order = OrderOf(id, nullptr);
  if (!order.ok()) return order.status();
  sqlite3_stmt* s = Prepare((std::string("SELECT ") + kSampleColumns +
                             " FROM samples WHERE job_order = ? AND seq >= ? ORDER BY seq LIMIT ?")
                                .c_str());
  if (!s) return Error("prepare");
  Reset r{s};
  sqlite3_bind_int64(s, 1, *order);
  sqlite3_bind_int64(s, 2, from_seq);
  sqlite3_bind_int(s, 3, limit);
  std::vector<v1::Sample> out;
  int rc;
  while ((rc = sqlite3_step(s)) == SQLITE_ROW) out.push_back(ReadSample(s, 0));
  if (rc != SQLITE_DONE) return Error("read samples");
  return out;
}

Result<std::optional<ExecutorRecord>> SqliteStore::GetExecutorRecord(const std::string& id) {
  std::lock_guard lock(mu_);
  auto order = OrderOf(id, nullptr);
  if (!order.ok()) return order.status();
  sqlite3_stmt* s = Prepare(
      "SELECT external_id, generation, credential_hash, resubmits, submitted_unix_ms "
      "FROM executor_runs WHERE job_order = ?");
  if (!s) return Error("prepare");
  Reset r{s};
  sqlite3_bind_int64(s, 1, *order);
  const int rc = sqlite3_step(s);
  if (rc == SQLITE_DONE) return std::optional<ExecutorRecord>();
  if (rc != SQLITE_ROW) return Error("get executor record");
  ExecutorRecord rec;
  rec.external_id = Text(s, 0);
  rec.generation = sqlite3_column_int64(s, 1);
  rec.credential_hash = Blob(s, 2);
  rec.resubmits = sqlite3_column_int(s, 3);
  rec.submitted_unix_ms = sqlite3_column_int64(s, 4);
  return std::optional<ExecutorRecord>(std::move(rec));
}

Status SqliteStore::PutExecutorRecord(const std::string& id, const ExecutorRecord& rec) {
  std::lock_guard lock(mu_);
  TRIAX_RETURN_IF_ERROR(WriteGuard());
  auto order = OrderOf(id, nullptr);
  if (!order.ok()) return order.status();
  sqlite3_stmt* s = Prepare(
      "INSERT OR REPLACE INTO executor_runs(job_order, external_id, generation, "
      "credential_hash, resubmits, submitted_unix_ms) VALUES(?, ?, ?, ?, ?, ?)");
  if (!s) return Fail(Error("prepare"));
  Reset r{s};
  sqlite3_bind_int64(s, 1, *order);
  BindText(s, 2, rec.external_id);
  sqlite3_bind_int64(s, 3, rec.generation);
  BindBlob(s, 4, rec.credential_hash);
  sqlite3_bind_int(s, 5, rec.resubmits);
  sqlite3_bind_int64(s, 6, rec.submitted_unix_ms);
  if (sqlite3_step(s) != SQLITE_DONE) return Fail(Error("put executor record"));  // autocommit
  return Status::Ok();
}

Status SqliteStore::PutSnapshot(const std::string& id, const v1::ParticleSnapshot& p) {
  const std::string raw = p.SerializeAsString();
  uLongf packed_len = compressBound(raw.size());
  std::string packed(packed_len, '\0');
  if (compress2(reinterpret_cast<Bytef*>(packed.data()), &packed_len,
                reinterpret_cast<const Bytef*>(raw.data()), raw.size(), 6) != Z_OK)
    return Status::Internal("snapshot: zlib compress failed");
  packed.resize(packed_len);
  std::lock_guard lock(mu_);
  TRIAX_RETURN_IF_ERROR(WriteGuard());
  auto order = OrderOf(id, nullptr);
  if (!order.ok()) return order.status();
  {
    sqlite3_stmt* c = Prepare("SELECT COUNT(*) FROM snapshots WHERE job_order = ? AND seq != ?");
    if (!c) return Error("prepare");
    Reset r{c};
    sqlite3_bind_int64(c, 1, *order);
    sqlite3_bind_int64(c, 2, p.seq());
    if (sqlite3_step(c) != SQLITE_ROW) return Error("count snapshots");
    if (sqlite3_column_int64(c, 0) >= kMaxSnapshotsPerJob)
      return Status(
          StatusCode::kResourceExhausted,
          "job " + id + " already holds " + std::to_string(kMaxSnapshotsPerJob) + " snapshots");
  }
  sqlite3_stmt* s = Prepare(
      "INSERT OR REPLACE INTO snapshots(job_order, seq, kind, step, time_s, eps_ax, "
      "num_spheres, num_contacts, raw_bytes, data) VALUES(?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  if (!s) return Fail(Error("prepare"));
  Reset r{s};
  sqlite3_bind_int64(s, 1, *order);
  sqlite3_bind_int64(s, 2, p.seq());
  sqlite3_bind_int(s, 3, p.kind());
  sqlite3_bind_int64(s, 4, p.step());
  sqlite3_bind_double(s, 5, p.time_s());
  sqlite3_bind_double(s, 6, p.eps_ax());
  sqlite3_bind_int(s, 7, p.sphere_radius_m_size());
  sqlite3_bind_int(s, 8, p.contact_a_size());
  sqlite3_bind_int64(s, 9, static_cast<int64_t>(raw.size()));
  BindBlob(s, 10, packed);
  if (sqlite3_step(s) != SQLITE_DONE) return Fail(Error("put snapshot"));  // autocommit
  return Status::Ok();
}

Result<std::vector<v1::SnapshotInfo>> SqliteStore::ListSnapshots(const std::string& id) {
  std::lock_guard lock(mu_);
  auto order = OrderOf(id, nullptr);
  if (!order.ok()) return order.status();
  sqlite3_stmt* s = Prepare(
      "SELECT seq, kind, step, time_s, eps_ax, num_spheres, num_contacts, length(data) "
      "FROM snapshots WHERE job_order = ? ORDER BY seq");
  if (!s) return Error("prepare");
  Reset r{s};
  sqlite3_bind_int64(s, 1, *order);
  std::vector<v1::SnapshotInfo> out;
  int rc;
  while ((rc = sqlite3_step(s)) == SQLITE_ROW) {
    v1::SnapshotInfo& i = out.emplace_back();
    i.set_seq(sqlite3_column_int64(s, 0));
    i.set_kind(static_cast<v1::SnapshotKind>(sqlite3_column_int(s, 1)));
    i.set_step(sqlite3_column_int64(s, 2));
    i.set_time_s(sqlite3_column_double(s, 3));
    i.set_eps_ax(sqlite3_column_double(s, 4));
    i.set_num_spheres(sqlite3_column_int(s, 5));
    i.set_num_contacts(sqlite3_column_int(s, 6));
    i.set_stored_bytes(sqlite3_column_int64(s, 7));
  }
  if (rc != SQLITE_DONE) return Error("list snapshots");
  return out;
}

Result<v1::ParticleSnapshot> SqliteStore::GetSnapshot(const std::string& id, int64_t seq) {
  std::string packed;
  int64_t raw_len = 0;
  {
    std::lock_guard lock(mu_);
    auto order = OrderOf(id, nullptr);
    if (!order.ok()) return order.status();
    sqlite3_stmt* s =
        Prepare("SELECT raw_bytes, data FROM snapshots WHERE job_order = ? AND seq = ?");
    if (!s) return Error("prepare");
    Reset r{s};
    sqlite3_bind_int64(s, 1, *order);
    sqlite3_bind_int64(s, 2, seq);
    const int rc = sqlite3_step(s);
    if (rc == SQLITE_DONE)
      return Status::NotFound("job " + id + " has no snapshot at seq " + std::to_string(seq));
    if (rc != SQLITE_ROW) return Error("get snapshot");
    raw_len = sqlite3_column_int64(s, 0);
    packed = Blob(s, 1);
  }
  std::string raw(static_cast<size_t>(raw_len), '\0');
  uLongf len = raw.size();
  if (uncompress(reinterpret_cast<Bytef*>(raw.data()), &len,
                 reinterpret_cast<const Bytef*>(packed.data()), packed.size()) != Z_OK ||
      len != raw.size())
    return Status::DataLoss("snapshot " + std::to_string(seq) + " of job " + id + " is corrupt");
  v1::ParticleSnapshot p;
  if (!p.ParseFromString(raw))
    return Status::DataLoss("snapshot " + std::to_string(seq) + " of job " + id + " is corrupt");
  return p;
}

}  // namespace triax::server

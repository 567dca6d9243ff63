#include "server/jobs/campaign_archive.h"

#include <chrono>
#include <set>
#include <vector>

#include "server/jobs/watch_cursor.h"  // IsFinal
#include "triax/v1/finite.h"
#include "triax/v1/json.h"

namespace triax::server {
namespace {

// Ids as the daemon makes them ("c-…", "j-…"), and any a user could type: 1–64 characters of
// letters, digits, '-', '_' and '.'.
std::string IdProblem(const std::string& id) {
  if (id.empty()) return "is empty";
  if (id.size() > 64) return "is longer than 64 characters";
  for (char ch : id) {
    const bool ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') ||
                    (ch >= '0' && ch <= '9') || ch == '-' || ch == '_' || ch == '.';
    if (!ok) return "has a character other than letters, digits, '-', '_' and '.'";
  }
  return "";
}

// What the daemon itself stores, at most: a campaign's name (SubmitCampaign's limit), its
// description (SubmitCampaign writes every axis value: 10,000 jobs' worth is ~120 KB) and a
// job's error (a runner's message; validation messages are a few hundred bytes).
constexpr size_t kMaxNameBytes = 200;
constexpr size_t kMaxDescriptionBytes = 256 * 1024;
constexpr size_t kMaxErrorBytes = 16 * 1024;
constexpr size_t kMaxRequestBytes = 4 * 1024 * 1024;  // the rpc's request limit
constexpr int64_t kDayMs = 24 * 3600 * 1000LL;

// A time as the daemon stores it: 0 (never) or milliseconds since the epoch, not past a day
// from now (clocks of two machines differ, not by a day).
std::string TimeProblem(int64_t t, int64_t now_ms) {
  if (t < 0) return std::to_string(t) + " is negative";
  if (t > now_ms + kDayMs) return std::to_string(t) + " is in the future";
  return "";
}

void CheckFinite(const google::protobuf::Message& m, const std::string& at,
                 std::vector<std::string>* bad) {
  std::vector<std::string> paths;
  if (!v1::NonFiniteFields(m, &paths, at, 4)) return;
  for (const std::string& p : paths) bad->push_back(p + ": not a finite number");
}

// A stored sample as the runner emits it (the phase a known one, counts and times >= 0,
// every number finite).
void CheckSample(const v1::Sample& s, int32_t num_clumps, const std::string& at,
                 std::vector<std::string>* bad) {
  if (s.phase() != v1::PHASE_COMPACTION && s.phase() != v1::PHASE_SHEAR)
    bad->push_back(at + "phase: " + std::to_string(static_cast<int>(s.phase())) +
                   " is not PHASE_COMPACTION or PHASE_SHEAR");
  if (s.step() < 0) bad->push_back(at + "step: " + std::to_string(s.step()) + " is negative");
  if (s.rattlers() < 0 || s.rattlers() > num_clumps)
    bad->push_back(at + "rattlers: " + std::to_string(s.rattlers()) + " is outside [0, " +
                   std::to_string(num_clumps) + "]");
  CheckFinite(s, at, bad);
  if (s.time_s() < 0) bad->push_back(at + "time_s: is negative");
  if (s.wall_time_s() < 0) bad->push_back(at + "wall_time_s: is negative");
}

void CheckResult(const v1::JobResult& r, const std::string& at, std::vector<std::string>* bad) {
  CheckFinite(r, at, bad);
  if (r.steps() < 0) bad->push_back(at + "steps: is negative");
  if (r.wall_time_s() < 0) bad->push_back(at + "wall_time_s: is negative");
  for (const auto& [name, ph] :
       {std::pair<const char*, const v1::PhaseSummary*>{"compaction", &r.compaction()},
        {"shear", &r.shear()}}) {
    if (ph->steps() < 0 || ph->wall_time_s() < 0 || ph->simulated_time_s() < 0)
      bad->push_back(at + name + ": a negative count or time");
  }
}

}  // namespace

Result<v1::CampaignArchive> ParseCampaignArchive(const std::string& json) {
  v1::CampaignArchive a;
  if (std::string err = v1::FromJson(json, &a); !err.empty())
    return Status::InvalidArgument("not a campaign archive: " + err);
  return a;
}

Result<ImportSummary> ImportCampaignArchive(Store* store, const RunnerFns& runner,
                                            const v1::CampaignArchive& a, const JobBounds& bounds) {
  const int64_t now_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                             std::chrono::system_clock::now().time_since_epoch())
                             .count();
  std::vector<std::string> bad;
  if (a.format_version() != kCampaignArchiveVersion) {
    bad.push_back("format_version: " + std::to_string(a.format_version()) + " is not " +
                  std::to_string(kCampaignArchiveVersion) +
                  " (the archive version this triax reads)");
  }
  const v1::Campaign& c = a.campaign();
  if (std::string p = IdProblem(c.id()); !p.empty()) bad.push_back("campaign.id: " + p);
  if (c.name().size() > kMaxNameBytes)
    bad.push_back("campaign.name: " + std::to_string(c.name().size()) + " bytes exceed " +
                  std::to_string(kMaxNameBytes));
  if (c.description().size() > kMaxDescriptionBytes)
    bad.push_back("campaign.description: " + std::to_string(c.description().size()) +
                  " bytes exceed " + std::to_string(kMaxDescriptionBytes));
  if (c.request().ByteSizeLong() > kMaxRequestBytes)
    bad.push_back("campaign.request: " + std::to_string(c.request().ByteSizeLong()) +
                  " bytes exceed the request limit of " + std::to_string(kMaxRequestBytes));
  if (c.request().name().size() > kMaxNameBytes)
    bad.push_back("campaign.request.name: " + std::to_string(c.request().name().size()) +
                  " bytes exceed " + std::to_string(kMaxNameBytes));
  CheckFinite(c.request(), "campaign.request.", &bad);
  if (!v1::CampaignState_IsValid(c.state()))
    bad.push_back("campaign.state: " + std::to_string(static_cast<int>(c.state())) +
                  " is not a CampaignState");
  if (std::string p = TimeProblem(c.created_unix_ms(), now_ms); !p.empty())
    bad.push_back("campaign.created_unix_ms: " + p);
  if (a.jobs().empty()) bad.push_back("jobs: the archive holds no job");

  ImportSummary sum;
  sum.campaign_id = c.id();
  sum.campaign_name = c.name();
  std::vector<ImportedJob> jobs;
  jobs.reserve(a.jobs_size());
  std::set<std::string> ids;
  for (int i = 0; i < a.jobs_size(); ++i) {
    const v1::ArchivedJob& aj = a.jobs(i);
    const v1::Job& j = aj.job();
    const std::string at = "jobs[" + std::to_string(i) + "].";
    const size_t before = bad.size();
    if (std::string p = IdProblem(j.id()); !p.empty()) bad.push_back(at + "job.id: " + p);
    if (!ids.insert(j.id()).second)
      bad.push_back(at + "job.id: \"" + j.id().substr(0, 64) + "\" appears twice in the archive");
    if (j.spec().campaign_id() != c.id()) {
      bad.push_back(at + "job.spec.campaign_id: \"" + j.spec().campaign_id().substr(0, 64) +
                    "\" is not the archive's campaign \"" + c.id().substr(0, 64) + "\"");
    }
    if (j.state() < v1::JOB_STATE_QUEUED || j.state() > v1::JOB_STATE_CANCELLED ||
        !v1::JobState_IsValid(j.state())) {
      bad.push_back(at + "job.state: must be QUEUED, RUNNING, COMPLETED, FAILED or CANCELLED");
    }
    if (std::string p = TimeProblem(j.created_unix_ms(), now_ms); !p.empty())
      bad.push_back(at + "job.created_unix_ms: " + p);
    ImportedJob im;
    im.rec.id = j.id();
    im.rec.spec = j.spec();
    im.rec.created_unix_ms = j.created_unix_ms();
    if (IsFinal(j.state())) {
      // Stored as it was: every field must be one the daemon could have stored. The spec is
      // checked by the runner's validation and the service's own ranges (not by this
      // daemon's --threads-per-job / --max-clumps: it ran elsewhere and does not run here).
      {
        JobBounds any;
        any.threads_per_job = 64;
        any.max_clumps = 200000;
        auto r = ResolveJobSpec(runner, any, j.spec(), c.id());
        if (!r.ok()) bad.push_back(at + "job.spec: " + r.status().message());
      }
      if (!v1::FailureReason_IsValid(j.failure_reason()))
        bad.push_back(
            at + "job.failure_reason: " + std::to_string(static_cast<int>(j.failure_reason())) +
            " is not a FailureReason");
      if (j.error().size() > kMaxErrorBytes)
        bad.push_back(at + "job.error: " + std::to_string(j.error().size()) + " bytes exceed " +
                      std::to_string(kMaxErrorBytes));
      if (std::string p = TimeProblem(j.started_unix_ms(), now_ms); !p.empty())
        bad.push_back(at + "job.started_unix_ms: " + p);
      if (std::string p = TimeProblem(j.finished_unix_ms(), now_ms); !p.empty())
        bad.push_back(at + "job.finished_unix_ms: " + p);
      if (j.started_unix_ms() > 0 && j.finished_unix_ms() < j.started_unix_ms())
        bad.push_back(at + "job.finished_unix_ms: before started_unix_ms");
      if (j.state() == v1::JOB_STATE_COMPLETED) {
        if (!j.has_result())
          bad.push_back(at + "job.result: a COMPLETED job must carry its result");
        else
          CheckResult(j.result(), at + "job.result.", &bad);
      }
      if (j.num_samples() != aj.samples_size()) {
        bad.push_back(at + "job.num_samples: " + std::to_string(j.num_samples()) + " but " +
                      std::to_string(aj.samples_size()) + " samples in the archive");
      }
      const int32_t n = j.spec().num_clumps();
      for (int k = 0; k < aj.samples_size(); ++k) {
        const std::string sat = at + "samples[" + std::to_string(k) + "].";
        if (aj.samples(k).seq() != k) {
          bad.push_back(sat + "seq: " + std::to_string(aj.samples(k).seq()) + ", expected " +
                        std::to_string(k));
          break;
        }
        const size_t had = bad.size();
        CheckSample(aj.samples(k), n, sat, &bad);
        if (bad.size() != had) break;  // one bad sample named per job
      }
      im.rec.state = j.state();
      im.rec.started_unix_ms = j.started_unix_ms();
      im.rec.finished_unix_ms = j.finished_unix_ms();
      im.rec.attempts = j.started_unix_ms() > 0 ? 1 : 0;
      im.rec.failure_reason = j.failure_reason();
      im.rec.error = j.error();
      if (j.state() == v1::JOB_STATE_COMPLETED) im.rec.result = j.result();
      im.samples.assign(aj.samples().begin(), aj.samples().end());
    } else {
      // It runs here: SubmitJob's whole validation with this daemon's bounds, and stored
      // resolved, as SubmitJob stores it.
      auto r = ResolveJobSpec(runner, bounds, j.spec(), c.id());
      if (!r.ok())
        bad.push_back(at + "job.spec: " + r.status().message());
      else
        im.rec.spec = std::move(*r);
      im.rec.state = v1::JOB_STATE_QUEUED;
    }
    if (bad.size() != before) continue;
    switch (im.rec.state) {
      case v1::JOB_STATE_COMPLETED:
        ++sum.completed;
        break;
      case v1::JOB_STATE_FAILED:
        ++sum.failed;
        break;
      case v1::JOB_STATE_CANCELLED:
        ++sum.cancelled;
        break;
      default:
        ++sum.queued;
        break;
    }
    sum.samples += static_cast<int64_t>(im.samples.size());
    jobs.push_back(std::move(im));
  }
  if (!bad.empty()) {
    std::string m;
    for (size_t i = 0; i < bad.size() && i < 8; ++i) m += (i ? "; " : "") + bad[i];
    if (bad.size() > 8) m += "; and " + std::to_string(bad.size() - 8) + " more";
    return Status::InvalidArgument(m);
  }

  CampaignRecord rec;
  rec.id = c.id();
  rec.name = c.name();
  rec.description = c.description();
  rec.request = c.request();
  rec.created_unix_ms = c.created_unix_ms();
  rec.cancel_requested = c.state() == v1::CAMPAIGN_STATE_CANCELLED;
  if (Status st = store->ImportCampaign(&rec, &jobs); !st.ok()) {
    if (st.code() != StatusCode::kAlreadyExists) return st;
    return Status(StatusCode::kAlreadyExists,
                  st.message() + ": campaign \"" + c.id() +
                      "\" or one of its jobs is already in this database; nothing imported");
  }
  return sum;
}

}  // namespace triax::server

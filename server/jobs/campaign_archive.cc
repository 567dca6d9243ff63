#include "server/jobs/campaign_archive.h"

#include <set>
#include <vector>

#include "server/jobs/watch_cursor.h"  // IsFinal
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

}  // namespace

Result<v1::CampaignArchive> ParseCampaignArchive(const std::string& json) {
  v1::CampaignArchive a;
  if (std::string err = v1::FromJson(json, &a); !err.empty())
    return Status::InvalidArgument("not a campaign archive: " + err);
  return a;
}

Result<ImportSummary> ImportCampaignArchive(Store* store, const RunnerFns& runner,
                                            const v1::CampaignArchive& a) {
  std::vector<std::string> bad;
  if (a.format_version() != kCampaignArchiveVersion) {
    bad.push_back("format_version: " + std::to_string(a.format_version()) + " is not " +
                  std::to_string(kCampaignArchiveVersion) +
                  " (the archive version this triax reads)");
  }
  const v1::Campaign& c = a.campaign();
  if (std::string p = IdProblem(c.id()); !p.empty()) bad.push_back("campaign.id: " + p);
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
      bad.push_back(at + "job.id: \"" + j.id() + "\" appears twice in the archive");
    if (j.spec().campaign_id() != c.id()) {
      bad.push_back(at + "job.spec.campaign_id: \"" + j.spec().campaign_id() +
                    "\" is not the archive's campaign \"" + c.id() + "\"");
    }
    if (j.state() < v1::JOB_STATE_QUEUED || j.state() > v1::JOB_STATE_CANCELLED ||
        !v1::JobState_IsValid(j.state())) {
      bad.push_back(at + "job.state: must be QUEUED, RUNNING, COMPLETED, FAILED or CANCELLED");
    }
    ImportedJob im;
    im.rec.id = j.id();
    im.rec.spec = j.spec();
    im.rec.created_unix_ms = j.created_unix_ms();
    if (IsFinal(j.state())) {
      if (j.state() == v1::JOB_STATE_COMPLETED && !j.has_result())
        bad.push_back(at + "job.result: a COMPLETED job must carry its result");
      if (j.num_samples() != aj.samples_size()) {
        bad.push_back(at + "job.num_samples: " + std::to_string(j.num_samples()) + " but " +
                      std::to_string(aj.samples_size()) + " samples in the archive");
      }
      for (int k = 0; k < aj.samples_size(); ++k) {
        if (aj.samples(k).seq() != k) {
          bad.push_back(at + "samples[" + std::to_string(k) + "].seq: " +
                        std::to_string(aj.samples(k).seq()) + ", expected " + std::to_string(k));
          break;
        }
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
      // It runs here: its spec must be one this daemon's runner takes.
      if (Status st = runner.validate(runner.with_defaults(j.spec())); !st.ok())
        bad.push_back(at + "job.spec: " + st.message());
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

#include "server/jobs/analysis_service.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <set>

#include "analysis/study.h"
#include "server/jobs/watch_cursor.h"

namespace triax::server {
namespace {
constexpr int32_t kJobPage = 1000;
constexpr int32_t kSamplePage = 100000;
}  // namespace

Result<v1::AnalysisReport> AnalysisService::Analyze(const v1::AnalyzeRequest& req) {
  TRIAX_RETURN_IF_ERROR(analysis::ValidateAnalyzeRequest(req));
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<analysis::StudyJob> jobs;
  std::vector<std::pair<std::string, std::string>> campaigns;
  if (!req.campaign_id().empty()) campaigns.emplace_back("campaign_id", req.campaign_id());
  for (int i = 0; i < req.more_campaign_ids_size(); ++i)
    campaigns.emplace_back("more_campaign_ids[" + std::to_string(i) + "]",
                           req.more_campaign_ids(i));
  for (const auto& [field, id] : campaigns) {
    JobFilter f;
    f.campaign_id = id;
    f.limit = kJobPage;
    const size_t before = jobs.size();
    TRIAX_RETURN_IF_ERROR(ForEachJob(store_, f, [&](const JobRecord& rec) {
      jobs.push_back({ToJobProto(rec, nullptr), {}});  // results, not progress
    }));
    if (jobs.size() == before)
      return Status::NotFound(field + ": no job carries campaign id " + id);
  }
  // Jobs by id, after the campaigns' (a job in both is taken once).
  std::set<std::string> have;
  for (const analysis::StudyJob& j : jobs) have.insert(j.job.id());
  for (int i = 0; i < req.job_ids_size(); ++i) {
    const std::string& id = req.job_ids(i);
    if (have.count(id)) continue;
    auto rec = store_->GetJob(id);
    if (!rec.ok()) {
      if (rec.status().code() == StatusCode::kNotFound)
        return Status::NotFound("job_ids[" + std::to_string(i) + "]: no job " + id);
      return rec.status();
    }
    jobs.push_back({ToJobProto(*rec, nullptr), {}});
    have.insert(id);
  }
  size_t samples = 0;
  if (analysis::NeedsCurves(req.kind())) {
    for (analysis::StudyJob& j : jobs) {
      if (j.job.state() != v1::JOB_STATE_COMPLETED) continue;
      int64_t from = 0;
      for (;;) {
        auto s = store_->GetSamples(j.job.id(), from, kSamplePage);
        if (!s.ok()) return s.status();
        if (s->empty()) break;
        from = s->back().seq() + 1;
        const bool last = static_cast<int32_t>(s->size()) < kSamplePage;
        for (v1::Sample& x : *s)
          if (x.phase() == v1::PHASE_SHEAR) j.samples.push_back(std::move(x));
        if (last) break;
      }
      samples += j.samples.size();
    }
  }
  auto report = analysis::Analyze(req, jobs);
  if (report.ok() && req.job_ids_size() > 0) {
    const std::string what = req.campaign_id().empty()
                                 ? fmt::format("{} jobs selected by id", req.job_ids_size())
                                 : fmt::format("{} more jobs selected by id", req.job_ids_size());
    report->set_title(report->title() + "; " + what);
    report->add_notes(fmt::format("{} jobs analysed, {}", jobs.size(), what));
  }
  if (report.ok() && req.more_campaign_ids_size() > 0) {
    std::string all = req.campaign_id();
    for (const auto& c : req.more_campaign_ids()) all += " + " + c;
    report->set_title(report->title() + "; campaigns " + all);
    report->add_notes("jobs of campaigns " + all + ", analysed together");
  }
  spdlog::info("analysis {} of campaign '{}': {} jobs, {} samples, {:.3f} s: {}",
               analysis::AnalysisKindName(req.kind()), req.campaign_id(), jobs.size(), samples,
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
               report.ok() ? "ok" : report.status().message());
  return report;
}

}  // namespace triax::server

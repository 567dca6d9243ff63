#include "server/jobs/job_service.h"

#include <google/protobuf/text_format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <map>
#include <set>
#include <thread>

#include "triaxial/campaign.h"

namespace triax::server {
namespace {

constexpr size_t kMaxNameChars = 200;

// "NAME #k", NAME cut (at a UTF-8 character boundary) so that the whole fits in
// kMaxNameChars bytes: a legal campaign name always gives legal job names.
std::string CampaignJobName(const std::string& name, size_t k) {
  const std::string suffix = " #" + std::to_string(k);
  std::string head = name;
  if (head.size() + suffix.size() > kMaxNameChars) {
    size_t cut = kMaxNameChars - suffix.size();
    while (cut > 0 && (static_cast<unsigned char>(head[cut]) & 0xC0) == 0x80) --cut;
    head.resize(cut);
  }
  return head + suffix;
}

std::string FormatDouble(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}
constexpr int32_t kMaxPageSize = 1000;
constexpr int32_t kDefaultPageSize = 100;
constexpr int32_t kMaxSamplesLimit = 100000;
constexpr size_t kMaxIdChars = 64;

Status CheckId(const std::string& id) {
  if (id.empty()) return Status::InvalidField("id", "must not be empty");
  if (id.size() > kMaxIdChars) return Status::InvalidField("id", "longer than 64 characters");
  return Status::Ok();
}

}  // namespace

JobService::JobService(Store* store, RunnerFns runner, ServiceOptions opt, ExecutorFactory executor)
    : store_(store),
      runner_(std::move(runner)),
      opt_(std::move(opt)),
      rng_(std::random_device{}()) {
  if (executor)
    pool_ = executor(store_, &queue_, &hub_);
  else
    pool_ = std::make_unique<WorkerPool>(store_, &queue_, &hub_, runner_, opt_.worker);
}

JobService::~JobService() { Shutdown(); }

Status JobService::Start() {
  auto jobs = store_->UnfinishedJobs();
  if (!jobs.ok()) return jobs.status();
  int resumed = 0, queued = 0, cancelled = 0, reattached = 0;
  std::map<std::string, bool> campaign_cancelled;
  std::vector<std::string> stop_after_start;  // re-attached jobs of cancelled campaigns
  for (const JobRecord& j : *jobs) {
    const bool was_running = j.state == v1::JOB_STATE_RUNNING;
    const std::string& cid = j.spec.campaign_id();
    if (!cid.empty()) {
      auto it = campaign_cancelled.find(cid);
      if (it == campaign_cancelled.end()) {
        auto c = store_->GetCampaign(cid);
        // A job whose campaign row is missing (stored before campaigns were) runs as before.
        it = campaign_cancelled.emplace(cid, c.ok() && c->cancel_requested).first;
      }
      if (it->second) {  // the campaign was cancelled before the restart: finish the cancel
        ++cancelled;
        if (was_running && pool_->Reattach(j)) {  // still running remotely: stop it there
          stop_after_start.push_back(j.id);
          continue;
        }
        FinalState fin{
            v1::JOB_STATE_CANCELLED, v1::FAILURE_REASON_UNSPECIFIED, "cancelled", {}, NowUnixMs()};
        TRIAX_RETURN_IF_ERROR(store_->FinishJob(j.id, {}, fin));
        continue;
      }
    }
    if (was_running && pool_->Reattach(j)) {  // still running remotely (Slurm)
      ++reattached;
      continue;
    }
    queue_.Push(j.id, j.spec.priority(), j.order, was_running);
    (was_running ? resumed : queued)++;
  }
  if (resumed + queued + cancelled + reattached > 0)
    spdlog::info(
        "recovery: {} running job(s) to resume, {} queued job(s) re-queued, {} re-attached, {} "
        "job(s) of cancelled campaigns cancelled",
        resumed, queued, reattached, cancelled);
  pool_->Start();
  for (const std::string& id : stop_after_start) (void)pool_->Cancel(id);
  accepting_ = true;
  return Status::Ok();
}

void JobService::Shutdown() {
  accepting_ = false;
  queue_.Close();
  pool_->Stop();
}

std::string JobService::NewId(char prefix) {
  std::lock_guard lock(mu_);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%c-%012llx", prefix,
                static_cast<unsigned long long>(rng_() & 0xffffffffffffULL));
  return buf;
}

Result<std::string> JobService::Submit(const v1::JobSpec& in) {
  if (!accepting_) return Status::Unavailable("the daemon is shutting down");
  auto spec = Resolve(in, "");
  if (!spec.ok()) return spec.status();
  if (static_cast<int64_t>(queue_.Size()) >= opt_.max_queue) {
    return Status::ResourceExhausted("the queue is full (" + std::to_string(opt_.max_queue) +
                                     " jobs waiting); try again later");
  }
  return Enqueue(*spec);
}

Result<v1::SubmitCampaignResponse> JobService::SubmitCampaign(
    const v1::SubmitCampaignRequest& req) {
  if (!accepting_) return Status::Unavailable("the daemon is shutting down");
  if (req.name().size() > kMaxNameChars)
    return Status::InvalidField(
        "name", std::to_string(req.name().size()) + " characters is outside [0, 200]");
  if (req.has_scale() && !(req.scale() > 0.0 && req.scale() <= 1.0))
    return Status::InvalidField("scale", FormatDouble(req.scale()) + " is outside (0, 1]");
  if (!v1::SweepMode_IsValid(req.mode()))
    return Status::InvalidField("mode",
                                std::to_string(static_cast<int>(req.mode())) +
                                    " is not a sweep mode (1 cross product, 2 one at a time)");
  if (!req.base().campaign_id().empty())
    return Status::InvalidField("base.campaign_id", "must be empty (set by the daemon)");
  {
    // A map, not a pairwise loop: a 4 MB request of axes is refused in O(n log n).
    std::map<std::string, int> seen;
    for (int i = 0; i < req.axes_size(); ++i) {
      auto [it, fresh] = seen.emplace(req.axes(i).field(), i);
      if (!fresh)
        return Status::InvalidArgument("axes[" + std::to_string(i) +
                                       "].field: " + req.axes(i).field() + " is already axes[" +
                                       std::to_string(it->second) + "]");
    }
  }
  v1::JobSpec base = req.base();
  std::vector<protocol::SweepAxis> axes;
  protocol::SweepMode mode = req.mode() == v1::SWEEP_MODE_ONE_AT_A_TIME
                                 ? protocol::SweepMode::kOneAtATime
                                 : protocol::SweepMode::kCrossProduct;
  std::string description;
  std::string preset_text;  // an overridden preset's own description, said after the count
  bool count_in_description = req.preset().empty();
  if (!req.preset().empty()) {
    auto p = protocol::MakePreset(req.preset(), req.has_scale() ? req.scale() : 1.0);
    if (!p.ok()) return p.status();
    base = p->base;
    base.MergeFrom(req.base());  // the request's overrides win
    axes = p->axes;
    mode = p->mode;
    description = p->description;
    std::vector<std::string> changed;
    std::map<std::string, size_t> preset_axis;  // the preset's own axes (a few)
    for (size_t i = 0; i < axes.size(); ++i) preset_axis.emplace(axes[i].field, i);
    for (const v1::SweepAxis& a : req.axes()) {
      protocol::SweepAxis x{a.field(), {a.values().begin(), a.values().end()}};
      if (auto it = preset_axis.find(x.field); it != preset_axis.end())
        axes[it->second] = std::move(x);
      else
        axes.push_back(std::move(x));
      changed.push_back(a.field());
    }
    // Overridden, the preset's own description (its N, its axes, its job count) no longer
    // holds: say what runs, then what the preset was.
    if (req.base().ByteSizeLong() > 0 || !changed.empty()) {
      std::string now = "preset " + req.preset() + " changed:";
      if (req.base().ByteSizeLong() > 0) {
        std::string text;
        google::protobuf::TextFormat::Printer printer;
        printer.SetSingleLineMode(true);
        printer.PrintToString(req.base(), &text);
        while (!text.empty() && text.back() == ' ') text.pop_back();
        now += " base {" + text + "}";
      }
      const std::set<std::string> changed_set(changed.begin(), changed.end());
      for (size_t i = 0; i < axes.size(); ++i) {
        const protocol::SweepAxis& x = axes[i];
        now += (i == 0 && req.base().ByteSizeLong() == 0 ? " " : "; ") + x.field + " =";
        for (size_t k = 0; k < x.values.size(); ++k)
          now += (k ? ", " : " ") + FormatDouble(x.values[k]);
        if (changed_set.count(x.field)) now += " (axis overridden)";
      }
      preset_text = description;
      description = now;
    }
    count_in_description = req.base().ByteSizeLong() > 0 || !changed.empty();
  } else {
    if (req.axes().empty()) return Status::InvalidField("axes", "none given and no preset");
    for (const v1::SweepAxis& a : req.axes())
      axes.push_back({a.field(), {a.values().begin(), a.values().end()}});
    description = std::to_string(axes.size()) + " axes";
  }
  // ExpandCampaign fills every default (numerics.threads = 1 among them): the daemon's
  // --threads-per-job must be in the base before, as Resolve does for a single job.
  if (!base.numerics().has_threads()) base.mutable_numerics()->set_threads(opt_.threads_per_job);
  auto jobs = protocol::ExpandCampaign(base, axes, mode, static_cast<size_t>(opt_.max_queue));
  if (!jobs.ok()) return jobs.status();
  // Validate every job before storing any.
  std::vector<v1::JobSpec> resolved;
  std::string id = NewId('c');
  for (size_t k = 0; k < jobs->size(); ++k) {
    v1::JobSpec j = (*jobs)[k];
    j.set_name(CampaignJobName(req.name().empty() ? std::string("campaign") : req.name(), k));
    auto r = Resolve(j, id);
    if (!r.ok()) return r.status().WithContext("job " + std::to_string(k));
    resolved.push_back(std::move(*r));
  }
  if (static_cast<int64_t>(queue_.Size() + resolved.size()) > opt_.max_queue)
    return Status::ResourceExhausted("the queue cannot take " + std::to_string(resolved.size()) +
                                     " more jobs (limit " + std::to_string(opt_.max_queue) + ")");
  if (count_in_description) description += ", " + std::to_string(resolved.size()) + " jobs";
  if (!preset_text.empty()) description += " (the preset as defined: " + preset_text + ")";

  // The campaign and all its jobs in one transaction: a crash stores all of it or none.
  CampaignRecord camp;
  camp.name = req.name().empty() ? (req.preset().empty() ? "campaign" : req.preset()) : req.name();
  camp.description = description;
  camp.request = req;
  camp.created_unix_ms = NowUnixMs();
  std::vector<JobRecord> recs(resolved.size());
  Status st;
  for (int attempt = 0; attempt < 3; ++attempt) {  // retried only on an id collision
    if (attempt > 0) id = NewId('c');
    camp.id = id;
    for (size_t k = 0; k < resolved.size(); ++k) {
      recs[k].id = NewId();
      recs[k].state = v1::JOB_STATE_QUEUED;
      recs[k].spec = resolved[k];
      recs[k].spec.set_campaign_id(id);
      recs[k].created_unix_ms = camp.created_unix_ms;
    }
    st = store_->CreateCampaign(&camp, &recs);
    if (st.code() != StatusCode::kAlreadyExists) break;
  }
  if (!st.ok()) return st;
  v1::SubmitCampaignResponse resp;
  resp.set_id(id);
  resp.set_description(description);
  for (const JobRecord& r : recs) {
    queue_.Push(r.id, r.spec.priority(), r.order);
    resp.add_job_ids(r.id);
  }
  spdlog::info("campaign {}: {} jobs queued ({})", id, recs.size(), description);
  return resp;
}

Result<v1::Campaign> JobService::GetCampaign(const std::string& id) {
  TRIAX_RETURN_IF_ERROR(CheckId(id));
  return LoadCampaign(store_, id, NowUnixMs());
}

Result<v1::ListCampaignsResponse> JobService::ListCampaigns(const v1::ListCampaignsRequest& req) {
  if (req.page_size() < 0 || req.page_size() > kMaxPageSize)
    return Status::InvalidField("page_size",
                                std::to_string(req.page_size()) + " is outside [0, 1000]");
  const int32_t page = req.page_size() == 0 ? kDefaultPageSize : req.page_size();
  int64_t after = 0;
  if (!req.page_token().empty()) {
    const std::string& t = req.page_token();
    auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), after);
    if (ec != std::errc() || p != t.data() + t.size() || after < 0)
      return Status::InvalidField("page_token", "not a token from a previous ListCampaigns");
  }
  auto recs = store_->ListCampaigns(after, page + 1);
  if (!recs.ok()) return recs.status();
  v1::ListCampaignsResponse resp;
  const int64_t now = NowUnixMs();
  for (int32_t i = 0; i < static_cast<int32_t>(recs->size()) && i < page; ++i) {
    auto c = LoadCampaign(store_, (*recs)[i].id, now);
    if (!c.ok()) return c.status();
    *resp.add_campaigns() = std::move(*c);
  }
  if (static_cast<int32_t>(recs->size()) > page)
    resp.set_next_page_token(std::to_string((*recs)[page - 1].order));
  return resp;
}

Result<v1::Campaign> JobService::CancelCampaign(const std::string& id, int wait_ms) {
  TRIAX_RETURN_IF_ERROR(CheckId(id));
  auto before = LoadCampaign(store_, id, NowUnixMs());
  if (!before.ok()) return before.status();
  if (CampaignEnded(*before))
    return Status::FailedPrecondition("campaign " + id + ": every job has already ended");
  TRIAX_RETURN_IF_ERROR(store_->MarkCampaignCancelled(id));
  JobFilter f;
  f.campaign_id = id;
  std::vector<std::string> unfinished;
  TRIAX_RETURN_IF_ERROR(ForEachJob(store_, f, [&](const JobRecord& j) {
    if (!IsFinal(j.state)) unfinished.push_back(j.id);
  }));
  int queued = 0;
  for (const std::string& j : unfinished) {
    auto r = CancelUnfinished(j);
    if (!r.ok()) return r.status();
    queued += *r ? 1 : 0;
  }
  spdlog::info("campaign {}: cancelled ({} queued job(s) cancelled, {} running asked to stop)", id,
               queued, unfinished.size() - queued);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(wait_ms);
  for (;;) {
    auto c = LoadCampaign(store_, id, NowUnixMs());
    if (!c.ok()) return c.status();
    if (CampaignEnded(*c) || std::chrono::steady_clock::now() >= deadline) return c;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

Result<std::unique_ptr<CampaignCursor>> JobService::WatchCampaign(
    const v1::WatchCampaignRequest& req, std::function<void()> notify) {
  TRIAX_RETURN_IF_ERROR(CheckId(req.id()));
  auto rec = store_->GetCampaign(req.id());
  if (!rec.ok()) return rec.status();
  return std::make_unique<CampaignCursor>(store_, &hub_, req.id(), opt_.watcher_buffer,
                                          std::move(notify));
}

Result<bool> JobService::CancelUnfinished(const std::string& id) {
  if (queue_.Remove(id)) {
    FinalState fin{
        v1::JOB_STATE_CANCELLED, v1::FAILURE_REASON_UNSPECIFIED, "cancelled", {}, NowUnixMs()};
    if (Status st = store_->FinishJob(id, {}, fin); !st.ok()) {
      // Not cancelled (a full disk): back in the queue as it was, not dropped.
      if (auto rec = store_->GetJob(id); rec.ok() && !IsFinal(rec->state))
        queue_.Push(id, rec->spec.priority(), rec->order);
      return st;
    }
    hub_.PublishState(id);
    spdlog::info("job {}: cancelled while queued", id);
    return true;
  }
  (void)pool_->Cancel(id);
  return false;
}

Result<v1::JobSpec> JobService::Resolve(const v1::JobSpec& in, const std::string& campaign_id) {
  return ResolveJobSpec(runner_, JobBounds{opt_.threads_per_job, opt_.max_clumps}, in, campaign_id);
}

Result<std::string> JobService::Enqueue(const v1::JobSpec& spec) {
  JobRecord rec;
  rec.state = v1::JOB_STATE_QUEUED;
  rec.spec = spec;
  rec.created_unix_ms = NowUnixMs();
  Status st;
  for (int attempt = 0; attempt < 3; ++attempt) {
    rec.id = NewId();
    st = store_->CreateJob(&rec);
    if (st.code() != StatusCode::kAlreadyExists) break;
  }
  if (!st.ok()) return st;
  queue_.Push(rec.id, spec.priority(), rec.order);
  spdlog::info("job {}: queued (N={}, P_c={} Pa, priority {})", rec.id, spec.num_clumps(),
               spec.confining_pressure_pa(), spec.priority());
  return rec.id;
}

Result<v1::Job> JobService::Get(const std::string& id) {
  TRIAX_RETURN_IF_ERROR(CheckId(id));
  auto rec = store_->GetJob(id);
  if (!rec.ok()) return rec.status();
  return ToJobProto(*rec, store_);
}

Result<v1::ListJobsResponse> JobService::List(const v1::ListJobsRequest& req) {
  if (req.page_size() < 0 || req.page_size() > kMaxPageSize)
    return Status::InvalidField("page_size",
                                std::to_string(req.page_size()) + " is outside [0, 1000]");
  if (!v1::JobState_IsValid(req.state()))
    return Status::InvalidField("state", std::to_string(req.state()) + " is not a JobState");
  JobFilter f;
  f.state = req.state();
  f.campaign_id = req.campaign_id();
  const int32_t page = req.page_size() == 0 ? kDefaultPageSize : req.page_size();
  f.limit = page + 1;
  if (!req.page_token().empty()) {
    const std::string& t = req.page_token();
    int64_t v = -1;
    auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
    if (ec != std::errc() || p != t.data() + t.size() || v < 0)
      return Status::InvalidField("page_token", "not a token from a previous ListJobs");
    f.after_order = v;
  }
  auto jobs = store_->ListJobs(f);
  if (!jobs.ok()) return jobs.status();
  v1::ListJobsResponse resp;
  for (int32_t i = 0; i < static_cast<int32_t>(jobs->size()) && i < page; ++i)
    *resp.add_jobs() = ToJobProto((*jobs)[i], store_);
  if (static_cast<int32_t>(jobs->size()) > page)
    resp.set_next_page_token(std::to_string((*jobs)[page - 1].order));
  return resp;
}

Result<v1::Job> JobService::Cancel(const std::string& id, int wait_ms) {
  TRIAX_RETURN_IF_ERROR(CheckId(id));
  auto rec = store_->GetJob(id);
  if (!rec.ok()) return rec.status();
  if (IsFinal(rec->state)) {
    return Status::FailedPrecondition("job " + id + " has already ended (" +
                                      v1::JobState_Name(rec->state).substr(10) + ")");
  }
  auto was_queued = CancelUnfinished(id);
  if (!was_queued.ok()) return was_queued.status();
  if (!*was_queued && wait_ms > 0) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(wait_ms);
    while (std::chrono::steady_clock::now() < deadline) {
      auto r = store_->GetJob(id);
      if (!r.ok()) return r.status();
      if (IsFinal(r->state)) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  return Get(id);
}

Result<v1::GetSamplesResponse> JobService::GetSamples(const v1::GetSamplesRequest& req) {
  TRIAX_RETURN_IF_ERROR(CheckId(req.id()));
  if (req.from_seq() < 0)
    return Status::InvalidField("from_seq", std::to_string(req.from_seq()) + " is negative");
  if (req.limit() < 0 || req.limit() > kMaxSamplesLimit)
    return Status::InvalidField("limit", std::to_string(req.limit()) + " is outside [0, 100000]");
  auto s = store_->GetSamples(req.id(), req.from_seq(),
                              req.limit() == 0 ? kMaxSamplesLimit : req.limit());
  if (!s.ok()) return s.status();
  v1::GetSamplesResponse resp;
  for (auto& x : *s) *resp.add_samples() = std::move(x);
  return resp;
}

Result<v1::ListSnapshotsResponse> JobService::ListSnapshots(const v1::ListSnapshotsRequest& req) {
  TRIAX_RETURN_IF_ERROR(CheckId(req.id()));
  auto s = store_->ListSnapshots(req.id());
  if (!s.ok()) return s.status();
  v1::ListSnapshotsResponse resp;
  for (auto& x : *s) *resp.add_snapshots() = std::move(x);
  return resp;
}

Result<v1::ParticleSnapshot> JobService::GetSnapshot(const v1::GetSnapshotRequest& req) {
  TRIAX_RETURN_IF_ERROR(CheckId(req.id()));
  return store_->GetSnapshot(req.id(), req.seq());
}

Result<std::unique_ptr<WatchCursor>> JobService::Watch(const v1::WatchJobRequest& req,
                                                       std::function<void()> notify) {
  TRIAX_RETURN_IF_ERROR(CheckId(req.id()));
  if (req.from_seq() < 0)
    return Status::InvalidField("from_seq", std::to_string(req.from_seq()) + " is negative");
  auto rec = store_->GetJob(req.id());
  if (!rec.ok()) return rec.status();
  return std::make_unique<WatchCursor>(store_, &hub_, req.id(), req.from_seq(), opt_.watcher_buffer,
                                       std::move(notify));
}

v1::ServerInfo JobService::Info() {
  v1::ServerInfo info;
  info.set_version(opt_.version);
  info.set_workers(pool_->NumWorkers());
  info.set_threads_per_job(opt_.threads_per_job);
  info.set_queued(static_cast<int32_t>(queue_.Size()));
  info.set_running(pool_->NumRunning());
  info.set_database(opt_.database_name);
  return info;
}

}  // namespace triax::server

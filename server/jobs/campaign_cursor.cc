#include "server/jobs/campaign_cursor.h"

#include <algorithm>

#include "server/jobs/watch_cursor.h"
#include "server/jobs/worker_pool.h"

namespace triax::server {

Result<v1::Campaign> LoadCampaign(Store* store, const std::string& id, int64_t now_unix_ms) {
  auto rec = store->GetCampaign(id);
  if (!rec.ok()) return rec.status();
  auto counts = store->CountCampaignJobs(id);
  if (!counts.ok()) return counts.status();
  v1::Campaign c;
  c.set_id(rec->id);
  c.set_name(rec->name);
  c.set_description(rec->description);
  *c.mutable_request() = rec->request;
  c.set_created_unix_ms(rec->created_unix_ms);
  const auto& n = counts->by_state;
  c.set_queued(n[v1::JOB_STATE_QUEUED]);
  c.set_running(n[v1::JOB_STATE_RUNNING]);
  c.set_completed(n[v1::JOB_STATE_COMPLETED]);
  c.set_failed(n[v1::JOB_STATE_FAILED]);
  c.set_cancelled(n[v1::JOB_STATE_CANCELLED]);
  const int32_t total = c.queued() + c.running() + c.completed() + c.failed() + c.cancelled();
  c.set_total(total);
  c.set_started_unix_ms(counts->first_started_unix_ms);
  const int32_t ended = c.completed() + c.failed() + c.cancelled();
  double work = ended;
  // One pass over the campaign's jobs: the running jobs' own progress (progress.h), and the
  // seconds its jobs have run with the work they did, for the ETA. The ETA is the campaign's
  // own pace times the work left, over the jobs it runs at once (one when none runs now);
  // not the time since its first start, which makes a campaign queued behind others look
  // slow (a 21-minute campaign once showed 13.9 h).
  double run_s = 0.0, run_work = 0.0;
  if (ended < total) {
    JobFilter f;
    f.campaign_id = id;
    Status fold;
    TRIAX_RETURN_IF_ERROR(ForEachJob(store, f, [&](const JobRecord& j) {
      if (j.state == v1::JOB_STATE_RUNNING) {
        auto est = FoldProgress(store, j);
        if (!est.ok()) {
          if (fold.ok()) fold = est.status();
          return;
        }
        work += est->progress();
        if (j.started_unix_ms > 0) {
          run_s += std::max<int64_t>(0, now_unix_ms - j.started_unix_ms) / 1000.0;
          run_work += est->progress();
        }
      } else if ((j.state == v1::JOB_STATE_COMPLETED || j.state == v1::JOB_STATE_FAILED) &&
                 j.started_unix_ms > 0) {
        run_s += std::max<int64_t>(0, j.finished_unix_ms - j.started_unix_ms) / 1000.0;
        run_work += 1.0;
      }
    }));
    TRIAX_RETURN_IF_ERROR(fold);
  }
  const bool all_ended = ended == total;
  c.set_progress(total > 0 ? std::clamp(work / total, 0.0, 1.0) : 1.0);
  if (all_ended) {
    c.set_eta_s(0);
    c.set_finished_unix_ms(counts->last_finished_unix_ms);
  } else if (run_work >= 0.05 && run_s > 0.0) {
    const double left = total * (1.0 - c.progress());
    c.set_eta_s(left * (run_s / run_work) / std::max(1, c.running()));
  } else {
    c.set_eta_s(-1);
  }
  c.set_state(rec->cancel_requested ? v1::CAMPAIGN_STATE_CANCELLED
              : all_ended           ? v1::CAMPAIGN_STATE_DONE
                                    : v1::CAMPAIGN_STATE_ACTIVE);
  return c;
}

bool CampaignEnded(const v1::Campaign& c) { return c.queued() == 0 && c.running() == 0; }

CampaignCursor::CampaignCursor(Store* store, ProgressHub* hub, std::string id, size_t capacity,
                               std::function<void()> notify)
    : store_(store), hub_(hub), id_(std::move(id)) {
  // Subscribed before the first load: no change after it can be missed.
  sub_ = hub_->Subscribe(ProgressHub::kAllJobs, capacity, std::move(notify));
}

CampaignCursor::~CampaignCursor() { Close(); }

void CampaignCursor::Close() {
  if (sub_) {
    hub_->Unsubscribe(sub_);
    sub_.reset();
  }
}

Result<CampaignCursor::Kind> CampaignCursor::Next(v1::CampaignEvent* ev) {
  if (done_) return Kind::kEnd;
  if (!started_) {
    auto c = LoadCampaign(store_, id_, NowUnixMs());
    if (!c.ok()) return c.status();
    started_ = true;
    *ev->mutable_campaign() = std::move(*c);
    done_ = CampaignEnded(ev->campaign());
    return Kind::kEvent;
  }
  bool overflowed = false;
  if (sub_) {
    Subscription::Drained d = sub_->Drain();
    overflowed = d.overflowed;
    // A job changed twice before it was reported is reported once (its state is read then).
    for (std::string& j : d.changed_jobs)
      if (std::find(pending_.begin(), pending_.end(), j) == pending_.end())
        pending_.push_back(std::move(j));
  }
  while (!pending_.empty()) {
    const std::string job_id = std::move(pending_.front());
    pending_.pop_front();
    auto rec = store_->GetJob(job_id);
    if (!rec.ok() || rec->spec.campaign_id() != id_) continue;  // another campaign's job
    auto c = LoadCampaign(store_, id_, NowUnixMs());
    if (!c.ok()) return c.status();
    *ev->mutable_job() = ToJobProto(*rec, store_);
    *ev->mutable_campaign() = std::move(*c);
    // Ended: the jobs whose change is still pending are reported too (the campaign ended
    // in the meantime; a slow reader lost the last jobs' ends when they were dropped here).
    done_ = CampaignEnded(ev->campaign()) && pending_.empty();
    return Kind::kEvent;
  }
  if (overflowed) {  // changes were dropped: report the campaign as it is now
    auto c = LoadCampaign(store_, id_, NowUnixMs());
    if (!c.ok()) return c.status();
    *ev->mutable_campaign() = std::move(*c);
    done_ = CampaignEnded(ev->campaign());
    return Kind::kEvent;
  }
  return Kind::kWait;
}

}  // namespace triax::server

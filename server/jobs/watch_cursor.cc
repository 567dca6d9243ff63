#include "server/jobs/watch_cursor.h"

#include <spdlog/spdlog.h>

#include <algorithm>

namespace triax::server {

namespace {
constexpr int32_t kPage = 512;
constexpr int32_t kFoldPage = 4096;
}  // namespace

bool IsFinal(v1::JobState s) {
  return s == v1::JOB_STATE_COMPLETED || s == v1::JOB_STATE_FAILED || s == v1::JOB_STATE_CANCELLED;
}

Result<protocol::ProgressEstimator> FoldProgress(Store* store, const JobRecord& rec) {
  protocol::ProgressEstimator est(rec.spec);
  for (int64_t from = 0; from < rec.num_samples;) {
    auto page = store->GetSamples(rec.id, from, kFoldPage);
    if (!page.ok()) return page.status();
    if (page->empty()) break;
    est.AddAll(*page);
    from = page->back().seq() + 1;
  }
  return est;
}

v1::Job ToJobProto(const JobRecord& r, Store* store) {
  v1::Job j;
  j.set_id(r.id);
  j.set_state(r.state);
  *j.mutable_spec() = r.spec;
  if (r.result) *j.mutable_result() = *r.result;
  j.set_failure_reason(r.failure_reason);
  j.set_error(r.error);
  j.set_created_unix_ms(r.created_unix_ms);
  j.set_started_unix_ms(r.started_unix_ms);
  j.set_finished_unix_ms(r.finished_unix_ms);
  if (r.last_sample) *j.mutable_last_sample() = *r.last_sample;
  j.set_num_samples(r.num_samples);
  double progress = 0;
  double eta = -1;
  if (r.state == v1::JOB_STATE_COMPLETED) {
    progress = 1;
    eta = 0;
  } else if (store && r.num_samples > 0 && r.state != v1::JOB_STATE_QUEUED) {
    auto est = FoldProgress(store, r);
    if (est.ok()) {
      progress = est->progress();
      if (r.state == v1::JOB_STATE_RUNNING) eta = est->eta_s();
    } else {
      spdlog::warn("job {}: progress not estimated: {}", r.id, est.status().ToString());
    }
  }
  j.set_progress(progress);
  j.set_eta_s(eta);
  return j;
}

WatchCursor::WatchCursor(Store* store, ProgressHub* hub, std::string id, int64_t from_seq,
                         size_t capacity, std::function<void()> notify)
    : store_(store), hub_(hub), id_(std::move(id)), next_seq_(from_seq) {
  sub_ = hub_->Subscribe(id_, capacity, std::move(notify));
}

WatchCursor::~WatchCursor() { Close(); }

void WatchCursor::Close() {
  if (sub_) {
    hub_->Unsubscribe(sub_);
    sub_.reset();
  }
}

Result<v1::Job> WatchCursor::LoadJob() {
  auto rec = store_->GetJob(id_);
  if (!rec.ok()) return rec.status();
  return ToJobProto(*rec, store_);
}

Status WatchCursor::CatchUp(bool until_empty) {
  do {
    auto page = store_->GetSamples(id_, next_seq_, kPage);
    if (!page.ok()) return page.status();
    for (auto& s : *page) {
      if (s.seq() != next_seq_) break;  // cannot happen: the store has no gaps
      buffer_.push_back(std::move(s));
      ++next_seq_;
    }
    need_catchup_ = static_cast<int32_t>(page->size()) == kPage;
  } while (until_empty && need_catchup_);
  return Status::Ok();
}

Result<WatchCursor::Kind> WatchCursor::Next(v1::WatchEvent* ev) {
  if (done_) return Kind::kEnd;
  if (!started_) {
    // Subscribed before this read: any later change is flagged in the subscription.
    auto job = LoadJob();
    if (!job.ok()) return job.status();
    started_ = true;
    last_state_ = job->state();
    if (IsFinal(last_state_)) final_job_ = *job;
    *ev->mutable_job() = std::move(*job);
    return Kind::kEvent;
  }
  if (buffer_.empty() && !final_job_ && sub_) {
    Subscription::Drained d = sub_->Drain();
    if (d.overflowed) need_catchup_ = true;
    state_dirty_ = state_dirty_ || d.state_changed;
    if (!need_catchup_) {
      for (auto& s : d.samples) {
        if (s.seq() < next_seq_) continue;  // already sent (from the store)
        if (s.seq() > next_seq_) {          // a hole: fill it from the store
          need_catchup_ = true;
          break;
        }
        buffer_.push_back(std::move(s));
        ++next_seq_;
      }
    }
    if (need_catchup_) TRIAX_RETURN_IF_ERROR(CatchUp(false));
    if (buffer_.empty() && state_dirty_) {
      state_dirty_ = false;
      auto job = LoadJob();
      if (!job.ok()) return job.status();
      if (IsFinal(job->state())) {
        final_job_ = *job;  // its samples were committed with it: take them all first
        TRIAX_RETURN_IF_ERROR(CatchUp(true));
      } else if (job->state() != last_state_) {
        last_state_ = job->state();
        *ev->mutable_job() = std::move(*job);
        return Kind::kEvent;
      }
    }
  } else if (buffer_.empty() && final_job_ && need_catchup_) {
    TRIAX_RETURN_IF_ERROR(CatchUp(true));
  }
  if (!buffer_.empty()) {
    *ev->mutable_sample() = std::move(buffer_.front());
    buffer_.pop_front();
    return Kind::kEvent;
  }
  if (final_job_) {
    if (need_catchup_) TRIAX_RETURN_IF_ERROR(CatchUp(true));
    if (!buffer_.empty()) {
      *ev->mutable_sample() = std::move(buffer_.front());
      buffer_.pop_front();
      return Kind::kEvent;
    }
    *ev->mutable_job() = std::move(*final_job_);
    final_job_.reset();
    done_ = true;
    Close();
    return Kind::kEvent;
  }
  return Kind::kWait;
}

}  // namespace triax::server

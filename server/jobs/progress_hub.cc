#include "server/jobs/progress_hub.h"

namespace triax::server {

Subscription::Drained Subscription::Drain() {
  std::lock_guard lock(mu_);
  Drained d;
  d.samples.assign(samples_.begin(), samples_.end());
  samples_.clear();
  d.overflowed = overflowed_;
  d.state_changed = state_changed_;
  d.changed_jobs.swap(changed_jobs_);
  overflowed_ = state_changed_ = false;
  return d;
}

std::shared_ptr<Subscription> ProgressHub::Subscribe(const std::string& job_id, size_t capacity,
                                                     std::function<void()> notify) {
  auto sub = std::make_shared<Subscription>();
  sub->job_id_ = job_id;
  sub->capacity_ = capacity;
  sub->notify_ = std::move(notify);
  std::lock_guard lock(mu_);
  subs_.emplace(job_id, sub);
  return sub;
}

void ProgressHub::Unsubscribe(const std::shared_ptr<Subscription>& sub) {
  std::lock_guard lock(mu_);
  auto [b, e] = subs_.equal_range(sub->job_id_);
  for (auto it = b; it != e; ++it) {
    if (it->second == sub) {
      subs_.erase(it);
      return;
    }
  }
}

void ProgressHub::PublishSamples(const std::string& job_id, std::span<const v1::Sample> samples) {
  if (samples.empty()) return;
  std::lock_guard lock(mu_);
  auto [b, e] = subs_.equal_range(job_id);
  for (auto it = b; it != e; ++it) {
    Subscription& s = *it->second;
    {
      std::lock_guard sl(s.mu_);
      for (const v1::Sample& x : samples) {
        if (s.samples_.size() >= s.capacity_) {
          s.overflowed_ = true;
          break;
        }
        s.samples_.push_back(x);
      }
    }
    if (s.notify_) s.notify_();
  }
}

void ProgressHub::PublishState(const std::string& job_id) {
  std::lock_guard lock(mu_);
  for (const std::string& key : {job_id, std::string(kAllJobs)}) {
    auto [b, e] = subs_.equal_range(key);
    for (auto it = b; it != e; ++it) {
      Subscription& s = *it->second;
      {
        std::lock_guard sl(s.mu_);
        s.state_changed_ = true;
        if (key == kAllJobs) {
          if (s.changed_jobs_.size() < s.capacity_)
            s.changed_jobs_.push_back(job_id);
          else
            s.overflowed_ = true;  // the watcher reloads its campaign instead
        }
      }
      if (s.notify_) s.notify_();
    }
  }
}

size_t ProgressHub::NumSubscribers() const {
  std::lock_guard lock(mu_);
  return subs_.size();
}

}  // namespace triax::server

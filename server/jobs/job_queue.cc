#include "server/jobs/job_queue.h"

namespace triax::server {

void JobQueue::Push(const std::string& id, int32_t priority, int64_t order, bool resumed) {
  {
    std::lock_guard lock(mu_);
    items_.emplace(resumed ? 0 : 1, -static_cast<int64_t>(priority), order, id);
  }
  cv_.notify_one();
}

std::optional<std::string> JobQueue::Pop(std::stop_token stop) {
  std::unique_lock lock(mu_);
  cv_.wait(lock, stop, [&] { return closed_ || !items_.empty(); });
  if (closed_ || items_.empty() || stop.stop_requested()) return std::nullopt;
  std::string id = std::get<3>(*items_.begin());
  items_.erase(items_.begin());
  return id;
}

bool JobQueue::Remove(const std::string& id) {
  std::lock_guard lock(mu_);
  for (auto it = items_.begin(); it != items_.end(); ++it) {
    if (std::get<3>(*it) == id) {
      items_.erase(it);
      return true;
    }
  }
  return false;
}

size_t JobQueue::Size() const {
  std::lock_guard lock(mu_);
  return items_.size();
}

void JobQueue::Close() {
  {
    std::lock_guard lock(mu_);
    closed_ = true;
  }
  cv_.notify_all();
}

}  // namespace triax::server

// JobQueue: the ids of jobs waiting for a worker, ordered by (resumed first, priority
// descending, submission order ascending): FIFO within a priority.
//
// Thread safety: all methods lock mu_; Pop blocks until a job, Close() or the stop token.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>
#include <set>
#include <stop_token>
#include <string>
#include <tuple>

namespace triax::server {

class JobQueue {
 public:
  // Adds a job. `resumed` jobs (running when the daemon stopped) go before all others.
  void Push(const std::string& id, int32_t priority, int64_t order, bool resumed = false);
  // Blocks for the next job; nullopt once closed or when `stop` is requested.
  std::optional<std::string> Pop(std::stop_token stop);
  // Removes a waiting job; false when it is not in the queue.
  bool Remove(const std::string& id);
  size_t Size() const;
  // Wakes every Pop and makes later ones return nullopt.
  void Close();

 private:
  using Key = std::tuple<int, int64_t, int64_t, std::string>;  // (!resumed, -priority, order, id)
  mutable std::mutex mu_;
  std::condition_variable_any cv_;
  std::set<Key> items_;  // GUARDED_BY(mu_)
  bool closed_ = false;  // GUARDED_BY(mu_)
};

}  // namespace triax::server

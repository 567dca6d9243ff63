// ProgressHub: fan-out of a job's committed samples and state changes to its watchers.
//
// Each subscriber has a bounded queue. Publishing never blocks and never waits for a
// watcher: when a queue is full the new samples are dropped and the subscriber is flagged
// `overflowed`, so it catches up from the store (everything published was committed first).
// Publishers call `notify` (under the hub's lock: it must be cheap and must not call back
// into the hub) after adding to a subscriber's queue.
//
// Thread safety: all methods lock mu_ (the hub) and then the subscriber's own mutex; after
// Unsubscribe returns, that subscriber's notify is never called again.
#pragma once

#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <vector>

#include "triax/v1/triax.pb.h"

namespace triax::server {

class Subscription {
 public:
  struct Drained {
    std::vector<v1::Sample> samples;
    bool overflowed = false;
    bool state_changed = false;
    std::vector<std::string> changed_jobs;  // kAllJobs subscriptions: whose state changed
  };
  // Takes everything queued so far and clears the flags.
  Drained Drain();

 private:
  friend class ProgressHub;
  std::string job_id_;
  size_t capacity_ = 0;
  std::function<void()> notify_;
  std::mutex mu_;
  std::deque<v1::Sample> samples_;         // GUARDED_BY(mu_)
  bool overflowed_ = false;                // GUARDED_BY(mu_)
  bool state_changed_ = false;             // GUARDED_BY(mu_)
  std::vector<std::string> changed_jobs_;  // GUARDED_BY(mu_)
};

class ProgressHub {
 public:
  // A subscription to kAllJobs gets the state changes of every job (and no samples): the
  // campaign watchers' feed.
  static constexpr const char* kAllJobs = "*";
  std::shared_ptr<Subscription> Subscribe(const std::string& job_id, size_t capacity,
                                          std::function<void()> notify);
  void Unsubscribe(const std::shared_ptr<Subscription>& sub);
  // REQUIRES: the samples are committed to the store.
  void PublishSamples(const std::string& job_id, std::span<const v1::Sample> samples);
  // REQUIRES: the new state is committed to the store.
  void PublishState(const std::string& job_id);
  size_t NumSubscribers() const;

 private:
  mutable std::mutex mu_;
  std::multimap<std::string, std::shared_ptr<Subscription>> subs_;  // GUARDED_BY(mu_)
};

}  // namespace triax::server

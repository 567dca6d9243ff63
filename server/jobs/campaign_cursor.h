// Campaigns as the API sees them: a stored CampaignRecord plus its jobs counted by state,
// progress and ETA (LoadCampaign), and CampaignCursor, one watcher's position in a
// campaign's event sequence (the campaign first, then one event per state change of any of
// its jobs, a job changed twice before it was reported once, with its state then; ending
// when every job has ended and every change seen has been reported).
//
// Progress: ended jobs count 1, running ones their whole-test fraction by the one estimate
// (protocol::ProgressEstimator::progress over their stored samples), queued ones 0, over
// the number of jobs. ETA: the time since the first job started times
// (1 - progress) / progress; it assumes the remaining work runs at the rate seen so far (so it
// already counts the workers in parallel), and is unknown (< 0) below 1 % progress.
//
// Thread safety: LoadCampaign may be called from any thread. A cursor's Next() and Close()
// must not run concurrently (the caller serialises them); the hub calls `notify` from any
// thread.
#pragma once

#include <deque>
#include <functional>
#include <memory>
#include <string>

#include "core/status.h"
#include "server/jobs/progress_hub.h"
#include "server/store/store.h"

namespace triax::server {

// The campaign with its counts, progress and ETA at `now_unix_ms`. NotFound.
Result<v1::Campaign> LoadCampaign(Store* store, const std::string& id, int64_t now_unix_ms);
// True when every job of the campaign has ended.
bool CampaignEnded(const v1::Campaign& c);

class CampaignCursor {
 public:
  enum class Kind { kEvent, kWait, kEnd };

  // Subscribes to every job's state changes. `notify` is called (cheaply, from any thread)
  // when Next may have more.
  CampaignCursor(Store* store, ProgressHub* hub, std::string id, size_t capacity,
                 std::function<void()> notify);
  ~CampaignCursor();  // Close()

  // kEvent: *ev is the next event. kWait: nothing now. kEnd: the last event was delivered.
  Result<Kind> Next(v1::CampaignEvent* ev);
  void Close();
  bool HasBuffered() const { return !pending_.empty(); }

 private:
  Store* store_;
  ProgressHub* hub_;
  std::string id_;
  std::shared_ptr<Subscription> sub_;
  bool started_ = false;
  bool done_ = false;
  std::deque<std::string> pending_;  // job ids whose state changed, not yet reported
};

}  // namespace triax::server

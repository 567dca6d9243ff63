// WatchCursor: one watcher's position in a job's event sequence: the job first, then its
// samples from from_seq (stored history, then live ones from the ProgressHub), the job again
// on each state change, and last the final job. No sample is sent twice or skipped: the
// cursor keeps next_seq and fills any hole (a full queue, the history/live seam) from the
// store, which holds every published sample.
//
// Thread safety: Next() and Close() must not run concurrently (the caller serialises them);
// the hub calls `notify` from worker threads.
#pragma once

#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "server/jobs/progress_hub.h"
#include "server/store/store.h"
#include "triaxial/progress.h"

namespace triax::server {

class WatchCursor {
 public:
  enum class Kind { kEvent, kWait, kEnd };

  // Subscribes. `notify` is called (cheaply, from any thread) when Next may have more.
  WatchCursor(Store* store, ProgressHub* hub, std::string id, int64_t from_seq, size_t capacity,
              std::function<void()> notify);
  ~WatchCursor();  // Close()

  // kEvent: *ev is the next event. kWait: nothing now, `notify` will be called. kEnd: the
  // final job was delivered (or the job vanished). Store errors are returned as the status.
  Result<Kind> Next(v1::WatchEvent* ev);
  // Unsubscribes; after it returns `notify` is never called again.
  void Close();
  int64_t next_seq() const { return next_seq_; }
  // True when the next Next() returns an event at once (one is already buffered).
  bool HasBuffered() const { return !buffer_.empty() || (final_job_.has_value() && !done_); }

 private:
  Status CatchUp(bool until_empty);
  Result<v1::Job> LoadJob();

  Store* store_;
  ProgressHub* hub_;
  std::string id_;
  std::shared_ptr<Subscription> sub_;
  int64_t next_seq_;
  std::deque<v1::Sample> buffer_;
  bool started_ = false;
  bool need_catchup_ = true;
  bool state_dirty_ = false;
  v1::JobState last_state_ = v1::JOB_STATE_UNSPECIFIED;
  std::optional<v1::Job> final_job_;
  bool done_ = false;
};

// The API view of a stored job. Progress and ETA are protocol::ProgressEstimator's
// (src/triaxial/progress.h, what `triax watch` shows) over the job's stored samples: the
// whole test's progress and ETA while RUNNING; where it stopped, ETA unknown (-1), when
// FAILED or CANCELLED; 1 and 0 when COMPLETED; 0 and -1 when QUEUED. `store` null: no
// samples read (progress 0 unless COMPLETED; for callers that only need the rest).
v1::Job ToJobProto(const JobRecord& rec, Store* store);
// The estimator over every stored sample of the job, in seq order.
Result<protocol::ProgressEstimator> FoldProgress(Store* store, const JobRecord& rec);
bool IsFinal(v1::JobState s);

}  // namespace triax::server

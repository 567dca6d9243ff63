#include "server/rpc/triax_service.h"

#include <spdlog/spdlog.h>

#include <atomic>

#include "server/rpc/auth.h"
#include "server/rpc/raw_call.h"
#include "server/rpc/status_conversion.h"

namespace triax::server {

Executor::Executor() {
  thread_ = std::thread([this] {
    std::unique_lock lock(mu_);
    for (;;) {
      cv_.wait(lock, [&] { return stop_ || !tasks_.empty(); });
      if (tasks_.empty()) return;  // stop_ and drained
      auto f = std::move(tasks_.front());
      tasks_.pop_front();
      lock.unlock();
      f();
      lock.lock();
    }
  });
}

Executor::~Executor() { Stop(); }

void Executor::Post(std::function<void()> f) {
  {
    std::lock_guard lock(mu_);
    tasks_.push_back(std::move(f));
  }
  cv_.notify_one();
}

void Executor::Stop() {
  {
    std::lock_guard lock(mu_);
    stop_ = true;
  }
  cv_.notify_one();
  if (thread_.joinable()) thread_.join();
}

namespace {

// One watcher of a job (WatchCursor, WatchEvent) or of a campaign (CampaignCursor,
// CampaignEvent), written as raw bytes. Reference counted: OnDone and every pending executor
// task hold a reference. `pre` not OK (the token, the request's parse) finishes it at once.
template <typename Event, typename Cursor>
class WatchReactor final : public grpc::ServerWriteReactor<grpc::ByteBuffer> {
 public:
  using Open = std::function<Result<std::unique_ptr<Cursor>>(std::function<void()> notify)>;
  WatchReactor(Executor* ex, const Open& open, Status pre) : ex_(ex) {
    std::lock_guard lock(mu_);
    if (!pre.ok()) {
      finished_ = true;
      this->Finish(ToGrpcStatus(pre));
      return;
    }
    auto cur = open([this] { Notify(); });
    if (!cur.ok()) {
      finished_ = true;
      this->Finish(ToGrpcStatus(cur.status()));
      return;
    }
    cursor_ = std::move(*cur);
    PumpLocked();
  }

  void OnWriteDone(bool ok) override {
    std::lock_guard lock(mu_);
    writing_ = false;
    if (!ok || cancelled_) {
      FinishLocked(grpc::Status(grpc::StatusCode::CANCELLED, "the watcher went away"));
      return;
    }
    PumpLocked();
  }

  void OnCancel() override {
    std::lock_guard lock(mu_);
    cancelled_ = true;
    if (!writing_) FinishLocked(grpc::Status(grpc::StatusCode::CANCELLED, "cancelled"));
  }

  void OnDone() override {
    {
      std::lock_guard lock(mu_);
      if (cursor_) cursor_->Close();  // no Notify after this
    }
    Unref();
  }

 private:
  void Notify() {  // from a worker thread, under the hub's lock: cheap
    if (scheduled_.exchange(true)) return;
    refs_.fetch_add(1);
    ex_->Post([this] {
      scheduled_ = false;
      {
        std::lock_guard lock(mu_);
        PumpLocked();
      }
      Unref();
    });
  }

  void Unref() {
    if (refs_.fetch_sub(1) == 1) delete this;
  }

  void FinishLocked(const grpc::Status& st) {
    if (finished_) return;
    finished_ = true;
    if (cursor_) cursor_->Close();
    this->Finish(st);
  }

  void PumpLocked() {
    if (writing_ || finished_ || !cursor_) return;
    if (cancelled_) {
      FinishLocked(grpc::Status(grpc::StatusCode::CANCELLED, "cancelled"));
      return;
    }
    ev_.Clear();
    auto k = cursor_->Next(&ev_);
    if (!k.ok()) {
      FinishLocked(ToGrpcStatus(k.status()));
      return;
    }
    switch (*k) {
      case Cursor::Kind::kEvent: {
        writing_ = true;
        // More already waiting: let gRPC coalesce them into fewer frames and syscalls. Never
        // on the first write: a hinted first write (it carries the initial metadata) is held
        // back by the transport, OnWriteDone never comes, and a watcher of an ended job,
        // whose every event is already waiting, got nothing and hung.
        grpc::WriteOptions opts;
        if (wrote_any_ && cursor_->HasBuffered()) opts.set_buffer_hint();
        wrote_any_ = true;
        wire_.Clear();
        if (Status st = SerializeReply(ev_, &wire_); !st.ok()) {
          writing_ = false;
          FinishLocked(ToGrpcStatus(st));
          break;
        }
        this->StartWrite(&wire_, opts);
        break;
      }
      case Cursor::Kind::kEnd:
        FinishLocked(grpc::Status::OK);
        break;
      case Cursor::Kind::kWait:
      default:
        break;
    }
  }

  Executor* ex_;
  std::atomic<int> refs_{1};
  std::atomic<bool> scheduled_{false};
  std::recursive_mutex mu_;
  std::unique_ptr<Cursor> cursor_;  // GUARDED_BY(mu_)
  Event ev_;                        // GUARDED_BY(mu_)
  grpc::ByteBuffer wire_;           // GUARDED_BY(mu_): ev_ serialized; alive until OnWriteDone
  bool writing_ = false;            // GUARDED_BY(mu_)
  bool wrote_any_ = false;          // GUARDED_BY(mu_)
  bool finished_ = false;           // GUARDED_BY(mu_)
  bool cancelled_ = false;          // GUARDED_BY(mu_)
};

}  // namespace

TriaxServiceImpl::TriaxServiceImpl(JobService* jobs, std::string token)
    : jobs_(jobs), analysis_(jobs->store()), token_(std::move(token)) {}

TriaxServiceImpl::~TriaxServiceImpl() { executor_.Stop(); }

grpc::ServerUnaryReactor* TriaxServiceImpl::SubmitJob(grpc::CallbackServerContext* ctx,
                                                      const grpc::ByteBuffer* wire_req,
                                                      grpc::ByteBuffer* wire_resp) {
  return RawUnary<v1::SubmitJobRequest, v1::SubmitJobResponse>(
      ctx, token_, wire_req, wire_resp,
      [&](const v1::SubmitJobRequest& req, v1::SubmitJobResponse* resp) -> Status {
        auto id = jobs_->Submit(req.spec());
        if (!id.ok()) return id.status();
        resp->set_id(*id);
        return Status::Ok();
      });
}

grpc::ServerUnaryReactor* TriaxServiceImpl::SubmitCampaign(grpc::CallbackServerContext* ctx,
                                                           const grpc::ByteBuffer* wire_req,
                                                           grpc::ByteBuffer* wire_resp) {
  return RawUnary<v1::SubmitCampaignRequest, v1::SubmitCampaignResponse>(
      ctx, token_, wire_req, wire_resp,
      [&](const v1::SubmitCampaignRequest& req, v1::SubmitCampaignResponse* resp) -> Status {
        auto r = jobs_->SubmitCampaign(req);
        if (!r.ok()) return r.status();
        *resp = std::move(*r);
        return Status::Ok();
      });
}

grpc::ServerUnaryReactor* TriaxServiceImpl::Analyze(grpc::CallbackServerContext* ctx,
                                                    const grpc::ByteBuffer* wire_req,
                                                    grpc::ByteBuffer* wire_resp) {
  return RawUnary<v1::AnalyzeRequest, v1::AnalysisReport>(
      ctx, token_, wire_req, wire_resp,
      [&](const v1::AnalyzeRequest& req, v1::AnalysisReport* resp) -> Status {
        auto r = analysis_.Analyze(req);
        if (!r.ok()) return r.status();
        *resp = std::move(*r);
        return Status::Ok();
      });
}

grpc::ServerUnaryReactor* TriaxServiceImpl::GetJob(grpc::CallbackServerContext* ctx,
                                                   const grpc::ByteBuffer* wire_req,
                                                   grpc::ByteBuffer* wire_resp) {
  return RawUnary<v1::GetJobRequest, v1::Job>(
      ctx, token_, wire_req, wire_resp, [&](const v1::GetJobRequest& req, v1::Job* resp) -> Status {
        auto j = jobs_->Get(req.id());
        if (!j.ok()) return j.status();
        *resp = std::move(*j);
        return Status::Ok();
      });
}

grpc::ServerUnaryReactor* TriaxServiceImpl::ListJobs(grpc::CallbackServerContext* ctx,
                                                     const grpc::ByteBuffer* wire_req,
                                                     grpc::ByteBuffer* wire_resp) {
  return RawUnary<v1::ListJobsRequest, v1::ListJobsResponse>(
      ctx, token_, wire_req, wire_resp,
      [&](const v1::ListJobsRequest& req, v1::ListJobsResponse* resp) -> Status {
        auto r = jobs_->List(req);
        if (!r.ok()) return r.status();
        *resp = std::move(*r);
        return Status::Ok();
      });
}

grpc::ServerUnaryReactor* TriaxServiceImpl::CancelJob(grpc::CallbackServerContext* ctx,
                                                      const grpc::ByteBuffer* wire_req,
                                                      grpc::ByteBuffer* wire_resp) {
  return RawUnary<v1::CancelJobRequest, v1::Job>(
      ctx, token_, wire_req, wire_resp,
      [&](const v1::CancelJobRequest& req, v1::Job* resp) -> Status {
        auto j = jobs_->Cancel(req.id());
        if (!j.ok()) return j.status();
        *resp = std::move(*j);
        return Status::Ok();
      });
}

grpc::ServerWriteReactor<grpc::ByteBuffer>* TriaxServiceImpl::WatchJob(
    grpc::CallbackServerContext* ctx, const grpc::ByteBuffer* wire_req) {
  v1::WatchJobRequest r;
  Status pre = CheckToken(*ctx, token_);
  if (pre.ok()) pre = ParseRequest(*wire_req, &r);
  return new WatchReactor<v1::WatchEvent, WatchCursor>(
      &executor_, [&](std::function<void()> notify) { return jobs_->Watch(r, std::move(notify)); },
      pre);
}

grpc::ServerWriteReactor<grpc::ByteBuffer>* TriaxServiceImpl::WatchCampaign(
    grpc::CallbackServerContext* ctx, const grpc::ByteBuffer* wire_req) {
  v1::WatchCampaignRequest r;
  Status pre = CheckToken(*ctx, token_);
  if (pre.ok()) pre = ParseRequest(*wire_req, &r);
  return new WatchReactor<v1::CampaignEvent, CampaignCursor>(
      &executor_,
      [&](std::function<void()> notify) { return jobs_->WatchCampaign(r, std::move(notify)); },
      pre);
}

grpc::ServerUnaryReactor* TriaxServiceImpl::GetCampaign(grpc::CallbackServerContext* ctx,
                                                        const grpc::ByteBuffer* wire_req,
                                                        grpc::ByteBuffer* wire_resp) {
  return RawUnary<v1::GetCampaignRequest, v1::Campaign>(
      ctx, token_, wire_req, wire_resp,
      [&](const v1::GetCampaignRequest& req, v1::Campaign* resp) -> Status {
        auto c = jobs_->GetCampaign(req.id());
        if (!c.ok()) return c.status();
        *resp = std::move(*c);
        return Status::Ok();
      });
}

grpc::ServerUnaryReactor* TriaxServiceImpl::ListCampaigns(grpc::CallbackServerContext* ctx,
                                                          const grpc::ByteBuffer* wire_req,
                                                          grpc::ByteBuffer* wire_resp) {
  return RawUnary<v1::ListCampaignsRequest, v1::ListCampaignsResponse>(
      ctx, token_, wire_req, wire_resp,
      [&](const v1::ListCampaignsRequest& req, v1::ListCampaignsResponse* resp) -> Status {
        auto r = jobs_->ListCampaigns(req);
        if (!r.ok()) return r.status();
        *resp = std::move(*r);
        return Status::Ok();
      });
}

grpc::ServerUnaryReactor* TriaxServiceImpl::CancelCampaign(grpc::CallbackServerContext* ctx,
                                                           const grpc::ByteBuffer* wire_req,
                                                           grpc::ByteBuffer* wire_resp) {
  return RawUnary<v1::CancelCampaignRequest, v1::Campaign>(
      ctx, token_, wire_req, wire_resp,
      [&](const v1::CancelCampaignRequest& req, v1::Campaign* resp) -> Status {
        auto c = jobs_->CancelCampaign(req.id());
        if (!c.ok()) return c.status();
        *resp = std::move(*c);
        return Status::Ok();
      });
}

grpc::ServerUnaryReactor* TriaxServiceImpl::GetSamples(grpc::CallbackServerContext* ctx,
                                                       const grpc::ByteBuffer* wire_req,
                                                       grpc::ByteBuffer* wire_resp) {
  return RawUnary<v1::GetSamplesRequest, v1::GetSamplesResponse>(
      ctx, token_, wire_req, wire_resp,
      [&](const v1::GetSamplesRequest& req, v1::GetSamplesResponse* resp) -> Status {
        auto r = jobs_->GetSamples(req);
        if (!r.ok()) return r.status();
        *resp = std::move(*r);
        return Status::Ok();
      });
}

grpc::ServerUnaryReactor* TriaxServiceImpl::ListSnapshots(grpc::CallbackServerContext* ctx,
                                                          const grpc::ByteBuffer* wire_req,
                                                          grpc::ByteBuffer* wire_resp) {
  return RawUnary<v1::ListSnapshotsRequest, v1::ListSnapshotsResponse>(
      ctx, token_, wire_req, wire_resp,
      [&](const v1::ListSnapshotsRequest& req, v1::ListSnapshotsResponse* resp) -> Status {
        auto r = jobs_->ListSnapshots(req);
        if (!r.ok()) return r.status();
        *resp = std::move(*r);
        return Status::Ok();
      });
}

grpc::ServerUnaryReactor* TriaxServiceImpl::GetSnapshot(grpc::CallbackServerContext* ctx,
                                                        const grpc::ByteBuffer* wire_req,
                                                        grpc::ByteBuffer* wire_resp) {
  return RawUnary<v1::GetSnapshotRequest, v1::ParticleSnapshot>(
      ctx, token_, wire_req, wire_resp,
      [&](const v1::GetSnapshotRequest& req, v1::ParticleSnapshot* resp) -> Status {
        auto r = jobs_->GetSnapshot(req);
        if (!r.ok()) return r.status();
        *resp = std::move(*r);
        return Status::Ok();
      });
}

grpc::ServerUnaryReactor* TriaxServiceImpl::GetServerInfo(grpc::CallbackServerContext* ctx,
                                                          const grpc::ByteBuffer* wire_req,
                                                          grpc::ByteBuffer* wire_resp) {
  return RawUnary<v1::GetServerInfoRequest, v1::ServerInfo>(
      ctx, token_, wire_req, wire_resp,
      [&](const v1::GetServerInfoRequest&, v1::ServerInfo* resp) -> Status {
        *resp = jobs_->Info();
        return Status::Ok();
      });
}

}  // namespace triax::server

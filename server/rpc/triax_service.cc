#include "server/rpc/triax_service.h"

#include <spdlog/spdlog.h>

#include <atomic>

#include "server/rpc/auth.h"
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

template <typename F>
grpc::ServerUnaryReactor* Unary(grpc::CallbackServerContext* ctx, const std::string& token,
                                F&& body) {
  auto* reactor = ctx->DefaultReactor();
  Status st = CheckToken(*ctx, token);
  if (st.ok()) st = body();
  reactor->Finish(ToGrpcStatus(st));
  return reactor;
}

// One watcher of a job (WatchCursor, WatchEvent) or of a campaign (CampaignCursor,
// CampaignEvent). Reference counted: OnDone and every pending executor task hold a reference.
template <typename Event, typename Cursor>
class WatchReactor final : public grpc::ServerWriteReactor<Event> {
 public:
  using Open = std::function<Result<std::unique_ptr<Cursor>>(std::function<void()> notify)>;
  WatchReactor(Executor* ex, const Open& open, Status auth) : ex_(ex) {
    std::lock_guard lock(mu_);
    if (!auth.ok()) {
      finished_ = true;
      this->Finish(ToGrpcStatus(auth));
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
        this->StartWrite(&ev_, opts);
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
  Event ev_;                        // GUARDED_BY(mu_); alive until OnWriteDone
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
                                                      const v1::SubmitJobRequest* req,
                                                      v1::SubmitJobResponse* resp) {
  return Unary(ctx, token_, [&]() -> Status {
    auto id = jobs_->Submit(req->spec());
    if (!id.ok()) return id.status();
    resp->set_id(*id);
    return Status::Ok();
  });
}

grpc::ServerUnaryReactor* TriaxServiceImpl::SubmitCampaign(grpc::CallbackServerContext* ctx,
                                                           const v1::SubmitCampaignRequest* req,
                                                           v1::SubmitCampaignResponse* resp) {
  return Unary(ctx, token_, [&]() -> Status {
    auto r = jobs_->SubmitCampaign(*req);
    if (!r.ok()) return r.status();
    *resp = std::move(*r);
    return Status::Ok();
  });
}

grpc::ServerUnaryReactor* TriaxServiceImpl::Analyze(grpc::CallbackServerContext* ctx,
                                                    const v1::AnalyzeRequest* req,
                                                    v1::AnalysisReport* resp) {
  return Unary(ctx, token_, [&]() -> Status {
    auto r = analysis_.Analyze(*req);
    if (!r.ok()) return r.status();
    *resp = std::move(*r);
    return Status::Ok();
  });
}

grpc::ServerUnaryReactor* TriaxServiceImpl::GetJob(grpc::CallbackServerContext* ctx,
                                                   const v1::GetJobRequest* req, v1::Job* resp) {
  return Unary(ctx, token_, [&]() -> Status {
    auto j = jobs_->Get(req->id());
    if (!j.ok()) return j.status();
    *resp = std::move(*j);
    return Status::Ok();
  });
}

grpc::ServerUnaryReactor* TriaxServiceImpl::ListJobs(grpc::CallbackServerContext* ctx,
                                                     const v1::ListJobsRequest* req,
                                                     v1::ListJobsResponse* resp) {
  return Unary(ctx, token_, [&]() -> Status {
    auto r = jobs_->List(*req);
    if (!r.ok()) return r.status();
    *resp = std::move(*r);
    return Status::Ok();
  });
}

grpc::ServerUnaryReactor* TriaxServiceImpl::CancelJob(grpc::CallbackServerContext* ctx,
                                                      const v1::CancelJobRequest* req,
                                                      v1::Job* resp) {
  return Unary(ctx, token_, [&]() -> Status {
    auto j = jobs_->Cancel(req->id());
    if (!j.ok()) return j.status();
    *resp = std::move(*j);
    return Status::Ok();
  });
}

grpc::ServerWriteReactor<v1::WatchEvent>* TriaxServiceImpl::WatchJob(
    grpc::CallbackServerContext* ctx, const v1::WatchJobRequest* req) {
  const v1::WatchJobRequest r = *req;
  return new WatchReactor<v1::WatchEvent, WatchCursor>(
      &executor_, [&](std::function<void()> notify) { return jobs_->Watch(r, std::move(notify)); },
      CheckToken(*ctx, token_));
}

grpc::ServerWriteReactor<v1::CampaignEvent>* TriaxServiceImpl::WatchCampaign(
    grpc::CallbackServerContext* ctx, const v1::WatchCampaignRequest* req) {
  const v1::WatchCampaignRequest r = *req;
  return new WatchReactor<v1::CampaignEvent, CampaignCursor>(
      &executor_,
      [&](std::function<void()> notify) { return jobs_->WatchCampaign(r, std::move(notify)); },
      CheckToken(*ctx, token_));
}

grpc::ServerUnaryReactor* TriaxServiceImpl::GetCampaign(grpc::CallbackServerContext* ctx,
                                                        const v1::GetCampaignRequest* req,
                                                        v1::Campaign* resp) {
  return Unary(ctx, token_, [&]() -> Status {
    auto c = jobs_->GetCampaign(req->id());
    if (!c.ok()) return c.status();
    *resp = std::move(*c);
    return Status::Ok();
  });
}

grpc::ServerUnaryReactor* TriaxServiceImpl::ListCampaigns(grpc::CallbackServerContext* ctx,
                                                          const v1::ListCampaignsRequest* req,
                                                          v1::ListCampaignsResponse* resp) {
  return Unary(ctx, token_, [&]() -> Status {
    auto r = jobs_->ListCampaigns(*req);
    if (!r.ok()) return r.status();
    *resp = std::move(*r);
    return Status::Ok();
  });
}

grpc::ServerUnaryReactor* TriaxServiceImpl::CancelCampaign(grpc::CallbackServerContext* ctx,
                                                           const v1::CancelCampaignRequest* req,
                                                           v1::Campaign* resp) {
  return Unary(ctx, token_, [&]() -> Status {
    auto c = jobs_->CancelCampaign(req->id());
    if (!c.ok()) return c.status();
    *resp = std::move(*c);
    return Status::Ok();
  });
}

grpc::ServerUnaryReactor* TriaxServiceImpl::GetSamples(grpc::CallbackServerContext* ctx,
                                                       const v1::GetSamplesRequest* req,
                                                       v1::GetSamplesResponse* resp) {
  return Unary(ctx, token_, [&]() -> Status {
    auto r = jobs_->GetSamples(*req);
    if (!r.ok()) return r.status();
    *resp = std::move(*r);
    return Status::Ok();
  });
}

grpc::ServerUnaryReactor* TriaxServiceImpl::ListSnapshots(grpc::CallbackServerContext* ctx,
                                                          const v1::ListSnapshotsRequest* req,
                                                          v1::ListSnapshotsResponse* resp) {
  return Unary(ctx, token_, [&]() -> Status {
    auto r = jobs_->ListSnapshots(*req);
    if (!r.ok()) return r.status();
    *resp = std::move(*r);
    return Status::Ok();
  });
}

grpc::ServerUnaryReactor* TriaxServiceImpl::GetSnapshot(grpc::CallbackServerContext* ctx,
                                                        const v1::GetSnapshotRequest* req,
                                                        v1::ParticleSnapshot* resp) {
  return Unary(ctx, token_, [&]() -> Status {
    auto r = jobs_->GetSnapshot(*req);
    if (!r.ok()) return r.status();
    *resp = std::move(*r);
    return Status::Ok();
  });
}

grpc::ServerUnaryReactor* TriaxServiceImpl::GetServerInfo(grpc::CallbackServerContext* ctx,
                                                          const v1::GetServerInfoRequest*,
                                                          v1::ServerInfo* resp) {
  return Unary(ctx, token_, [&]() -> Status {
    *resp = jobs_->Info();
    return Status::Ok();
  });
}

}  // namespace triax::server

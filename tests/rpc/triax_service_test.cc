// server/rpc over a real gRPC channel on 127.0.0.1 (in-process server, fake runner): each
// rejection's code and the field it names, with the database unchanged afterwards; the
// token check; 50 concurrent watchers receiving identical sequences.
#include "server/rpc/triax_service.h"

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <thread>

#include "google/rpc/error_details.pb.h"
#include "google/rpc/status.pb.h"
#include "server/rpc/auth.h"
#include "server/rpc/status_conversion.h"
#include "server/rpc/worker_service.h"
#include "server/store/sqlite_store.h"
#include "testutil/service_fakes.h"

namespace triax::server {
namespace {

using namespace std::chrono_literals;

struct Options {
  std::string token;
  int64_t max_queue = 10000;
  int32_t max_clumps = 100000;
  int max_request_bytes = 1 << 20;
  testutil::FakeRunnerOptions runner;
};

class InProcServer {
 public:
  InProcServer(const std::string& name, const Options& o) {
    path_ = ::testing::TempDir() + "/rpc_test_" + name + ".db";
    std::filesystem::remove(path_);
    store_ = std::move(SqliteStore::Open(path_).value());
    ServiceOptions so;
    so.worker.workers = 1;
    so.worker.sample_batch = 8;
    so.worker.flush_interval_s = 0.01;
    so.max_queue = o.max_queue;
    so.max_clumps = o.max_clumps;
    jobs_ = std::make_unique<JobService>(store_.get(), testutil::FakeRunner(o.runner), so);
    EXPECT_TRUE(jobs_->Start().ok());
    impl_ = std::make_unique<TriaxServiceImpl>(jobs_.get(), o.token);
    grpc::ServerBuilder b;
    b.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port_);
    b.SetMaxReceiveMessageSize(o.max_request_bytes);
    b.RegisterService(impl_.get());
    server_ = b.BuildAndStart();
    channel_ = grpc::CreateChannel("127.0.0.1:" + std::to_string(port_),
                                   grpc::InsecureChannelCredentials());
    stub_ = v1::Triax::NewStub(channel_);
  }
  ~InProcServer() {
    jobs_->Shutdown();
    server_->Shutdown(std::chrono::system_clock::now() + 1s);
    server_->Wait();
    impl_.reset();
    jobs_.reset();
  }
  v1::Triax::Stub* stub() { return stub_.get(); }
  std::shared_ptr<grpc::Channel> channel() { return channel_; }
  SqliteStore* store() { return store_.get(); }

  // Everything a request could have changed: jobs, their states and sample counts.
  std::string Fingerprint() {
    JobFilter f;
    f.limit = 100000;
    std::string s;
    auto jobs = store_->ListJobs(f);
    EXPECT_TRUE(jobs.ok());
    if (!jobs.ok()) return "error";
    for (const auto& j : jobs.value())
      s += j.id + ":" + std::to_string(j.state) + ":" + std::to_string(j.num_samples) + ";";
    return s;
  }

  std::string WaitFinal(const std::string& id) {
    for (int i = 0; i < 3000; ++i) {
      auto j = store_->GetJob(id);
      if (j.ok() && IsFinal(j->state)) return id;
      std::this_thread::sleep_for(5ms);
    }
    ADD_FAILURE() << "not finished: " << id;
    return id;
  }

 private:
  std::string path_;
  std::unique_ptr<SqliteStore> store_;
  std::unique_ptr<JobService> jobs_;
  std::unique_ptr<TriaxServiceImpl> impl_;
  std::unique_ptr<grpc::Server> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::Triax::Stub> stub_;
  int port_ = 0;
};

v1::JobSpec Tiny() {
  v1::JobSpec s;
  s.set_num_clumps(20);
  s.mutable_shear()->set_inertial_number(0.05);
  s.mutable_shear()->set_stop_strain(0.05);
  return s;
}

grpc::Status Submit(v1::Triax::Stub* stub, const v1::JobSpec& spec, std::string* id = nullptr,
                    const std::string& token = "") {
  grpc::ClientContext ctx;
  if (!token.empty()) ctx.AddMetadata("authorization", token);
  v1::SubmitJobRequest req;
  *req.mutable_spec() = spec;
  v1::SubmitJobResponse resp;
  grpc::Status st = stub->SubmitJob(&ctx, req, &resp);
  if (id) *id = resp.id();
  return st;
}

grpc::Status WatchAll(v1::Triax::Stub* stub, const std::string& id,
                      std::vector<std::string>* events, const std::string& token = "") {
  grpc::ClientContext ctx;
  if (!token.empty()) ctx.AddMetadata("authorization", token);
  ctx.set_deadline(std::chrono::system_clock::now() + 60s);
  v1::WatchJobRequest req;
  req.set_id(id);
  auto reader = stub->WatchJob(&ctx, req);
  v1::WatchEvent ev;
  while (reader->Read(&ev)) {
    if (ev.has_sample())
      events->push_back("s" + std::to_string(ev.sample().seq()) + ":" +
                        std::to_string(ev.sample().q_pa()));
    else
      events->push_back("j" + std::to_string(ev.job().state()));
  }
  return reader->Finish();
}

struct BadCase {
  std::string what;
  std::function<grpc::Status(v1::Triax::Stub*)> call;
  grpc::StatusCode code;
  std::string field;  // must appear in the message
};

TEST(TriaxServiceRpc, RejectsBadRequestsNamingTheFieldAndChangesNothing) {
  Options o;
  o.runner.samples = 5;
  InProcServer srv("bad", o);
  std::string done_id;
  ASSERT_TRUE(Submit(srv.stub(), Tiny(), &done_id).ok());
  srv.WaitFinal(done_id);

  auto spec = [](std::function<void(v1::JobSpec*)> edit) {
    return [edit](v1::Triax::Stub* stub) {
      v1::JobSpec s = Tiny();
      edit(&s);
      return Submit(stub, s);
    };
  };
  using C = grpc::StatusCode;
  std::vector<BadCase> cases = {
      {"num_clumps 0", spec([](auto* s) { s->set_num_clumps(0); }), C::INVALID_ARGUMENT,
       "num_clumps: 0 is outside [1, 200000]"},
      {"num_clumps 300000", spec([](auto* s) { s->set_num_clumps(300000); }), C::INVALID_ARGUMENT,
       "num_clumps"},
      {"num_clumps over the daemon's limit", spec([](auto* s) { s->set_num_clumps(150000); }),
       C::RESOURCE_EXHAUSTED, "num_clumps"},
      {"pressure 0", spec([](auto* s) { s->set_confining_pressure_pa(0); }), C::INVALID_ARGUMENT,
       "confining_pressure_pa"},
      {"pressure < 0", spec([](auto* s) { s->set_confining_pressure_pa(-5); }), C::INVALID_ARGUMENT,
       "confining_pressure_pa"},
      {"pressure 2e8", spec([](auto* s) { s->set_confining_pressure_pa(2e8); }),
       C::INVALID_ARGUMENT, "confining_pressure_pa"},
      {"pressure NaN", spec([](auto* s) { s->set_confining_pressure_pa(std::nan("")); }),
       C::INVALID_ARGUMENT, "confining_pressure_pa"},
      {"inertial number 0", spec([](auto* s) { s->mutable_shear()->set_inertial_number(0); }),
       C::INVALID_ARGUMENT, "shear.inertial_number"},
      {"inertial number 0.5", spec([](auto* s) { s->mutable_shear()->set_inertial_number(0.5); }),
       C::INVALID_ARGUMENT, "shear.inertial_number"},
      {"stop strain 0", spec([](auto* s) { s->mutable_shear()->set_stop_strain(0); }),
       C::INVALID_ARGUMENT, "shear.stop_strain"},
      {"stop strain 2", spec([](auto* s) { s->mutable_shear()->set_stop_strain(2); }),
       C::INVALID_ARGUMENT, "shear.stop_strain"},
      {"threads 0", spec([](auto* s) { s->mutable_numerics()->set_threads(0); }),
       C::INVALID_ARGUMENT, "numerics.threads"},
      {"threads 100", spec([](auto* s) { s->mutable_numerics()->set_threads(100); }),
       C::INVALID_ARGUMENT, "numerics.threads"},
      {"threads over --threads-per-job",
       spec([](auto* s) { s->mutable_numerics()->set_threads(4); }), C::INVALID_ARGUMENT,
       "numerics.threads: 4 is outside [1, 1]"},
      {"name too long", spec([](auto* s) { s->set_name(std::string(201, 'x')); }),
       C::INVALID_ARGUMENT, "name"},
      {"priority 5000", spec([](auto* s) { s->set_priority(5000); }), C::INVALID_ARGUMENT,
       "priority"},
      {"campaign_id set", spec([](auto* s) { s->set_campaign_id("c1"); }), C::INVALID_ARGUMENT,
       "campaign_id"},
      {"oversized request", spec([](auto* s) { s->set_name(std::string(2 << 20, 'x')); }),
       C::RESOURCE_EXHAUSTED, ""},
      {"get unknown id",
       [](v1::Triax::Stub* st) {
         grpc::ClientContext c;
         v1::GetJobRequest r;
         r.set_id("j-000000000000");
         v1::Job j;
         return st->GetJob(&c, r, &j);
       },
       C::NOT_FOUND, "j-000000000000"},
      {"get empty id",
       [](v1::Triax::Stub* st) {
         grpc::ClientContext c;
         v1::GetJobRequest r;
         v1::Job j;
         return st->GetJob(&c, r, &j);
       },
       C::INVALID_ARGUMENT, "id"},
      {"cancel unknown id",
       [](v1::Triax::Stub* st) {
         grpc::ClientContext c;
         v1::CancelJobRequest r;
         r.set_id("j-nope");
         v1::Job j;
         return st->CancelJob(&c, r, &j);
       },
       C::NOT_FOUND, "j-nope"},
      {"cancel a finished job",
       [&](v1::Triax::Stub* st) {
         grpc::ClientContext c;
         v1::CancelJobRequest r;
         r.set_id(done_id);
         v1::Job j;
         return st->CancelJob(&c, r, &j);
       },
       C::FAILED_PRECONDITION, "COMPLETED"},
      {"watch unknown id",
       [](v1::Triax::Stub* st) {
         std::vector<std::string> ev;
         return WatchAll(st, "j-nope", &ev);
       },
       C::NOT_FOUND, "j-nope"},
      {"watch from_seq -1",
       [&](v1::Triax::Stub* st) {
         grpc::ClientContext c;
         v1::WatchJobRequest r;
         r.set_id(done_id);
         r.set_from_seq(-1);
         auto rd = st->WatchJob(&c, r);
         v1::WatchEvent e;
         while (rd->Read(&e)) {
         }
         return rd->Finish();
       },
       C::INVALID_ARGUMENT, "from_seq"},
      {"samples of unknown id",
       [](v1::Triax::Stub* st) {
         grpc::ClientContext c;
         v1::GetSamplesRequest r;
         r.set_id("j-nope");
         v1::GetSamplesResponse s;
         return st->GetSamples(&c, r, &s);
       },
       C::NOT_FOUND, "j-nope"},
      {"samples limit too large",
       [&](v1::Triax::Stub* st) {
         grpc::ClientContext c;
         v1::GetSamplesRequest r;
         r.set_id(done_id);
         r.set_limit(200001);
         v1::GetSamplesResponse s;
         return st->GetSamples(&c, r, &s);
       },
       C::INVALID_ARGUMENT, "limit"},
      {"list page_size 5000",
       [](v1::Triax::Stub* st) {
         grpc::ClientContext c;
         v1::ListJobsRequest r;
         r.set_page_size(5000);
         v1::ListJobsResponse s;
         return st->ListJobs(&c, r, &s);
       },
       C::INVALID_ARGUMENT, "page_size"},
      {"list bad page_token",
       [](v1::Triax::Stub* st) {
         grpc::ClientContext c;
         v1::ListJobsRequest r;
         r.set_page_token("zzz");
         v1::ListJobsResponse s;
         return st->ListJobs(&c, r, &s);
       },
       C::INVALID_ARGUMENT, "page_token"},
      {"list unknown state",
       [](v1::Triax::Stub* st) {
         grpc::ClientContext c;
         v1::ListJobsRequest r;
         r.set_state(static_cast<v1::JobState>(99));
         v1::ListJobsResponse s;
         return st->ListJobs(&c, r, &s);
       },
       C::INVALID_ARGUMENT, "state"},
  };
  ASSERT_GE(cases.size(), 20u);
  const std::string before = srv.Fingerprint();
  for (const BadCase& c : cases) {
    SCOPED_TRACE(c.what);
    grpc::Status st = c.call(srv.stub());
    EXPECT_EQ(st.error_code(), c.code) << st.error_message();
    EXPECT_NE(st.error_message().find(c.field), std::string::npos) << st.error_message();
    EXPECT_LE(st.error_message().size(), 1024u);
  }
  EXPECT_EQ(srv.Fingerprint(), before);
}

// Errors as data: a bad spec's INVALID_ARGUMENT carries, in its status details, a serialized
// google.rpc.Status whose one detail is a google.rpc.BadRequest naming each bad field (the
// message, for humans, as before); a campaign's names the job's fields with the job as context.
TEST(TriaxServiceRpc, BadSpecDetailsDecodeToABadRequestNamingEachField) {
  InProcServer srv("details", Options{});
  v1::JobSpec s = Tiny();
  s.set_num_clumps(0);
  s.set_confining_pressure_pa(-5);
  s.mutable_shear()->set_stop_strain(2.0);
  s.mutable_shear()->set_critical_strain_max(0.5);
  grpc::Status st = Submit(srv.stub(), s);
  ASSERT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("num_clumps: 0 is outside [1, 200000]; "), std::string::npos)
      << st.error_message();
  ASSERT_FALSE(st.error_details().empty());
  google::rpc::Status details;
  ASSERT_TRUE(details.ParseFromString(st.error_details()));
  EXPECT_EQ(details.code(), static_cast<int>(grpc::StatusCode::INVALID_ARGUMENT));
  EXPECT_EQ(details.message(), st.error_message());
  ASSERT_EQ(details.details_size(), 1);
  EXPECT_EQ(details.details(0).type_url(), "type.googleapis.com/google.rpc.BadRequest");
  google::rpc::BadRequest bad;
  ASSERT_TRUE(details.details(0).UnpackTo(&bad));
  std::vector<std::string> fields;
  for (const auto& f : bad.field_violations()) fields.push_back(f.field());
  EXPECT_EQ(fields,
            (std::vector<std::string>{"num_clumps", "confining_pressure_pa", "shear.stop_strain"}))
      << st.error_message();
  ASSERT_EQ(bad.field_violations_size(), 3);
  EXPECT_EQ(bad.field_violations(0).description(), "0 is outside [1, 200000]");
  EXPECT_EQ(bad.field_violations(1).description().rfind("-5 is outside (0, ", 0), 0u);
  EXPECT_EQ(bad.field_violations(2).description(), "2 is outside (0, 1.5]");
  // The same through the server's own decoder.
  const std::vector<FieldViolation> v = server::FieldViolationsOf(st);
  ASSERT_EQ(v.size(), 3u);
  EXPECT_EQ(v[1].field, "confining_pressure_pa");

  // A campaign: the violating job named in each description.
  grpc::ClientContext ctx;
  v1::SubmitCampaignRequest req;
  *req.mutable_base() = Tiny();
  auto* ax = req.add_axes();
  ax->set_field("num_clumps");
  ax->add_values(20);
  ax->add_values(0);
  v1::SubmitCampaignResponse resp;
  st = srv.stub()->SubmitCampaign(&ctx, req, &resp);
  ASSERT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  const std::vector<FieldViolation> cv = server::FieldViolationsOf(st);
  ASSERT_EQ(cv.size(), 1u) << st.error_message();
  EXPECT_EQ(cv[0].field, "num_clumps");
  EXPECT_NE(cv[0].description.find("0 is outside [1, 200000] ("), std::string::npos)
      << cv[0].description;

  // A status without fields carries no details.
  grpc::ClientContext c2;
  v1::GetJobRequest g;
  g.set_id("j-nonesuch");
  v1::Job j;
  st = srv.stub()->GetJob(&c2, g, &j);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_TRUE(st.error_details().empty());
}

// Bytes sent raw (grpc::GenericStub) to a method.
grpc::Status RawCall(std::shared_ptr<grpc::Channel> channel, const std::string& method,
                     const std::string& bytes, const std::string& token = "",
                     std::string* reply = nullptr) {
  grpc::GenericStub stub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + 10s);
  if (!token.empty()) ctx.AddMetadata("authorization", token);
  grpc::Slice slice(bytes);
  grpc::ByteBuffer req(&slice, 1), resp;
  std::mutex mu;
  std::condition_variable cv;
  bool done = false;
  grpc::Status out;
  stub.UnaryCall(&ctx, method, grpc::StubOptions(), &req, &resp, [&](grpc::Status st) {
    std::lock_guard lock(mu);
    out = std::move(st);
    done = true;
    cv.notify_one();
  });
  std::unique_lock lock(mu);
  cv.wait(lock, [&] { return done; });
  if (reply) {
    std::vector<grpc::Slice> slices;
    (void)resp.Dump(&slices);
    reply->clear();
    for (const auto& sl : slices)
      reply->append(reinterpret_cast<const char*>(sl.begin()), sl.size());
  }
  return out;
}

// Bytes that are not the request: INVALID_ARGUMENT saying the request could not be parsed
// (gRPC's typed callback handlers answered UNIMPLEMENTED with an empty message), unary and
// streaming methods alike; the token is checked first; good bytes still work; nothing stored.
TEST(TriaxServiceRpc, UnparseableRequestsAreInvalidArgumentSayingSo) {
  InProcServer srv("garbage", {});
  // A length-delimited field 1 announcing 100 bytes and carrying 2; a string that is not UTF-8.
  const std::string truncated(
      "\x0a\x64"
      "ab",
      4);
  const std::string not_utf8("\x0a\x02\xff\xfe", 4);
  for (const char* method :
       {"/triax.v1.Triax/SubmitJob", "/triax.v1.Triax/GetJob", "/triax.v1.Triax/CancelJob",
        "/triax.v1.Triax/WatchJob", "/triax.v1.Triax/SubmitCampaign",
        "/triax.v1.Triax/WatchCampaign", "/triax.v1.Triax/Analyze"}) {
    grpc::Status st = RawCall(srv.channel(), method, truncated);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << method;
    EXPECT_NE(st.error_message().find("request: the 4 bytes received could not be parsed as a "
                                      "triax.v1."),
              std::string::npos)
        << method << ": " << st.error_message();
  }
  grpc::Status st = RawCall(srv.channel(), "/triax.v1.Triax/GetJob", not_utf8);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("triax.v1.GetJobRequest"), std::string::npos)
      << st.error_message();
  EXPECT_EQ(srv.Fingerprint(), "");
  // Well-formed bytes through the same raw path: parsed and answered.
  v1::GetJobRequest get;
  get.set_id("j-000000000000");
  st = RawCall(srv.channel(), "/triax.v1.Triax/GetJob", get.SerializeAsString());
  EXPECT_EQ(st.error_code(), grpc::StatusCode::NOT_FOUND) << st.error_message();
  std::string reply;
  ASSERT_TRUE(RawCall(srv.channel(), "/triax.v1.Triax/GetServerInfo", "", "", &reply).ok());
  v1::ServerInfo info;
  ASSERT_TRUE(info.ParseFromString(reply));
  EXPECT_EQ(info.workers(), 1);
  // An unknown method is still UNIMPLEMENTED.
  EXPECT_EQ(RawCall(srv.channel(), "/triax.v1.Triax/NoSuch", "").error_code(),
            grpc::StatusCode::UNIMPLEMENTED);

  {  // the worker service too (the parse fails before the executor is used)
    TriaxWorkerServiceImpl worker(nullptr);
    grpc::ServerBuilder b;
    int port = 0;
    b.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    b.RegisterService(&worker);
    auto server = b.BuildAndStart();
    auto ch = grpc::CreateChannel("127.0.0.1:" + std::to_string(port),
                                  grpc::InsecureChannelCredentials());
    st = RawCall(ch, "/triax.v1.TriaxWorker/FetchJob", truncated);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(st.error_message().find("triax.v1.FetchJobRequest"), std::string::npos)
        << st.error_message();
    server->Shutdown(std::chrono::system_clock::now() + 1s);
    server->Wait();
  }

  Options with_token;
  with_token.token = "s3cret";
  InProcServer locked("garbage_token", with_token);
  EXPECT_EQ(RawCall(locked.channel(), "/triax.v1.Triax/SubmitJob", truncated).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(RawCall(locked.channel(), "/triax.v1.Triax/SubmitJob", truncated, "Bearer s3cret")
                .error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
}

TEST(TriaxServiceRpc, QueueLimit) {
  Options o;
  o.max_queue = 2;
  o.runner.samples = 100000;
  o.runner.period = 1ms;
  InProcServer srv("queue", o);
  std::string first;
  ASSERT_TRUE(Submit(srv.stub(), Tiny(), &first).ok());
  while (srv.store()->GetJob(first)->state != v1::JOB_STATE_RUNNING)
    std::this_thread::sleep_for(2ms);
  ASSERT_TRUE(Submit(srv.stub(), Tiny()).ok());
  ASSERT_TRUE(Submit(srv.stub(), Tiny()).ok());
  // Jobs and states only: the running job keeps storing samples meanwhile.
  auto jobs = [&] {
    JobFilter f;
    f.limit = 1000;
    auto list = srv.store()->ListJobs(f);
    std::string s;
    if (!list.ok()) return s;
    for (const auto& j : *list) s += j.id + ":" + std::to_string(j.state) + ";";
    return s;
  };
  const std::string before = jobs();
  grpc::Status st = Submit(srv.stub(), Tiny());
  EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(st.error_message().find("queue"), std::string::npos);
  EXPECT_EQ(jobs(), before);
}

TEST(TriaxServiceRpc, TokenRequiredWhenConfigured) {
  Options o;
  o.token = "s3cret-token";
  o.runner.samples = 5;
  InProcServer srv("auth", o);
  EXPECT_EQ(Submit(srv.stub(), Tiny()).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(Submit(srv.stub(), Tiny(), nullptr, "Bearer wrong").error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(Submit(srv.stub(), Tiny(), nullptr, "s3cret-token").error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  std::vector<std::string> ev;
  EXPECT_EQ(WatchAll(srv.stub(), "j-x", &ev).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  {
    grpc::ClientContext c;
    v1::ServerInfo info;
    EXPECT_EQ(srv.stub()->GetServerInfo(&c, {}, &info).error_code(),
              grpc::StatusCode::UNAUTHENTICATED);
  }
  EXPECT_EQ(srv.Fingerprint(), "");
  std::string id;
  ASSERT_TRUE(Submit(srv.stub(), Tiny(), &id, "Bearer s3cret-token").ok());
  srv.WaitFinal(id);
  ev.clear();
  EXPECT_TRUE(WatchAll(srv.stub(), id, &ev, "Bearer s3cret-token").ok());
  EXPECT_EQ(ev.size(), 5u + 2u);
}

TEST(TriaxServiceRpc, FiftyConcurrentWatchersGetIdenticalSequences) {
  Options o;
  o.runner.samples = 200;
  o.runner.period = 2ms;
  InProcServer srv("watchers", o);
  std::string id;
  ASSERT_TRUE(Submit(srv.stub(), Tiny(), &id).ok());
  constexpr int kWatchers = 50;
  std::vector<std::vector<std::string>> got(kWatchers);
  std::vector<grpc::Status> st(kWatchers);
  std::vector<std::thread> threads;
  for (int w = 0; w < kWatchers; ++w) {
    threads.emplace_back([&, w] {
      if (w % 10 == 9) std::this_thread::sleep_for(std::chrono::milliseconds(30 * w));  // late ones
      st[w] = WatchAll(srv.stub(), id, &got[w]);
    });
  }
  for (auto& t : threads) t.join();
  std::vector<std::string> samples_only;
  for (const auto& e : got[0])
    if (e[0] == 's') samples_only.push_back(e);
  ASSERT_EQ(samples_only.size(), 200u);
  for (int i = 0; i < 200; ++i)
    ASSERT_EQ(samples_only[i].substr(0, samples_only[i].find(':')), "s" + std::to_string(i));
  EXPECT_EQ(got[0].back(), "j" + std::to_string(v1::JOB_STATE_COMPLETED));
  for (int w = 0; w < kWatchers; ++w) {
    SCOPED_TRACE(w);
    EXPECT_TRUE(st[w].ok()) << st[w].error_message();
    std::vector<std::string> s;
    for (const auto& e : got[w])
      if (e[0] == 's') s.push_back(e);
    EXPECT_EQ(s, samples_only);
    EXPECT_EQ(got[w].back(), got[0].back());
  }
}

TEST(Auth, ConstantTimeEqualsAndLoopback) {
  EXPECT_TRUE(ConstantTimeEquals("abc", "abc"));
  EXPECT_FALSE(ConstantTimeEquals("abc", "abd"));
  EXPECT_FALSE(ConstantTimeEquals("abc", "abcd"));
  EXPECT_FALSE(ConstantTimeEquals("", "a"));
  EXPECT_TRUE(IsLoopbackAddress("127.0.0.1:50051"));
  EXPECT_TRUE(IsLoopbackAddress("localhost:1"));
  EXPECT_TRUE(IsLoopbackAddress("[::1]:50051"));
  EXPECT_TRUE(IsLoopbackAddress("unix:/tmp/triax.sock"));
  EXPECT_FALSE(IsLoopbackAddress("0.0.0.0:50051"));
  EXPECT_FALSE(IsLoopbackAddress("[::]:50051"));
  EXPECT_FALSE(IsLoopbackAddress("10.1.2.3:50051"));
  // Issue 30 item 5: the parsed address, not a string prefix.
  EXPECT_FALSE(IsLoopbackAddress("127.0.0.1.example.com:50051"));
  EXPECT_FALSE(IsLoopbackAddress("127.evil:1"));
  EXPECT_FALSE(IsLoopbackAddress("[::1.example]:1"));
  EXPECT_FALSE(IsLoopbackAddress("[::1:1"));
  EXPECT_TRUE(IsLoopbackAddress("127.255.0.9:1"));
  EXPECT_TRUE(IsLoopbackAddress("[::ffff:127.0.0.1]:1"));
  EXPECT_TRUE(IsLoopbackHost("::1"));
  EXPECT_FALSE(IsLoopbackHost("attacker.example"));
}

}  // namespace
}  // namespace triax::server

namespace triax::server {
namespace {

TEST(TriaxServiceRpc, CampaignRpcsNeedTheTokenAndWatchersSeeEveryJobEnd) {
  Options o;
  o.token = "s3cret-token";
  o.runner.samples = 20;
  o.runner.period = 2ms;
  InProcServer srv("campaign", o);
  const std::string bearer = "Bearer s3cret-token";
  v1::SubmitCampaignRequest req;
  *req.mutable_base() = Tiny();
  auto* a = req.add_axes();
  a->set_field("seed");
  for (double s : {1, 2, 3, 4}) a->add_values(s);
  {
    grpc::ClientContext c;
    v1::SubmitCampaignResponse r;
    EXPECT_EQ(srv.stub()->SubmitCampaign(&c, req, &r).error_code(),
              grpc::StatusCode::UNAUTHENTICATED);
  }
  EXPECT_EQ(srv.Fingerprint(), "");
  v1::SubmitCampaignResponse resp;
  {
    grpc::ClientContext c;
    c.AddMetadata("authorization", bearer);
    ASSERT_TRUE(srv.stub()->SubmitCampaign(&c, req, &resp).ok());
  }
  for (auto call : {0, 1, 2, 3}) {  // each campaign RPC refuses a call without the token
    grpc::ClientContext c;
    grpc::Status st;
    v1::Campaign camp;
    if (call == 0) {
      v1::GetCampaignRequest g;
      g.set_id(resp.id());
      st = srv.stub()->GetCampaign(&c, g, &camp);
    } else if (call == 1) {
      v1::ListCampaignsResponse l;
      st = srv.stub()->ListCampaigns(&c, {}, &l);
    } else if (call == 2) {
      v1::CancelCampaignRequest x;
      x.set_id(resp.id());
      st = srv.stub()->CancelCampaign(&c, x, &camp);
    } else {
      v1::WatchCampaignRequest w;
      w.set_id(resp.id());
      auto reader = srv.stub()->WatchCampaign(&c, w);
      v1::CampaignEvent ev;
      while (reader->Read(&ev)) {
      }
      st = reader->Finish();
    }
    EXPECT_EQ(st.error_code(), grpc::StatusCode::UNAUTHENTICATED) << call;
  }
  // Ten watchers, some joining late: each ends with every job completed, never going back.
  constexpr int kWatchers = 10;
  std::vector<v1::Campaign> last(kWatchers);
  std::vector<grpc::Status> st(kWatchers);
  std::vector<int> regressions(kWatchers, 0);
  std::vector<std::thread> threads;
  for (int w = 0; w < kWatchers; ++w) {
    threads.emplace_back([&, w] {
      std::this_thread::sleep_for(std::chrono::milliseconds(15 * w));
      grpc::ClientContext c;
      c.AddMetadata("authorization", bearer);
      c.set_deadline(std::chrono::system_clock::now() + 60s);
      v1::WatchCampaignRequest wr;
      wr.set_id(resp.id());
      auto reader = srv.stub()->WatchCampaign(&c, wr);
      v1::CampaignEvent ev;
      int done = 0;
      while (reader->Read(&ev)) {
        if (ev.campaign().completed() < done) ++regressions[w];
        done = ev.campaign().completed();
        last[w] = ev.campaign();
      }
      st[w] = reader->Finish();
    });
  }
  for (auto& t : threads) t.join();
  for (int w = 0; w < kWatchers; ++w) {
    EXPECT_TRUE(st[w].ok()) << w << ": " << st[w].error_message();
    EXPECT_EQ(last[w].completed(), 4) << w;
    EXPECT_EQ(last[w].state(), v1::CAMPAIGN_STATE_DONE) << w;
    EXPECT_EQ(regressions[w], 0) << w;
  }
  grpc::ClientContext c;
  c.AddMetadata("authorization", bearer);
  v1::WatchCampaignRequest unknown;
  unknown.set_id("c-unknown");
  auto reader = srv.stub()->WatchCampaign(&c, unknown);
  v1::CampaignEvent ev;
  EXPECT_FALSE(reader->Read(&ev));
  EXPECT_EQ(reader->Finish().error_code(), grpc::StatusCode::NOT_FOUND);
}

}  // namespace
}  // namespace triax::server

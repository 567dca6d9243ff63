#include "server/http/http_server.h"

#include <fmt/format.h>
#include <httplib.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <map>
#include <mutex>
#include <set>

#include "server/http/assets.h"
#include "server/jobs/analysis_service.h"
#include "server/rpc/auth.h"
#include "triax/v1/json.h"

namespace triax::server {
namespace {

using Clock = std::chrono::steady_clock;
constexpr auto kPoll = std::chrono::milliseconds(500);          // stop-flag check of a stream
constexpr auto kKeepAlive = std::chrono::seconds(10);           // comment line on a quiet stream
constexpr auto kRowInterval = std::chrono::milliseconds(1000);  // a running job's row, at most
constexpr char kCookie[] = "triax_token";
constexpr size_t kMaxBodyBytes = 16 * 1024;  // the login form is ~100 bytes
// Handler threads kept for pages and JSON however many event streams are open: a stream
// holds its thread (cpp-httplib's pool), so streams past max_connections - this get 503.
constexpr int kReservedThreads = 8;

// The host part of a Host or Origin authority ("127.0.0.1:8080", "[::1]:80", "localhost").
std::string HostPart(std::string a) {
  if (const size_t s = a.find("://"); s != std::string::npos) a = a.substr(s + 3);
  if (const size_t slash = a.find('/'); slash != std::string::npos) a.resize(slash);
  if (!a.empty() && a.front() == '[') return a.substr(0, a.find(']') + 1);
  if (const size_t c = a.rfind(':'); c != std::string::npos) a.resize(c);
  return a;
}
std::string Authority(std::string origin) {
  if (const size_t s = origin.find("://"); s != std::string::npos) origin = origin.substr(s + 3);
  if (const size_t slash = origin.find('/'); slash != std::string::npos) origin.resize(slash);
  return origin;
}

// The one JSON convention (triax/v1/json.h), as every other JSON of triax: one line (strings'
// newlines are escaped), so it fits an SSE data line.
std::string Json(const google::protobuf::Message& m) { return v1::ToJson(m); }

std::string Event(const char* name, const std::string& data, int64_t id = -1) {
  std::string s;
  if (id >= 0) s += "id: " + std::to_string(id) + "\n";
  s += "event: ";
  s += name;
  s += "\ndata: ";
  s += data;
  s += "\n\n";
  return s;
}

int HttpCode(StatusCode c) {
  switch (c) {
    case StatusCode::kNotFound:
      return 404;
    case StatusCode::kInvalidArgument:
      return 400;
    case StatusCode::kUnauthenticated:
      return 401;
    case StatusCode::kUnavailable:
      return 503;
    default:
      return 500;
  }
}

// A JSON string literal; <, > and & escaped too, so it is inert even inside HTML.
std::string JsonString(const std::string& in) {
  std::string out = "\"";
  for (unsigned char c : in) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += static_cast<char>(c);
    } else if (c < 0x20 || c == '<' || c == '>' || c == '&') {
      out += fmt::format("\\u{:04x}", c);
    } else {
      out += static_cast<char>(c);
    }
  }
  return out + "\"";
}

void Error(httplib::Response& res, const Status& s) {
  res.status = HttpCode(s.code());
  res.set_content("{\"error\":" + JsonString(s.message()) + "}", "application/json");
}

// The pages' wake-up: notify() is called under the hub's lock, so it only flips a flag.
struct Wake {
  std::mutex mu;
  std::condition_variable cv;
  bool flag = false;
  void Notify() {
    {
      std::lock_guard l(mu);
      flag = true;
    }
    cv.notify_one();
  }
  // True when notified (and clears it); false on timeout.
  bool WaitFor(Clock::duration d) {
    std::unique_lock l(mu);
    const bool got = cv.wait_for(l, d, [this] { return flag; });
    flag = false;
    return got;
  }
};

bool Send(httplib::DataSink& sink, const std::string& s) { return sink.write(s.data(), s.size()); }

std::string CookieToken(const httplib::Request& req) {
  const std::string c = req.get_header_value("Cookie");
  const std::string key = std::string(kCookie) + "=";
  size_t pos = 0;
  while (pos < c.size()) {
    while (pos < c.size() && (c[pos] == ' ' || c[pos] == ';')) ++pos;
    const size_t end = c.find(';', pos);
    const std::string kv = c.substr(pos, end == std::string::npos ? std::string::npos : end - pos);
    if (kv.rfind(key, 0) == 0) return kv.substr(key.size());
    if (end == std::string::npos) break;
    pos = end + 1;
  }
  return "";
}

void Page(httplib::Response& res, const char* name) {
  const Asset* a = FindAsset(name);
  res.set_content(std::string(a->body), std::string(a->content_type).c_str());
}

// The jobs table's feed: the hub's state changes of every job, and the committed samples of
// each running job (one small subscription each: only "something came" matters; its row is
// re-read from the store at most once a second).
class JobsFeed {
 public:
  JobsFeed(JobService* jobs, std::shared_ptr<std::atomic<bool>> stopping)
      : jobs_(jobs), hub_(jobs->hub()), stopping_(std::move(stopping)) {
    all_ = hub_->Subscribe(ProgressHub::kAllJobs, 4096, [this] { wake_.Notify(); });
  }
  ~JobsFeed() {
    hub_->Unsubscribe(all_);
    for (auto& [id, s] : running_) hub_->Unsubscribe(s);
  }

  bool Run(httplib::DataSink& sink) {
    // Subscribed first, listed second: no change falls between the two.
    std::string rows = "[";
    std::string token;
    bool first = true;
    do {
      v1::ListJobsRequest req;
      req.set_page_size(1000);
      req.set_page_token(token);
      auto page = jobs_->List(req);
      if (!page.ok()) return false;
      for (const v1::Job& j : page->jobs()) {
        if (!first) rows += ",";
        rows += Json(j);
        first = false;
        if (j.state() == v1::JOB_STATE_RUNNING) Track(j.id());
      }
      token = page->next_page_token();
    } while (!token.empty());
    if (!Send(sink, Event("jobs", rows + "]"))) return false;
    auto last_write = Clock::now();
    std::map<std::string, Clock::time_point> sent;  // a running job's last row
    std::set<std::string> due;                      // rows with new samples, not yet sent
    while (!stopping_->load()) {
      Subscription::Drained d = all_->Drain();
      std::set<std::string> now_rows(d.changed_jobs.begin(), d.changed_jobs.end());
      for (auto& [id, s] : running_) {
        Subscription::Drained r = s->Drain();
        if (!r.samples.empty() || r.overflowed || r.state_changed) due.insert(id);
      }
      const auto now = Clock::now();
      for (auto it = due.begin(); it != due.end();) {
        if (now - sent[*it] >= kRowInterval) {
          now_rows.insert(*it);
          it = due.erase(it);
        } else {
          ++it;
        }
      }
      for (const std::string& id : now_rows) {
        auto j = jobs_->Get(id);
        if (!j.ok()) continue;
        if (j->state() == v1::JOB_STATE_RUNNING) {
          Track(id);
        } else if (auto it = running_.find(id); it != running_.end()) {
          hub_->Unsubscribe(it->second);
          running_.erase(it);
          due.erase(id);
        }
        sent[id] = now;
        if (!Send(sink, Event("job", Json(*j)))) return false;
        last_write = now;
      }
      if (Clock::now() - last_write >= kKeepAlive) {
        if (!Send(sink, ": keep-alive\n\n")) return false;
        last_write = Clock::now();
      }
      wake_.WaitFor(due.empty() ? kPoll : std::min<Clock::duration>(kPoll, kRowInterval / 4));
    }
    return false;
  }

 private:
  void Track(const std::string& id) {
    if (running_.count(id)) return;
    running_[id] = hub_->Subscribe(id, 8, [this] { wake_.Notify(); });
  }

  JobService* jobs_;
  ProgressHub* hub_;
  std::shared_ptr<std::atomic<bool>> stopping_;
  Wake wake_;  // before the subscriptions: they notify it until unsubscribed
  std::shared_ptr<Subscription> all_;
  std::map<std::string, std::shared_ptr<Subscription>> running_;
};

// One open event stream, counted while its response lives (the provider holds it).
struct StreamSlot {
  std::shared_ptr<std::atomic<int>> open;
  ~StreamSlot() {
    if (open) open->fetch_sub(1);
  }
};

// A slot, or null (and a 503 in `res`) when `max` streams are open.
std::shared_ptr<StreamSlot> TakeStreamSlot(const std::shared_ptr<std::atomic<int>>& open, int max,
                                           httplib::Response& res) {
  if (open->fetch_add(1) >= max) {
    open->fetch_sub(1);
    Error(res, Status::Unavailable("too many live views open (" + std::to_string(max) +
                                   "); try again later"));
    res.set_header("Retry-After", "5");
    return nullptr;
  }
  auto slot = std::make_shared<StreamSlot>();  // built in place: no temporary to count down
  slot->open = open;
  return slot;
}

// One job's page feed: a WatchCursor, as `triax watch`.
struct JobStream {
  Wake wake;  // declared before the cursor, destroyed after it
  std::unique_ptr<WatchCursor> cursor;
};

struct CampaignStream {
  Wake wake;
  std::unique_ptr<CampaignCursor> cursor;
};

}  // namespace

HttpServer::HttpServer(JobService* jobs, HttpOptions opt) : jobs_(jobs), opt_(std::move(opt)) {}

HttpServer::~HttpServer() { Stop(); }

Status HttpServer::Start() {
  const size_t colon = opt_.listen.rfind(':');
  if (colon == std::string::npos)
    return Status::InvalidArgument("--http-listen: " + opt_.listen + " is not HOST:PORT");
  std::string host = opt_.listen.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  int port = 0;
  try {
    port = std::stoi(opt_.listen.substr(colon + 1));
  } catch (...) {
    return Status::InvalidArgument("--http-listen: " + opt_.listen + " has no port");
  }
  if (!opt_.tls_cert.empty()) {
    srv_ = std::make_unique<httplib::SSLServer>(opt_.tls_cert.c_str(), opt_.tls_key.c_str());
    if (!srv_->is_valid())
      return Status::InvalidArgument("--http-listen: cannot use the TLS certificate/key");
  } else {
    srv_ = std::make_unique<httplib::Server>();
  }
  const int threads = std::max(2, opt_.max_connections);
  srv_->new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
  srv_->set_write_timeout(5, 0);  // a tab that stops reading is dropped after 5 s
  srv_->set_read_timeout(5, 0);   // a read that waits longer ends the connection
  // The body limit: the pre-routing handler refuses a larger Content-Length before the
  // body is read; this is cpp-httplib's own backstop (it reads and discards past it).
  srv_->set_payload_max_length(kMaxBodyBytes);
  Routes();
  port_ = port == 0 ? srv_->bind_to_any_port(host) : (srv_->bind_to_port(host, port) ? port : -1);
  if (port_ <= 0) return Status::Unavailable("--http-listen: cannot listen on " + opt_.listen);
  thread_ = std::thread([this] { srv_->listen_after_bind(); });
  spdlog::info("http: serving the browser view on {}://{}:{}{}",
               opt_.tls_cert.empty() ? "http" : "https", host, port_,
               opt_.token.empty() ? "" : " (token required)");
  return Status::Ok();
}

void HttpServer::Stop() {
  if (!srv_) return;
  stopping_->store(true);
  srv_->stop();
  if (thread_.joinable()) thread_.join();
  srv_.reset();
}

void HttpServer::Routes() {
  httplib::Server& s = *srv_;
  s.set_default_headers({
      {"Content-Security-Policy",
       "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
       "connect-src 'self'; form-action 'self'; frame-ancestors 'none'; base-uri 'none'"},
      {"X-Content-Type-Options", "nosniff"},
      {"Referrer-Policy", "no-referrer"},
      {"Cache-Control", "no-store"},
  });
  const std::string token = opt_.token;
  const bool tls = !opt_.tls_cert.empty();
  s.set_pre_routing_handler([token](const httplib::Request& req, httplib::Response& res) {
    // No request of the view has a body past a login form. cpp-httplib reads a body after
    // this handler: a larger (or chunked, unbounded) one is answered 413 before it is read,
    // and the connection closed, so it is never buffered (before any auth).
    if (req.has_header("Content-Length") || req.has_header("Transfer-Encoding")) {
      const std::string len = req.get_header_value("Content-Length");
      char* end = nullptr;
      const unsigned long long n = std::strtoull(len.c_str(), &end, 10);
      if (req.has_header("Transfer-Encoding") || len.empty() || *end != '\0' || n > kMaxBodyBytes) {
        Error(res, Status(StatusCode::kInvalidArgument, "a request body is at most " +
                                                            std::to_string(kMaxBodyBytes) +
                                                            " bytes (and not chunked)"));
        res.status = 413;
        res.set_header("Connection", "close");
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    // Without a token the view is open to this machine only (triaxd refuses otherwise).
    // A page of another site whose name resolves to 127.0.0.1 (DNS rebinding) reaches it
    // with its own name in Host: only loopback names and literals are served.
    if (token.empty() && !IsLoopbackHost(HostPart(req.get_header_value("Host")))) {
      Error(res, Status(StatusCode::kUnauthenticated,
                        "this view answers only to a loopback Host (127.0.0.1, [::1], localhost)"));
      res.status = 421;
      return httplib::Server::HandlerResponse::Handled;
    }
    // A request that changes state (the login POST) from another site's page: refused.
    if (req.method != "GET" && req.method != "HEAD") {
      const std::string origin = req.get_header_value("Origin");
      if ((!origin.empty() && Authority(origin) != req.get_header_value("Host")) ||
          req.get_header_value("Sec-Fetch-Site") == "cross-site") {
        Error(res, Status(StatusCode::kUnauthenticated, "a cross-origin request is refused"));
        res.status = 403;
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    if (token.empty() || req.path == "/login" || req.path == "/static/app.css")
      return httplib::Server::HandlerResponse::Unhandled;
    std::string got;
    const std::string auth = req.get_header_value("Authorization");
    if (auth.rfind("Bearer ", 0) == 0) got = auth.substr(7);
    if (got.empty()) got = CookieToken(req);
    if (!got.empty() && ConstantTimeEquals(got, token))
      return httplib::Server::HandlerResponse::Unhandled;
    if (req.path.rfind("/api/", 0) == 0) {
      Error(res, Status(StatusCode::kUnauthenticated, "a token is required"));
    } else {
      res.status = 303;
      res.set_header("Location", "/login");
    }
    return httplib::Server::HandlerResponse::Handled;
  });

  // ---- pages and static files
  s.Get("/", [](const httplib::Request&, httplib::Response& res) { Page(res, "page:jobs"); });
  s.Get(R"(/jobs/([A-Za-z0-9_.-]+))",
        [](const httplib::Request&, httplib::Response& res) { Page(res, "page:job"); });
  s.Get(R"(/campaigns/([A-Za-z0-9_.-]+))",
        [](const httplib::Request&, httplib::Response& res) { Page(res, "page:campaign"); });
  s.Get(R"(/static/([A-Za-z0-9_.-]+))", [](const httplib::Request& req, httplib::Response& res) {
    const Asset* a = FindAsset(req.path);
    if (!a) {
      res.status = 404;
      return;
    }
    res.set_content(std::string(a->body), std::string(a->content_type).c_str());
  });
  s.Get("/login", [](const httplib::Request&, httplib::Response& res) { Page(res, "page:login"); });
  s.Post("/login", [token, tls](const httplib::Request& req, httplib::Response& res) {
    // The token only in the form body: one in the URL (logged, kept in history, sent as
    // Referer) is refused, whatever the body holds.
    if (const size_t q = req.target.find('?'); q != std::string::npos) {
      Error(res, Status::InvalidArgument("a token in a URL is refused: POST it as the form's "
                                         "'token' field"));
      return;
    }
    const std::string got = req.get_param_value("token");
    res.status = 303;
    if (token.empty() || !ConstantTimeEquals(got, token)) {
      spdlog::warn("http: a login from {} with a wrong token", req.remote_addr);
      res.set_header("Location", "/login#wrong");
      return;
    }
    res.set_header("Set-Cookie", std::string(kCookie) + "=" + token +
                                     "; Path=/; HttpOnly; SameSite=Strict" +
                                     (tls ? "; Secure" : ""));
    res.set_header("Location", "/");
  });

  // ---- JSON
  s.Get("/api/jobs", [this](const httplib::Request& req, httplib::Response& res) {
    v1::ListJobsRequest lr;
    lr.set_campaign_id(req.get_param_value("campaign"));
    std::string out = "[";
    bool first = true;
    std::string page_token;
    do {
      lr.set_page_size(1000);
      lr.set_page_token(page_token);
      auto page = jobs_->List(lr);
      if (!page.ok()) return Error(res, page.status());
      for (const v1::Job& j : page->jobs()) {
        if (!first) out += ",";
        out += Json(j);
        first = false;
      }
      page_token = page->next_page_token();
    } while (!page_token.empty());
    res.set_content(out + "]", "application/json");
  });
  s.Get(R"(/api/jobs/([A-Za-z0-9_.-]+))",
        [this](const httplib::Request& req, httplib::Response& res) {
          auto j = jobs_->Get(req.matches[1]);
          if (!j.ok()) return Error(res, j.status());
          res.set_content(Json(*j), "application/json");
        });
  s.Get("/api/campaigns", [this](const httplib::Request&, httplib::Response& res) {
    v1::ListCampaignsRequest lr;
    lr.set_page_size(1000);
    auto c = jobs_->ListCampaigns(lr);
    if (!c.ok()) return Error(res, c.status());
    res.set_content(Json(*c), "application/json");
  });
  s.Get(R"(/api/campaigns/([A-Za-z0-9_.-]+))",
        [this](const httplib::Request& req, httplib::Response& res) {
          auto c = jobs_->GetCampaign(req.matches[1]);
          if (!c.ok()) return Error(res, c.status());
          res.set_content(Json(*c), "application/json");
        });
  // The campaign's CSL analysis (`triax analyze csl`): its points and four fits, for the
  // campaign page's chart.
  s.Get(R"(/api/campaigns/([A-Za-z0-9_.-]+)/csl)",
        [this](const httplib::Request& req, httplib::Response& res) {
          v1::AnalyzeRequest ar;
          ar.set_campaign_id(req.matches[1]);
          ar.set_kind(v1::ANALYSIS_KIND_CSL);
          AnalysisService analysis(jobs_->store());
          auto r = analysis.Analyze(ar);
          if (!r.ok()) return Error(res, r.status());
          res.set_content(Json(*r), "application/json");
        });

  // ---- live feeds (Server-Sent Events)
  auto sse_headers = [](httplib::Response& res) { res.set_header("X-Accel-Buffering", "no"); };
  const int max_streams = std::max(1, std::max(2, opt_.max_connections) - kReservedThreads);
  auto streams = streams_;
  s.Get("/api/events/jobs",
        [this, sse_headers, streams, max_streams](const httplib::Request&, httplib::Response& res) {
          auto slot = TakeStreamSlot(streams, max_streams, res);
          if (!slot) return;
          sse_headers(res);
          auto stopping = stopping_;
          JobService* jobs = jobs_;
          res.set_chunked_content_provider("text/event-stream",
                                           [jobs, stopping, slot](size_t, httplib::DataSink& sink) {
                                             JobsFeed feed(jobs, stopping);
                                             feed.Run(sink);
                                             return false;  // the feed ends with the connection
                                           });
        });
  s.Get(R"(/api/jobs/([A-Za-z0-9_.-]+)/events)",
        [this, sse_headers, streams, max_streams](const httplib::Request& req,
                                                  httplib::Response& res) {
          auto slot = TakeStreamSlot(streams, max_streams, res);
          if (!slot) return;
          // Resume after the last sample the page saw (EventSource's Last-Event-ID), else from_seq.
          int64_t from = 0;
          try {
            const std::string last = req.get_header_value("Last-Event-ID");
            if (!last.empty())
              from = std::stoll(last) + 1;
            else if (req.has_param("from_seq"))
              from = std::stoll(req.get_param_value("from_seq"));
          } catch (...) {
            return Error(res, Status::InvalidArgument("from_seq / Last-Event-ID is not a number"));
          }
          auto st = std::make_shared<JobStream>();
          v1::WatchJobRequest wr;
          wr.set_id(req.matches[1]);
          wr.set_from_seq(from);
          Wake* wake = &st->wake;
          auto cursor = jobs_->Watch(wr, [wake] { wake->Notify(); });
          if (!cursor.ok()) return Error(res, cursor.status());
          st->cursor = std::move(*cursor);
          sse_headers(res);
          auto stopping = stopping_;
          JobService* jobs = jobs_;
          const std::string job_id = req.matches[1];
          res.set_chunked_content_provider(
              "text/event-stream",
              [st, stopping, slot, jobs, job_id](size_t, httplib::DataSink& sink) {
                auto last_write = Clock::now();
                // The job's row (progress, ETA) follows its samples, re-read from the store
                // at most once per kRowInterval: the cursor itself sends it on state
                // changes only, and the page's bar would stand still while the job runs.
                bool row_due = false;
                auto row_sent = Clock::now();
                auto send_row = [&]() {
                  if (!row_due || Clock::now() - row_sent < kRowInterval) return true;
                  row_due = false;
                  row_sent = Clock::now();
                  auto j = jobs->Get(job_id);
                  if (!j.ok()) return true;
                  last_write = row_sent;
                  return Send(sink, Event("job", Json(*j)));
                };
                while (!stopping->load()) {
                  v1::WatchEvent ev;
                  auto k = st->cursor->Next(&ev);
                  if (!k.ok()) {
                    spdlog::warn("http: job stream: {}", k.status().ToString());
                    return false;
                  }
                  if (*k == WatchCursor::Kind::kEnd) {
                    Send(sink, Event("end", "{}"));
                    sink.done();
                    return true;
                  }
                  if (*k == WatchCursor::Kind::kEvent) {
                    const bool ok =
                        ev.has_sample()
                            ? Send(sink, Event("sample", Json(ev.sample()), ev.sample().seq()))
                            : Send(sink, Event("job", Json(ev.job())));
                    if (!ok) return false;
                    last_write = Clock::now();
                    if (ev.has_sample()) row_due = true;
                    if (!send_row()) return false;
                    continue;
                  }
                  if (!send_row()) return false;
                  if (Clock::now() - last_write >= kKeepAlive) {
                    if (!Send(sink, ": keep-alive\n\n")) return false;
                    last_write = Clock::now();
                  }
                  st->wake.WaitFor(row_due ? kRowInterval / 4 : kPoll);
                }
                return false;
              },
              [st](bool) { st->cursor->Close(); });
        });
  s.Get(R"(/api/campaigns/([A-Za-z0-9_.-]+)/events)",
        [this, sse_headers, streams, max_streams](const httplib::Request& req,
                                                  httplib::Response& res) {
          auto slot = TakeStreamSlot(streams, max_streams, res);
          if (!slot) return;
          auto st = std::make_shared<CampaignStream>();
          v1::WatchCampaignRequest wr;
          wr.set_id(req.matches[1]);
          Wake* wake = &st->wake;
          auto cursor = jobs_->WatchCampaign(wr, [wake] { wake->Notify(); });
          if (!cursor.ok()) return Error(res, cursor.status());
          st->cursor = std::move(*cursor);
          sse_headers(res);
          auto stopping = stopping_;
          JobService* jobs = jobs_;
          const std::string id = req.matches[1];
          res.set_chunked_content_provider(
              "text/event-stream",
              [st, stopping, jobs, id, slot](size_t, httplib::DataSink& sink) {
                // The campaign's jobs first (after the cursor subscribed: no change is lost).
                std::string rows = "[";
                bool first = true;
                std::string page_token;
                do {
                  v1::ListJobsRequest lr;
                  lr.set_campaign_id(id);
                  lr.set_page_size(1000);
                  lr.set_page_token(page_token);
                  auto page = jobs->List(lr);
                  if (!page.ok()) return false;
                  for (const v1::Job& j : page->jobs()) {
                    if (!first) rows += ",";
                    rows += Json(j);
                    first = false;
                  }
                  page_token = page->next_page_token();
                } while (!page_token.empty());
                if (!Send(sink, Event("jobs", rows + "]"))) return false;
                auto last_write = Clock::now();
                while (!stopping->load()) {
                  v1::CampaignEvent ev;
                  auto k = st->cursor->Next(&ev);
                  if (!k.ok()) return false;
                  if (*k == CampaignCursor::Kind::kEnd) {
                    Send(sink, Event("end", "{}"));
                    sink.done();
                    return true;
                  }
                  if (*k == CampaignCursor::Kind::kEvent) {
                    if (!Send(sink, Event("campaign", Json(ev.campaign())))) return false;
                    if (ev.has_job() && !Send(sink, Event("job", Json(ev.job())))) return false;
                    last_write = Clock::now();
                    continue;
                  }
                  if (Clock::now() - last_write >= kKeepAlive) {
                    if (!Send(sink, ": keep-alive\n\n")) return false;
                    last_write = Clock::now();
                  }
                  st->wake.WaitFor(kPoll);
                }
                return false;
              },
              [st](bool) { st->cursor->Close(); });
        });
}

}  // namespace triax::server

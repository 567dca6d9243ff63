// HttpServer: the browser view of triaxd (`--http-listen ADDR:PORT`, off by default).
//
// Pages (static HTML + /static/app.js; every stored string reaches the page as JSON and is
// put in with textContent, never as markup; CSP forbids inline scripts):
//   /                  the jobs table, live (state, N, P_c, progress, ETA, e_0, q_crit, e_crit)
//   /jobs/ID           the four charts of `triax plot`, history then live, and the result
//   /campaigns/ID      its jobs and progress, and the CSL chart (e, e_WOR against log p)
//   /login             the token form (when a token is set); sets an HTTP-only cookie
// Feeds (JSON; Server-Sent Events for the live ones):
//   /api/jobs, /api/jobs/ID, /api/campaigns, /api/campaigns/ID
//   /api/events/jobs            `jobs` (the whole table) then `job` per change: the hub's
//                               state changes of every job, and a running job's committed
//                               samples (its row at most once a second)
//   /api/jobs/ID/events         a WatchCursor (the same as `triax watch`): `job`, then
//                               `sample` events with `id: seq`, then `job` per state change,
//                               `end` last; a reconnecting EventSource sends Last-Event-ID
//                               and resumes at seq + 1: no gap, no duplicate
//   /api/campaigns/ID/events    a CampaignCursor: `campaign` + `job` per state change, `end`
// Every feed comes from the ProgressHub and the store, as the gRPC streams do; nothing polls
// the database. A slow or closed tab costs its bounded cursor buffer (`watcher_buffer`
// samples, then it resyncs from the store) and one connection thread until the next write
// fails (a keep-alive comment every 10 s); at most `max_connections` are served at once.
//
// Limits (issue 30): a request body is at most 16 KiB (413 before it is read, before auth);
// at most max_connections - 8 event streams at once (503 with Retry-After past that), so 8
// handler threads always serve pages and JSON; without a token only a loopback Host
// (127.0.0.1, [::1], localhost) is answered (421 otherwise: DNS rebinding); a POST whose
// Origin is not the Host, or that is Sec-Fetch-Site: cross-site, is refused (403); a login
// with anything in its URL's query is refused (400). Not bounded yet (cpp-httplib 0.11.4's
// thread-per-connection reader): a slow client holds a thread while it sends its request
// head (5 s a read, no deadline for the whole head), and the header lines' count.
//
// Access: with an empty token (loopback only; triaxd refuses otherwise) everything is open.
// With a token, every request but /login and /static/app.css must carry it as
// "Authorization: Bearer TOKEN" or in the `triax_token` cookie that POST /login sets
// (HttpOnly, SameSite=Strict, Secure under TLS); never in a URL. TLS with cert + key files.
//
// Thread safety: Start/Stop from one thread; the handlers run on the server's own threads.
#pragma once

#include <atomic>
#include <memory>
#include <string>
#include <thread>

#include "core/status.h"
#include "server/jobs/job_service.h"

namespace httplib {
class Server;
}

namespace triax::server {

struct HttpOptions {
  std::string listen;             // HOST:PORT; port 0 picks a free one
  std::string token;              // empty: no check (loopback only)
  std::string tls_cert, tls_key;  // PEM files: serve HTTPS
  int max_connections = 32;       // handler threads (each live page holds one)
};

class HttpServer {
 public:
  HttpServer(JobService* jobs, HttpOptions opt);
  ~HttpServer();  // Stop()
  // Binds and starts serving on its own thread. Unavailable when it cannot bind,
  // InvalidArgument for a bad address.
  Status Start();
  int port() const { return port_; }
  // Ends the live streams (within ~0.5 s) and stops the server. Idempotent.
  void Stop();

 private:
  void Routes();
  JobService* jobs_;
  HttpOptions opt_;
  std::unique_ptr<httplib::Server> srv_;
  std::thread thread_;
  int port_ = 0;
  std::shared_ptr<std::atomic<bool>> stopping_ = std::make_shared<std::atomic<bool>>(false);
  std::shared_ptr<std::atomic<int>> streams_ = std::make_shared<std::atomic<int>>(0);  // open SSE
};

}  // namespace triax::server

// service_bench: the service's figures, printed as a table (not part of ctest).
//   1. submissions per second to a real triaxd (sequential, and from 8 client threads);
//   2. watchers held at once on one running job, each getting every sample, with the
//      latency from a sample's creation (job start + its wall_time_s) to its receipt;
//   3. bytes of database per sample (SqliteStore, 100k samples in batches of 64).
// Usage: service_bench [--watchers W] [--submits N]
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <thread>

#include "server/store/sqlite_store.h"
#include "testutil/service_fakes.h"
#include "testutil/triaxd_process.h"
#include "triax/v1/triax.grpc.pb.h"

using namespace std::chrono_literals;
namespace v1 = triax::v1;

namespace {

double NowMs() {
  return std::chrono::duration<double, std::milli>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

v1::JobSpec Tiny(double stop_strain) {
  v1::JobSpec s;
  s.set_num_clumps(30);
  s.mutable_shear()->set_inertial_number(5e-3);  // faster shear loses P_c: SERVO_STALLED
  s.mutable_shear()->set_stop_strain(stop_strain);
  return s;
}

std::unique_ptr<triax::testutil::TriaxdProcess> Daemon(const std::string& dir) {
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return triax::testutil::TriaxdProcess::Start(
      TRIAXD_PATH,
      {"--listen", "127.0.0.1:0", "--db", dir + "/triax.db", "--workers", "1", "--max-queue",
       "1000000", "--log-level", "warn", "--watcher-buffer", "256"},
      dir + "/triaxd.log");
}

}  // namespace

int main(int argc, char** argv) {
  int watchers = 200, submits = 500;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--watchers")) watchers = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--submits")) submits = std::atoi(argv[i + 1]);
  }
  const std::string base = std::filesystem::temp_directory_path() / "triax_service_bench";

  // 1. Submissions.
  {
    auto d = Daemon(base + "/submit");
    if (!d) return 1;
    auto ch = grpc::CreateChannel(d->address(), grpc::InsecureChannelCredentials());
    auto stub = v1::Triax::NewStub(ch);
    v1::SubmitJobRequest req;
    *req.mutable_spec() = Tiny(0.05);
    auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < submits; ++i) {
      grpc::ClientContext ctx;
      v1::SubmitJobResponse r;
      if (!stub->SubmitJob(&ctx, req, &r).ok()) return 1;
    }
    const double seq_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::atomic<int> ok{0};
    t0 = std::chrono::steady_clock::now();
    std::vector<std::thread> th;
    for (int t = 0; t < 8; ++t)
      th.emplace_back([&] {
        auto s = v1::Triax::NewStub(ch);
        for (int i = 0; i < submits / 8; ++i) {
          grpc::ClientContext ctx;
          v1::SubmitJobResponse r;
          if (s->SubmitJob(&ctx, req, &r).ok()) ++ok;
        }
      });
    for (auto& t : th) t.join();
    const double par_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf(
        "submissions (each committed, synchronous=FULL): sequential %d in %.2f s = %.0f /s; "
        "8 client threads %d in %.2f s = %.0f /s\n",
        submits, seq_s, submits / seq_s, ok.load(), par_s, ok / par_s);
  }

  // 2. Watchers held at once.
  {
    auto d = Daemon(base + "/watch");
    if (!d) return 1;
    auto ch = grpc::CreateChannel(d->address(), grpc::InsecureChannelCredentials());
    auto stub = v1::Triax::NewStub(ch);
    grpc::ClientContext sctx;
    v1::SubmitJobRequest req;
    *req.mutable_spec() = Tiny(0.2);  // ~106 samples
    v1::SubmitJobResponse resp;
    if (!stub->SubmitJob(&sctx, req, &resp).ok()) return 1;
    std::vector<std::vector<double>> lat(watchers);
    std::vector<int> counts(watchers, 0);
    std::vector<bool> complete(watchers, false);
    std::atomic<int> connected{0}, peak{0}, live{0};
    std::vector<std::thread> th;
    for (int w = 0; w < watchers; ++w)
      th.emplace_back([&, w] {
        grpc::ClientContext ctx;
        ctx.set_deadline(std::chrono::system_clock::now() + 120s);
        v1::WatchJobRequest wr;
        wr.set_id(resp.id());
        auto reader = stub->WatchJob(&ctx, wr);
        v1::WatchEvent ev;
        int64_t started_ms = 0, next = 0;
        bool first = true;
        while (reader->Read(&ev)) {
          if (first) {
            first = false;
            ++connected;
            int now_live = ++live;
            int p = peak.load();
            while (now_live > p && !peak.compare_exchange_weak(p, now_live)) {
            }
          }
          if (ev.has_job()) {
            started_ms = ev.job().started_unix_ms();
            if (ev.job().state() == v1::JOB_STATE_COMPLETED)
              complete[w] = next == ev.job().num_samples();
            continue;
          }
          if (ev.sample().seq() != next) break;
          ++next;
          // Live samples only (history replayed to a late watcher is not latency).
          if (started_ms > 0) {
            const double l = NowMs() - (started_ms + 1000 * ev.sample().wall_time_s());
            if (l < 5000) lat[w].push_back(l);
          }
        }
        --live;
        counts[w] = static_cast<int>(next);
        (void)reader->Finish();
      });
    for (auto& t : th) t.join();
    std::vector<double> all;
    int full = 0;
    for (int w = 0; w < watchers; ++w) {
      all.insert(all.end(), lat[w].begin(), lat[w].end());
      full += complete[w] ? 1 : 0;
    }
    std::sort(all.begin(), all.end());
    auto pct = [&](double p) {
      return all.empty() ? 0.0 : all[std::min(all.size() - 1, size_t(p * all.size()))];
    };
    std::printf(
        "watchers: %d opened, %d held at once, %d got every sample (%d each) and the final state; "
        "sample->watcher latency p50 %.1f ms, p99 %.1f ms, max %.1f ms (includes the 0.2 s commit "
        "batching)\n",
        watchers, peak.load(), full, counts[0], pct(0.5), pct(0.99), all.empty() ? 0 : all.back());
  }

  // 3. Bytes per sample.
  {
    const std::string path = base + "/bytes.db";
    std::filesystem::remove(path);
    constexpr int kN = 100000;
    uintmax_t before;
    {
      auto s = triax::server::SqliteStore::Open(path);
      triax::server::JobRecord r;
      r.id = "j-bench";
      r.spec = Tiny(0.8);
      (void)(*s)->CreateJob(&r);
    }
    before = std::filesystem::file_size(path);
    auto t0 = std::chrono::steady_clock::now();
    {
      auto s = triax::server::SqliteStore::Open(path);
      std::vector<v1::Sample> batch;
      for (int i = 0; i < kN; ++i) {
        v1::Sample x = triax::testutil::FakeSample(1, i, kN);
        x.set_p_pa(1e5 + i * 0.37);
        x.set_e(0.6 + 1e-6 * i);
        x.set_e_wor(0.55 + 1e-6 * i);
        x.set_z(4.1 + 1e-7 * i);
        x.set_z_m(4.5 + 1e-7 * i);
        x.set_unbalanced(0.01 / (1 + i));
        x.set_sigma_x_pa(1e5 + i);
        x.set_sigma_y_pa(1e5 - i);
        x.set_sigma_z_pa(2e5 + i);
        x.set_time_s(1e-5 * i);
        x.set_wall_time_s(0.01 * i);
        batch.push_back(x);
        if (batch.size() == 64) {
          (void)(*s)->AppendSamples("j-bench", batch);
          batch.clear();
        }
      }
      (void)(*s)->AppendSamples("j-bench", batch);
    }
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const uintmax_t after = std::filesystem::file_size(path);
    std::printf(
        "store: %d samples (18 fields each) in batches of 64: %.1f bytes of database per sample; "
        "%.0f samples/s written\n",
        kN, static_cast<double>(after - before) / kN, kN / secs);
  }
  return 0;
}

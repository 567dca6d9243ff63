// `triax list [--state S] [--campaign C] [--limit N] [--json]`: the daemon's jobs, newest
// first (as kubectl and git log); --limit N keeps the N newest. The table fits the terminal
// ($COLUMNS, else its width, else 80 columns): the name takes what is left and is cut with
// "…"; P_c in kPa. --json prints every field, in the same order (newest first).
#include <fmt/format.h>
#include <grpcpp/grpcpp.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <iostream>
#include <vector>

#include "client/remote.h"
#include "client/report/print.h"
#include "client/report/progress.h"
#include "client/report/table.h"

namespace triax::client {
namespace {

// The table's headers: short, so that a row fits 80 columns (the Job fields they show:
// id, state, spec.num_clumps, spec.confining_pressure_pa in kPa, last_sample.phase, progress
// and eta_s of the current phase, spec.name; `show ID` and --json carry every field).
const std::vector<std::string> kHeader = {"id",    "state",    "N",   "P_c[kPa]",
                                          "phase", "progress", "eta", "name"};

// The first `width` display columns of `s` (UTF-8 aware), ending in "…" when cut.
std::string Fit(const std::string& s, int width) {
  auto columns = [](const std::string& t) {
    int n = 0;
    for (unsigned char c : t) n += (c & 0xC0) != 0x80;
    return n;
  };
  if (columns(s) <= width) return s;
  if (width <= 1) return width == 1 ? "…" : "";
  std::string out;
  int n = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if ((c & 0xC0) != 0x80) {
      if (n == width - 1) break;
      ++n;
    }
    out += s[i];
  }
  return out + "…";
}

}  // namespace

int RunList(const RemoteOptions& o, const ListArgs& a) {
  v1::JobState state = v1::JOB_STATE_UNSPECIFIED;
  std::string upper = a.state;  // case-insensitive; the JOB_STATE_ prefix is optional
  for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  if (upper.rfind("JOB_STATE_", 0) != 0) upper = "JOB_STATE_" + upper;
  if (!a.state.empty() &&
      (!v1::JobState_Parse(upper, &state) || state == v1::JOB_STATE_UNSPECIFIED)) {
    std::cerr << "triax: --state: " << a.state
              << " is not one of QUEUED, RUNNING, COMPLETED, FAILED, CANCELLED\n";
    return 2;
  }
  if (a.limit < 0) {
    std::cerr << "triax: --limit: " << a.limit << " is negative\n";
    return 2;
  }
  auto stub = MakeStub(o);
  std::string token;
  std::vector<v1::Job> jobs;  // oldest first, as ListJobs pages them
  do {
    grpc::ClientContext ctx;
    PrepareContext(&ctx, o);
    v1::ListJobsRequest req;
    req.set_state(state);
    req.set_campaign_id(a.campaign);
    req.set_page_size(1000);
    req.set_page_token(token);
    v1::ListJobsResponse resp;
    grpc::Status st = stub->ListJobs(&ctx, req, &resp);
    if (!st.ok()) return PrintError(st);
    for (auto& j : *resp.mutable_jobs()) jobs.push_back(std::move(j));
    // Only the newest are kept: drop the oldest as pages come.
    if (a.limit > 0 && static_cast<int>(jobs.size()) > a.limit)
      jobs.erase(jobs.begin(), jobs.end() - a.limit);
    token = resp.next_page_token();
  } while (!token.empty());
  std::reverse(jobs.begin(), jobs.end());  // newest first
  if (a.json) {
    std::printf("[");
    for (size_t i = 0; i < jobs.size(); ++i)
      std::printf("%s%s", i ? "," : "", JobToJson(jobs[i]).c_str());
    std::printf("]\n");
    return 0;
  }
  std::vector<std::vector<std::string>> rows;
  for (const v1::Job& j : jobs) {
    const bool has_phase = j.has_last_sample() && j.last_sample().phase() != v1::PHASE_UNSPECIFIED;
    rows.push_back({j.id(), StateName(j.state()), std::to_string(j.spec().num_clumps()),
                    fmt::format("{:g}", j.spec().confining_pressure_pa() / 1e3),
                    has_phase ? PhaseName(j.last_sample().phase()) : "-",
                    fmt::format("{:.1f}%", 100 * j.progress()), FormatEta(j.eta_s()),
                    Printable(j.spec().name())});
  }
  // The name column gets what the others leave of the width (at least 4 columns).
  std::vector<size_t> widths(kHeader.size());
  for (size_t c = 0; c < kHeader.size(); ++c) {
    widths[c] = kHeader[c].size();
    for (const auto& r : rows) widths[c] = std::max(widths[c], r[c].size());
  }
  int used = 0;
  for (size_t c = 0; c + 1 < kHeader.size(); ++c) used += static_cast<int>(widths[c]) + 2;
  const int name_width = std::max(4, TerminalWidth(STDOUT_FILENO) - used);
  for (auto& r : rows) r.back() = Fit(r.back(), name_width);
  std::fputs(TableText(kHeader, rows).c_str(), stdout);
  return 0;
}

}  // namespace triax::client

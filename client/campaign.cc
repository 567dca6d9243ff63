// `triax campaign submit|list|show|cancel|watch` (campaigns are stored objects in the daemon).
#include <fcntl.h>
#include <google/protobuf/struct.pb.h>
#include <google/protobuf/util/json_util.h>
#include <grpcpp/grpcpp.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>

#include "client/remote.h"
#include "client/report/print.h"
#include "client/report/table.h"
#include "client/spec_input.h"
#include "triax/v1/json.h"
#include "triaxial/spec_fields.h"

namespace triax::client {
namespace {

// "FIELD=VALUE" -> that field of *spec set (spec_fields.h: FIELD is a path like
// shear.inertial_number, its flag spelling or an alias). The value is set on the message by
// reflection, never pasted into JSON. False with *err naming the problem.
bool ParseSet(const std::string& kv, v1::JobSpec* spec, std::string* err) {
  const auto eq = kv.find('=');
  if (eq == std::string::npos || eq == 0) {
    *err = "--set " + kv + ": expected FIELD=VALUE";
    return false;
  }
  Status st = protocol::SetSpecField(spec, kv.substr(0, eq), kv.substr(eq + 1));
  if (!st.ok()) {
    *err = "--set " + kv + ": " + st.message();
    return false;
  }
  return true;
}

// "FIELD=v1,v2,..." -> a sweep axis (FIELD one of protocol::SweepableFields(), or its flag
// spelling; pressures take units: confining_pressure_pa=40kPa,100kPa).
bool ParseAxis(const std::string& kv, v1::SweepAxis* out, std::string* err) {
  const auto eq = kv.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == kv.size()) {
    *err = "--axis " + kv + ": expected FIELD=V1,V2,...";
    return false;
  }
  const std::string field = protocol::SweepFieldName(kv.substr(0, eq));
  if (field.empty()) {
    std::string known;
    for (const auto& k : protocol::SweepableFields()) known += (known.empty() ? "" : ", ") + k;
    *err = "--axis " + kv + ": '" + kv.substr(0, eq) + "' is not sweepable (one of: " + known + ")";
    return false;
  }
  const auto targets = protocol::SweepTargets(field);
  const bool pressure = targets.size() == 1 && targets[0]->pressure;
  out->set_field(field);
  std::stringstream ss(kv.substr(eq + 1));
  std::string v;
  while (std::getline(ss, v, ',')) {
    double x = 0;
    if (pressure) {
      auto p = protocol::ParsePressure(v, field);
      if (!p.ok()) {
        *err = "--axis " + kv + ": " + p.status().message();
        return false;
      }
      x = *p;
    } else {
      char* end = nullptr;
      x = std::strtod(v.c_str(), &end);
      if (v.empty() || !end || *end != '\0') {
        *err = "--axis " + kv + ": '" + v + "' is not a number";
        return false;
      }
    }
    out->add_values(x);
  }
  return true;
}

// The CLI's spelling of a sweep mode (cross, one-at-a-time) or its proto name.
bool ParseMode(const std::string& m, v1::SweepMode* out) {
  std::string u = m;
  for (char& c : u)
    c = c == '-' ? '_' : static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  if (u == "CROSS" || u == "CROSS_PRODUCT" || u == "SWEEP_MODE_CROSS_PRODUCT") {
    *out = v1::SWEEP_MODE_CROSS_PRODUCT;
    return true;
  }
  if (u == "ONE_AT_A_TIME" || u == "SWEEP_MODE_ONE_AT_A_TIME") {
    *out = v1::SWEEP_MODE_ONE_AT_A_TIME;
    return true;
  }
  return false;
}
constexpr const char* kModes =
    "cross, one-at-a-time (or SWEEP_MODE_CROSS_PRODUCT, SWEEP_MODE_ONE_AT_A_TIME)";

std::string CampaignStateName(v1::CampaignState s) {
  const std::string n = v1::CampaignState_Name(s);
  return n.rfind("CAMPAIGN_STATE_", 0) == 0 ? n.substr(15) : n;
}

std::string Duration(double s) {
  if (s < 0) return "--";
  char buf[32];
  if (s < 90)
    std::snprintf(buf, sizeof buf, "%.0fs", s);
  else if (s < 5400)
    std::snprintf(buf, sizeof buf, "%.0fm", s / 60);
  else
    std::snprintf(buf, sizeof buf, "%.1fh", s / 3600);
  return buf;
}

std::string CampaignLine(const v1::Campaign& c) {
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "%d/%d completed, %d failed, %d cancelled, %d running, %d queued | %5.1f%% | "
                "ETA %s",
                c.completed(), c.total(), c.failed(), c.cancelled(), c.running(), c.queued(),
                100.0 * c.progress(), Duration(c.eta_s()).c_str());
  return buf;
}

std::string Fmt(const char* fmt, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, v);
  return buf;
}

std::string Clock(int64_t unix_ms) {
  if (unix_ms <= 0) return "--";
  const std::time_t t = unix_ms / 1000;
  std::tm tm{};
  localtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", &tm);
  return buf;
}

}  // namespace

int RunCampaignSubmit(const RemoteOptions& o, const CampaignSubmitArgs& a) {
  v1::SubmitCampaignRequest req;
  std::error_code ec;
  const bool looks_like_file = a.preset.find('/') != std::string::npos ||
                               (a.preset.size() > 5 && a.preset.ends_with(".json"));
  if (std::filesystem::is_regular_file(a.preset, ec) || looks_like_file) {
    auto text = ReadTextFile(a.preset);
    if (!text.ok()) {
      std::cerr << "triax: " << text.status().message() << "\n";
      return 2;
    }
    // The command line's rules: pressures with units (no bare number below 1 kPa), enum
    // values as the flags spell them, proto names only, no trailing comma.
    if (Status ps = protocol::ApplySpecRulesInJson(&*text, v1::SubmitCampaignRequest::descriptor());
        !ps.ok()) {
      std::cerr << "triax: " << a.preset << ": " << ps.message() << "\n";
      return 2;
    }
    std::string err = v1::FromJson(*text, &req);
    // The CLI's spelling of the mode ("mode": "cross", "one-at-a-time") is accepted in a file
    // too: when the file does not parse as it is and its mode is such a string, the mode is
    // taken out (through a Struct, which keeps every other value) and the rest parsed again.
    google::protobuf::Struct raw;
    if (!err.empty() && google::protobuf::util::JsonStringToMessage(*text, &raw).ok() &&
        raw.fields().contains("mode") && raw.fields().at("mode").has_string_value()) {
      v1::SweepMode mode;
      if (!ParseMode(raw.fields().at("mode").string_value(), &mode)) {
        std::cerr << "triax: " << a.preset << ": mode: '" << raw.fields().at("mode").string_value()
                  << "' is not one of " << kModes << "\n";
        return 2;
      }
      raw.mutable_fields()->erase("mode");
      std::string rest;
      (void)google::protobuf::util::MessageToJsonString(raw, &rest);
      err = v1::FromJson(rest, &req);
      req.set_mode(mode);
    }
    if (!err.empty()) {
      std::cerr << "triax: " << a.preset << " is not a valid campaign: " << err << "\n";
      return 2;
    }
  } else {
    req.set_preset(a.preset);
  }
  if (a.scale) req.set_scale(*a.scale);
  if (!a.name.empty()) req.set_name(a.name);
  if (req.name().empty()) req.set_name(req.preset().empty() ? "campaign" : req.preset());
  for (const std::string& kv : a.sets) {
    std::string err;
    if (!ParseSet(kv, req.mutable_base(), &err)) {
      std::cerr << "triax: " << err << "\n";
      return 2;
    }
  }
  for (const std::string& kv : a.axes) {
    std::string err;
    if (!ParseAxis(kv, req.add_axes(), &err)) {
      std::cerr << "triax: " << err << "\n";
      return 2;
    }
  }
  if (!a.mode.empty()) {
    v1::SweepMode mode;
    if (!ParseMode(a.mode, &mode)) {
      std::cerr << "triax: --mode: '" << a.mode << "' is not one of " << kModes << "\n";
      return 2;
    }
    req.set_mode(mode);
  }
  auto stub = MakeStub(o);
  grpc::ClientContext ctx;
  PrepareContext(&ctx, o, 120);
  v1::SubmitCampaignResponse resp;
  grpc::Status st = stub->SubmitCampaign(&ctx, req, &resp);
  if (!st.ok()) return PrintError(st);
  std::printf("campaign %s (%d jobs): %s\n", resp.id().c_str(), resp.job_ids_size(),
              resp.description().c_str());
  if (a.watch) return RunCampaignWatch(o, resp.id());
  if (!a.quiet)
    for (const std::string& id : resp.job_ids()) std::printf("%s\n", id.c_str());
  return 0;
}

int RunCampaignList(const RemoteOptions& o, bool json) {
  auto stub = MakeStub(o);
  std::vector<v1::Campaign> all;
  std::string token;
  do {
    grpc::ClientContext ctx;
    PrepareContext(&ctx, o);
    v1::ListCampaignsRequest req;
    req.set_page_size(1000);
    req.set_page_token(token);
    v1::ListCampaignsResponse resp;
    grpc::Status st = stub->ListCampaigns(&ctx, req, &resp);
    if (!st.ok()) return PrintError(st);
    for (auto& c : *resp.mutable_campaigns()) all.push_back(std::move(c));
    token = resp.next_page_token();
  } while (!token.empty());
  if (json) {
    std::printf("[");
    for (size_t i = 0; i < all.size(); ++i)
      std::printf("%s%s", i ? "," : "", MessageToJson(all[i]).c_str());
    std::printf("]\n");
    return 0;
  }
  // Headed by the Campaign fields' proto names (client/report/table.h).
  static const std::vector<Column> kColumns = {
      {"id"},
      {"state"},
      {"completed"},
      {"failed"},
      {"cancelled"},
      {"running"},
      {"queued"},
      {"total"},
      {"progress", Column::Format::kPercent},
      {"eta_s", Column::Format::kDuration},
      {"created_unix_ms", Column::Format::kClock},
      {"name"},
  };
  std::vector<const google::protobuf::Message*> rows;
  for (const v1::Campaign& c : all) rows.push_back(&c);
  std::fputs(MessageTable(v1::Campaign::descriptor(), kColumns, rows).c_str(), stdout);
  return 0;
}

int RunCampaignCancel(const RemoteOptions& o, const std::string& id) {
  auto stub = MakeStub(o);
  grpc::ClientContext ctx;
  PrepareContext(&ctx, o);
  v1::CancelCampaignRequest req;
  req.set_id(id);
  v1::Campaign c;
  grpc::Status st = stub->CancelCampaign(&ctx, req, &c);
  if (!st.ok()) return PrintError(st);
  // CancelCampaign returns at once; its running jobs stop within about a second.
  const auto deadline = std::chrono::steady_clock::now() + kCancelWait;
  while (c.running() + c.queued() > 0 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    grpc::ClientContext get_ctx;
    PrepareContext(&get_ctx, o);
    v1::GetCampaignRequest get;
    get.set_id(id);
    v1::Campaign now;
    if (grpc::Status g = stub->GetCampaign(&get_ctx, get, &now); !g.ok()) return PrintError(g);
    c = std::move(now);
  }
  std::printf("campaign %s: %s: %s\n", c.id().c_str(), CampaignStateName(c.state()).c_str(),
              CampaignLine(c).c_str());
  return 0;
}

int RunCampaignWatch(const RemoteOptions& o, const std::string& id) {
  auto stub = MakeStub(o);
  grpc::ClientContext ctx;
  PrepareContext(&ctx, o, 0);
  v1::WatchCampaignRequest req;
  req.set_id(id);
  auto reader = stub->WatchCampaign(&ctx, req);
  v1::CampaignEvent ev;
  v1::Campaign last;
  while (reader->Read(&ev)) {
    last = ev.campaign();
    const std::string now = Clock(std::chrono::duration_cast<std::chrono::milliseconds>(
                                      std::chrono::system_clock::now().time_since_epoch())
                                      .count());
    if (ev.has_job()) {
      const v1::Job& j = ev.job();
      std::string what = StateName(j.state());
      if (j.state() == v1::JOB_STATE_FAILED)
        what += " (" + ReasonName(j.failure_reason()) + ": " + Printable(j.error()) + ")";
      std::printf("%s  %s %-24.24s %-40s | %s\n", now.c_str(), j.id().c_str(),
                  Printable(j.spec().name()).c_str(), what.c_str(), CampaignLine(last).c_str());
    } else {
      std::printf("%s  campaign %s (%s): %s | %s\n", now.c_str(), last.id().c_str(),
                  Printable(last.name()).c_str(), CampaignStateName(last.state()).c_str(),
                  CampaignLine(last).c_str());
    }
    std::fflush(stdout);
  }
  grpc::Status st = reader->Finish();
  if (!st.ok()) return PrintError(st);
  std::printf("campaign %s ended: %s\n", last.id().c_str(), CampaignLine(last).c_str());
  return last.completed() == last.total() ? 0 : 1;
}

}  // namespace triax::client

namespace triax::client {
namespace {

// Every job of a campaign, in submission order.
grpc::Status CampaignJobs(v1::Triax::Stub* stub, const RemoteOptions& o, const std::string& id,
                          std::vector<v1::Job>* out) {
  std::string token;
  do {
    grpc::ClientContext ctx;
    PrepareContext(&ctx, o);
    v1::ListJobsRequest req;
    req.set_campaign_id(id);
    req.set_page_size(1000);
    req.set_page_token(token);
    v1::ListJobsResponse resp;
    grpc::Status st = stub->ListJobs(&ctx, req, &resp);
    if (!st.ok()) return st;
    for (auto& j : *resp.mutable_jobs()) out->push_back(std::move(j));
    token = resp.next_page_token();
  } while (!token.empty());
  return grpc::Status::OK;
}

}  // namespace

int RunCampaignShow(const RemoteOptions& o, const std::string& id, bool json) {
  auto stub = MakeStub(o);
  v1::Campaign c;
  {
    grpc::ClientContext ctx;
    PrepareContext(&ctx, o);
    v1::GetCampaignRequest req;
    req.set_id(id);
    grpc::Status st = stub->GetCampaign(&ctx, req, &c);
    if (!st.ok()) return PrintError(st);
  }
  std::vector<v1::Job> jobs;
  if (grpc::Status st = CampaignJobs(stub.get(), o, id, &jobs); !st.ok()) return PrintError(st);
  if (json) {
    std::printf("{\"campaign\":%s,\"jobs\":[", MessageToJson(c).c_str());
    for (size_t i = 0; i < jobs.size(); ++i)
      std::printf("%s%s", i ? "," : "", JobToJson(jobs[i]).c_str());
    std::printf("]}\n");
    return 0;
  }
  std::printf("campaign %s (%s): %s\n", c.id().c_str(), Printable(c.name()).c_str(),
              CampaignStateName(c.state()).c_str());
  std::printf("  %s\n", Printable(c.description()).c_str());
  std::printf("  created %s, first start %s, finished %s\n", Clock(c.created_unix_ms()).c_str(),
              Clock(c.started_unix_ms()).c_str(), Clock(c.finished_unix_ms()).c_str());
  std::printf("  %s\n\n", CampaignLine(c).c_str());
  // Columns from the descriptors: the campaign's swept fields (else the study's four knobs)
  // and the JobResult fields, headed by their proto names (SI units, as in JSON and SQL).
  std::vector<std::string> knobs;
  for (const auto& ax : c.request().axes()) knobs.push_back(ax.field());
  if (knobs.empty())
    knobs = {"num_clumps", "confining_pressure_pa", "compaction.friction_deg",
             "shear.inertial_number"};
  const std::vector<std::string> results = {"e0", "q_crit_pa", "e_crit", "wall_time_s"};
  const auto* jd = v1::Job::descriptor();
  std::vector<std::string> header = {ColumnHeader(jd, "id"), ColumnHeader(jd, "state")};
  header.insert(header.end(), knobs.begin(), knobs.end());  // sweep names (campaign.h)
  for (const std::string& r : results) header.push_back(ColumnHeader(jd, "result." + r));
  header.push_back(ColumnHeader(jd, "error"));
  std::vector<std::vector<std::string>> rows;
  for (const v1::Job& j : jobs) {
    std::vector<std::string> row = {j.id(), StateName(j.state())};
    for (const std::string& k : knobs) {
      const auto targets = protocol::SweepTargets(k);
      row.push_back(targets.empty() ? "--"
                                    : Fmt("%.6g", protocol::GetSpecNumber(j.spec(), *targets[0])));
    }
    const auto* rd = v1::JobResult::descriptor();
    for (const std::string& name : results) {
      const auto* f = rd->FindFieldByName(name);
      const bool done = j.state() == v1::JOB_STATE_COMPLETED;
      if (name == "wall_time_s" && !done)
        row.push_back(Fmt("%.1f", j.last_sample().wall_time_s()));
      else if (!done || !f)
        row.push_back("--");
      else
        row.push_back(Fmt("%.6g", j.result().GetReflection()->GetDouble(j.result(), f)));
    }
    row.push_back(j.error() == "cancelled" ? "" : Printable(j.error()));
    rows.push_back(std::move(row));
  }
  std::fputs(TableText(header, rows).c_str(), stdout);
  return 0;
}

}  // namespace triax::client

namespace triax::client {

int RunCampaignExport(const RemoteOptions& o, const std::string& id, const std::string& output) {
  auto stub = MakeStub(o);
  v1::CampaignArchive archive;
  archive.set_format_version(1);
  {
    grpc::ClientContext ctx;
    PrepareContext(&ctx, o);
    v1::GetCampaignRequest req;
    req.set_id(id);
    grpc::Status st = stub->GetCampaign(&ctx, req, archive.mutable_campaign());
    if (!st.ok()) return PrintError(st);
  }
  std::vector<v1::Job> jobs;
  if (grpc::Status st = CampaignJobs(stub.get(), o, id, &jobs); !st.ok()) return PrintError(st);
  int64_t samples = 0;
  int unfinished = 0;
  for (v1::Job& j : jobs) {
    v1::ArchivedJob* aj = archive.add_jobs();
    // Samples of ended jobs only: an unfinished job is imported QUEUED and runs again.
    if (IsFinal(j.state())) {
      v1::GetSamplesResponse s;
      if (grpc::Status st = FetchSamples(stub.get(), o, j.id(), &s); !st.ok())
        return PrintError(st);
      // The job as listed and its samples agree: an ended job's samples no longer change.
      j.set_num_samples(s.samples_size());
      samples += s.samples_size();
      *aj->mutable_samples() = std::move(*s.mutable_samples());
    } else {
      ++unfinished;
    }
    *aj->mutable_job() = std::move(j);
  }
  char host[256] = "";
  if (gethostname(host, sizeof host - 1) != 0) host[0] = 0;
  archive.set_exported_by(std::string("triax campaign export on ") + host + " from " + o.server);
  archive.set_exported_unix_ms(std::chrono::duration_cast<std::chrono::milliseconds>(
                                   std::chrono::system_clock::now().time_since_epoch())
                                   .count());
  const std::string text = v1::ToJson(archive) + "\n";
  if (output.empty() || output == "-") {
    std::fwrite(text.data(), 1, text.size(), stdout);
  } else {
    // Owner-only, as the database it comes from (0600): an archive holds every job's spec,
    // names and samples. The temporary file is created 0600 (not the umask's 0644) and a
    // stale one is made 0600 before anything is written to it.
    const std::string tmp = output + ".tmp";
    {
      const int fd =
          ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_NOFOLLOW, 0600);
      bool ok = fd >= 0 && ::fchmod(fd, 0600) == 0;
      for (size_t done = 0; ok && done < text.size();) {
        const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
        if (n < 0 && errno == EINTR) continue;
        ok = n > 0;
        if (ok) done += static_cast<size_t>(n);
      }
      if (fd >= 0 && ::close(fd) != 0) ok = false;
      if (!ok) {
        std::fprintf(stderr, "triax: cannot write %s: %s\n", tmp.c_str(), std::strerror(errno));
        return 1;
      }
    }
    std::error_code ec;
    std::filesystem::rename(tmp, output, ec);
    if (ec) {
      std::fprintf(stderr, "triax: cannot write %s: %s\n", output.c_str(), ec.message().c_str());
      return 1;
    }
  }
  std::fprintf(stderr,
               "campaign %s: %d jobs, %lld samples%s; import with `triaxd --db DB --import %s`\n",
               id.c_str(), archive.jobs_size(), static_cast<long long>(samples),
               unfinished ? (", " + std::to_string(unfinished) +
                             " unfinished (imported queued: they run there from the start)")
                                .c_str()
                          : "",
               output.empty() ? "FILE" : output.c_str());
  return 0;
}

}  // namespace triax::client

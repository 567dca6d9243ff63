// Shared helpers of the remote commands: channel, context (token, deadline), errors, JSON.
#include <google/protobuf/util/json_util.h>
#include <grpcpp/grpcpp.h>

#include <cctype>
#include <fstream>
#include <iostream>
#include <sstream>

#include "client/remote.h"
#include "client/report/print.h"
#include "google/rpc/error_details.pb.h"
#include "google/rpc/status.pb.h"
#include "triax/v1/json.h"

namespace triax::client {

namespace {
// The server of the last stub made: what PrintError names when it cannot be reached (the CLI
// runs one command against one server).
std::string& LastServer() {
  static std::string server = RemoteOptions{}.server;
  return server;
}
}  // namespace

bool IsUnreachable(const grpc::Status& s) {
  if (s.error_code() != grpc::StatusCode::UNAVAILABLE) return false;
  // gRPC's own connection failures, not the daemon's UNAVAILABLE answers ("shutting down").
  const std::string& m = s.error_message();
  for (const char* p :
       {"failed to connect", "Failed to connect", "Connection refused", "DNS resolution failed",
        "connections to all backends failing", "Socket closed", "Connection reset",
        "Name or service not known", "No route to host"})
    if (m.find(p) != std::string::npos) return true;
  return false;
}

std::unique_ptr<v1::Triax::Stub> MakeStub(const RemoteOptions& o) {
  LastServer() = o.server;
  std::shared_ptr<grpc::ChannelCredentials> creds;
  if (!o.ca_file.empty()) {
    grpc::SslCredentialsOptions ssl;
    std::ifstream f(o.ca_file);
    std::stringstream ss;
    ss << f.rdbuf();
    ssl.pem_root_certs = ss.str();
    creds = grpc::SslCredentials(ssl);
  } else {
    creds = grpc::InsecureChannelCredentials();
  }
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(256 << 20);
  return v1::Triax::NewStub(grpc::CreateCustomChannel(o.server, creds, args));
}

void PrepareContext(grpc::ClientContext* ctx, const RemoteOptions& o, int timeout_s) {
  if (!o.token.empty()) ctx->AddMetadata("authorization", "Bearer " + o.token);
  if (timeout_s > 0)
    ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(timeout_s));
}

int PrintError(const grpc::Status& s) {
  static const char* const kNames[] = {"OK",
                                       "CANCELLED",
                                       "UNKNOWN",
                                       "INVALID_ARGUMENT",
                                       "DEADLINE_EXCEEDED",
                                       "NOT_FOUND",
                                       "ALREADY_EXISTS",
                                       "PERMISSION_DENIED",
                                       "RESOURCE_EXHAUSTED",
                                       "FAILED_PRECONDITION",
                                       "ABORTED",
                                       "OUT_OF_RANGE",
                                       "UNIMPLEMENTED",
                                       "INTERNAL",
                                       "UNAVAILABLE",
                                       "DATA_LOSS",
                                       "UNAUTHENTICATED"};
  if (IsUnreachable(s)) {
    std::cerr << "triax: cannot reach triaxd at " << Printable(LastServer())
              << " \u2014 is it running? (`triaxd &`; another address: --server HOST:PORT or "
                 "$TRIAX_SERVER)\n";
    return 1;
  }
  const int c = static_cast<int>(s.error_code());
  const char* name = c >= 0 && c <= 16 ? kNames[c] : "UNKNOWN";
  const std::vector<std::pair<std::string, std::string>> bad = FieldViolations(s);
  if (bad.size() == 1) {  // "triax: INVALID_ARGUMENT: field: description"
    std::cerr << "triax: " << name << ": " << Printable(bad[0].first) << ": "
              << Printable(bad[0].second) << "\n";
    return 1;
  }
  if (bad.empty()) {
    std::cerr << "triax: " << name << ": " << Printable(s.error_message()) << "\n";
    return 1;
  }
  // The fields the daemon named, as data (the status details): one a line.
  std::cerr << "triax: " << name << ": " << bad.size()
            << (bad.size() == 1 ? " field is" : " fields are") << " invalid:\n";
  for (const auto& [field, description] : bad)
    std::cerr << "  " << Printable(field) << ": " << Printable(description) << "\n";
  return 1;
}

std::vector<std::pair<std::string, std::string>> FieldViolations(const grpc::Status& s) {
  std::vector<std::pair<std::string, std::string>> out;
  google::rpc::Status details;
  if (s.error_details().empty() || !details.ParseFromString(s.error_details())) return out;
  for (const auto& any : details.details()) {
    google::rpc::BadRequest bad;
    if (!any.Is<google::rpc::BadRequest>() || !any.UnpackTo(&bad)) continue;
    for (const auto& f : bad.field_violations()) out.emplace_back(f.field(), f.description());
  }
  return out;
}

std::string StateName(v1::JobState s) {
  const std::string n = v1::JobState_Name(s);
  return n.rfind("JOB_STATE_", 0) == 0 ? n.substr(10) : n;
}
bool IsFinal(v1::JobState s) {
  return s == v1::JOB_STATE_COMPLETED || s == v1::JOB_STATE_FAILED || s == v1::JOB_STATE_CANCELLED;
}
std::string ReasonName(v1::FailureReason r) {
  if (r == v1::FAILURE_REASON_UNSPECIFIED) return "";
  const std::string n = v1::FailureReason_Name(r);
  return n.rfind("FAILURE_REASON_", 0) == 0 ? n.substr(15) : n;
}
std::string PhaseName(v1::Phase p) {
  const std::string n = v1::Phase_Name(p);
  return n.rfind("PHASE_", 0) == 0 ? n.substr(6) : n;
}

std::string MessageToJson(const google::protobuf::Message& m) { return v1::ToJson(m); }

std::string JobToJson(const v1::Job& j) { return v1::ToJson(j); }

grpc::Status FetchSamples(v1::Triax::Stub* stub, const RemoteOptions& o, const std::string& id,
                          v1::GetSamplesResponse* out) {
  out->Clear();
  for (;;) {
    grpc::ClientContext ctx;
    PrepareContext(&ctx, o, 120);
    v1::GetSamplesRequest req;
    req.set_id(id);
    req.set_from_seq(out->samples_size());
    req.set_limit(100000);
    v1::GetSamplesResponse page;
    grpc::Status st = stub->GetSamples(&ctx, req, &page);
    if (!st.ok()) return st;
    for (auto& s : *page.mutable_samples()) *out->add_samples() = std::move(s);
    if (page.samples_size() < 100000) return grpc::Status::OK;
  }
}

grpc::Status FetchJobAndSamples(v1::Triax::Stub* stub, const RemoteOptions& o,
                                const std::string& id, v1::Job* job,
                                v1::GetSamplesResponse* samples) {
  grpc::ClientContext ctx;
  PrepareContext(&ctx, o);
  v1::GetJobRequest req;
  req.set_id(id);
  grpc::Status st = stub->GetJob(&ctx, req, job);
  if (!st.ok()) return st;
  return FetchSamples(stub, o, id, samples);
}

namespace {

// A whole id: the prefix ("j-", "c-") and 12 hex digits (server/store/schema.md).
bool IsWholeId(const std::string& id, char kind) {
  if (id.size() != 14 || id[0] != kind || id[1] != '-') return false;
  for (size_t i = 2; i < id.size(); ++i)
    if (!std::isxdigit(static_cast<unsigned char>(id[i]))) return false;
  return true;
}

// The ids of `all` that start with `prefix` (with or without the "j-"/"c-").
std::vector<std::string> Matching(const std::vector<std::string>& all, const std::string& prefix,
                                  char kind) {
  const std::string p = prefix.rfind(std::string(1, kind) + "-", 0) == 0
                            ? prefix
                            : std::string(1, kind) + "-" + prefix;
  std::vector<std::string> out;
  for (const std::string& id : all)
    if (id.rfind(p, 0) == 0) out.push_back(id);
  return out;
}

grpc::Status Pick(const std::string& prefix, const std::vector<std::string>& found,
                  const char* what, std::string* id) {
  if (found.size() == 1) {
    *id = found.front();
    return grpc::Status::OK;
  }
  if (found.empty())
    return grpc::Status(grpc::StatusCode::NOT_FOUND,
                        std::string("no ") + what + " id starts with " + prefix);
  std::string list;
  for (size_t i = 0; i < found.size() && i < 5; ++i) list += (i ? ", " : "") + found[i];
  if (found.size() > 5) list += ", ...";
  return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                      prefix + " is ambiguous: " + std::to_string(found.size()) + " " + what +
                          "s start with it (" + list + "); give more of the id");
}

}  // namespace

// Every id a paged List rpc returns: `call` makes the request for one page token, appends
// that page's ids and sets the next token.
template <typename Call>
grpc::Status AllIds(const RemoteOptions& o, Call call, std::vector<std::string>* all) {
  std::string token;
  do {
    grpc::ClientContext ctx;
    PrepareContext(&ctx, o);
    if (grpc::Status st = call(&ctx, token, all, &token); !st.ok()) return st;
  } while (!token.empty());
  return grpc::Status::OK;
}

grpc::Status ResolveJobId(const RemoteOptions& o, std::string* id) {
  if (id->empty() || IsWholeId(*id, 'j')) return grpc::Status::OK;
  auto stub = MakeStub(o);
  std::vector<std::string> all;
  const grpc::Status st = AllIds(
      o,
      [&](grpc::ClientContext* ctx, const std::string& page, std::vector<std::string>* out,
          std::string* next) {
        v1::ListJobsRequest req;
        req.set_page_size(1000);
        req.set_page_token(page);
        v1::ListJobsResponse resp;
        grpc::Status s = stub->ListJobs(ctx, req, &resp);
        for (const v1::Job& j : resp.jobs()) out->push_back(j.id());
        *next = resp.next_page_token();
        return s;
      },
      &all);
  if (!st.ok()) return st;
  return Pick(*id, Matching(all, *id, 'j'), "job", id);
}

grpc::Status ResolveCampaignId(const RemoteOptions& o, std::string* id) {
  if (id->empty() || IsWholeId(*id, 'c')) return grpc::Status::OK;
  auto stub = MakeStub(o);
  std::vector<std::string> all;
  const grpc::Status st = AllIds(
      o,
      [&](grpc::ClientContext* ctx, const std::string& page, std::vector<std::string>* out,
          std::string* next) {
        v1::ListCampaignsRequest req;
        req.set_page_size(1000);
        req.set_page_token(page);
        v1::ListCampaignsResponse resp;
        grpc::Status s = stub->ListCampaigns(ctx, req, &resp);
        for (const v1::Campaign& c : resp.campaigns()) out->push_back(c.id());
        *next = resp.next_page_token();
        return s;
      },
      &all);
  if (!st.ok()) return st;
  return Pick(*id, Matching(all, *id, 'c'), "campaign", id);
}

}  // namespace triax::client

// Remote commands of the `triax` CLI: each talks to a triaxd over gRPC (one file per
// command). Every command prints the server's message and returns non-zero on error.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "triax/v1/triax.grpc.pb.h"

namespace grpc {
class ClientContext;
class Status;
}  // namespace grpc

namespace triax::client {

struct RemoteOptions {
  std::string server = "127.0.0.1:50051";
  std::string token;    // --token or $TRIAX_TOKEN; sent as "authorization: Bearer TOKEN"
  std::string ca_file;  // PEM roots: use TLS
};

// ---- connection.cc: shared helpers
std::unique_ptr<v1::Triax::Stub> MakeStub(const RemoteOptions& o);
void PrepareContext(grpc::ClientContext* ctx, const RemoteOptions& o, int timeout_s = 30);
// Prints "triax: CODE: message" to stderr and returns the exit code (1).
int PrintError(const grpc::Status& s);
// "QUEUED", "RUNNING", ... (the enum name without its prefix).
std::string StateName(v1::JobState s);
std::string ReasonName(v1::FailureReason r);
std::string PhaseName(v1::Phase p);
// The job as one JSON object: id, state, failure_reason, error, spec, result (null unless
// COMPLETED), times, num_samples, progress, eta_s; snake_case keys.
std::string JobToJson(const v1::Job& job);
std::string MessageToJson(const google::protobuf::Message& m);
// Fetches every stored sample of a job. Returns the status of the first failed call.
grpc::Status FetchSamples(v1::Triax::Stub* stub, const RemoteOptions& o, const std::string& id,
                          v1::GetSamplesResponse* out);
// The job and every stored sample of it (export, plot).
grpc::Status FetchJobAndSamples(v1::Triax::Stub* stub, const RemoteOptions& o,
                                const std::string& id, v1::Job* job,
                                v1::GetSamplesResponse* samples);

// ---- the commands
struct SubmitArgs {
  std::string spec_file;  // JSON (protobuf JSON mapping of JobSpec); empty: defaults + flags
  std::string name;
  std::optional<int> clumps;
  std::optional<double> pressure_pa;
  std::optional<double> inertial_number;
  std::optional<double> stop_strain;
  std::optional<int> threads;
  std::optional<uint64_t> seed;
  std::optional<int> priority;
  bool watch = false;
  bool quiet = false;
};
int RunSubmit(const RemoteOptions& o, const SubmitArgs& a);

struct WatchArgs {
  std::string id;
  int64_t from_seq = 0;
  bool lines = false;  // one line per sample even on a terminal
};
int RunWatch(const RemoteOptions& o, const WatchArgs& a);

struct ListArgs {
  std::string state;  // empty: any; else QUEUED, RUNNING, COMPLETED, FAILED, CANCELLED
  std::string campaign;
  int limit = 0;  // 0: all
  bool json = false;
};
int RunList(const RemoteOptions& o, const ListArgs& a);

struct ShowArgs {
  std::string id;
  bool json = false;
};
int RunShow(const RemoteOptions& o, const ShowArgs& a);

int RunCancel(const RemoteOptions& o, const std::string& id);

struct ExportArgs {
  std::string id;
  std::string format = "csv";  // csv | json
  std::string output;          // empty: stdout
};
int RunExport(const RemoteOptions& o, const ExportArgs& a);

struct PlotArgs {
  std::string id;
  std::string output;  // FILE.png or FILE.svg
};
int RunPlot(const RemoteOptions& o, const PlotArgs& a);

int RunInfo(const RemoteOptions& o);

struct CampaignSubmitArgs {
  std::string preset;  // s1, s2, speed-accuracy, stability
  double scale = 1.0;  // (0, 1]
  std::string name;
};
// `triax campaign submit PRESET [--scale S] [--name N]`: prints the campaign id, what was
// expanded and the job ids; `triax list --campaign ID` follows them.
int RunCampaignSubmit(const RemoteOptions& o, const CampaignSubmitArgs& a);
// `triax campaign show ID`: its jobs by state, progress and a rough ETA (computed here from
// ListJobs(campaign_id); there is no campaign row yet).
int RunCampaignShow(const RemoteOptions& o, const std::string& id);

}  // namespace triax::client

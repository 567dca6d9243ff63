// Remote commands of the `triax` CLI: each talks to a triaxd over gRPC (one file per
// command). Every command prints the server's message and returns non-zero on error.
#pragma once

#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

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
// Prints "triax: CODE: message" to stderr and returns the exit code (1); when the daemon
// cannot be reached (IsUnreachable), "triax: cannot reach triaxd at HOST:PORT — is it
// running? ..." with the server of the last MakeStub instead of gRPC's address dump.
// An INVALID_ARGUMENT whose details name fields (google.rpc.BadRequest) prints them from the
// details: "triax: INVALID_ARGUMENT: field: description" for one, else "triax:
// INVALID_ARGUMENT: K fields are invalid:" and then "  field: description", one a line.
int PrintError(const grpc::Status& s);
// The (field, description) pairs of the google.rpc.BadRequest in a status's details, in order;
// empty when there is none.
std::vector<std::pair<std::string, std::string>> FieldViolations(const grpc::Status& s);
// A short id as git takes a short hash: `j-3236` (or `3236`) for the one job whose id starts
// with it; a whole id is left as it is without a call. NOT_FOUND "no job id starts with P",
// INVALID_ARGUMENT "P is ambiguous: N jobs start with it (...)"; the ListJobs status on its
// failure. ResolveCampaignId: the same over campaigns ("c-").
grpc::Status ResolveJobId(const RemoteOptions& o, std::string* id);
grpc::Status ResolveCampaignId(const RemoteOptions& o, std::string* id);
// UNAVAILABLE from gRPC itself (refused, unresolvable, reset), not an answer of the daemon.
bool IsUnreachable(const grpc::Status& s);
// "QUEUED", "RUNNING", ... (the enum name without its prefix).
std::string StateName(v1::JobState s);
// COMPLETED, FAILED or CANCELLED.
bool IsFinal(v1::JobState s);
// How long `cancel` and `campaign cancel` wait for running jobs to stop (the rpcs return
// at once).
inline constexpr std::chrono::seconds kCancelWait{10};
std::string ReasonName(v1::FailureReason r);
std::string PhaseName(v1::Phase p);
// The job as one JSON object, by the one convention (triax/v1/json.h): the Job message's
// fields by their proto names; `result` only when COMPLETED.
std::string JobToJson(const v1::Job& job);
std::string MessageToJson(const google::protobuf::Message& m);  // v1::ToJson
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
  // The spec flags given (spec_fields.h), in order: (field path, value).
  std::vector<std::pair<std::string, std::string>> sets;
  bool watch = false;
  bool quiet = false;
  bool dry_run = false;  // print the resolved spec, submit nothing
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
  std::string format = "csv";  // csv | json | vtk (output: a folder)
  std::string output;          // empty: stdout
};
int RunExport(const RemoteOptions& o, const ExportArgs& a);

struct PlotArgs {
  std::string id;
  std::string output;  // FILE.png or FILE.svg
};
int RunPlot(const RemoteOptions& o, const PlotArgs& a);

int RunInfo(const RemoteOptions& o, bool json);

struct CampaignSubmitArgs {
  std::string preset;  // s1, s2, speed-accuracy, stability, or a JSON SubmitCampaignRequest file
  std::optional<double> scale;  // (0, 1]
  std::string name;
  std::vector<std::string> sets;  // FIELD=VALUE: base overrides
  std::vector<std::string> axes;  // FIELD=V1,V2,...: an axis replaced or added
  std::string mode;               // "", cross, one-at-a-time
  bool watch = false;
  bool quiet = false;
};
// `triax campaign submit PRESET|FILE [--scale S] [--name N] [--set F=V]... [--axis F=V,...]...
// [--mode M] [--watch]`: prints the campaign id, what was expanded and the job ids.
int RunCampaignSubmit(const RemoteOptions& o, const CampaignSubmitArgs& a);
// `triax campaign list [--json]`: every campaign with its counts, progress and ETA.
int RunCampaignList(const RemoteOptions& o, bool json);
// `triax campaign show ID [--json]`: the campaign (counts, progress, ETA) and its jobs.
int RunCampaignShow(const RemoteOptions& o, const std::string& id, bool json);
// `triax campaign export ID [-o FILE]`: the campaign and every job with its samples as one
// v1::CampaignArchive (protobuf JSON), for `triaxd --db DB --import FILE` on another database.
int RunCampaignExport(const RemoteOptions& o, const std::string& id, const std::string& output);
// `triax campaign cancel ID`.
int RunCampaignCancel(const RemoteOptions& o, const std::string& id);
// `triax campaign watch ID`: a line per job state change until every job has ended; exit 0
// when all completed, 1 otherwise.
int RunCampaignWatch(const RemoteOptions& o, const std::string& id);

}  // namespace triax::client

// libFuzzer target (clang -fsanitize=fuzzer,address,undefined; deploy/fuzz.sh) for the
// spec and campaign parsers: each input is read as protobuf JSON into a JobSpec and into a
// SubmitCampaignRequest, and each message that parses goes through what the daemon does with
// it: WithDefaults + ValidateJobSpec, MakePreset + ExpandCampaign. The contract checked:
// every input is either refused with a message that starts by naming the field (or the
// campaign), an INVALID_ARGUMENT carrying its field violations as data, or accepted, and then every
// resulting job validates again and is unchanged by a second WithDefaults. A broken contract aborts
// (a crash for libFuzzer); so do the sanitizers' findings.
#include <google/protobuf/util/json_util.h>

#include <cctype>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "triaxial/campaign.h"
#include "triaxial/runner.h"

namespace {

using triax::Status;
namespace protocol = triax::protocol;
namespace v1 = triax::v1;

[[noreturn]] void Broken(const char* what, const std::string& detail) {
  std::fprintf(stderr, "contract broken: %s: %s\n", what, detail.c_str());
  std::abort();
}

// "field.path[3]...: ..." or "field (...) : ...": a lower-case identifier path first.
bool NamesAField(const std::string& m) {
  size_t i = 0;
  while (i < m.size() && (std::islower(static_cast<unsigned char>(m[i])) ||
                          std::isdigit(static_cast<unsigned char>(m[i])) || m[i] == '_' ||
                          m[i] == '.' || m[i] == '[' || m[i] == ']'))
    ++i;
  return i > 0 && i < m.size() && (m[i] == ':' || m[i] == ' ');
}

void CheckRefusal(const Status& st, const char* where) {
  if (st.message().empty()) Broken(where, "refused without a message");
  if (!NamesAField(st.message())) Broken(where, "refusal names no field: " + st.message());
  // Errors as data: every INVALID_ARGUMENT of these parsers carries its field violations,
  // each with a field and a description (the rpc layer sends them as a google.rpc.BadRequest).
  if (st.code() == triax::StatusCode::kInvalidArgument) {
    if (st.violations().empty()) Broken(where, "refusal carries no violation: " + st.message());
    for (const auto& v : st.violations())
      if (v.field.empty() || v.description.empty())
        Broken(where, "a violation without field or description: " + st.message());
  }
}

void CheckAccepted(const v1::JobSpec& job, const char* where) {
  if (Status st = protocol::ValidateJobSpec(job); !st.ok())
    Broken(where, "accepted job does not validate: " + st.message());
  if (protocol::WithDefaults(job).SerializeAsString() != job.SerializeAsString())
    Broken(where, "WithDefaults is not idempotent on an accepted job");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  google::protobuf::util::JsonParseOptions opt;

  v1::JobSpec spec;
  if (google::protobuf::util::JsonStringToMessage(text, &spec, opt).ok()) {
    const v1::JobSpec resolved = protocol::WithDefaults(spec);
    if (Status st = protocol::ValidateJobSpec(resolved); st.ok())
      CheckAccepted(resolved, "spec");
    else
      CheckRefusal(st, "spec");
  }

  v1::SubmitCampaignRequest req;
  if (google::protobuf::util::JsonStringToMessage(text, &req, opt).ok()) {
    v1::JobSpec base = req.base();
    std::vector<protocol::SweepAxis> axes;
    for (const auto& a : req.axes())
      axes.push_back({a.field(), {a.values().begin(), a.values().end()}});
    protocol::SweepMode mode = req.mode() == v1::SWEEP_MODE_ONE_AT_A_TIME
                                   ? protocol::SweepMode::kOneAtATime
                                   : protocol::SweepMode::kCrossProduct;
    if (!req.preset().empty()) {
      auto p = protocol::MakePreset(req.preset(), req.has_scale() ? req.scale() : 1.0);
      if (!p.ok()) {
        CheckRefusal(p.status(), "preset");
        return 0;
      }
      base = p->base;
      base.MergeFrom(req.base());
      for (const auto& a : axes) {
        bool replaced = false;
        for (auto& b : p->axes)
          if (b.field == a.field) b = a, replaced = true;
        if (!replaced) p->axes.push_back(a);
      }
      axes = p->axes;
      mode = p->mode;
    }
    // A small job limit keeps each input fast; the limit itself is part of the contract.
    auto jobs = protocol::ExpandCampaign(base, axes, mode, 16);
    if (jobs.ok()) {
      if (jobs->size() > 16) Broken("campaign", "more jobs than the limit");
      for (const auto& j : *jobs) CheckAccepted(j, "campaign");
    } else {
      CheckRefusal(jobs.status(), "campaign");
    }
  }
  return 0;
}

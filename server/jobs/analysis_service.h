// AnalysisService: the study's analyses (src/analysis/study.h) over a campaign's stored
// jobs. It fetches the campaign's jobs (every page) and, for the analyses that read curves,
// the stored samples of the completed ones, then calls triax::analysis::Analyze. It knows
// nothing of gRPC (server/rpc wraps it) nor of how the analyses are computed.
//
// Error codes: INVALID_ARGUMENT naming the field (kind, options, a reference job not in the
// campaign); NOT_FOUND when no job carries the campaign id; FAILED_PRECONDITION when an
// analysis needs a completed reference job and has none; the store's codes on its failures.
//
// Thread safety: every method may be called from any thread (the Store serialises).
#pragma once

#include "server/store/store.h"
#include "triax/v1/analysis.pb.h"

namespace triax::server {

class AnalysisService {
 public:
  // `store` is borrowed and must outlive the service.
  explicit AnalysisService(Store* store) : store_(store) {}

  Result<v1::AnalysisReport> Analyze(const v1::AnalyzeRequest& req);

 private:
  Store* store_;
};

}  // namespace triax::server

// `triax campaign submit PRESET [--scale S] [--name N]`.
#include <grpcpp/grpcpp.h>

#include <cstdio>

#include "client/remote.h"

namespace triax::client {

int RunCampaignSubmit(const RemoteOptions& o, const CampaignSubmitArgs& a) {
  auto stub = MakeStub(o);
  grpc::ClientContext ctx;
  PrepareContext(&ctx, o, 120);
  v1::SubmitCampaignRequest req;
  req.set_preset(a.preset);
  req.set_scale(a.scale);
  req.set_name(a.name.empty() ? a.preset : a.name);
  v1::SubmitCampaignResponse resp;
  grpc::Status st = stub->SubmitCampaign(&ctx, req, &resp);
  if (!st.ok()) return PrintError(st);
  std::printf("campaign %s: %s\n", resp.id().c_str(), resp.description().c_str());
  for (const std::string& id : resp.job_ids()) std::printf("%s\n", id.c_str());
  return 0;
}

}  // namespace triax::client

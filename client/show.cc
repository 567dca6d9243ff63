// `triax show ID [--json]`: one job: state, error, spec and result.
#include <grpcpp/grpcpp.h>

#include <cstdio>

#include "client/remote.h"
#include "client/report/print.h"

namespace triax::client {

int RunShow(const RemoteOptions& o, const ShowArgs& a) {
  auto stub = MakeStub(o);
  grpc::ClientContext ctx;
  PrepareContext(&ctx, o);
  v1::GetJobRequest req;
  req.set_id(a.id);
  v1::Job j;
  grpc::Status st = stub->GetJob(&ctx, req, &j);
  if (!st.ok()) return PrintError(st);
  if (a.json) {
    std::printf("%s\n", JobToJson(j).c_str());
    return 0;
  }
  std::printf("id        %s\nname      %s\nstate     %s\n", Printable(j.id()).c_str(),
              Printable(j.spec().name()).c_str(), StateName(j.state()).c_str());
  if (j.state() == v1::JOB_STATE_FAILED)
    std::printf("reason    %s\nerror     %s\n", ReasonName(j.failure_reason()).c_str(),
                Printable(j.error()).c_str());
  std::printf("N         %d\nP_c       %g kPa\nseed      %llu\nsamples   %lld\nprogress  %.1f%%\n",
              j.spec().num_clumps(), j.spec().confining_pressure_pa() / 1e3,
              static_cast<unsigned long long>(j.spec().seed()),
              static_cast<long long>(j.num_samples()), 100 * j.progress());
  // The critical window follows the stop strain unless set (triax.proto, ShearSpec).
  std::printf("window    eps_ax in [%g, %g] (critical values: means over it)\n",
              j.spec().shear().critical_strain_min(), j.spec().shear().critical_strain_max());
  if (j.state() == v1::JOB_STATE_COMPLETED) {
    const v1::JobResult& r = j.result();
    std::printf(
        "e0        %.4f\nq_peak    %.4g kPa at eps_ax %.4f\nq_crit    %.4g kPa\np_crit    %.4g "
        "kPa\n"
        "M_crit    %.4f\ne_crit    %.4f\ne_WOR     %.4f\nZ_crit    %.3f\nrattlers  %.1f%%\n"
        "steps     %lld\nwall      %.1f s\ndt        %.3g s\n",
        r.e0(), r.q_peak_pa() / 1e3, r.eps_ax_peak(), r.q_crit_pa() / 1e3, r.p_crit_pa() / 1e3,
        r.m_crit(), r.e_crit(), r.e_wor_crit(), r.z_crit(), 100 * r.rattler_fraction_crit(),
        static_cast<long long>(r.steps()), r.wall_time_s(), r.dt_s());
  }
  return 0;
}

}  // namespace triax::client

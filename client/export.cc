// `triax export ID --format csv|json [-o FILE]`: the stored samples (CSV: one row per
// sample, SI units in the column names; JSON: {"job": ..., "samples": [...]}).
#include <grpcpp/grpcpp.h>

#include <cstdio>
#include <fstream>
#include <iostream>

#include "client/remote.h"

namespace triax::client {

int RunExport(const RemoteOptions& o, const ExportArgs& a) {
  if (a.format != "csv" && a.format != "json") {
    std::cerr << "triax: --format: " << a.format << " is not csv or json\n";
    return 2;
  }
  auto stub = MakeStub(o);
  v1::Job job;
  v1::GetSamplesResponse samples;
  if (grpc::Status st = FetchJobAndSamples(stub.get(), o, a.id, &job, &samples); !st.ok())
    return PrintError(st);
  std::ofstream file;
  if (!a.output.empty()) {
    file.open(a.output);
    if (!file) {
      std::cerr << "triax: cannot write " << a.output << "\n";
      return 2;
    }
  }
  std::ostream& out = a.output.empty() ? std::cout : file;
  out.precision(17);
  if (a.format == "csv") {
    out << "seq,phase,step,time_s,eps_ax,q_pa,p_pa,eps_v,e,e_wor,rattlers,z,z_m,unbalanced,"
           "sigma_x_pa,sigma_y_pa,sigma_z_pa,wall_time_s\n";
    for (const v1::Sample& s : samples.samples()) {
      out << s.seq() << ',' << PhaseName(s.phase()) << ',' << s.step() << ',' << s.time_s() << ','
          << s.eps_ax() << ',' << s.q_pa() << ',' << s.p_pa() << ',' << s.eps_v() << ',' << s.e()
          << ',' << s.e_wor() << ',' << s.rattlers() << ',' << s.z() << ',' << s.z_m() << ','
          << s.unbalanced() << ',' << s.sigma_x_pa() << ',' << s.sigma_y_pa() << ','
          << s.sigma_z_pa() << ',' << s.wall_time_s() << '\n';
    }
  } else {
    out << "{\"job\":" << JobToJson(job) << ",\"samples\":[";
    for (int i = 0; i < samples.samples_size(); ++i)
      out << (i ? "," : "") << MessageToJson(samples.samples(i));
    out << "]}\n";
  }
  return out.good() ? 0 : 2;
}

}  // namespace triax::client

// `triax plot ID -o FILE.png|.svg`: four panels with gnuplot (Debian's gnuplot-nox); the
// script is client/report/job_chart.h's, run by client/report/gnuplot.h (no shell).
#include <grpcpp/grpcpp.h>

#include <cstdio>
#include <iostream>

#include "client/remote.h"
#include "client/report/gnuplot.h"
#include "client/report/job_chart.h"

namespace triax::client {

int RunPlot(const RemoteOptions& o, const PlotArgs& a) {
  // Check -o before asking the daemon for anything.
  if (auto s = JobPlotScript(v1::Job(), v1::GetSamplesResponse(), a.output); !s.ok()) {
    std::cerr << "triax: " << s.status().message() << "\n";
    return 2;
  }
  auto stub = MakeStub(o);
  v1::Job job;
  v1::GetSamplesResponse samples;
  if (grpc::Status st = FetchJobAndSamples(stub.get(), o, a.id, &job, &samples); !st.ok())
    return PrintError(st);
  int num_shear = 0;
  for (const v1::Sample& x : samples.samples()) num_shear += x.phase() == v1::PHASE_SHEAR;
  if (num_shear == 0)
    std::cerr << "triax: job " << a.id << " has no shear samples yet (" << samples.samples_size()
              << " compaction samples, " << StateName(job.state())
              << "): the shear panels are empty, the stress path drawn as it is\n";
  auto script = JobPlotScript(job, samples, a.output);
  if (!script.ok()) {
    std::cerr << "triax: " << script.status().message() << "\n";
    return 2;
  }
  if (Status st = RunGnuplot(*script, a.output, "-o"); !st.ok()) {
    std::cerr << "triax: " << st.message() << "\n";
    return 2;
  }
  std::printf("%s\n", a.output.c_str());
  return 0;
}

}  // namespace triax::client

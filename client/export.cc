// `triax export ID --format csv|json [-o FILE]`: the stored samples (CSV: the one sample
// writer of triaxial/report.h, as `run --local`'s samples.csv; JSON: {"job": ...,
// "samples": [...]} by the one convention of triax/v1/json.h).
#include <grpcpp/grpcpp.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>

#include "client/remote.h"
#include "triaxial/report.h"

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
      std::cerr << "triax: cannot write " << a.output << ": " << std::strerror(errno) << "\n";
      return 2;
    }
  }
  std::ostream& out = a.output.empty() ? std::cout : file;
  if (a.format == "csv") {
    out << protocol::SampleCsvHeader() << '\n';
    for (const v1::Sample& s : samples.samples()) out << protocol::SampleCsvRow(s) << '\n';
  } else {
    out << "{\"job\":" << JobToJson(job) << ",\"samples\":[";
    for (int i = 0; i < samples.samples_size(); ++i)
      out << (i ? "," : "") << MessageToJson(samples.samples(i));
    out << "]}\n";
  }
  return out.good() ? 0 : 2;
}

}  // namespace triax::client

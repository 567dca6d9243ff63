// `triax export ID --format csv|json [-o FILE]`: the stored samples (CSV: the one sample
// writer of triaxial/report.h, as `run --local`'s samples.csv; JSON: {"job": ...,
// "samples": [...]} by the one convention of triax/v1/json.h).
// `triax export ID --format vtk -o DIR`: the job's particle snapshots as ParaView files
// (client/report/vtk.h): DIR/snapshots.pvd and three .vtp files per snapshot.
#include <grpcpp/grpcpp.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>

#include "client/remote.h"
#include "client/report/vtk.h"
#include "triaxial/report.h"

namespace triax::client {

namespace {

int ExportVtk(const RemoteOptions& o, const ExportArgs& a) {
  if (a.output.empty()) {
    std::cerr << "triax: --format vtk needs -o DIR\n";
    return 2;
  }
  auto stub = MakeStub(o);
  v1::ListSnapshotsRequest lreq;
  lreq.set_id(a.id);
  v1::ListSnapshotsResponse list;
  {
    grpc::ClientContext ctx;
    PrepareContext(&ctx, o);
    if (grpc::Status st = stub->ListSnapshots(&ctx, lreq, &list); !st.ok()) return PrintError(st);
  }
  if (list.snapshots_size() == 0) {
    std::cerr << "triax: job " << a.id
              << " has no snapshots (submit it with sampling.snapshot_strain_interval set)\n";
    return 1;
  }
  VtkSeries series(a.output);
  for (const v1::SnapshotInfo& info : list.snapshots()) {
    v1::GetSnapshotRequest req;
    req.set_id(a.id);
    req.set_seq(info.seq());
    v1::ParticleSnapshot p;
    grpc::ClientContext ctx;
    PrepareContext(&ctx, o, 120);
    if (grpc::Status st = stub->GetSnapshot(&ctx, req, &p); !st.ok()) return PrintError(st);
    if (Status s = series.Add(p); !s.ok()) {
      std::cerr << "triax: " << s.message() << "\n";
      return 2;
    }
  }
  std::cerr << "triax: wrote " << list.snapshots_size() << " snapshots to " << a.output
            << "/snapshots.pvd (" << series.files().size() << " .vtp files)\n";
  return 0;
}

}  // namespace

int RunExport(const RemoteOptions& o, const ExportArgs& a) {
  if (a.format == "vtk") return ExportVtk(o, a);
  if (a.format != "csv" && a.format != "json") {
    std::cerr << "triax: --format: " << a.format << " is not csv, json or vtk\n";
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

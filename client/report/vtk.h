// ParaView files from particle snapshots (v1::ParticleSnapshot, sampling.snapshot_strain_interval).
//
// Per snapshot, three VTK XML PolyData files (binary: raw appended data, little endian,
// UInt64 headers, Float32 values as stored):
//   particles_SEQ.vtp  one point per sphere (its centre), a vertex cell each; point data
//                      radius [m], clump_id, velocity [m/s] (its clump's), contacts (its
//                      clump's, walls included), rattler (1: contacts <= 1);
//   contacts_SEQ.vtp   one line per touching contact: sphere centre to sphere centre, or to
//                      the sphere's foot on the wall; cell data force_n [N] (normal force
//                      magnitude) and wall (-1: sphere pair, else the wall 0..5). Its points
//                      are the sphere centres (same order as particles_SEQ.vtp) followed by
//                      the wall feet;
//   walls_SEQ.vtp      the box: 8 corners, 6 quads, cell data wall (0..5: -x, +x, -y, +y, -z, +z).
// and one DIR/STEM.pvd collection listing every snapshot written so far, timestep = the
// simulated time [s], part 0/1/2 = particles/contacts/walls: ParaView opens it in one step
// (File > Open STEM.pvd; Tube on the contacts coloured by force_n shows the force chains).
//
// Thread safety: a VtkSeries is used by one thread.
#pragma once

#include <string>
#include <vector>

#include "core/status.h"
#include "triax/v1/triax.pb.h"

namespace triax::client {

class VtkSeries {
 public:
  // Files go to `dir` (created if missing); the collection is dir/stem.pvd.
  explicit VtkSeries(std::string dir, std::string stem = "snapshots");
  // Writes the three files of `p` and rewrites the .pvd. Unavailable on an I/O error;
  // InvalidArgument when the arrays' lengths disagree.
  Status Add(const v1::ParticleSnapshot& p);
  const std::vector<std::string>& files() const { return files_; }

 private:
  Status WriteCollection();
  std::string dir_, stem_;
  struct Entry {
    double time_s;
    std::string particles, contacts, walls;
  };
  std::vector<Entry> entries_;
  std::vector<std::string> files_;
};

}  // namespace triax::client

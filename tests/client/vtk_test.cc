// ParaView files of a particle snapshot (client/report/vtk.h), read back with VTK itself:
// tests/client/vtk_readback.py (Debian python3-vtk9) checks point and cell counts, array
// names and every value against the engine's, dumped here straight from the Simulation.
#include "client/report/vtk.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "dem/simulation.h"
#include "triaxial/measure.h"
#include "triaxial/particles.h"
#include "triaxial/sample.h"

namespace triax::client {
namespace {

// The engine's values, independently of the snapshot: JSON read by vtk_readback.py.
void DumpEngine(const dem::Simulation& s, const std::string& path, double radius_scale) {
  std::ofstream f(path);
  f.precision(17);
  const dem::ContactStats c = s.Contacts();
  f << "{\"box_lo\":[";
  for (int a = 0; a < 3; ++a) f << (a ? "," : "") << s.wall(2 * a).point_m[a];
  f << "],\"box_hi\":[";
  for (int a = 0; a < 3; ++a) f << (a ? "," : "") << s.wall(2 * a + 1).point_m[a];
  f << "],\"spheres\":[";
  for (int i = 0; i < s.num_spheres(); ++i) {
    const Vec3 x = s.sphere_position(i);
    const int b = s.sphere_body(i);
    const Vec3& v = s.velocity(b);
    f << (i ? "," : "")
      << fmt::format("[{:.17g},{:.17g},{:.17g},{:.17g},{},{:.17g},{:.17g},{:.17g},{}]", x.x(),
                     x.y(), x.z(), s.sphere_radius(i) * (i == 0 ? radius_scale : 1.0), b, v.x(),
                     v.y(), v.z(), c.contacts_per_body[b]);
  }
  f << "],\"contacts\":[";
  bool first = true;
  for (const dem::TouchingContact& t : s.TouchingContacts()) {
    f << (first ? "" : ",")
      << fmt::format("[{},{},{},{:.17g}]", t.a, t.b, t.with_wall ? 1 : 0, t.normal_force_n);
    first = false;
  }
  f << "]}\n";
}

int ReadBack(const std::string& dir, const std::string& expected) {
  const std::string cmd = fmt::format("/usr/bin/python3 {}/tests/client/vtk_readback.py {} {}",
                                      TRIAX_SOURCE_DIR, dir, expected);
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

TEST(VtkTest, ReadBackWithVtkGivesTheEngineValues) {
  dem::EngineOptions opt;
  protocol::CloudSpec cloud;
  cloud.n = 60;
  auto sim =
      protocol::GenerateCloud(dem::ClumpTemplate::Tetrahedral(), dem::Material{}, opt, cloud);
  ASSERT_TRUE(sim.ok());
  dem::Simulation& s = **sim;
  ASSERT_TRUE(s.Initialize().ok());
  const Vec3 l0 = protocol::BoxLengths(s);
  protocol::CompactionSpec cs;
  cs.pressure_pa = 10e3;
  cs.friction_deg = 20.0;
  ASSERT_TRUE(protocol::CompactIsotropic(s, cs).ok());
  ASSERT_TRUE(s.Step(50).ok());  // moving: velocities are not all zero
  const v1::Sample m = protocol::Measure(s, l0, v1::PHASE_SHEAR, 7, 0.0);
  const v1::ParticleSnapshot p = protocol::TakeParticleSnapshot(s, m, v1::SNAPSHOT_KIND_SHEAR);
  ASSERT_EQ(p.sphere_radius_m_size(), s.num_spheres());
  ASSERT_GT(p.contact_a_size(), s.num_bodies());  // a dense packing
  int wall_contacts = 0;
  for (int b : p.contact_b()) wall_contacts += b < 0;
  ASSERT_GT(wall_contacts, 0);

  const std::string dir = ::testing::TempDir() + "/triax_vtk_test";
  std::filesystem::remove_all(dir);
  VtkSeries series(dir);
  ASSERT_TRUE(series.Add(p).ok());
  v1::ParticleSnapshot p2 = p;  // a second time step, same state
  p2.set_seq(9);
  p2.set_time_s(p.time_s() + 1e-3);
  ASSERT_TRUE(series.Add(p2).ok());
  EXPECT_EQ(series.files().size(), 6u);

  const std::string expected = dir + "/expected.json";
  DumpEngine(s, expected, 1.0);
  EXPECT_EQ(ReadBack(dir, expected), 0);
  // The check can fail: one radius off by 1% is caught.
  DumpEngine(s, expected, 1.01);
  EXPECT_NE(ReadBack(dir, expected), 0);

  // Arrays that disagree are refused, not written.
  v1::ParticleSnapshot bad = p;
  bad.mutable_contact_force_n()->RemoveLast();
  EXPECT_EQ(series.Add(bad).code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace triax::client

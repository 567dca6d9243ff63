#include "client/report/vtk.h"

#include <fmt/format.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <span>

namespace triax::client {
namespace {

// One VTK XML PolyData file with raw appended arrays: the XML names each array by its offset
// into the appended block; each block is a UInt64 byte count followed by the bytes.
class VtpBuilder {
 public:
  // Adds an array; returns its XML element. type: Float32, Int32, Int64, UInt8.
  template <typename T>
  std::string Array(const char* type, const std::string& name, int components,
                    std::span<const T> data) {
    const uint64_t offset = blob_.size();
    const uint64_t n = data.size_bytes();
    blob_.append(reinterpret_cast<const char*>(&n), 8);
    blob_.append(reinterpret_cast<const char*>(data.data()), n);
    return fmt::format(
        "<DataArray type=\"{}\"{} NumberOfComponents=\"{}\" format=\"appended\" offset=\"{}\"/>\n",
        type, name.empty() ? "" : fmt::format(" Name=\"{}\"", name), components, offset);
  }
  const std::string& blob() const { return blob_; }

 private:
  std::string blob_;
};

template <typename T>
std::span<const T> Span(const google::protobuf::RepeatedField<T>& f) {
  return std::span<const T>(f.data(), static_cast<size_t>(f.size()));
}

Status WriteVtp(const std::string& path, const std::string& piece_attrs, const std::string& body,
                const std::string& blob) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) return Status::Unavailable("cannot write " + path);
  f << "<?xml version=\"1.0\"?>\n"
       "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" "
       "header_type=\"UInt64\">\n<PolyData>\n<Piece "
    << piece_attrs << ">\n"
    << body << "</Piece>\n</PolyData>\n<AppendedData encoding=\"raw\">\n_";
  f.write(blob.data(), static_cast<std::streamsize>(blob.size()));
  f << "\n</AppendedData>\n</VTKFile>\n";
  f.close();
  if (!f) return Status::Unavailable("cannot write " + path);
  return Status::Ok();
}

// Cells of one kind (Verts, Lines or Polys): connectivity and offsets.
std::string Cells(VtpBuilder& b, const char* kind, const std::vector<int64_t>& conn,
                  const std::vector<int64_t>& offsets) {
  return fmt::format("<{}>\n", kind) + b.Array<int64_t>("Int64", "connectivity", 1, conn) +
         b.Array<int64_t>("Int64", "offsets", 1, offsets) + fmt::format("</{}>\n", kind);
}

}  // namespace

VtkSeries::VtkSeries(std::string dir, std::string stem)
    : dir_(std::move(dir)), stem_(std::move(stem)) {
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
}

Status VtkSeries::Add(const v1::ParticleSnapshot& p) {
  const int64_t ns = p.sphere_radius_m_size();
  const int64_t nb = p.clump_contacts_size();
  const int64_t nc = p.contact_a_size();
  if (p.sphere_xyz_m_size() != 3 * ns || p.sphere_clump_size() != ns ||
      p.clump_velocity_m_s_size() != 3 * nb || p.contact_b_size() != nc ||
      p.contact_force_n_size() != nc || p.box_lo_m_size() != 3 || p.box_hi_m_size() != 3)
    return Status::InvalidArgument(fmt::format("snapshot {}: array lengths disagree", p.seq()));
  for (int64_t s = 0; s < ns; ++s)
    if (p.sphere_clump(s) < 0 || p.sphere_clump(s) >= nb)
      return Status::InvalidArgument(fmt::format("snapshot {}: bad clump id", p.seq()));
  const std::string tag = fmt::format("{:06d}", p.seq());
  Entry e{p.time_s(), "particles_" + tag + ".vtp", "contacts_" + tag + ".vtp",
          "walls_" + tag + ".vtp"};

  // Particles.
  {
    VtpBuilder b;
    std::vector<float> vel(3 * ns);
    std::vector<int32_t> contacts(ns);
    std::vector<uint8_t> rattler(ns);
    std::vector<int64_t> conn(ns), offsets(ns);
    for (int64_t s = 0; s < ns; ++s) {
      const int c = p.sphere_clump(s);
      for (int i = 0; i < 3; ++i) vel[3 * s + i] = p.clump_velocity_m_s(3 * c + i);
      contacts[s] = p.clump_contacts(c);
      rattler[s] = p.clump_contacts(c) <= 1 ? 1 : 0;
      conn[s] = s;
      offsets[s] = s + 1;
    }
    std::string body = "<PointData Scalars=\"radius\" Vectors=\"velocity\">\n";
    body += b.Array<float>("Float32", "radius", 1, Span(p.sphere_radius_m()));
    body += b.Array<int32_t>("Int32", "clump_id", 1, Span(p.sphere_clump()));
    body += b.Array<float>("Float32", "velocity", 3, vel);
    body += b.Array<int32_t>("Int32", "contacts", 1, contacts);
    body += b.Array<uint8_t>("UInt8", "rattler", 1, rattler);
    body += "</PointData>\n<Points>\n";
    body += b.Array<float>("Float32", "", 3, Span(p.sphere_xyz_m()));
    body += "</Points>\n";
    body += Cells(b, "Verts", conn, offsets);
    TRIAX_RETURN_IF_ERROR(WriteVtp(
        dir_ + "/" + e.particles, fmt::format("NumberOfPoints=\"{}\" NumberOfVerts=\"{}\"", ns, ns),
        body, b.blob()));
  }
  // Contacts: sphere centres, then one wall foot per sphere-wall contact.
  {
    VtpBuilder b;
    std::vector<float> pts(p.sphere_xyz_m().begin(), p.sphere_xyz_m().end());
    std::vector<int64_t> conn, offsets;
    std::vector<int32_t> wall;
    conn.reserve(2 * nc);
    for (int64_t k = 0; k < nc; ++k) {
      const int a = p.contact_a(k), o = p.contact_b(k);
      if (a < 0 || a >= ns || o >= ns || o < -6)
        return Status::InvalidArgument(fmt::format("snapshot {}: bad contact {}", p.seq(), k));
      conn.push_back(a);
      if (o >= 0) {
        conn.push_back(o);
        wall.push_back(-1);
      } else {
        const int w = -1 - o, axis = w / 2;
        float foot[3] = {p.sphere_xyz_m(3 * a), p.sphere_xyz_m(3 * a + 1),
                         p.sphere_xyz_m(3 * a + 2)};
        foot[axis] = static_cast<float>(w % 2 == 0 ? p.box_lo_m(axis) : p.box_hi_m(axis));
        conn.push_back(static_cast<int64_t>(pts.size() / 3));
        pts.insert(pts.end(), foot, foot + 3);
        wall.push_back(w);
      }
      offsets.push_back(2 * (k + 1));
    }
    std::string body = "<CellData Scalars=\"force_n\">\n";
    body += b.Array<float>("Float32", "force_n", 1, Span(p.contact_force_n()));
    body += b.Array<int32_t>("Int32", "wall", 1, wall);
    body += "</CellData>\n<Points>\n";
    body += b.Array<float>("Float32", "", 3, pts);
    body += "</Points>\n";
    body += Cells(b, "Lines", conn, offsets);
    TRIAX_RETURN_IF_ERROR(
        WriteVtp(dir_ + "/" + e.contacts,
                 fmt::format("NumberOfPoints=\"{}\" NumberOfLines=\"{}\"", pts.size() / 3, nc),
                 body, b.blob()));
  }
  // Walls: the box's 8 corners (bit i of the corner index: high side of axis i), 6 quads.
  {
    VtpBuilder b;
    std::vector<float> pts;
    for (int c = 0; c < 8; ++c)
      for (int i = 0; i < 3; ++i)
        pts.push_back(static_cast<float>((c >> i) & 1 ? p.box_hi_m(i) : p.box_lo_m(i)));
    std::vector<int64_t> conn, offsets;
    std::vector<int32_t> wall;
    for (int w = 0; w < 6; ++w) {
      const int axis = w / 2, side = w % 2;
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      const int corners[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
      for (const auto& cv : corners) conn.push_back((side << axis) | (cv[0] << u) | (cv[1] << v));
      offsets.push_back(4 * (w + 1));
      wall.push_back(w);
    }
    std::string body = "<CellData Scalars=\"wall\">\n";
    body += b.Array<int32_t>("Int32", "wall", 1, wall);
    body += "</CellData>\n<Points>\n";
    body += b.Array<float>("Float32", "", 3, pts);
    body += "</Points>\n";
    body += Cells(b, "Polys", conn, offsets);
    TRIAX_RETURN_IF_ERROR(
        WriteVtp(dir_ + "/" + e.walls, "NumberOfPoints=\"8\" NumberOfPolys=\"6\"", body, b.blob()));
  }
  files_.push_back(dir_ + "/" + e.particles);
  files_.push_back(dir_ + "/" + e.contacts);
  files_.push_back(dir_ + "/" + e.walls);
  entries_.push_back(std::move(e));
  return WriteCollection();
}

Status VtkSeries::WriteCollection() {
  const std::string path = dir_ + "/" + stem_ + ".pvd";
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::trunc);
    if (!f) return Status::Unavailable("cannot write " + tmp);
    f << "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" "
         "byte_order=\"LittleEndian\">\n<Collection>\n";
    for (const Entry& e : entries_) {
      f << fmt::format(
          "<DataSet timestep=\"{:.17g}\" part=\"0\" name=\"particles\" file=\"{}\"/>\n"
          "<DataSet timestep=\"{:.17g}\" part=\"1\" name=\"contacts\" file=\"{}\"/>\n"
          "<DataSet timestep=\"{:.17g}\" part=\"2\" name=\"walls\" file=\"{}\"/>\n",
          e.time_s, e.particles, e.time_s, e.contacts, e.time_s, e.walls);
    }
    f << "</Collection>\n</VTKFile>\n";
    f.close();
    if (!f) return Status::Unavailable("cannot write " + tmp);
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return Status::Unavailable("cannot write " + path + ": " + ec.message());
  return Status::Ok();
}

}  // namespace triax::client

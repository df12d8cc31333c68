#include "io/output.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>

#include <fmt/format.h>
#include <unistd.h>

namespace impsph {

namespace fs = std::filesystem;

void write_file_atomic(const fs::path& path, const std::string& content) {
  const fs::path tmp = path.string() + fmt::format(".tmp{}", ::getpid());
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw std::runtime_error(fmt::format("cannot write {}: {}", tmp.string(), std::strerror(errno)));
  const bool wrote = std::fwrite(content.data(), 1, content.size(), f) == content.size();
  const int write_errno = errno;
  const bool flushed = std::fflush(f) == 0 && ::fsync(::fileno(f)) == 0;
  const int flush_errno = errno;
  const bool closed = std::fclose(f) == 0;
  if (!wrote || !flushed || !closed) {
    std::remove(tmp.c_str());
    throw std::runtime_error(fmt::format("cannot write {}: {}", path.string(),
                                         std::strerror(!wrote ? write_errno : flush_errno)));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    std::remove(tmp.c_str());
    throw std::runtime_error(fmt::format("cannot replace {}: {}", path.string(), std::strerror(e)));
  }
}

void prepare_output_dir(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error(fmt::format("cannot create output directory {}: {}", dir.string(), ec.message()));
  if (!fs::is_directory(dir)) throw std::runtime_error(fmt::format("output path {} is not a directory", dir.string()));
  // Writability is what matters, whatever the permission bits say (root, ACLs, read-only mounts).
  write_file_atomic(dir / ".impsph-write-test", "");
  fs::remove(dir / ".impsph-write-test", ec);
}

namespace {

// An appended-data block: UInt64 byte count then the values, as Float32/Float64/UInt32.
struct Appender {
  std::string data;
  std::string arrays_xml;
  template <class T>
  std::size_t add(const std::vector<T>& values) {
    const std::size_t offset = data.size();
    const std::uint64_t bytes = values.size() * sizeof(T);
    data.append(reinterpret_cast<const char*>(&bytes), sizeof bytes);
    data.append(reinterpret_cast<const char*>(values.data()), bytes);
    return offset;
  }
  std::size_t add_real(const std::vector<double>& v, bool single) {
    if (!single) return add(v);
    return add(std::vector<float>(v.begin(), v.end()));
  }
};

bool little_endian() {
  const std::uint16_t one = 1;
  return *reinterpret_cast<const unsigned char*>(&one) == 1;
}

}  // namespace

std::string vtp_document(const VtkSnapshot& s) {
  Appender app;
  const char* real = s.single_precision ? "Float32" : "Float64";
  const auto real_array = [&](const char* name, int comps, const std::vector<double>& v) {
    const std::size_t off = app.add_real(v, s.single_precision);
    return fmt::format(
        "        <DataArray type=\"{}\" Name=\"{}\" NumberOfComponents=\"{}\" format=\"appended\" offset=\"{}\"/>\n",
        real, name, comps, off);
  };
  std::string point_data;
  point_data += real_array("velocity", 3, s.velocity);
  point_data += real_array("density", 1, s.density);
  point_data += real_array("pressure", 1, s.pressure);
  point_data += fmt::format(
      "        <DataArray type=\"UInt32\" Name=\"id\" NumberOfComponents=\"1\" format=\"appended\" offset=\"{}\"/>\n",
      app.add(s.id));
  const std::string points = real_array("Points", 3, s.points);
  std::vector<std::int64_t> connectivity(s.n), offsets(s.n);
  for (std::size_t i = 0; i < s.n; ++i) {
    connectivity[i] = std::int64_t(i);
    offsets[i] = std::int64_t(i + 1);
  }
  const std::size_t conn_off = app.add(connectivity), offs_off = app.add(offsets);
  std::string doc = fmt::format(
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"{}\" header_type=\"UInt64\">\n"
      "  <PolyData>\n"
      "    <Piece NumberOfPoints=\"{}\" NumberOfVerts=\"{}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" "
      "NumberOfPolys=\"0\">\n"
      "      <PointData Scalars=\"density\" Vectors=\"velocity\">\n{}      </PointData>\n"
      "      <Points>\n{}      </Points>\n"
      "      <Verts>\n"
      "        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"appended\" offset=\"{}\"/>\n"
      "        <DataArray type=\"Int64\" Name=\"offsets\" format=\"appended\" offset=\"{}\"/>\n"
      "      </Verts>\n"
      "    </Piece>\n"
      "  </PolyData>\n"
      "  <AppendedData encoding=\"raw\">\n   _",
      little_endian() ? "LittleEndian" : "BigEndian", s.n, s.n, point_data, points, conn_off, offs_off);
  doc += app.data;
  doc += "\n  </AppendedData>\n</VTKFile>\n";
  return doc;
}

std::string pvd_document(const std::vector<PvdEntry>& entries) {
  std::string doc = "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n  <Collection>\n";
  for (const auto& e : entries)
    doc += fmt::format("    <DataSet timestep=\"{:.17g}\" part=\"0\" file=\"{}\"/>\n", e.time, e.file);
  doc += "  </Collection>\n</VTKFile>\n";
  return doc;
}

}  // namespace impsph

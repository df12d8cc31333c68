#include "io/output.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>

#include <fmt/format.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

namespace impsph {

namespace fs = std::filesystem;

namespace {

// What makes an existing entry of the output directory one impsph does not write: "" if it
// is a regular file with no other name, else why not. A link would carry the write outside
// the directory; a hard-linked file would change under its other names too.
std::string unwritable_because(const struct stat& st) {
  if (S_ISLNK(st.st_mode)) return "is a symbolic link";
  if (!S_ISREG(st.st_mode)) return "is not a regular file";
  if (st.st_nlink > 1) return fmt::format("has {} hard links (writing it would change the others too)", st.st_nlink);
  return "";
}

[[noreturn]] void refuse(const fs::path& path, const std::string& why) {
  throw std::invalid_argument(fmt::format(
      "{} {}: impsph writes only regular files of its own in the output directory; remove it, or choose another --out",
      path.string(), why));
}

// Opens a file of the output directory for writing without following a symbolic link
// (O_NOFOLLOW: a link planted in the directory cannot redirect the write), and refuses
// (std::invalid_argument) a link, anything but a regular file, or a hard-linked one. O_NONBLOCK:
// a FIFO in its place is refused, not waited on.
int open_output_file(const fs::path& path, int flags, const char* verb = "write") {
  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0) {
    const std::string why = unwritable_because(st);
    if (!why.empty()) refuse(path, why);
  }
  const int fd = ::open(path.c_str(), flags | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC, 0644);
  if (fd < 0) {
    const int e = errno;
    if (e == ELOOP) refuse(path, "is a symbolic link");
    throw std::runtime_error(fmt::format("cannot {} {}: {}", verb, path.string(), std::strerror(e)));
  }
  if (::fstat(fd, &st) != 0 || !unwritable_because(st).empty()) {
    const std::string why = unwritable_because(st);
    ::close(fd);
    refuse(path, why.empty() ? "cannot be examined" : why);
  }
  return fd;
}

// Writes all of s at offset at (pwrite, retried after a partial write or EINTR); false with
// errno set on failure.
bool write_all(int fd, const std::string& s, std::uint64_t at) {
  std::size_t done = 0;
  while (done < s.size()) {
    const ssize_t w = ::pwrite(fd, s.data() + done, s.size() - done, off_t(at + done));
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    done += std::size_t(w);
  }
  return true;
}

struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

// The temporary that is renamed to path (NAME.tmpPID), created anew, open for writing.
int create_temporary(const fs::path& path, fs::path& tmp) {
  tmp = path.string() + fmt::format(".tmp{}", ::getpid());
  // The file itself is replaced by a rename, which never follows a link; one in its place is
  // still refused, as for the files written in place.
  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0 && (S_ISLNK(st.st_mode) || !S_ISREG(st.st_mode)))
    refuse(path, unwritable_because(st));
  // A fresh temporary: whatever has its name (a link, another file's hard link) is unlinked, and
  // O_EXCL | O_NOFOLLOW create it anew or fail.
  ::unlink(tmp.c_str());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error(fmt::format("cannot write {}: {}", tmp.string(), std::strerror(errno)));
  return fd;
}

}  // namespace

fs::path create_temporary(const fs::path& path) {
  fs::path tmp;
  ::close(create_temporary(path, tmp));
  return tmp;
}

void rename_into_place(const fs::path& tmp, const fs::path& path) {
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    std::remove(tmp.c_str());
    throw std::runtime_error(fmt::format("cannot replace {}: {}", path.string(), std::strerror(e)));
  }
}

void write_file_atomic(const fs::path& path, const std::string& content, bool sync) {
  fs::path tmp;
  Fd f;
  f.fd = create_temporary(path, tmp);
  // Whatever ends this function before the rename (a full disk, a file size limit, an
  // exception) takes the temporary with it.
  struct Unlink {
    const fs::path& p;
    bool armed = true;
    ~Unlink() {
      if (armed) ::unlink(p.c_str());
    }
  } guard{tmp};
  const bool ok = write_all(f.fd, content, 0) && (!sync || ::fsync(f.fd) == 0);
  const int e = errno;
  const int fd = f.fd;
  f.fd = -1;
  if (::close(fd) != 0 || !ok)
    throw std::runtime_error(fmt::format("cannot write {}: {}", path.string(), std::strerror(ok ? errno : e)));
  guard.armed = false;
  rename_into_place(tmp, path);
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

DirectoryLock::DirectoryLock(const fs::path& dir) {
  const fs::path path = dir / lock_file_name;
  fd_ = open_output_file(path, O_RDWR | O_CREAT, "create");
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int e = errno;
    char buf[32] = {};
    const ssize_t got = ::pread(fd_, buf, sizeof buf - 1, 0);
    ::close(fd_);
    fd_ = -1;
    if (e != EWOULDBLOCK) throw std::runtime_error(fmt::format("cannot lock {}: {}", path.string(), std::strerror(e)));
    std::string pid = got > 0 ? std::string(buf, std::size_t(got)) : "";
    while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
    throw OutputInUse(fmt::format("output directory {} is in use by another impsph run{}, which holds the lock {}",
                                  dir.string(), pid.empty() ? "" : ", pid " + pid, path.string()));
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, pid.data(), pid.size(), 0) != ssize_t(pid.size())) {
    const int e = errno;
    ::close(fd_);
    fd_ = -1;
    throw std::runtime_error(fmt::format("cannot write {}: {}", path.string(), std::strerror(e)));
  }
}

DirectoryLock::~DirectoryLock() {
  if (fd_ >= 0) ::close(fd_);  // releases the lock
}

SpaceReserve::SpaceReserve(const fs::path& dir, std::size_t bytes) : path_(dir / reserve_file_name), bytes_(bytes) {
  Fd f;
  f.fd = open_output_file(path_, O_WRONLY | O_CREAT | O_TRUNC, "create");
  held_ = true;
  if (!write_all(f.fd, std::string(bytes, '\0'), 0) || ::fsync(f.fd) != 0) {
    const int e = errno;
    ::unlink(path_.c_str());
    held_ = false;
    throw std::runtime_error(fmt::format("cannot reserve {} KiB for the final summary in {}: {}", bytes / 1024,
                                         path_.string(), std::strerror(e)));
  }
}

SpaceReserve::~SpaceReserve() {
  if (held_) ::unlink(path_.c_str());
}

void SpaceReserve::replace(const fs::path& target, const std::string& content) {
  if (!held_) throw std::logic_error("SpaceReserve::replace after it was used");
  std::string in_place = "larger than the reserve";
  if (content.size() <= bytes_) {
    Fd f;
    f.fd = open_output_file(path_, O_WRONLY);
    if (write_all(f.fd, content, 0) && ::ftruncate(f.fd, off_t(content.size())) == 0 && ::fsync(f.fd) == 0 &&
        std::rename(path_.c_str(), target.c_str()) == 0) {
      held_ = false;
      return;
    }
    in_place = std::strerror(errno);
  }
  ::unlink(path_.c_str());
  held_ = false;
  try {
    write_file_atomic(target, content);
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(fmt::format("{} (in the reserved space: {})", e.what(), in_place));
  }
}

namespace {

// The number in NAME_NNNNNN.EXT, or -1.
long numbered(const std::string& name, const std::string& prefix, const std::string& ext) {
  if (name.size() <= prefix.size() + ext.size() || name.compare(0, prefix.size(), prefix) != 0 ||
      name.compare(name.size() - ext.size(), ext.size(), ext) != 0)
    return -1;
  const std::string digits = name.substr(prefix.size(), name.size() - prefix.size() - ext.size());
  if (digits.size() > 15 || digits.find_first_not_of("0123456789") != std::string::npos) return -1;
  return std::stol(digits);
}

bool is_temporary(const std::string& name) {
  const auto at = name.rfind(".tmp");
  return at != std::string::npos && at + 4 < name.size() &&
         name.find_first_not_of("0123456789", at + 4) == std::string::npos;
}

std::vector<std::string> names_in(const fs::path& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return out;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) out.push_back(it->path().filename().string());
  return out;
}

void remove_file(const fs::path& p) {
  std::error_code ec;
  fs::remove(p, ec);
  if (ec) throw std::runtime_error(fmt::format("cannot remove {}: {}", p.string(), ec.message()));
}

}  // namespace

std::string checkpoint_name(long step) { return fmt::format("checkpoint_{:06d}.impsph", step); }
long checkpoint_step(const std::string& name) { return numbered(name, "checkpoint_", ".impsph"); }
std::string snapshot_name(long step) { return fmt::format("particles_{:06d}.vtp", step); }
long snapshot_step(const std::string& name) {
  const long s = numbered(name, "particles_", ".vtp");
  if (s >= 0) return s;
  const long p = numbered(name, "particles_", ".pvtp");
  if (p >= 0) return p;
  // A piece of a parallel snapshot: particles_NNNNNN_rK.vtp
  const auto at = name.rfind("_r");
  const std::string ext = ".vtp";
  if (at == std::string::npos || name.size() < ext.size() || name.compare(name.size() - ext.size(), ext.size(), ext) != 0)
    return -1;
  const std::string rank = name.substr(at + 2, name.size() - ext.size() - at - 2);
  if (rank.empty() || rank.size() > 9 || rank.find_first_not_of("0123456789") != std::string::npos) return -1;
  return numbered(name.substr(0, at) + ext, "particles_", ext);
}
std::string parallel_snapshot_name(long step) { return fmt::format("particles_{:06d}.pvtp", step); }
std::string snapshot_piece_name(long step, int rank) { return fmt::format("particles_{:06d}_r{}.vtp", step, rank); }

std::vector<fs::path> run_files(const fs::path& dir) {
  std::vector<fs::path> out;
  for (const auto& n : names_in(dir))
    if (std::find(run_file_names.begin(), run_file_names.end(), n) != run_file_names.end() || checkpoint_step(n) >= 0)
      out.push_back(dir / n);
  for (const auto& n : names_in(dir / "vtk"))
    if (snapshot_step(n) >= 0) out.push_back(dir / "vtk" / n);
  std::sort(out.begin(), out.end());
  return out;
}

void check_run_entries(const fs::path& dir) {
  struct stat st {};
  const fs::path vtk = dir / "vtk";
  if (::lstat(vtk.c_str(), &st) == 0 && S_ISLNK(st.st_mode)) refuse(vtk, "is a symbolic link");
  for (const auto& p : run_files(dir))
    if (::lstat(p.c_str(), &st) == 0 && (S_ISLNK(st.st_mode) || !S_ISREG(st.st_mode)))
      refuse(p, unwritable_because(st));
}

void remove_run_files(const fs::path& dir) {
  for (const auto& p : run_files(dir)) remove_file(p);
  std::error_code ec;
  if (fs::is_directory(dir / "vtk", ec) && fs::is_empty(dir / "vtk", ec)) fs::remove(dir / "vtk", ec);
}

std::size_t remove_stale_temporaries(const fs::path& dir) {
  std::size_t n = 0;
  for (const fs::path& d : {dir, dir / "vtk"})
    for (const auto& name : names_in(d))
      if (is_temporary(name)) {
        remove_file(d / name);
        ++n;
      }
  return n;
}

void prune_checkpoints(const fs::path& dir, long step, long keep) {
  if (keep <= 0) return;
  std::vector<long> steps;
  for (const auto& n : names_in(dir)) {
    const long s = checkpoint_step(n);
    if (s >= 0 && s <= step) steps.push_back(s);
  }
  std::sort(steps.begin(), steps.end(), std::greater<long>());
  for (std::size_t k = std::size_t(keep); k < steps.size(); ++k) remove_file(dir / checkpoint_name(steps[k]));
}

void remove_files_after(const fs::path& dir, long step) {
  for (const auto& n : names_in(dir))
    if (checkpoint_step(n) > step) remove_file(dir / n);
  for (const auto& n : names_in(dir / "vtk"))
    if (snapshot_step(n) > step) remove_file(dir / "vtk" / n);
}

std::uint64_t fnv1a(const char* data, std::size_t n, std::uint64_t h) {
  for (std::size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(data[i]);
    h *= 1099511628211ull;
  }
  return h;
}

AppendedFile::AppendedFile(std::string header, std::string footer)
    : header_(std::move(header)), footer_(std::move(footer)) {
  hash_ = fnv1a(header_.data(), header_.size());
  length_ = header_.size();
  pending_ = header_;
  commit();
}

void AppendedFile::add(const std::string& text) {
  pending_ += text;
  length_ += text.size();
  hash_ = fnv1a(text.data(), text.size(), hash_);
}

void AppendedFile::commit() {
  commit_length_ = length_;
  commit_hash_ = hash_;
}

void AppendedFile::rollback() {
  // Only rows still buffered can be dropped; flush() runs at step ends, after commit().
  const std::uint64_t drop = length_ - commit_length_;
  if (drop > pending_.size()) throw std::logic_error("AppendedFile: rolling back rows already written");
  pending_.resize(pending_.size() - std::size_t(drop));
  length_ = commit_length_;
  hash_ = commit_hash_;
}

void AppendedFile::create(const fs::path& path) {
  if (written_ != 0) throw std::logic_error("AppendedFile::create of a file already written");
  path_ = path;
  {
    Fd f;
    f.fd = open_output_file(path, O_WRONLY | O_CREAT | O_TRUNC);
  }
  flush(false);  // everything so far (the header and any rows) is still buffered
}

namespace {

// The first length bytes of source, if it has them and they hash to checksum; "" otherwise
// (a valid prefix always holds at least the header).
std::string matching_prefix(const fs::path& source, std::uint64_t length, std::uint64_t checksum, bool* readable) {
  std::ifstream in(source, std::ios::binary);
  *readable = bool(in);
  std::string prefix;
  if (!in) return prefix;
  std::error_code ec;
  const auto size = fs::file_size(source, ec);
  if (ec || size < length) return std::string();
  prefix.resize(std::size_t(length));
  in.read(prefix.data(), std::streamsize(length));
  if (std::uint64_t(in.gcount()) != length || fnv1a(prefix.data(), prefix.size()) != checksum) return std::string();
  return prefix;
}

}  // namespace

void AppendedFile::verify(const fs::path& source, std::uint64_t length, std::uint64_t checksum) const {
  bool readable = false;
  const std::string prefix = matching_prefix(source, length, checksum, &readable);
  if (prefix.empty() || prefix.compare(0, header_.size(), header_) != 0)
    throw std::invalid_argument(fmt::format(
        "{} {} the {} bytes the checkpoint recorded of it (a restart continues the checkpointed run's files: "
        "restart from the run's own directory, or keep the files beside the checkpoint)",
        source.string(), readable ? "does not begin with" : "cannot be read: it should hold", length));
}

void AppendedFile::resume(const fs::path& path, const fs::path& source, std::uint64_t length, std::uint64_t checksum) {
  verify(source, length, checksum);
  bool readable = false;
  const std::string prefix = matching_prefix(source, length, checksum, &readable);
  path_ = path;
  std::error_code ec;
  const bool same = fs::exists(path, ec) && fs::equivalent(path, source, ec);
  Fd f;
  f.fd = open_output_file(path, O_WRONLY | O_CREAT);
  if ((!same && !write_all(f.fd, prefix, 0)) || !write_all(f.fd, footer_, length) ||
      ::ftruncate(f.fd, off_t(length + footer_.size())) != 0)
    throw std::runtime_error(fmt::format("cannot write {}: {}", path.string(), std::strerror(errno)));
  length_ = written_ = length;
  hash_ = checksum;
  pending_.clear();
  commit();
}

void AppendedFile::flush(bool sync) {
  if (path_.empty()) throw std::logic_error("AppendedFile::flush before create or resume");
  if (pending_.empty() && !sync) return;
  Fd f;
  f.fd = open_output_file(path_, O_WRONLY);
  const std::string tail = pending_ + footer_;
  bool ok = write_all(f.fd, tail, written_) && ::ftruncate(f.fd, off_t(written_ + tail.size())) == 0;
  if (ok && sync) ok = ::fsync(f.fd) == 0;
  if (!ok) {
    const int e = errno;
    // Leave the file as it was: no half row (a full disk), the footer back in place.
    if (::ftruncate(f.fd, off_t(written_)) == 0) write_all(f.fd, footer_, written_);
    throw std::runtime_error(fmt::format("cannot write {}: {}", path_.string(), std::strerror(e)));
  }
  written_ += pending_.size();
  pending_.clear();
}

std::string AppendedFile::read_content() const {
  std::ifstream in(path_, std::ios::binary);
  std::string s(std::size_t(written_), '\0');
  in.read(s.data(), std::streamsize(written_));
  s.resize(std::size_t(in.gcount()));
  return s + pending_;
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

std::string pvtp_document(const std::vector<std::string>& pieces, bool single_precision) {
  const char* real = single_precision ? "Float32" : "Float64";
  std::string doc = fmt::format(
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"PPolyData\" version=\"1.0\" byte_order=\"{}\" header_type=\"UInt64\">\n"
      "  <PPolyData GhostLevel=\"0\">\n"
      "    <PPointData Scalars=\"density\" Vectors=\"velocity\">\n"
      "      <PDataArray type=\"{}\" Name=\"velocity\" NumberOfComponents=\"3\"/>\n"
      "      <PDataArray type=\"{}\" Name=\"density\" NumberOfComponents=\"1\"/>\n"
      "      <PDataArray type=\"{}\" Name=\"pressure\" NumberOfComponents=\"1\"/>\n"
      "      <PDataArray type=\"UInt32\" Name=\"id\" NumberOfComponents=\"1\"/>\n"
      "    </PPointData>\n"
      "    <PPoints>\n"
      "      <PDataArray type=\"{}\" Name=\"Points\" NumberOfComponents=\"3\"/>\n"
      "    </PPoints>\n",
      little_endian() ? "LittleEndian" : "BigEndian", real, real, real, real);
  for (const auto& p : pieces) doc += fmt::format("    <Piece Source=\"{}\"/>\n", p);
  doc += "  </PPolyData>\n</VTKFile>\n";
  return doc;
}

std::string pvd_header() { return "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n  <Collection>\n"; }
std::string pvd_entry(const PvdEntry& e) {
  return fmt::format("    <DataSet timestep=\"{:.17g}\" part=\"0\" file=\"{}\"/>\n", e.time, e.file);
}
std::string pvd_footer() { return "  </Collection>\n</VTKFile>\n"; }

std::string pvd_document(const std::vector<PvdEntry>& entries) {
  std::string doc = pvd_header();
  for (const auto& e : entries) doc += pvd_entry(e);
  return doc + pvd_footer();
}

}  // namespace impsph

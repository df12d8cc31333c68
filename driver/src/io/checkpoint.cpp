#include "io/checkpoint.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <new>

namespace impsph {

namespace {

constexpr char magic[8] = {'I', 'M', 'P', 'S', 'P', 'H', 'C', 'K'};
constexpr std::size_t header_bytes = 32;
constexpr std::size_t checksum_bytes = 8;

std::uint64_t fnv1a(const char* data, std::size_t n) {
  std::uint64_t h = 1469598103934665603ull;
  for (std::size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(data[i]);
    h *= 1099511628211ull;
  }
  return h;
}

template <class T>
void put(std::string& out, T v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof v);
}

template <class T>
T get(const std::string& in, std::size_t at) {
  T v;
  std::memcpy(&v, in.data() + at, sizeof v);
  return v;
}

}  // namespace

void CheckpointWriter::add(const std::string& name, const void* data, std::size_t bytes) {
  put(payload_, std::uint32_t(name.size()));
  payload_ += name;
  put(payload_, std::uint64_t(bytes));
  payload_.append(static_cast<const char*>(data), bytes);
}

std::string CheckpointWriter::finish() const {
  std::string out(magic, sizeof magic);
  put(out, checkpoint_version);
  put(out, real_bytes_);
  put(out, dim_);
  put(out, std::uint32_t(0));
  put(out, std::uint64_t(payload_.size()));
  out += payload_;
  put(out, fnv1a(out.data(), out.size()));
  return out;
}

void CheckpointReader::fail(const std::string& what) const {
  throw CheckpointError("checkpoint " + source_ + ": " + what);
}

CheckpointReader::CheckpointReader(const std::string& bytes, const std::string& source) : source_(source) {
  if (bytes.size() < header_bytes + checksum_bytes) fail("too short to be a checkpoint (" + std::to_string(bytes.size()) + " bytes)");
  if (std::memcmp(bytes.data(), magic, sizeof magic) != 0) fail("not an impsph checkpoint (bad magic)");
  const auto version = get<std::uint32_t>(bytes, 8);
  if (version != checkpoint_version)
    fail("format version " + std::to_string(version) + " is not supported (this impsph reads version " +
         std::to_string(checkpoint_version) + ")");
  real_bytes_ = get<std::uint32_t>(bytes, 12);
  dim_ = get<std::uint32_t>(bytes, 16);
  const auto payload = get<std::uint64_t>(bytes, 24);
  if (payload != bytes.size() - header_bytes - checksum_bytes)
    fail("truncated or padded: the header announces " + std::to_string(payload) + " payload bytes, the file has " +
         std::to_string(bytes.size() - header_bytes - checksum_bytes));
  const std::size_t end = header_bytes + std::size_t(payload);
  if (get<std::uint64_t>(bytes, end) != fnv1a(bytes.data(), end)) fail("checksum mismatch (the file is corrupt)");
  if ((real_bytes_ != 4 && real_bytes_ != 8) || (dim_ != 2 && dim_ != 3))
    fail("unsupported precision or dimension in the header");
  std::size_t at = header_bytes;
  while (at < end) {
    if (end - at < 4) fail("malformed blob header");
    const auto name_len = get<std::uint32_t>(bytes, at);
    at += 4;
    if (end - at < std::size_t(name_len) + 8) fail("malformed blob name");
    std::string name = bytes.substr(at, name_len);
    at += name_len;
    const auto len = get<std::uint64_t>(bytes, at);
    at += 8;
    if (len > end - at) fail("blob '" + name + "' runs past the end");
    blobs_[name] = bytes.substr(at, std::size_t(len));
    at += std::size_t(len);
  }
}

// Reads only a regular file (a FIFO would block, a device never end), and only as many bytes as
// its header announces, after checking that the file has that size.
CheckpointReader CheckpointReader::from_file(const std::string& path) {
  const auto fail = [&](const std::string& what) -> void { throw CheckpointError("checkpoint " + path + ": " + what); };
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) fail(std::string("cannot open (") + std::strerror(errno) + ")");
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) fail(std::string("cannot stat (") + std::strerror(errno) + ")");
  if (!S_ISREG(st.st_mode))
    fail(std::string("not a regular file (") +
         (S_ISDIR(st.st_mode) ? "a directory" : S_ISFIFO(st.st_mode) ? "a FIFO" : S_ISCHR(st.st_mode) || S_ISBLK(st.st_mode) ? "a device" : "not a file") +
         "); a checkpoint is a file written by --checkpoint-every");
  const std::uint64_t size = std::uint64_t(st.st_size);
  const auto read_at = [&](std::string& buf, std::uint64_t at) {
    std::size_t done = 0;
    while (done < buf.size()) {
      const ssize_t r = ::pread(fd, buf.data() + done, buf.size() - done, off_t(at + done));
      if (r < 0 && errno == EINTR) continue;
      if (r < 0) fail(std::string("cannot read (") + std::strerror(errno) + ")");
      if (r == 0) fail("truncated while it was read (the file shrank)");
      done += std::size_t(r);
    }
  };
  if (size < header_bytes + checksum_bytes) fail("too short to be a checkpoint (" + std::to_string(size) + " bytes)");
  std::string head(header_bytes, '\0');
  read_at(head, 0);
  if (std::memcmp(head.data(), magic, sizeof magic) != 0) fail("not an impsph checkpoint (bad magic)");
  const auto version = get<std::uint32_t>(head, 8);
  if (version != checkpoint_version)
    fail("format version " + std::to_string(version) + " is not supported (this impsph reads version " +
         std::to_string(checkpoint_version) + ")");
  const auto payload = get<std::uint64_t>(head, 24);
  if (payload != size - header_bytes - checksum_bytes)
    fail("truncated or padded: the header announces " + std::to_string(payload) + " payload bytes, the file has " +
         std::to_string(size - header_bytes - checksum_bytes));
  std::string bytes;
  try {
    bytes.resize(std::size_t(size));
  } catch (const std::bad_alloc&) {
    fail("too large to read into memory (" + std::to_string(size) + " bytes)");
  }
  read_at(bytes, 0);
  return CheckpointReader(bytes, path);
}

const std::string& CheckpointReader::blob(const std::string& name) const {
  const auto it = blobs_.find(name);
  if (it == blobs_.end()) fail("blob '" + name + "' is missing");
  return it->second;
}

}  // namespace impsph

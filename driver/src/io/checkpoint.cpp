#include "io/checkpoint.hpp"

#include <cerrno>
#include <fstream>
#include <sstream>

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

CheckpointReader CheckpointReader::from_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw CheckpointError("checkpoint " + path + ": cannot open (" + std::strerror(errno) + ")");
  std::ostringstream s;
  s << f.rdbuf();
  return CheckpointReader(s.str(), path);
}

const std::string& CheckpointReader::blob(const std::string& name) const {
  const auto it = blobs_.find(name);
  if (it == blobs_.end()) fail("blob '" + name + "' is missing");
  return it->second;
}

}  // namespace impsph

#pragma once
// Checkpoint files: a versioned container of named binary blobs with a checksum.
//
//   "IMPSPHCK"  u32 version  u32 real_bytes  u32 dim  u32 0  u64 payload_bytes   (32-byte header)
//   payload: blobs, each  u32 name_length, name, u64 data_length, data
//   u64 FNV-1a checksum of header and payload
//
// Little-endian, as written by the machine (the header records nothing else: a checkpoint is for
// continuing a run on the same kind of machine). Anything that does not check out (magic, version,
// sizes, checksum, a missing or mis-sized blob) is a CheckpointError naming the file and the fault.
#include <cstdint>
#include <cstring>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace impsph {

struct CheckpointError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

// 3: the tables are recorded by length and checksum (they are appended to their files).
// 4: the step controller also keeps its growth wait (control.counts has five entries).
inline constexpr std::uint32_t checkpoint_version = 4;

class CheckpointWriter {
 public:
  CheckpointWriter(std::uint32_t real_bytes, std::uint32_t dim) : real_bytes_(real_bytes), dim_(dim) {}
  void add(const std::string& name, const void* data, std::size_t bytes);
  void add_text(const std::string& name, const std::string& text) { add(name, text.data(), text.size()); }
  template <class T>
  void add_array(const std::string& name, const T* data, std::size_t count) {
    add(name, data, count * sizeof(T));
  }
  // The whole file's bytes.
  std::string finish() const;

 private:
  std::uint32_t real_bytes_, dim_;
  std::string payload_;
};

class CheckpointReader {
 public:
  // Parses and verifies the bytes; source names the file in messages.
  CheckpointReader(const std::string& bytes, const std::string& source);
  // Reads a regular file, no more bytes than its header announces (checked against its size).
  static CheckpointReader from_file(const std::string& path);
  const std::string& source() const { return source_; }

  std::uint32_t real_bytes() const { return real_bytes_; }
  std::uint32_t dim() const { return dim_; }
  bool has(const std::string& name) const { return blobs_.count(name) > 0; }
  const std::string& blob(const std::string& name) const;
  // A blob holding exactly count values of T.
  template <class T>
  std::vector<T> array(const std::string& name, std::size_t count) const {
    const std::string& b = blob(name);
    if (b.size() != count * sizeof(T))
      fail("blob '" + name + "' has " + std::to_string(b.size()) + " bytes, expected " +
           std::to_string(count * sizeof(T)));
    std::vector<T> v(count);
    if (count) std::memcpy(v.data(), b.data(), b.size());
    return v;
  }
  [[noreturn]] void fail(const std::string& what) const;

 private:
  std::string source_;
  std::uint32_t real_bytes_ = 0, dim_ = 0;
  std::map<std::string, std::string> blobs_;
};

}  // namespace impsph

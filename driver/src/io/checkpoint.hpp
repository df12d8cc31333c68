#pragma once
// Checkpoint files: a versioned container of named binary blobs with checksums, written and read
// by the ranks of a run together, each rank its own particles (MPI-IO under mpirun).
//
// Version 5 (written):
//   header, 64 bytes: "IMPSPHCK" u32 version u32 real_bytes u32 dim u32 blobs u64 payload_bytes
//                     u64 particles u64 head_bytes u32 head_crc u32 0 u64 0
//   head, head_bytes: the directory, a blob an entry: u32 name_length, name, u32 bytes_each,
//                     u64 data_length (bytes_each 0: a blob of its own; else one value of
//                     bytes_each bytes a particle, data_length = particles x bytes_each); then
//                     the data of the blobs of their own, in the directory's order
//   the per-particle blobs' data, in the directory's order
//   u32 CRC-32 of everything before it
// payload_bytes counts the head and the per-particle data; head_crc is the CRC-32 of the header's
// first 48 bytes and the head. The particles are in the ranks' order, each rank's in its own
// order (one process: its order); the file does not depend on the rank count that wrote it: R
// ranks write the bytes one process writes for the same particles in the same order. A rank
// computes the CRC-32 of its own slices and rank 0 combines them (zlib's crc32_combine), so no
// rank holds more than its own particles.
//
// Version 4 (read, for checkpoints of earlier versions):
//   "IMPSPHCK" u32 4 u32 real_bytes u32 dim u32 0 u64 payload_bytes   (32-byte header)
//   payload: blobs, each  u32 name_length, name, u64 data_length, data
//   u64 FNV-1a of header and payload
//   its per-particle blobs are "id" (u32) and "field.*" (real_bytes) of "n" values.
//
// Bounded reads: the sizes (header, directory, blobs, the file's length) are checked against each
// other before any particle data is read; the head (directory and own blobs) is at most
// max_head_bytes; a rank reads only the slices it asks for. So a restart's memory is bounded by
// the particle count the header declares (and a rank's share of it).
//
// Little-endian, as written by the machine (a checkpoint is for continuing a run on the same
// kind of machine). Anything that does not check out (magic, version, sizes, checksums, a missing
// or mis-sized blob) is a CheckpointError naming the file and the fault.
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "errors.hpp"
#include "parallel/communicator.hpp"

namespace impsph {

// 3: the tables are recorded by length and checksum (they are appended to their files).
// 4: the step controller also keeps its growth wait (control.counts has five entries).
// 5: written by all ranks together (MPI-IO): particles and a directory in the header, CRC-32s.
inline constexpr std::uint32_t checkpoint_version = 5;
inline constexpr std::uint32_t oldest_checkpoint_version = 4;
inline constexpr std::uint64_t max_head_bytes = std::uint64_t(64) << 20;

class CheckpointWriter {
 public:
  CheckpointWriter(std::uint32_t real_bytes, std::uint32_t dim, const Communicator& comm = serial_communicator())
      : real_bytes_(real_bytes), dim_(dim), comm_(&comm) {}
  // A blob of its own: rank 0's bytes are written (every rank adds the same blobs in the same order).
  void add(const std::string& name, const void* data, std::size_t bytes);
  void add_text(const std::string& name, const std::string& text) { add(name, text.data(), text.size()); }
  template <class T>
  void add_array(const std::string& name, const T* data, std::size_t count) {
    add(name, data, count * sizeof(T));
  }
  // A value of sizeof(T) bytes for each of this rank's count particles (the same count for every
  // such blob). Not copied: data must stay until write() or finish().
  template <class T>
  void add_particles(const std::string& name, const T* data, std::size_t count) {
    add_particles(name, data, count, sizeof(T));
  }
  void add_particles(const std::string& name, const void* data, std::size_t count, std::size_t each);

  // The whole file's bytes (one process).
  std::string finish() const;
  // Writes the file at path, a temporary renamed into place after fsync (collective).
  void write(const std::filesystem::path& path) const;

 private:
  struct Blob {
    std::string name;
    std::uint32_t each = 0;  // 0: a blob of its own (data), else per particle (values)
    std::string data;
    const void* values = nullptr;
  };
  // The header and the head for `particles` particles in all.
  std::string head(std::uint64_t particles) const;
  std::uint32_t real_bytes_, dim_;
  const Communicator* comm_;
  std::vector<Blob> blobs_;
  std::size_t count_ = 0;  // this rank's particles
  bool has_particles_ = false;
};

class CheckpointReader {
 public:
  // Parses and verifies the bytes of a file (one process); source names the file in messages.
  CheckpointReader(const std::string& bytes, const std::string& source);
  // Opens a regular file (for comm's ranks together) and reads and checks its header and head;
  // the particle data is read by slices (read_particles) and verified by verify().
  static CheckpointReader from_file(const std::string& path, const Communicator& comm = serial_communicator());
  const std::string& source() const { return source_; }

  std::uint32_t version() const { return version_; }
  std::uint32_t real_bytes() const { return real_bytes_; }
  std::uint32_t dim() const { return dim_; }
  // The particle count the file declares.
  std::uint64_t particles() const { return particles_; }
  bool has(const std::string& name) const { return blobs_.count(name) > 0 || entries_.count(name) > 0; }
  // A blob of its own.
  const std::string& blob(const std::string& name) const;
  // A blob of its own holding exactly count values of T; or, on one process, a per-particle blob
  // whole (count = particles()).
  template <class T>
  std::vector<T> array(const std::string& name, std::size_t count) const {
    std::vector<T> v(count);
    if (entries_.count(name)) {
      if (count != particles_) fail("blob '" + name + "' holds " + std::to_string(particles_) + " values, expected " + std::to_string(count));
      read_particles(name, 0, count, v.data());
      return v;
    }
    const std::string& b = blob(name);
    if (b.size() != count * sizeof(T))
      fail("blob '" + name + "' has " + std::to_string(b.size()) + " bytes, expected " +
           std::to_string(count * sizeof(T)));
    if (count) std::memcpy(v.data(), b.data(), b.size());
    return v;
  }
  // Particles [first, first + count) of a per-particle blob of T (collective: every rank its own).
  template <class T>
  void read_particles(const std::string& name, std::uint64_t first, std::size_t count, T* out) const {
    read_slice(name, first, count, sizeof(T), out);
  }
  // The checksum of the whole file, from the slices read so far and what no rank read (collective).
  void verify() const;
  [[noreturn]] void fail(const std::string& what) const;

 private:
  struct Entry {
    std::uint32_t each = 0;
    std::uint64_t at = 0, length = 0;
  };
  struct Slice {
    std::uint64_t first = 0, count = 0;
    std::uint32_t crc = 0;
  };
  CheckpointReader(std::shared_ptr<SharedFile> file, std::uint64_t size, const std::string& source,
                   const Communicator& comm);
  void open_v5(std::uint64_t size);
  void open_v4(std::uint64_t size);
  void read_slice(const std::string& name, std::uint64_t first, std::size_t count, std::size_t each, void* out) const;
  // Reads bytes at a position of the file (collective), a read error as a CheckpointError.
  void read_at(std::uint64_t at, void* data, std::size_t bytes) const;

  std::string source_;
  const Communicator* comm_;
  std::shared_ptr<SharedFile> file_;
  std::uint32_t version_ = 0, real_bytes_ = 0, dim_ = 0;
  std::uint64_t particles_ = 0;
  std::map<std::string, std::string> blobs_;             // of their own
  std::map<std::string, Entry> entries_;                 // per particle
  std::vector<std::string> order_;                       // the per-particle blobs in the file's order
  std::uint32_t prefix_crc_ = 0, file_crc_ = 0;          // v5: of the header and head; the trailer's
  mutable std::map<std::string, Slice> read_;            // v5: this rank's slices read so far
};

}  // namespace impsph

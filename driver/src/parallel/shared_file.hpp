#pragma once
// A file that the ranks of a communicator read or write together, each rank its own byte ranges
// (Communicator::open_shared). The calls are collective: every rank makes each of them, with 0
// bytes where it has nothing. An error of any rank is raised by the same call on every rank
// (std::runtime_error with the lowest failing rank's message), so that no rank is left waiting in
// a later collective. Distributed: MPI-IO (MPI_File_write_at_all, MPI_File_read_at_all); one
// process: pwrite and pread.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace impsph {

class SharedFile {
 public:
  virtual ~SharedFile() = default;  // closes the file (collective)
  virtual void write_at_all(std::uint64_t at, const void* data, std::size_t bytes) = 0;
  // Exactly bytes bytes (a short read is an error).
  virtual void read_at_all(std::uint64_t at, void* data, std::size_t bytes) = 0;
  // The written bytes on disk (fsync).
  virtual void sync() = 0;
};

// The file at path for one process: read, or written (it exists: a link is not followed).
// Messages name the file as name, or (empty) as path.
std::unique_ptr<SharedFile> open_local_file(const std::string& path, bool write, const std::string& name = "");
// Bytes in memory, read as a file (the checkpoint reader's tests).
std::unique_ptr<SharedFile> memory_file(std::string bytes);

}  // namespace impsph

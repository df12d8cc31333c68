#include "parallel/shared_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace impsph {

namespace {

class LocalFile final : public SharedFile {
 public:
  LocalFile(const std::string& path, bool write, const std::string& name) : path_(name.empty() ? path : name) {
    fd_ = ::open(path.c_str(), (write ? O_WRONLY : O_RDONLY) | O_NOFOLLOW | O_CLOEXEC);
    if (fd_ < 0) fail("cannot open");
  }
  ~LocalFile() override { ::close(fd_); }
  void write_at_all(std::uint64_t at, const void* data, std::size_t bytes) override {
    for (std::size_t done = 0; done < bytes;) {
      const ssize_t w = ::pwrite(fd_, static_cast<const char*>(data) + done, bytes - done, off_t(at + done));
      if (w < 0 && errno == EINTR) continue;
      if (w < 0) fail("cannot write");
      done += std::size_t(w);
    }
  }
  void read_at_all(std::uint64_t at, void* data, std::size_t bytes) override {
    for (std::size_t done = 0; done < bytes;) {
      const ssize_t r = ::pread(fd_, static_cast<char*>(data) + done, bytes - done, off_t(at + done));
      if (r < 0 && errno == EINTR) continue;
      if (r < 0) fail("cannot read");
      if (r == 0) throw std::runtime_error(path_ + ": truncated while it was read (the file shrank)");
      done += std::size_t(r);
    }
  }
  void sync() override {
    if (::fsync(fd_) != 0) fail("cannot sync");
  }

 private:
  [[noreturn]] void fail(const char* what) const {
    throw std::runtime_error(path_ + ": " + what + " (" + std::strerror(errno) + ")");
  }
  std::string path_;
  int fd_ = -1;
};

class MemoryFile final : public SharedFile {
 public:
  explicit MemoryFile(std::string bytes) : bytes_(std::move(bytes)) {}
  void write_at_all(std::uint64_t, const void*, std::size_t) override {
    throw std::logic_error("a memory file is read only");
  }
  void read_at_all(std::uint64_t at, void* data, std::size_t bytes) override {
    if (at > bytes_.size() || bytes > bytes_.size() - at) throw std::runtime_error("read past the end");
    if (bytes) std::memcpy(data, bytes_.data() + at, bytes);
  }
  void sync() override {}

 private:
  std::string bytes_;
};

}  // namespace

std::unique_ptr<SharedFile> open_local_file(const std::string& path, bool write, const std::string& name) {
  return std::make_unique<LocalFile>(path, write, name);
}

std::unique_ptr<SharedFile> memory_file(std::string bytes) { return std::make_unique<MemoryFile>(std::move(bytes)); }

}  // namespace impsph

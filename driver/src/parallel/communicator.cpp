#include "parallel/communicator.hpp"

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

#ifdef IMPSPH_HAVE_MPI
#include <mpi.h>

#include "impsph/mpi/reduce.hpp"
#endif

namespace impsph {

namespace {

const Communicator* the_world = nullptr;

#ifdef IMPSPH_HAVE_MPI
class MpiCommunicator final : public Communicator {
 public:
  explicit MpiCommunicator(MPI_Comm c) : comm_(c), rank_(mpi::comm_rank(c)), size_(mpi::comm_size(c)) {}
  int rank() const override { return rank_; }
  int size() const override { return size_; }
  void sum(double* v, std::size_t k) const override { mpi::ordered_sum(comm_, v, k); }
  long long sum(long long v) const override { return mpi::sum_count(comm_, v); }
  double max(double v) const override { return mpi::global_max(comm_, v); }
  bool any(bool v) const override {
    int in = v ? 1 : 0, out = 0;
    MPI_Allreduce(&in, &out, 1, MPI_INT, MPI_LOR, comm_);
    return out != 0;
  }
  Failure agree(const Failure& f) const override {
    // The lowest failing rank, then its kind and message from there.
    int mine = f ? rank_ : size_, first = size_;
    MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, comm_);
    if (first == size_) return {};
    int kind = f.kind;
    MPI_Bcast(&kind, 1, MPI_INT, first, comm_);
    std::string msg = f.message;
    long long len = (long long)msg.size();
    MPI_Bcast(&len, 1, MPI_LONG_LONG, first, comm_);
    msg.resize(std::size_t(len));
    MPI_Bcast(msg.data(), int(len), MPI_CHAR, first, comm_);
    return {kind, msg};
  }
  std::array<double, 3> quantile(float* v, std::size_t n, double q) const override { return quantile_of(v, n, q); }
  std::array<double, 3> quantile(double* v, std::size_t n, double q) const override { return quantile_of(v, n, q); }
  std::vector<std::string> gather(const std::string& mine) const override {
    long long len = (long long)mine.size();
    std::vector<long long> lens(static_cast<std::size_t>(size_));
    MPI_Gather(&len, 1, MPI_LONG_LONG, lens.data(), 1, MPI_LONG_LONG, 0, comm_);
    std::vector<std::string> out;
    if (rank_ == 0) {
      out.resize(static_cast<std::size_t>(size_));
      out[0] = mine;
      for (int r = 1; r < size_; ++r) {
        out[std::size_t(r)].resize(std::size_t(lens[std::size_t(r)]));
        recv_large(out[std::size_t(r)].data(), out[std::size_t(r)].size(), r);
      }
    } else {
      send_large(mine.data(), mine.size(), 0);
    }
    return out;
  }
  std::string scatter(const std::vector<std::string>& parts) const override {
    if (rank_ == 0) {
      for (int r = 1; r < size_; ++r) {
        const long long len = (long long)parts[std::size_t(r)].size();
        MPI_Send(&len, 1, MPI_LONG_LONG, r, tag_len, comm_);
        send_large(parts[std::size_t(r)].data(), parts[std::size_t(r)].size(), r);
      }
      return parts[0];
    }
    long long len = 0;
    MPI_Recv(&len, 1, MPI_LONG_LONG, 0, tag_len, comm_, MPI_STATUS_IGNORE);
    std::string s(std::size_t(len), '\0');
    recv_large(s.data(), s.size(), 0);
    return s;
  }
  void broadcast(std::string& s) const override {
    long long len = (long long)s.size();
    MPI_Bcast(&len, 1, MPI_LONG_LONG, 0, comm_);
    s.resize(std::size_t(len));
    for (std::size_t at = 0; at < s.size(); at += piece)
      MPI_Bcast(s.data() + at, int(std::min(piece, s.size() - at)), MPI_CHAR, 0, comm_);
  }
  void bit_or(std::uint64_t* v, std::size_t k) const override {
    constexpr std::size_t words = piece / 8;
    for (std::size_t at = 0; at < k; at += words)
      MPI_Allreduce(MPI_IN_PLACE, v + at, int(std::min(words, k - at)), MPI_UINT64_T, MPI_BOR, comm_);
  }
  std::unique_ptr<SharedFile> open_shared(const std::string& path, bool write, const std::string& name = "") const override;
  MPI_Comm comm() const { return comm_; }
  // A local error (rc of an MPI call, what failed) raised on every rank, with the lowest failing
  // rank's message.
  void agree_on(int rc, const std::string& what) const {
    Failure f;
    if (rc != MPI_SUCCESS) {
      char text[MPI_MAX_ERROR_STRING];
      int len = 0;
      MPI_Error_string(rc, text, &len);
      f = {1, what + " (" + std::string(text, std::size_t(len)) + ")"};
    }
    const Failure all = agree(f);
    if (all) throw std::runtime_error(all.message);
  }
  static constexpr std::size_t piece = std::size_t(1) << 30;  // messages below 2^31 bytes

 private:
  template <class Real>
  std::array<double, 3> quantile_of(const Real* v, std::size_t n, double q) const {
    const mpi::QuantileOf<Real> r = mpi::select_quantile(comm_, v, n, q);
    return {double(r.count), double(r.value), double(r.max)};
  }
  static constexpr int tag_len = 7401, tag_data = 7402;
  void send_large(const char* p, std::size_t n, int to) const {
    for (std::size_t at = 0; at < n; at += piece)
      MPI_Send(p + at, int(std::min(piece, n - at)), MPI_CHAR, to, tag_data, comm_);
  }
  void recv_large(char* p, std::size_t n, int from) const {
    for (std::size_t at = 0; at < n; at += piece)
      MPI_Recv(p + at, int(std::min(piece, n - at)), MPI_CHAR, from, tag_data, comm_, MPI_STATUS_IGNORE);
  }
  MPI_Comm comm_;
  int rank_, size_;
};

// MPI-IO: every rank its own ranges of one file, in collective calls of at most `piece` bytes a
// rank (MPI counts are ints): every rank makes as many calls as the rank with the most bytes.
class MpiFile final : public SharedFile {
 public:
  MpiFile(const MpiCommunicator& c, const std::string& path, bool write, const std::string& name)
      : comm_(c), path_(name.empty() ? path : name) {
    const int rc = MPI_File_open(c.comm(), path.c_str(), write ? MPI_MODE_WRONLY : MPI_MODE_RDONLY, MPI_INFO_NULL, &fh_);
    if (rc != MPI_SUCCESS) fh_ = MPI_FILE_NULL;
    try {
      c.agree_on(rc, path_ + ": cannot open");
    } catch (...) {  // another rank's failure: the destructor will not run
      if (fh_ != MPI_FILE_NULL) MPI_File_close(&fh_);
      throw;
    }
  }
  ~MpiFile() override {
    if (fh_ != MPI_FILE_NULL) MPI_File_close(&fh_);
  }
  void write_at_all(std::uint64_t at, const void* data, std::size_t bytes) override {
    transfer(at, const_cast<void*>(data), bytes, true);
  }
  void read_at_all(std::uint64_t at, void* data, std::size_t bytes) override { transfer(at, data, bytes, false); }
  void sync() override { comm_.agree_on(MPI_File_sync(fh_), path_ + ": cannot sync"); }

 private:
  void transfer(std::uint64_t at, void* data, std::size_t bytes, bool write) {
    constexpr std::size_t piece = MpiCommunicator::piece;
    long long mine = (long long)((bytes + piece - 1) / piece), rounds = 0;
    MPI_Allreduce(&mine, &rounds, 1, MPI_LONG_LONG, MPI_MAX, comm_.comm());
    int rc = MPI_SUCCESS;
    bool short_read = false;
    for (long long k = 0; k < rounds; ++k) {
      const std::size_t off = std::size_t(k) * piece;
      const int n = off < bytes ? int(std::min(piece, bytes - off)) : 0;
      char* p = n > 0 ? static_cast<char*>(data) + off : static_cast<char*>(data);
      MPI_Status st;
      const int e = write ? MPI_File_write_at_all(fh_, MPI_Offset(at + off), p, n, MPI_BYTE, &st)
                          : MPI_File_read_at_all(fh_, MPI_Offset(at + off), p, n, MPI_BYTE, &st);
      if (e != MPI_SUCCESS) {
        if (rc == MPI_SUCCESS) rc = e;
        continue;
      }
      int done = 0;
      MPI_Get_count(&st, MPI_BYTE, &done);
      if (done != n) short_read = true;
    }
    if (short_read && rc == MPI_SUCCESS) rc = MPI_ERR_TRUNCATE;
    comm_.agree_on(rc, path_ + (write ? ": cannot write" : short_read ? ": truncated while it was read" : ": cannot read"));
  }
  const MpiCommunicator& comm_;
  std::string path_;
  MPI_File fh_ = MPI_FILE_NULL;
};

std::unique_ptr<SharedFile> MpiCommunicator::open_shared(const std::string& path, bool write,
                                                         const std::string& name) const {
  return std::make_unique<MpiFile>(*this, path, write, name);
}

bool mpi_started = false;
MpiCommunicator* mpi_world = nullptr;

bool launched_by_mpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE"})
    if (std::getenv(v)) return true;
  const char* force = std::getenv("IMPSPH_MPI_INIT");
  return force && std::strcmp(force, "1") == 0;
}
#endif

}  // namespace

const Communicator& serial_communicator() {
  static const Communicator serial;
  return serial;
}

const Communicator& world() { return the_world ? *the_world : serial_communicator(); }

void start_parallel(int& argc, char**& argv) {
#ifdef IMPSPH_HAVE_MPI
  if (!launched_by_mpi()) return;
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
  mpi_started = true;
  // Errors come back as codes (and are fatal where unchecked): the library's default handler
  // aborts the job, which is what a failed collective must do anyway.
  mpi_world = new MpiCommunicator(MPI_COMM_WORLD);
  the_world = mpi_world;
#else
  (void)argc;
  (void)argv;
#endif
}

void end_parallel() {
#ifdef IMPSPH_HAVE_MPI
  if (!mpi_started) return;
  the_world = nullptr;
  delete mpi_world;
  mpi_world = nullptr;
  MPI_Finalize();
  mpi_started = false;
#endif
}

std::string mpi_library() {
#ifdef IMPSPH_HAVE_MPI
  // Callable before MPI_Init (MPI 3): a run without mpirun reports it too.
  char v[MPI_MAX_LIBRARY_VERSION_STRING];
  int len = 0;
  MPI_Get_library_version(v, &len);
  const std::string s(v, std::size_t(len));
  return s.substr(0, s.find_first_of("\r\n,"));
#else
  return "";
#endif
}

void abort_all(int code) {
#ifdef IMPSPH_HAVE_MPI
  if (mpi_started) {
    std::fflush(stderr);
    MPI_Abort(MPI_COMM_WORLD, code);
  }
#endif
  std::fflush(stderr);
  std::_Exit(code);
}

#ifdef IMPSPH_HAVE_MPI
// For the distribution (parallel/distribution.cpp): the MPI handle behind a communicator.
MPI_Comm native_handle(const Communicator& c) {
  const auto* m = dynamic_cast<const MpiCommunicator*>(&c);
  return m ? m->comm() : MPI_COMM_SELF;
}
#endif

}  // namespace impsph

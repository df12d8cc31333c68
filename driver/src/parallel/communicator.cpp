#include "parallel/communicator.hpp"

#include <cstdio>
#include <cstdlib>
#include <cstring>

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
  MPI_Comm comm() const { return comm_; }

 private:
  template <class Real>
  std::array<double, 3> quantile_of(const Real* v, std::size_t n, double q) const {
    const mpi::QuantileOf<Real> r = mpi::select_quantile(comm_, v, n, q);
    return {double(r.count), double(r.value), double(r.max)};
  }
  static constexpr int tag_len = 7401, tag_data = 7402;
  static constexpr std::size_t piece = std::size_t(1) << 30;  // messages below 2^31 bytes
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

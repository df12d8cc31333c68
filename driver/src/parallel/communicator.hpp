#pragma once
// The ranks a run is spread over, as the driver sees them: every sum, maximum and selection the
// driver forms over particles goes through a Communicator, and so does the agreement on errors.
//
// Sums: each rank forms its chunked local sums as before (impsph/reduce.hpp), then the ranks'
// partials are gathered and added in rank order, identically on every rank (never MPI_SUM, whose
// order is the library's). The serial communicator (one process, or a build without MPI) does
// nothing to them: a run on one rank is the code path it always was, bit for bit.
//
// world() is the process's communicator: MPI's world when the build has MPI and the process was
// started by an MPI launcher (mpirun), the serial one otherwise.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "impsph/reduce.hpp"
#include "parallel/selection.hpp"
#include "parallel/shared_file.hpp"

namespace impsph {

// An error raised on some ranks, to be raised on all: kind 0 is none.
struct Failure {
  int kind = 0;
  std::string message;
  explicit operator bool() const { return kind != 0; }
};

class Communicator {
 public:
  virtual ~Communicator() = default;
  virtual int rank() const { return 0; }
  virtual int size() const { return 1; }
  bool root() const { return rank() == 0; }
  bool distributed() const { return size() > 1; }

  // v[0..k) summed over the ranks in rank order, on every rank.
  virtual void sum(double* /*v*/, std::size_t /*k*/) const {}
  virtual long long sum(long long v) const { return v; }
  virtual double max(double v) const { return v; }
  virtual bool any(bool v) const { return v; }
  // The failure of the lowest rank that has one (none if no rank has), on every rank.
  virtual Failure agree(const Failure& f) const { return f; }
  // Of the values of all ranks together, exactly: the count, the q-quantile (the value of rank
  // ceil(q count) - 1 in increasing order) and the largest. Serial: a radix selection when the
  // values are non-negative numbers, else a selection in place (the values are reordered).
  virtual std::array<double, 3> quantile(float* v, std::size_t n, double q) const { return local_quantile(v, n, q); }
  virtual std::array<double, 3> quantile(double* v, std::size_t n, double q) const { return local_quantile(v, n, q); }
  // Every rank's bytes, on rank 0 in rank order (elsewhere: empty).
  virtual std::vector<std::string> gather(const std::string& mine) const { return {mine}; }
  // Rank 0's bytes, split: part r goes to rank r (parts has size() entries on rank 0).
  virtual std::string scatter(const std::vector<std::string>& parts) const { return parts.empty() ? "" : parts[0]; }
  // Rank 0's bytes on every rank.
  virtual void broadcast(std::string& /*s*/) const {}
  // v[0..k) or-ed bit by bit over the ranks, on every rank.
  virtual void bit_or(std::uint64_t* /*v*/, std::size_t /*k*/) const {}
  // The file at path, for all ranks together (shared_file.hpp): read, or written (it exists).
  // Messages name it as name (a temporary by the file it becomes), or as path.
  virtual std::unique_ptr<SharedFile> open_shared(const std::string& path, bool write,
                                                  const std::string& name = "") const {
    return open_local_file(path, write, name);
  }

 private:
  template <class Real>
  static std::array<double, 3> local_quantile(Real* v, std::size_t n, double q) {
    if (n == 0) return {0, 0, 0};
    const std::size_t rank = std::min(n - 1, std::size_t(std::ceil(q * double(n))) - 1);
    if (const auto r = radix_select(v, n, rank)) return {double(n), double(r->kth), double(r->max)};
    std::nth_element(v, v + long(rank), v + n);
    return {double(n), double(v[rank]), double(*std::max_element(v + long(rank), v + n))};
  }
};

const Communicator& serial_communicator();
const Communicator& world();

// Called first and last in main(): MPI is started when the build has it and an MPI launcher
// started the process (or IMPSPH_MPI_INIT=1), and ended again.
void start_parallel(int& argc, char**& argv);
void end_parallel();
// The MPI library the build uses, its first line (empty in a build without MPI).
std::string mpi_library();
// Ends every rank of the job at once (MPI_Abort), or this process without MPI.
[[noreturn]] void abort_all(int code);

// K sums over the n local particles, then over the ranks.
template <std::size_t K, class Term>
std::array<double, K> global_sums(const Communicator& c, std::size_t n, const Term& term) {
  std::array<double, K> s = deterministic_sums<K>(n, term);
  c.sum(s.data(), K);
  return s;
}
template <class Term>
double global_sum(const Communicator& c, std::size_t n, const Term& term) {
  double s = deterministic_sum(n, term);
  c.sum(&s, 1);
  return s;
}
// Partials (this rank's) summed over the ranks.
inline std::vector<double> summed(const Communicator& c, std::vector<double> v) {
  c.sum(v.data(), v.size());
  return v;
}
inline double summed(const Communicator& c, double v) {
  c.sum(&v, 1);
  return v;
}

// The q-quantile and the largest value of the n values of all ranks (Communicator::quantile).
struct Quantile {
  bool empty = true;
  double value = 0, max = 0;
};
template <class Real>
Quantile quantile_and_max(const Communicator& c, Real* v, std::size_t n, double q) {
  const std::array<double, 3> r = c.quantile(v, n, q);
  if (r[0] == 0) return {};
  return {false, r[1], r[2]};
}

}  // namespace impsph

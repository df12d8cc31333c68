#pragma once
// Moving particles between ranks: a Distributor is built from the destination rank of every local
// particle and then moves any number of per-particle arrays the same way (compare Cabana's
// Distributor). After the move a rank holds the particles that stayed, in their order, followed
// by those it received, by source rank and in the source's order: the result depends only on the
// destinations, never on message timing.
#include <mpi.h>

#include <cstddef>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "impsph/mpi/reduce.hpp"

namespace impsph::mpi {

class Distributor {
 public:
  // Collective. dest[i]: the rank local particle i goes to (this rank's own to stay).
  Distributor(MPI_Comm comm, const std::vector<int>& dest) : comm_(comm), rank_(comm_rank(comm)), size_(comm_size(comm)) {
    n_before_ = dest.size();
    send_count_.assign(std::size_t(size_), 0);
    for (const int r : dest) {
      if (r < 0 || r >= size_) throw std::invalid_argument("Distributor: destination rank " + std::to_string(r) +
                                                           " outside [0, " + std::to_string(size_) + ")");
      ++send_count_[std::size_t(r)];
    }
    recv_count_.assign(std::size_t(size_), 0);
    MPI_Alltoall(send_count_.data(), 1, MPI_LONG_LONG, recv_count_.data(), 1, MPI_LONG_LONG, comm_);
    // Items in send order: grouped by destination, in index order; own ones first in the result.
    std::vector<long long> offset(std::size_t(size_), 0);
    for (int r = 1; r < size_; ++r) offset[std::size_t(r)] = offset[std::size_t(r - 1)] + send_count_[std::size_t(r - 1)];
    order_.resize(dest.size());
    for (std::size_t i = 0; i < dest.size(); ++i) order_[std::size_t(offset[std::size_t(dest[i])]++)] = i;
    n_after_ = 0;
    for (int r = 0; r < size_; ++r) n_after_ += std::size_t(recv_count_[std::size_t(r)]);
    stay_ = std::size_t(send_count_[std::size_t(rank_)]);
  }

  std::size_t n_before() const { return n_before_; }
  std::size_t n_after() const { return n_after_; }
  // Particles that leave this rank / arrive on it.
  std::size_t sent() const { return n_before_ - stay_; }
  std::size_t received() const { return n_after_ - stay_; }

  // Moves several arrays of T at once (one message per pair of ranks): in[f] has n_before()
  // values, out[f] room for n_after(); in and out must not overlap.
  template <class T>
  void migrate(const std::vector<const T*>& in, const std::vector<T*>& out) const {
    static_assert(std::is_trivially_copyable_v<T>, "Distributor moves trivially copyable values");
    if (in.size() != out.size()) throw std::invalid_argument("Distributor::migrate: as many outputs as inputs");
    const std::size_t nf = in.size();
    if (nf == 0) return;
    // Pack everything but this rank's own share: by destination, field by field.
    std::vector<int> scount(static_cast<std::size_t>(size_)), sdispl(static_cast<std::size_t>(size_)), rcount(static_cast<std::size_t>(size_)),
        rdispl(static_cast<std::size_t>(size_));
    std::size_t sbytes = 0, rbytes = 0;
    const double limit = double(std::numeric_limits<int>::max());
    for (int r = 0; r < size_; ++r) {
      const std::size_t s = r == rank_ ? 0 : std::size_t(send_count_[std::size_t(r)]) * nf * sizeof(T);
      const std::size_t q = r == rank_ ? 0 : std::size_t(recv_count_[std::size_t(r)]) * nf * sizeof(T);
      if (double(sbytes + s) > limit || double(rbytes + q) > limit)
        throw std::length_error("Distributor::migrate: more than 2 GiB to move at once");
      scount[std::size_t(r)] = int(s);
      sdispl[std::size_t(r)] = int(sbytes);
      rcount[std::size_t(r)] = int(q);
      rdispl[std::size_t(r)] = int(rbytes);
      sbytes += s;
      rbytes += q;
    }
    std::vector<unsigned char> sbuf(sbytes), rbuf(rbytes);
    std::size_t first = 0;  // first item of rank r in order_
    for (int r = 0; r < size_; ++r) {
      const std::size_t c = std::size_t(send_count_[std::size_t(r)]);
      if (r != rank_) {
        T* dst = reinterpret_cast<T*>(sbuf.data() + sdispl[std::size_t(r)]);
        for (std::size_t f = 0; f < nf; ++f)
          for (std::size_t j = 0; j < c; ++j) std::memcpy(dst + f * c + j, in[f] + order_[first + j], sizeof(T));
      } else {
        for (std::size_t f = 0; f < nf; ++f)
          for (std::size_t j = 0; j < c; ++j) out[f][j] = in[f][order_[first + j]];
      }
      first += c;
    }
    MPI_Alltoallv(sbuf.data(), scount.data(), sdispl.data(), MPI_BYTE, rbuf.data(), rcount.data(), rdispl.data(),
                  MPI_BYTE, comm_);
    std::size_t at = stay_;
    for (int r = 0; r < size_; ++r) {
      if (r == rank_) continue;
      const std::size_t c = std::size_t(recv_count_[std::size_t(r)]);
      const T* src = reinterpret_cast<const T*>(rbuf.data() + rdispl[std::size_t(r)]);
      for (std::size_t f = 0; f < nf; ++f)
        for (std::size_t j = 0; j < c; ++j) std::memcpy(out[f] + at + j, src + f * c + j, sizeof(T));
      at += c;
    }
  }

  // One array, replaced by its moved values.
  template <class Vector>
  void migrate(Vector& v) const {
    using T = typename Vector::value_type;
    Vector out(n_after_);
    migrate<T>(std::vector<const T*>{v.data()}, std::vector<T*>{out.data()});
    v.swap(out);
  }

 private:
  MPI_Comm comm_;
  int rank_, size_;
  std::size_t n_before_ = 0, n_after_ = 0, stay_ = 0;
  std::vector<long long> send_count_, recv_count_;
  std::vector<std::size_t> order_;
};

}  // namespace impsph::mpi

#pragma once
// Ghost particles of a domain decomposition (compare Cabana's Halo): built from the owned
// positions of every rank, the ranks' domains (boxes) and a radius, a Halo knows which owned
// particles each neighbouring rank needs (those closer than the radius to its domain, periodic
// images included) and gather() refreshes any per-particle array's ghost entries from the owners.
//
// Layout: a rank's arrays hold its n_owned particles first and its ghosts after them,
// [n_owned, n_owned + n_ghost()), as impsph's ParticleView expects. Ghosts arrive by source rank,
// each in the source's order, unless the host reorders them (permute_ghosts, e.g. after a cell
// sort); permute_owned follows a reordering of the owned particles. A ghost is sent once per
// (particle, rank) even where it is near the domain through two periodic images: the positions
// are sent as they are (wrapped), and impsph's cell list finds the images itself.
//
// Neighbours are the ranks whose domains are closer than the radius to this rank's domain (a
// symmetric relation, so both sides of every message know of it); a gather is one message per
// neighbour that needs something, all fields of the call packed together. bytes_sent() and
// messages_sent() count what the last gather() sent from this rank.
#include <mpi.h>

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "impsph/mpi/reduce.hpp"
#include "impsph/mpi/space.hpp"

namespace impsph::mpi {

// Collective: the bounding box of every rank's n positions (an empty box for a rank without any).
template <class Real, int Dim>
std::vector<Box<Real, Dim>> gather_bounds(MPI_Comm comm, const std::array<const Real*, Dim>& x, std::size_t n) {
  Box<Real, Dim> b = Box<Real, Dim>::empty();
  for (std::size_t i = 0; i < n; ++i) {
    std::array<Real, Dim> p;
    for (int d = 0; d < Dim; ++d) p[d] = x[d][i];
    b.add(p);
  }
  std::vector<Box<Real, Dim>> all(std::size_t(comm_size(comm)));
  MPI_Allgather(&b, int(sizeof b), MPI_BYTE, all.data(), int(sizeof b), MPI_BYTE, comm);
  return all;
}

template <class Real, int Dim>
class Halo {
 public:
  Halo() = default;

  // Collective. x: this rank's n_owned positions; domains: one box per rank (e.g. the partition's
  // domains, or gather_bounds of the owned positions); radius: how far from a domain a particle
  // is still needed there. The ghosts' positions are not sent: call gather() for them.
  Halo(MPI_Comm comm, const std::array<const Real*, Dim>& x, std::size_t n_owned,
       const std::vector<Box<Real, Dim>>& domains, double radius, const Space<Real, Dim>& space)
      : comm_(comm), n_owned_(n_owned) {
    const int rank = comm_rank(comm), size = comm_size(comm);
    if (int(domains.size()) != size)
      throw std::invalid_argument("Halo: " + std::to_string(domains.size()) + " domains for " + std::to_string(size) +
                                  " ranks");
    if (!(radius >= 0)) throw std::invalid_argument("Halo: the radius must be >= 0");
    const double r2 = radius * radius;
    const Box<Real, Dim>& mine = domains[std::size_t(rank)];
    for (int r = 0; r < size; ++r)
      if (r != rank && distance2<Real, Dim>(mine, domains[std::size_t(r)], space) < r2) nbr_.push_back(r);
    send_.assign(nbr_.size(), {});
    for (std::size_t i = 0; i < n_owned; ++i) {
      std::array<Real, Dim> p;
      for (int d = 0; d < Dim; ++d) p[d] = x[d][i];
      for (std::size_t k = 0; k < nbr_.size(); ++k)
        if (distance2<Real, Dim>(p, domains[std::size_t(nbr_[k])], space) < r2) send_[k].push_back(std::uint32_t(i));
    }
    // Counts both ways.
    std::vector<long long> scount(nbr_.size()), rcount(nbr_.size(), 0);
    for (std::size_t k = 0; k < nbr_.size(); ++k) scount[k] = (long long)send_[k].size();
    std::vector<MPI_Request> req;
    req.reserve(2 * nbr_.size());
    for (std::size_t k = 0; k < nbr_.size(); ++k) {
      req.emplace_back();
      MPI_Irecv(&rcount[k], 1, MPI_LONG_LONG, nbr_[k], tag_counts, comm_, &req.back());
    }
    for (std::size_t k = 0; k < nbr_.size(); ++k) {
      req.emplace_back();
      MPI_Isend(&scount[k], 1, MPI_LONG_LONG, nbr_[k], tag_counts, comm_, &req.back());
    }
    MPI_Waitall(int(req.size()), req.data(), MPI_STATUSES_IGNORE);
    recv_count_.resize(nbr_.size());
    recv_offset_.resize(nbr_.size());
    std::size_t total = 0;
    for (std::size_t k = 0; k < nbr_.size(); ++k) {
      recv_count_[k] = std::size_t(rcount[k]);
      recv_offset_[k] = total;
      total += recv_count_[k];
    }
    n_ghost_ = total;
    recv_of_slot_.resize(total);
    for (std::size_t g = 0; g < total; ++g) recv_of_slot_[g] = g;
    source_of_recv_.resize(total);
    for (std::size_t k = 0; k < nbr_.size(); ++k)
      for (std::size_t j = 0; j < recv_count_[k]; ++j) source_of_recv_[recv_offset_[k] + j] = std::uint32_t(k);
  }

  std::size_t n_owned() const { return n_owned_; }
  std::size_t n_ghost() const { return n_ghost_; }
  const std::vector<int>& neighbours() const { return nbr_; }
  // Owned particles sent to neighbour k (indices into the owned range).
  const std::vector<std::uint32_t>& sent_to(std::size_t k) const { return send_[k]; }
  // Owned particles sent at all (counted once per neighbour).
  std::size_t n_sent() const {
    std::size_t s = 0;
    for (const auto& v : send_) s += v.size();
    return s;
  }
  // The rank ghost slot g came from.
  int ghost_source(std::size_t g) const { return nbr_[source_of_recv_[recv_of_slot_[g]]]; }

  // Refreshes the ghosts of several arrays at once (one message per neighbour): each holds at
  // least n_owned + n_ghost values.
  template <class T>
  void gather(const std::vector<T*>& fields) const {
    static_assert(std::is_trivially_copyable_v<T>, "Halo gathers trivially copyable values");
    const std::size_t nf = fields.size();
    last_bytes_ = 0;
    last_messages_ = 0;
    if (nf == 0 || nbr_.empty()) return;
    sbuf_.resize(n_sent() * nf * sizeof(T));
    rbuf_.resize(n_ghost_ * nf * sizeof(T));
    std::vector<MPI_Request> req;
    req.reserve(2 * nbr_.size());
    for (std::size_t k = 0; k < nbr_.size(); ++k) {
      if (recv_count_[k] == 0) continue;
      req.emplace_back();
      MPI_Irecv(rbuf_.data() + recv_offset_[k] * nf * sizeof(T), int(recv_count_[k] * nf * sizeof(T)), MPI_BYTE,
                nbr_[k], tag_data, comm_, &req.back());
    }
    std::size_t at = 0;
    for (std::size_t k = 0; k < nbr_.size(); ++k) {
      const std::vector<std::uint32_t>& idx = send_[k];
      if (idx.empty()) continue;
      T* dst = reinterpret_cast<T*>(sbuf_.data()) + at * nf;
      for (std::size_t f = 0; f < nf; ++f) {
        const T* src = fields[f];
        T* d = dst + f * idx.size();
        for (std::size_t j = 0; j < idx.size(); ++j) d[j] = src[idx[j]];
      }
      req.emplace_back();
      MPI_Isend(dst, int(idx.size() * nf * sizeof(T)), MPI_BYTE, nbr_[k], tag_data, comm_, &req.back());
      last_bytes_ += idx.size() * nf * sizeof(T);
      ++last_messages_;
      at += idx.size();
    }
    MPI_Waitall(int(req.size()), req.data(), MPI_STATUSES_IGNORE);
    const T* rb = reinterpret_cast<const T*>(rbuf_.data());
    for (std::size_t g = 0; g < n_ghost_; ++g) {
      const std::size_t ri = recv_of_slot_[g];
      const std::size_t k = source_of_recv_[ri];
      const std::size_t base = recv_offset_[k] * nf, j = ri - recv_offset_[k], c = recv_count_[k];
      for (std::size_t f = 0; f < nf; ++f) fields[f][n_owned_ + g] = rb[base + f * c + j];
    }
  }

  // The owned particles were reordered: new[i] = old[perm[i]] for i < n_owned.
  void permute_owned(const std::vector<std::size_t>& perm) {
    std::vector<std::uint32_t> new_of_old(n_owned_);
    for (std::size_t i = 0; i < n_owned_; ++i) new_of_old[perm[i]] = std::uint32_t(i);
    for (auto& v : send_)
      for (auto& i : v) i = new_of_old[i];  // the order of a message stays: the receiver relies on it
  }
  // The ghosts were reordered: new slot g holds what slot perm[g] held.
  void permute_ghosts(const std::vector<std::size_t>& perm) {
    std::vector<std::size_t> r(n_ghost_);
    for (std::size_t g = 0; g < n_ghost_; ++g) r[g] = recv_of_slot_[perm[g]];
    recv_of_slot_.swap(r);
  }

  std::size_t bytes_sent() const { return last_bytes_; }
  std::size_t messages_sent() const { return last_messages_; }

 private:
  static constexpr int tag_counts = 7301, tag_data = 7302;
  MPI_Comm comm_ = MPI_COMM_NULL;
  std::size_t n_owned_ = 0, n_ghost_ = 0;
  std::vector<int> nbr_;
  std::vector<std::vector<std::uint32_t>> send_;
  std::vector<std::size_t> recv_count_, recv_offset_, recv_of_slot_;
  std::vector<std::uint32_t> source_of_recv_;
  mutable std::vector<unsigned char> sbuf_, rbuf_;
  mutable std::size_t last_bytes_ = 0, last_messages_ = 0;
};

}  // namespace impsph::mpi

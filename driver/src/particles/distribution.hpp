#pragma once
// How the particles of a distributed run are spread over the ranks: a balanced space partition
// (recursive coordinate bisection on particle counts, periodic boxes included), migration of the
// owned particles to their domains' ranks, and the halo of ghosts every sweep reads.
//
// The neighbourhood drives it at a sort (Neighbourhood::prepare):
//   migrate(P, xs)           the first sort of a step: every owned particle, with all its fields
//                            and its id, to the rank whose domain holds xs; the partition is
//                            built first if there is none, and rebuilt when after the move the
//                            largest rank would hold more than (1 + rebalance threshold) times the
//                            mean;
//   build_halo(P, xs, r)     every sort: the ghosts are the particles within r (the search radius
//                            plus skin) of the bounding box of another rank's owned positions xs,
//                            periodic images included; P gets their slots and their positions;
//   reordered(perm)          the sort's cell order, applied to the halo's lists;
//   refresh(P, fields)       every sweep: the ghost values of the fields it reads, from the owners.
// Later sorts of a step rebuild the halo but do not migrate: a solver may be in the middle of an
// update, holding its arrays, and a migration changes the owned set. Between the sorts of a step
// particles stay with their rank even when they cross into another's domain; the halo, built from
// the owned positions themselves, stays exact.
//
// Everything here is collective, and a given state on a given rank count always gives the same
// partition, the same owned sets and the same local orders.
#include <cstddef>
#include <memory>
#include <vector>

#include "parallel/communicator.hpp"
#include "particles/particles.hpp"
#include "particles/settings.hpp"

namespace impsph {

struct HaloCounters {
  std::size_t ghosts = 0;       // ghosts of this rank now
  std::size_t bytes = 0;        // sent by the last refresh
  std::size_t messages = 0;     // sent by the last refresh
  double bytes_total = 0;       // sent by all refreshes so far
  long refreshes = 0;
  long migrations = 0, rebalances = 0;
  double exchange_seconds = 0;  // in refreshes so far
};

template <class Real, int Dim>
class Distribution {
 public:
  virtual ~Distribution() = default;
  virtual void migrate(Particles<Real, Dim>& P, const VectorId<Dim>& xs) = 0;
  virtual void build_halo(Particles<Real, Dim>& P, const VectorId<Dim>& xs, double reach) = 0;
  virtual void reordered(const std::vector<std::size_t>& perm, std::size_t n_owned) = 0;
  virtual void refresh(Particles<Real, Dim>& P, const std::vector<FieldId>& fields) = 0;
  // The partition as numbers (empty before the first one), to continue with on the same ranks.
  virtual std::vector<double> partition_state() const = 0;
  virtual void set_partition_state(const std::vector<double>& s) = 0;
  virtual const HaloCounters& counters() const = 0;
};

// The distribution for comm over the domain (null when comm is one rank).
template <class Real, int Dim>
std::shared_ptr<Distribution<Real, Dim>> make_distribution(const Communicator& comm, const Domain& domain,
                                                           double rebalance_threshold);

}  // namespace impsph

#include "particles/distribution.hpp"

#include <chrono>
#include <stdexcept>

#ifdef IMPSPH_HAVE_MPI
#include "impsph/mpi/distributor.hpp"
#include "impsph/mpi/halo.hpp"
#include "impsph/mpi/partition.hpp"
#endif

namespace impsph {

#ifdef IMPSPH_HAVE_MPI
MPI_Comm native_handle(const Communicator& c);  // parallel/communicator.cpp

namespace {

template <class Real, int Dim>
class MpiDistribution final : public Distribution<Real, Dim> {
 public:
  MpiDistribution(MPI_Comm comm, const Domain& domain, double threshold)
      : comm_(comm), size_(mpi::comm_size(comm)), threshold_(threshold) {
    for (int d = 0; d < Dim; ++d) {
      space_.periodic[d] = domain.periodic(d);
      space_.lo[d] = Real(domain.lo[std::size_t(d)]);
      space_.hi[d] = Real(domain.hi[std::size_t(d)]);
    }
  }

  void migrate(Particles<Real, Dim>& P, const VectorId<Dim>& xs) override {
    const std::size_t n = P.size();
    const std::array<const Real*, Dim> x = std::as_const(P)[xs];
    std::vector<int> dest(n);
    bool rebuild = part_.empty() || part_.ranks() != size_;
    if (!rebuild) {
      owners(x, n, dest);
      std::vector<long long> count(std::size_t(size_), 0), total(std::size_t(size_), 0);
      for (const int r : dest) ++count[std::size_t(r)];
      MPI_Allreduce(count.data(), total.data(), size_, MPI_LONG_LONG, MPI_SUM, comm_);
      long long all = 0, most = 0;
      for (const long long c : total) {
        all += c;
        most = std::max(most, c);
      }
      rebuild = double(most) > (1.0 + threshold_) * double(all) / double(size_);
    }
    if (rebuild) {
      part_ = mpi::Partition<Real, Dim>::bisect(comm_, x, n, space_);
      ++counters_.rebalances;
      owners(x, n, dest);
    }
    const mpi::Distributor dist(comm_, dest);
    ++counters_.migrations;
    // Nobody moves (most steps): the owned sets and their order stay as they are, no copy.
    int moves = dist.sent() + dist.received() > 0 ? 1 : 0, any = 0;
    MPI_Allreduce(&moves, &any, 1, MPI_INT, MPI_LOR, comm_);
    if (!any) {
      for (auto& f : P.fields()) f.values.resize(n);
      P.reset_owned(n);
      return;
    }
    const std::size_t m = dist.n_after();
    std::vector<AlignedVector<Real>> moved(P.fields().size());
    std::vector<const Real*> in;
    std::vector<Real*> out;
    for (std::size_t k = 0; k < P.fields().size(); ++k) {
      moved[k].resize(m);
      in.push_back(P.fields()[k].values.data());
      out.push_back(moved[k].data());
    }
    dist.migrate<Real>(in, out);
    dist.migrate(P.ids());
    for (std::size_t k = 0; k < P.fields().size(); ++k) P.fields()[k].values.swap(moved[k]);
    P.reset_owned(m);
  }

  void build_halo(Particles<Real, Dim>& P, const VectorId<Dim>& xs, double reach) override {
    P.set_ghosts(0);
    const std::size_t n = P.size();
    const std::array<const Real*, Dim> x = std::as_const(P)[xs];
    const auto domains = mpi::gather_bounds<Real, Dim>(comm_, x, n);
    // A little more than the reach: rounding in the distances must never drop a pair.
    halo_ = mpi::Halo<Real, Dim>(comm_, x, n, domains, reach * (1 + 1e-5), space_);
    P.set_ghosts(halo_.n_ghost());
    std::vector<Real*> f;
    for (int d = 0; d < Dim; ++d) f.push_back(P.with_ghosts(xs[d]));
    for (int d = 0; d < Dim; ++d) f[std::size_t(d)] = P[xs[d]];
    halo_.gather(f);
    counters_.ghosts = halo_.n_ghost();
  }

  void reordered(const std::vector<std::size_t>& perm, std::size_t n_owned) override {
    halo_.permute_owned(perm);
    std::vector<std::size_t> g(perm.size() - n_owned);
    for (std::size_t k = 0; k < g.size(); ++k) g[k] = perm[n_owned + k] - n_owned;
    halo_.permute_ghosts(g);
  }

  void refresh(Particles<Real, Dim>& P, const std::vector<FieldId>& fields) override {
    const auto t0 = std::chrono::steady_clock::now();
    for (const FieldId f : fields) P.with_ghosts(f);
    std::vector<Real*> ptr;
    for (const FieldId f : fields) ptr.push_back(P[f]);
    halo_.gather(ptr);
    counters_.bytes = halo_.bytes_sent();
    counters_.messages = halo_.messages_sent();
    counters_.bytes_total += double(halo_.bytes_sent());
    ++counters_.refreshes;
    counters_.exchange_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }

  std::vector<double> partition_state() const override { return part_.empty() ? std::vector<double>{} : part_.state(); }
  void set_partition_state(const std::vector<double>& s) override {
    part_ = s.empty() ? mpi::Partition<Real, Dim>() : mpi::Partition<Real, Dim>::from_state(s);
  }
  const HaloCounters& counters() const override { return counters_; }

 private:
  void owners(const std::array<const Real*, Dim>& x, std::size_t n, std::vector<int>& dest) const {
    for (std::size_t i = 0; i < n; ++i) {
      std::array<Real, Dim> p;
      for (int d = 0; d < Dim; ++d) p[d] = x[d][i];
      dest[i] = part_.owner(p);
    }
  }

  MPI_Comm comm_;
  int size_;
  double threshold_;
  mpi::Space<Real, Dim> space_;
  mpi::Partition<Real, Dim> part_;
  mpi::Halo<Real, Dim> halo_;
  HaloCounters counters_;
};

}  // namespace
#endif

template <class Real, int Dim>
std::shared_ptr<Distribution<Real, Dim>> make_distribution(const Communicator& comm, const Domain& domain,
                                                           double rebalance_threshold) {
  if (!comm.distributed()) return nullptr;
#ifdef IMPSPH_HAVE_MPI
  return std::make_shared<MpiDistribution<Real, Dim>>(native_handle(comm), domain, rebalance_threshold);
#else
  (void)domain;
  (void)rebalance_threshold;
  throw std::logic_error("a distributed communicator in a build without MPI");
#endif
}

template std::shared_ptr<Distribution<float, 2>> make_distribution(const Communicator&, const Domain&, double);
template std::shared_ptr<Distribution<float, 3>> make_distribution(const Communicator&, const Domain&, double);
template std::shared_ptr<Distribution<double, 2>> make_distribution(const Communicator&, const Domain&, double);
template std::shared_ptr<Distribution<double, 3>> make_distribution(const Communicator&, const Domain&, double);

}  // namespace impsph

// A host code that owns its arrays and spreads them over MPI ranks with impsph::mpi: every rank
// starts with a scattered share of the particles (id % ranks), the RCB partition and a
// Distributor move them to their domains, a Halo gathers the ghosts within the kernel's support
// (periodic in x), and the fused operators on owned + ghosts must give every particle the values
// one process computes with all of them: the same pairs, summed in another order (rounding only).
#include <mpi.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

#include <impsph/impsph.hpp>
#include <impsph/mpi.hpp>

namespace {

constexpr int side = 24;
constexpr double dx = 1.0 / side;

struct Arrays {
  std::vector<double> x, y, u, v, vol, p;
  std::vector<std::uint32_t> id;
  std::vector<double*> fields() { return {x.data(), y.data(), u.data(), v.data(), vol.data(), p.data()}; }
  void resize(std::size_t n) {
    for (auto* f : {&x, &y, &u, &v, &vol, &p}) f->resize(n);
    id.resize(n);
  }
};

// Particle q of the whole set: a jittered grid, fields that vary from particle to particle.
void particle(Arrays& a, std::size_t at, std::uint32_t q) {
  const int i = int(q % side), j = int(q / side);
  a.x[at] = (i + 0.5 + 0.2 * std::sin(3.0 * q)) * dx;
  a.y[at] = (j + 0.5 + 0.2 * std::cos(5.0 * q)) * dx;
  a.u[at] = std::sin(7.0 * i + j);
  a.v[at] = std::cos(3.0 * i - j);
  a.p[at] = std::sin(1.0 * i * j);
  a.vol[at] = dx * dx;
  a.id[at] = q;
}

impsph::CellListOptions<double, 2> options(double radius) {
  impsph::CellListOptions<double, 2> opt;
  opt.radius = radius;
  opt.boundary = {impsph::Boundary::periodic, impsph::Boundary::open};
  opt.lo = {0.0, 0.0};
  opt.hi = {1.0, 1.0};
  return opt;
}

// grad p (2) and div u of the first n_owned of a's n_total particles (sorted here, ids too).
std::array<std::vector<double>, 3> operators(Arrays& a, std::size_t n_owned, std::size_t n_total, double h) {
  const impsph::WendlandC2<double, 2> W(h);
  impsph::CellList<double, 2> cells(options(W.support));
  cells.build({a.x.data(), a.y.data()}, n_owned, n_total);
  for (double* f : a.fields()) cells.permute(f);
  cells.permute(a.id.data());
  impsph::ParticleView<double, 2> view;
  view.n_owned = n_owned;
  view.n_total = n_total;
  view.x = {a.x.data(), a.y.data()};
  view.u = {a.u.data(), a.v.data()};
  view.vol = a.vol.data();
  view.p = a.p.data();
  std::array<std::vector<double>, 3> r{std::vector<double>(n_owned), std::vector<double>(n_owned),
                                       std::vector<double>(n_owned)};
  impsph::RateView<double, 2> out;
  out.grad = {r[0].data(), r[1].data()};
  out.div = r[2].data();
  impsph::grad_div(impsph::SimdPath{}, cells, W, view, out);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  const MPI_Comm comm = MPI_COMM_WORLD;
  const int rank = impsph::mpi::comm_rank(comm), ranks = impsph::mpi::comm_size(comm);
  const std::uint32_t total = side * side;
  const double h = 1.3 * dx;

  // This rank's scattered share.
  Arrays a;
  std::size_t n = 0;
  for (std::uint32_t q = 0; q < total; ++q) n += q % unsigned(ranks) == unsigned(rank);
  a.resize(n);
  for (std::uint32_t q = 0, at = 0; q < total; ++q)
    if (q % unsigned(ranks) == unsigned(rank)) particle(a, at++, q);

  // To the domains of a balanced partition.
  impsph::mpi::Space<double, 2> space;
  space.periodic = {true, false};
  space.lo = {0.0, 0.0};
  space.hi = {1.0, 1.0};
  const auto part = impsph::mpi::Partition<double, 2>::bisect(comm, {a.x.data(), a.y.data()}, n, space);
  std::vector<int> dest(n);
  for (std::size_t i = 0; i < n; ++i) dest[i] = part.owner({a.x[i], a.y[i]});
  const impsph::mpi::Distributor dist(comm, dest);
  for (auto* f : {&a.x, &a.y, &a.u, &a.v, &a.vol, &a.p}) dist.migrate(*f);
  dist.migrate(a.id);
  n = dist.n_after();

  // The ghosts within the support of every other rank's domain.
  std::vector<impsph::mpi::Box<double, 2>> domains;
  for (int r = 0; r < ranks; ++r) domains.push_back(part.domain(r));
  const impsph::WendlandC2<double, 2> W(h);
  impsph::mpi::Halo<double, 2> halo(comm, {a.x.data(), a.y.data()}, n, domains, double(W.support), space);
  a.resize(n + halo.n_ghost());
  halo.gather(a.fields());
  halo.gather(std::vector<std::uint32_t*>{a.id.data()});
  const auto mine = operators(a, n, n + halo.n_ghost(), h);

  // The same on one process with every particle.
  Arrays all;
  all.resize(total);
  for (std::uint32_t q = 0; q < total; ++q) particle(all, q, q);
  const auto ref = operators(all, total, total, h);
  std::vector<std::size_t> at(total);
  for (std::size_t i = 0; i < total; ++i) at[all.id[i]] = i;

  // Every particle on one rank, once; every value as the single process has it, to rounding
  // (1e-12 of the largest: the sums over a particle's neighbours only run in another order).
  int bad = 0;
  double worst = 0, scale = 0;
  for (const auto& c : ref)
    for (const double v : c) scale = std::max(scale, std::fabs(v));
  for (std::size_t i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) worst = std::max(worst, std::fabs(mine[std::size_t(c)][i] - ref[std::size_t(c)][at[a.id[i]]]));
  if (!(worst <= 1e-12 * scale)) bad = 1;
  const long long owned = impsph::mpi::sum_count(comm, (long long)n);
  if (owned != (long long)total) bad = 1;
  std::vector<int> seen(total, 0);
  for (std::size_t i = 0; i < n; ++i) seen[a.id[i]] = 1;
  std::vector<int> seen_all(total, 0);
  MPI_Allreduce(seen.data(), seen_all.data(), int(total), MPI_INT, MPI_SUM, comm);
  for (const int s : seen_all) bad |= s != 1;
  double worst_all = 0;
  MPI_Allreduce(&worst, &worst_all, 1, MPI_DOUBLE, MPI_MAX, comm);
  int bad_all = 0;
  MPI_Allreduce(&bad, &bad_all, 1, MPI_INT, MPI_MAX, comm);
  if (rank == 0)
    std::printf("impsph mpi consumer: %d ranks, %lld particles, %zu ghosts on rank 0 from %zu neighbours, "
                "largest difference %.3e of %.3e%s\n",
                ranks, owned, halo.n_ghost(), halo.neighbours().size(), worst_all, scale, bad_all ? ": FAILED" : "");
  MPI_Finalize();
  return bad_all;
}

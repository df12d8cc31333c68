// The implicit step's acoustic Schur-complement preconditioner (driver/src/preconditioners/):
// its set-up (the neighbour pairs, G, the line blocks and the coarse grid), one product with the
// Schur complement K, one application, and whole preconditioned steps of the normal impact.
// `tools/bench.py targets` reports the first three as multiples of one sweep (GradDiv) of the
// same particles.
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "impsph/cell_list.hpp"
#include "impsph/wendland.hpp"
#include "imp_run.hpp"
#include "preconditioners/acoustic_schur.hpp"

namespace impsph::bench {

namespace {

// A jittered 2D lattice (h = 2 dx), sorted, with its pairs and a set-up preconditioner at
// CFL 50 (theta c = 25 h, c = 1).
struct SchurCase {
  explicit SchurCase(int nx)
      : P(jittered_lattice<double, 2>(nx)), kernel(2.0 / nx), cells([&] {
          CellListOptions<double, 2> o;
          o.radius = kernel.support;
          return o;
        }()) {
    auto v = P.view();
    cells.sort(v);
    x = {P.x[0].data(), P.x[1].data()};
    rho.assign(P.n_owned(), 1.0);
    m.assign(P.n_owned(), 1.0 / (double(nx) * nx));
    state.n = P.n_owned();
    state.x = {x[0], x[1]};
    state.rho = rho.data();
    state.m = m.data();
    state.c2.assign(P.n_owned(), 1.0);
    state.theta = 25 * double(kernel.h);
    state.spacing = 1.0 / nx;
    pairs = neighbour_pairs<double, 2>(cells, x, P.n_owned(), double(kernel.support));
    pc.setup(state, NeighbourPairs<2>(pairs), kernel);
  }
  ParticleArrays<double, 2> P;
  WendlandC2<double, 2> kernel;
  CellList<double, 2> cells;
  std::array<const double*, 2> x{};
  std::vector<double> rho, m;
  SchurState<double, 2> state;
  NeighbourPairs<2> pairs;
  AcousticSchur<double, 2> pc;
};

SchurCase& schur_case(int nx) {
  static std::unique_ptr<SchurCase> c;
  static int key = -1;
  if (key != nx) {
    c.reset();
    c = std::make_unique<SchurCase>(nx);
    key = nx;
  }
  return *c;
}

void schur_pairs(benchmark::State& state, int nx, int threads) {
  set_threads(threads);
  SchurCase& c = schur_case(nx);
  NeighbourPairs<2> out;  // refilled, as the driver's buffer is
  InstructionRegion region;
  for (auto _ : state) {
    neighbour_pairs<double, 2>(c.cells, c.x, c.P.n_owned(), double(c.kernel.support), out);
    benchmark::DoNotOptimize(out.j.data());
  }
  state.counters["particles"] = double(c.P.n_owned());
  state.counters["pairs_per_particle"] = double(c.pairs.j.size()) / double(c.P.n_owned());
}

void schur_setup(benchmark::State& state, int nx, int threads) {
  set_threads(threads);
  SchurCase& c = schur_case(nx);
  NeighbourPairs<2> pairs;
  const double assembly0 = c.pc.assembly_seconds();
  InstructionRegion region;
  for (auto _ : state) {
    state.PauseTiming();  // the driver hands its refilled pair list over; here it is copied
    pairs = c.pairs;
    state.ResumeTiming();
    c.pc.setup(c.state, pairs, c.kernel);
  }
  state.counters["particles"] = double(c.P.n_owned());
  state.counters["coarse_size"] = double(c.pc.coarse_size());
  // Of a set-up, the assembly of G (kernel factors and entries) alone.
  state.counters["assembly_ms"] =
      state.iterations() ? 1e3 * (c.pc.assembly_seconds() - assembly0) / double(state.iterations()) : 0.0;
}

void schur_product(benchmark::State& state, int nx, int threads) {
  set_threads(threads);
  SchurCase& c = schur_case(nx);
  std::vector<double> in(c.P.n_owned(), 1.0), out(c.P.n_owned());
  for (std::size_t i = 0; i < in.size(); ++i) in[i] = double(c.P.p[i]);
  InstructionRegion region;
  for (auto _ : state) {
    c.pc.apply_schur(in.data(), out.data());
    benchmark::ClobberMemory();
  }
  state.counters["particles"] = double(c.P.n_owned());
  // The bytes a product must move at least: G's entries (2 doubles) and column indices (4 bytes)
  // twice (the product with G, then with its transpose read from the same rows), each row's start
  // and diagonal twice, and the vectors (x, 1/rho, w written; x, the diagonal, V, w, y).
  const double n = double(c.P.n_owned()), nnz = double(c.pairs.j.size());
  state.counters["bytes_per_second"] = benchmark::Counter(2 * (nnz * 20 + n * 24) + n * 80,
                                                          benchmark::Counter::kIsIterationInvariantRate);
}

void schur_apply(benchmark::State& state, int nx, int threads) {
  set_threads(threads);
  SchurCase& c = schur_case(nx);
  const std::size_t n = c.P.n_owned();
  std::vector<double> ru0(n), ru1(n), rd(n), ou0(n), ou1(n), od(n);
  for (std::size_t i = 0; i < n; ++i) {
    ru0[i] = double(c.P.u[0][i]);
    ru1[i] = double(c.P.u[1][i]);
    rd[i] = double(c.P.p[i]);
  }
  InstructionRegion region;
  for (auto _ : state) {
    c.pc.apply({ru0.data(), ru1.data()}, rd.data(), {ou0.data(), ou1.data()}, od.data());
    benchmark::ClobberMemory();
  }
  state.counters["particles"] = double(n);
}

// Converged preconditioned steps of the normal impact at Ma 0.01, positions held, CFL 50.
void preconditioned_steps(benchmark::State& state, int nx, int threads) {
  set_threads(threads);
  RunConfig cfg;
  cfg.scene.nx = nx;
  cfg.scene.mach = 0.01;
  cfg.time.cfl = 50;
  cfg.time.dt_control = DtControl::fixed;
  cfg.integrator.positions = MidPositions::start;
  cfg.solver.solver = "newton";
  cfg.solver.preconditioner = "schur";
  ImpactRun<double> run(cfg);
  long iters = 0, sweeps = 0;
  run_steps(state, run, iters, sweeps);
  using benchmark::Counter;
  const double steps = double(state.iterations());
  state.counters["steps_per_second"] = Counter(steps, Counter::kIsRate);
  state.counters["sweeps_per_step"] = steps ? double(sweeps) / steps : 0.0;
  state.counters["particles"] = double(run.run.particles.size());
}

}  // namespace

void register_precond_benchmarks() {
  for (const long n : {10000L, 100000L}) {
    const int nx = lattice_side<2>(double(n));
    for (int threads : {1, 2}) {
      const std::string tail = "/real:double/dim:2/hdx:2/n:" + std::to_string(n) + "/omp:" + std::to_string(threads);
      add("SchurPairs" + tail, [=](benchmark::State& s) { schur_pairs(s, nx, threads); });
      add("SchurSetup" + tail, [=](benchmark::State& s) { schur_setup(s, nx, threads); });
      add("SchurProduct" + tail, [=](benchmark::State& s) { schur_product(s, nx, threads); });
      add("SchurApply" + tail, [=](benchmark::State& s) { schur_apply(s, nx, threads); });
    }
  }
  for (int threads : {1, 2})
    add("ImpPreconditioned/real:double/dim:2/nx:100/n:10000/cfl:50/omp:" + std::to_string(threads),
        [=](benchmark::State& s) { preconditioned_steps(s, 100, threads); });
}

}  // namespace impsph::bench

// The acoustic Schur-complement preconditioner: its operator against the SPH formulas, the
// cycle's convergence independent of the CFL, and the driver's runs with it (the same fixed
// point, fewer sweeps, bit-identical on any thread count, bad input refused).
#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "app/run_config.hpp"
#include "impsph/wendland.hpp"
#include "preconditioners/acoustic_schur.hpp"
#include "preconditioners/line_block.hpp"
#include "run_impsph.hpp"

namespace impsph {
namespace {

using test::run_impsph;
using test::scratch;
using test::slurp;

// n_side^2 particles of spacing dx (jittered by `jitter` dx), densities near 1, h = 2 dx.
struct Lattice {
  int n = 0;
  double dx = 0, h = 0;
  std::array<std::vector<double>, 2> x;
  std::vector<double> rho, m;
};

Lattice lattice(int n_side, double jitter, unsigned seed) {
  Lattice L;
  L.n = n_side * n_side;
  L.dx = 1.0 / n_side;
  L.h = 2 * L.dx;
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (int q = 0; q < L.n; ++q) {
    L.x[0].push_back((q % n_side + 0.5) * L.dx + jitter * L.dx * uni(gen));
    L.x[1].push_back((q / n_side + 0.5) * L.dx + jitter * L.dx * uni(gen));
    L.rho.push_back(1.0 + 0.02 * uni(gen));
    L.m.push_back(L.dx * L.dx);
  }
  return L;
}

// All pairs within the support, by brute force.
NeighbourPairs<2> brute_pairs(const Lattice& L) {
  NeighbourPairs<2> p;
  p.start.push_back(0);
  for (int i = 0; i < L.n; ++i) {
    for (int j = 0; j < L.n; ++j) {
      const std::array<double, 2> r{L.x[0][std::size_t(i)] - L.x[0][std::size_t(j)],
                                    L.x[1][std::size_t(i)] - L.x[1][std::size_t(j)]};
      if (i == j || !(r[0] * r[0] + r[1] * r[1] < 4 * L.h * L.h)) continue;
      p.j.push_back(std::uint32_t(j));
      p.r.push_back(r);
    }
    p.start.push_back(p.j.size());
  }
  return p;
}

SchurState<double, 2> state(const Lattice& L, const std::vector<double>& c2, double theta) {
  SchurState<double, 2> s;
  s.n = std::size_t(L.n);
  s.x = {L.x[0].data(), L.x[1].data()};
  s.rho = L.rho.data();
  s.m = L.m.data();
  s.c2 = c2;
  s.theta = theta;
  s.spacing = L.dx;
  return s;
}

// The skew-adjoint pair from docs/method.md, in long double: <grad p>_i = sum_j V_j (p_i + p_j)
// grad_i W_ij and <div u>_i = sum_j V_j (u_j - u_i) . grad_i W_ij, V = m / rho.
struct Operators {
  const Lattice& L;
  long double factor(long double r2) const {
    const long double pi = 3.141592653589793238462643383279502884L, h = L.h;
    const long double q = std::sqrt(r2) / h;
    if (q >= 2) return 0;
    const long double t = 1 - q / 2;
    return -(5 * 7 / (4 * pi * h * h) / (h * h)) * t * t * t;
  }
  template <class Visit>
  void pairs(int i, Visit&& f) const {
    for (int j = 0; j < L.n; ++j) {
      const long double rx = (long double)L.x[0][std::size_t(i)] - L.x[0][std::size_t(j)];
      const long double ry = (long double)L.x[1][std::size_t(i)] - L.x[1][std::size_t(j)];
      const long double F = factor(rx * rx + ry * ry);
      if (i != j && F != 0) f(j, (long double)L.m[std::size_t(j)] / L.rho[std::size_t(j)] * F, rx, ry);
    }
  }
  std::array<std::vector<long double>, 2> grad(const std::vector<long double>& p) const {
    std::array<std::vector<long double>, 2> g{std::vector<long double>(std::size_t(L.n)),
                                              std::vector<long double>(std::size_t(L.n))};
    for (int i = 0; i < L.n; ++i)
      pairs(i, [&](int j, long double vf, long double rx, long double ry) {
        g[0][std::size_t(i)] += vf * (p[std::size_t(i)] + p[std::size_t(j)]) * rx;
        g[1][std::size_t(i)] += vf * (p[std::size_t(i)] + p[std::size_t(j)]) * ry;
      });
    return g;
  }
  std::vector<long double> div(const std::array<std::vector<long double>, 2>& u) const {
    std::vector<long double> d(std::size_t(L.n));
    for (int i = 0; i < L.n; ++i)
      pairs(i, [&](int j, long double vf, long double rx, long double ry) {
        d[std::size_t(i)] += vf * ((u[0][std::size_t(j)] - u[0][std::size_t(i)]) * rx +
                                   (u[1][std::size_t(j)] - u[1][std::size_t(i)]) * ry);
      });
    return d;
  }
};

// K x = diag(V / (rho c^2)) x + theta^2 G^T diag(V / rho) G x, and V D = -G^T V, so
// K x = V x / (rho c^2) - theta^2 V div(grad(x) / rho): the assembled operator against the
// formulas on a jittered lattice (no lattice symmetry to hide an error). Bound: both sides are
// sums of ~50^2 terms of mixed signs in double; 1e-11 of the largest entry is far above their
// rounding (~1e-13) and far below any wrong term.
// The preconditioner's pairs (neighbour_pairs) at positions moved since the sort (within skin/2):
// every pair within the support, each once, with its separation.
TEST(NeighbourPairs, EveryPairWithinTheSupportOnce) {
  Lattice L = lattice(30, 0.3, 11u);
  CellListOptions<double, 2> o;
  o.radius = 2 * L.h;
  o.skin = 0.25 * L.h;
  CellList<double, 2> cells(o);
  ParticleView<double, 2> v;
  v.n_owned = v.n_total = std::size_t(L.n);
  v.x = {L.x[0].data(), L.x[1].data()};
  cells.sort(v);
  std::mt19937 gen(4);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (int d = 0; d < 2; ++d)
    for (double& xi : L.x[std::size_t(d)]) xi += 0.14 * o.skin * uni(gen);  // |moved| < 0.2 skin
  const std::array<const double*, 2> x{L.x[0].data(), L.x[1].data()};
  ASSERT_TRUE(cells.still_valid(x));
  NeighbourPairs<2> pairs;
  neighbour_pairs<double, 2>(cells, x, std::size_t(L.n), double(o.radius), pairs);
  const NeighbourPairs<2> brute = brute_pairs(L);
  ASSERT_EQ(pairs.start, brute.start);
  for (int i = 0; i < L.n; ++i) {
    std::vector<std::pair<std::uint32_t, std::array<double, 2>>> a, b;
    for (std::size_t p = pairs.start[std::size_t(i)]; p < pairs.start[std::size_t(i) + 1]; ++p) {
      a.emplace_back(pairs.j[p], pairs.r[p]);
      b.emplace_back(brute.j[p], brute.r[p]);
    }
    std::sort(a.begin(), a.end());
    ASSERT_EQ(a, b) << "particle " << i;
  }
}

TEST(AcousticSchur, IsTheLinearisedStepOfTheSphOperators) {
  const Lattice L = lattice(14, 0.2, 7u);
  std::vector<double> c2(std::size_t(L.n));
  std::mt19937 gen(3u);
  std::uniform_real_distribution<double> uni(0.5, 2.0);
  for (double& c : c2) c = uni(gen);
  const double theta = 3 * L.h;
  AcousticSchur<double, 2> pc;
  pc.setup(state(L, c2, theta), brute_pairs(L), WendlandC2<double, 2>(L.h));
  std::vector<double> x(std::size_t(L.n)), y(std::size_t(L.n));
  std::uniform_real_distribution<double> sym(-1.0, 1.0);
  for (double& v : x) v = sym(gen);
  pc.apply_schur(x.data(), y.data());

  const Operators op{L};
  std::vector<long double> xl(x.begin(), x.end());
  auto g = op.grad(xl);
  for (int k = 0; k < 2; ++k)
    for (int i = 0; i < L.n; ++i) g[std::size_t(k)][std::size_t(i)] /= L.rho[std::size_t(i)];
  const std::vector<long double> d = op.div(g);
  long double scale = 0, worst = 0;
  for (int i = 0; i < L.n; ++i) {
    const std::size_t ii = std::size_t(i);
    const long double V = (long double)L.m[ii] / L.rho[ii];
    const long double ref = V * xl[ii] / (L.rho[ii] * c2[ii]) - (long double)theta * theta * V * d[ii];
    scale = std::max(scale, std::fabs(ref));
    worst = std::max(worst, std::fabs(ref - y[ii]));
  }
  EXPECT_LT(worst, 1e-11 * scale);
}

// Preconditioned conjugate gradients on K y = b with the cycle as preconditioner; the iterations
// to a relative residual of 1e-8.
int pcg_iterations(AcousticSchur<double, 2>& pc, const std::vector<double>& b) {
  const std::size_t n = b.size();
  std::vector<double> x(n, 0.0), r = b, z(n), p(n), q(n);
  const auto dot = [&](const std::vector<double>& a, const std::vector<double>& c) {
    double s = 0;
    for (std::size_t i = 0; i < n; ++i) s += a[i] * c[i];
    return s;
  };
  const double b0 = std::sqrt(dot(b, b));
  pc.cycle(r.data(), z.data());
  p = z;
  double rz = dot(r, z);
  for (int it = 1; it <= 500; ++it) {
    pc.apply_schur(p.data(), q.data());
    const double alpha = rz / dot(p, q);
    for (std::size_t i = 0; i < n; ++i) {
      x[i] += alpha * p[i];
      r[i] -= alpha * q[i];
    }
    if (std::sqrt(dot(r, r)) <= 1e-8 * b0) return it;
    pc.cycle(r.data(), z.data());
    const double rz2 = dot(r, z);
    for (std::size_t i = 0; i < n; ++i) p[i] = z[i] + rz2 / rz * p[i];
    rz = rz2;
  }
  return 501;
}

// The reason for the line smoother (docs/schur.md): unpreconditioned, CG on K needs iterations
// in proportion to the CFL (about 55, 260 and 1700 at CFL 10, 50 and 400 on a 64^2 lattice); with
// one cycle as the preconditioner the count grows far slower. On a 32^2 lattice with free
// edges at CFL 10, 50 and 400 (theta c = CFL h / 2, c = 1): at most 40 iterations at any CFL,
// and CFL 400 at most 4 times CFL 10's: a count growing like the CFL would be 40 times, like
// its square root 6.3 times.
TEST(AcousticSchur, CycleKeepsConjugateGradientsFlatInTheCfl) {
  const Lattice L = lattice(32, 0.0, 1u);
  std::vector<double> c2(std::size_t(L.n), 1.0), b(std::size_t(L.n));
  std::mt19937 gen(1u);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (double& v : b) v = uni(gen);
  std::vector<int> its;
  for (const double cfl : {10.0, 50.0, 400.0}) {
    AcousticSchur<double, 2> pc;
    pc.setup(state(L, c2, cfl * L.h / 2), brute_pairs(L), WendlandC2<double, 2>(L.h));
    its.push_back(pcg_iterations(pc, b));
  }
  for (const int it : its) EXPECT_LE(it, 40) << its[0] << " " << its[1] << " " << its[2];
  EXPECT_LE(its[2], 4 * its[0]);
}

// A periodic line's block: a band of the support's width plus the couplings across the seam
// (LineBlock), solved against the dense block. K = I + sum_l w_l g_l g_l^T with g_l on ranks
// l-3..l+3 mod n; the pairs of a row's entries on both sides of the seam are the seam couplings.
// Bound: K's eigenvalues lie in [1, ~60], so a backward-stable solve is within ~1e-14 of the
// dense one; without the seam term the error is O(1).
TEST(LineBlock, SolvesAPeriodicLineExactly) {
  const std::size_t n = 48, reach = 3;
  std::mt19937 gen(11u);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  Eigen::MatrixXd dense = Eigen::MatrixXd::Identity(Eigen::Index(n), Eigen::Index(n));
  LineBlock block;
  block.band.n = n;
  block.band.bw = 2 * reach;
  block.band.a.assign(n * (2 * reach + 1), 0.0);
  for (std::size_t q = 0; q < n; ++q) block.band.at(q, 0) = 1.0;
  std::vector<std::vector<std::pair<std::size_t, double>>> rows(n);  // (rank, g) ascending in rank
  for (std::size_t l = 0; l < n; ++l) {
    for (std::size_t o = 0; o <= 2 * reach; ++o) rows[l].push_back({(l + n + o - reach) % n, uni(gen)});
    std::sort(rows[l].begin(), rows[l].end());
  }
  // A row near the ends wraps: its entries fall in two parts, the ranks below n/2 and above; the
  // seam is the ranks of the wrapping rows.
  const auto wraps = [&](std::size_t l) { return rows[l].back().first - rows[l].front().first > n / 2; };
  const auto part = [&](std::size_t l, std::size_t e) { return wraps(l) && rows[l][e].first >= n / 2; };
  for (std::size_t l = 0; l < n; ++l)
    if (wraps(l))
      for (const auto& entry : rows[l]) block.seam.push_back(std::uint32_t(entry.first));
  std::sort(block.seam.begin(), block.seam.end());
  block.seam.erase(std::unique(block.seam.begin(), block.seam.end()), block.seam.end());
  const auto at = [&](std::size_t rank) {
    return Eigen::Index(std::lower_bound(block.seam.begin(), block.seam.end(), std::uint32_t(rank)) - block.seam.begin());
  };
  block.S.setZero(Eigen::Index(block.seam.size()), Eigen::Index(block.seam.size()));
  for (std::size_t l = 0; l < n; ++l) {
    const double w = 0.5 + 0.5 * std::fabs(uni(gen));
    for (std::size_t a = 0; a < rows[l].size(); ++a)
      for (std::size_t c = 0; c <= a; ++c) {
        const auto [ra, ga] = rows[l][a];
        const auto [rc, gc] = rows[l][c];
        const double v = w * ga * gc;
        dense(Eigen::Index(ra), Eigen::Index(rc)) += v;
        if (a != c) dense(Eigen::Index(rc), Eigen::Index(ra)) += v;
        if (part(l, a) == part(l, c)) {
          block.band.at(ra, ra - rc) += v;
        } else {
          block.S(at(ra), at(rc)) += v;
          block.S(at(rc), at(ra)) += v;
        }
      }
  }
  ASSERT_FALSE(block.seam.empty());
  ASSERT_TRUE(block.factorise());
  Eigen::VectorXd b(static_cast<Eigen::Index>(n));
  for (Eigen::Index q = 0; q < b.size(); ++q) b(q) = uni(gen);
  const Eigen::VectorXd expected = dense.llt().solve(b);
  Eigen::VectorXd x = b;
  block.solve(x.data());
  EXPECT_LT((x - expected).norm(), 1e-12 * expected.norm());
}

TEST(AcousticSchur, RefusesANonPositiveSoundSpeed) {
  const Lattice L = lattice(8, 0.0, 1u);
  std::vector<double> c2(std::size_t(L.n), 1.0);
  c2[5] = 0;
  AcousticSchur<double, 2> pc;
  EXPECT_THROW(pc.setup(state(L, c2, L.h), brute_pairs(L), WendlandC2<double, 2>(L.h)), std::domain_error);
}

nlohmann::json summary(const std::filesystem::path& d) { return nlohmann::json::parse(slurp(d / "summary.json")); }

// The preconditioner changes the path to the fixed point, never the fixed point: the same run
// with and without it ends at the same energies to the solver's tolerance (tol 1e-10 on the
// per-step residual: states agree to ~1e-9 relative after 4 steps), with far fewer sweeps
// (unpreconditioned, the iterations grow like the CFL; here CFL 10).
TEST(Preconditioner, SameFixedPointFewerSweeps) {
  const std::string common =
      "run normal-impact --nx 20 --mach 0.01 --positions start --cfl 10 --steps 4 --dt-control fixed --tol 1e-10 "
      "--max-iters 2000 --quiet --threads 2";
  for (const std::string solver : {"newton", "anderson"}) {
    const auto a = scratch("pc_none_" + solver), b = scratch("pc_schur_" + solver);
    ASSERT_EQ(run_impsph(common + " --solver " + solver + " --out " + a.string()).code, 0);
    const auto r = run_impsph(common + " --solver " + solver + " --preconditioner schur --out " + b.string());
    ASSERT_EQ(r.code, 0) << r.output;
    const auto sa = summary(a), sb = summary(b);
    EXPECT_EQ(sb["status"], "ok");
    EXPECT_EQ(sb["preconditioner"], "schur");
    EXPECT_EQ(sb["multigrid_setups"], sb["steps"]);  // one linearisation a step
    EXPECT_GT(sb["preconditioner_applies"].get<long>(), 0);
    EXPECT_NEAR(sa["drift_state"].get<double>(), sb["drift_state"].get<double>(), 1e-8) << solver;
    EXPECT_LT(3 * sb["sweeps"].get<long>(), sa["sweeps"].get<long>()) << solver;
    EXPECT_GT(sb["work_per_t_c0"].get<double>(), 0);
  }
}

// Every sum in a fixed order: one and two threads write the same bytes.
TEST(Preconditioner, ResultsDoNotDependOnTheThreadCount) {
  std::string tables[2];
  for (int t = 1; t <= 2; ++t) {
    const auto d = scratch("pc_threads" + std::to_string(t));
    const auto r = run_impsph("run normal-impact --nx 24 --mach 0.01 --positions start --cfl 20 --steps 3 --dt-control "
                              "fixed --solver newton --preconditioner schur --quiet --out " +
                              d.string() + " --threads " + std::to_string(t));
    ASSERT_EQ(r.code, 0) << r.output;
    tables[t - 1] = slurp(d / "energy.csv") + slurp(d / "solver.csv");
  }
  EXPECT_EQ(tables[0], tables[1]);
}

TEST(Preconditioner, RefusedWhereItDoesNotApply) {
  const auto d = scratch("pc_bad");
  for (const std::string args : {"--scheme rk4 --preconditioner schur", "--solver relax --preconditioner schur",
                                 "--solver anderson --preconditioner multigrid"}) {
    const auto r = run_impsph("run normal-impact --nx 10 --steps 1 --out " + d.string() + " " + args);
    EXPECT_EQ(r.code, 2) << args << ": " << r.output;
    EXPECT_NE(r.output.find("preconditioner"), std::string::npos) << r.output;
  }
}

// A checkpoint written before --preconditioner existed has no value for it: the restart takes the
// default (what that version did), while an option that was always there stays required.
TEST(Preconditioner, OlderCheckpointsRestartWithoutTheOption) {
  RunConfig c;
  c.solver.solver = "newton";
  auto j = nlohmann::json::parse(config_to_json(c));
  ASSERT_TRUE(j.contains("preconditioner"));
  j.erase("preconditioner");
  const RunConfig back = config_from_json(j.dump());
  EXPECT_EQ(back.solver.preconditioner, "none");
  EXPECT_EQ(back.solver.solver, "newton");
  j.erase("solver");
  EXPECT_THROW(config_from_json(j.dump()), std::invalid_argument);
}

}  // namespace
}  // namespace impsph

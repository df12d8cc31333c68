// The fixed-point solvers on their own, on small linear maps z -> A z + b held in a plain field
// store: no particles, no SPH. This is the interface a new solver is written against.
#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "solvers/fixed_point.hpp"

namespace impsph {
namespace {

class PlainStore final : public FieldStore<double> {
 public:
  explicit PlainStore(std::size_t n) : n_(n) {}
  FieldId add(const std::string&, Keep) override {
    fields_.emplace_back(n_, 0.0);
    return FieldId{int(fields_.size()) - 1};
  }
  double* data(FieldId f) override { return fields_[std::size_t(f.index)].data(); }
  std::size_t size() const override { return n_; }

 private:
  std::size_t n_;
  std::vector<std::vector<double>> fields_;
};

// z = A z + b over K components of n values each, stacked as one vector of K n.
struct LinearMap {
  Eigen::MatrixXd A;
  Eigen::VectorXd b;
  Eigen::VectorXd operator()(const Eigen::VectorXd& z) const { return A * z + b; }
};

// A skew-symmetric A = Q S Q^T with S block-diagonal [[0, beta], [-beta, 0]], beta in
// [lo, hi], Q a random orthogonal matrix: the spectrum is +-i beta, as for the IMP's acoustic map.
LinearMap skew_map(int size, double lo, double hi, unsigned seed) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> uni(-1.0, 1.0), beta(lo, hi);
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(size, size);
  for (int k = 0; k + 1 < size; k += 2) {
    const double bk = beta(gen);
    S(k, k + 1) = bk;
    S(k + 1, k) = -bk;
  }
  Eigen::MatrixXd R(size, size);
  for (int i = 0; i < size; ++i)
    for (int j = 0; j < size; ++j) R(i, j) = uni(gen);
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(R);
  const Eigen::MatrixXd Q = qr.householderQ();
  LinearMap m{Q * S * Q.transpose(), Eigen::VectorXd(size)};
  for (int i = 0; i < size; ++i) m.b(i) = uni(gen);
  return m;
}

// The GMRES iterates x_0..x_k for (I - A) x = b from x_0: x_j minimises |b - (I - A) x| over
// x_0 + the Krylov space of dimension j (Arnoldi with modified Gram-Schmidt, dense least squares).
std::vector<Eigen::VectorXd> gmres_iterates(const LinearMap& g, const Eigen::VectorXd& x0, int k) {
  const int n = int(x0.size());
  const Eigen::MatrixXd M = Eigen::MatrixXd::Identity(n, n) - g.A;
  const Eigen::VectorXd r0 = g.b - M * x0;
  const double beta = r0.norm();
  Eigen::MatrixXd V = Eigen::MatrixXd::Zero(n, k + 1), H = Eigen::MatrixXd::Zero(k + 1, k);
  V.col(0) = r0 / beta;
  std::vector<Eigen::VectorXd> xs{x0};
  for (int j = 0; j < k; ++j) {
    Eigen::VectorXd w = M * V.col(j);
    for (int i = 0; i <= j; ++i) {
      H(i, j) = V.col(i).dot(w);
      w -= H(i, j) * V.col(i);
    }
    H(j + 1, j) = w.norm();
    V.col(j + 1) = w / H(j + 1, j);
    Eigen::VectorXd e = Eigen::VectorXd::Zero(j + 2);
    e(0) = beta;
    const Eigen::VectorXd y = H.topLeftCorner(j + 2, j + 1).colPivHouseholderQr().solve(e);
    xs.push_back(x0 + V.leftCols(j + 1) * y);
  }
  return xs;
}

// Runs a solver from z0 for `iters` updates; returns the iterates z_0..z_iters.
std::vector<Eigen::VectorXd> iterate(FixedPointSolver<double>& solver, PlainStore& store, int components,
                                     const LinearMap& g, const Eigen::VectorXd& z0, int iters) {
  const std::size_t n = store.size();
  std::vector<FieldId> z, gz;
  for (int c = 0; c < components; ++c) {
    z.push_back(store.add("z", Keep::scratch));
    gz.push_back(store.add("g", Keep::scratch));
  }
  auto block = [&](const std::vector<FieldId>& ids) {
    Block<double> b;
    b.n = n;
    for (FieldId f : ids) b.c.push_back(store.data(f));
    return b;
  };
  auto get = [&](const std::vector<FieldId>& ids) {
    Eigen::VectorXd v(components * int(n));
    for (int c = 0; c < components; ++c)
      for (std::size_t i = 0; i < n; ++i) v(c * int(n) + int(i)) = store.data(ids[std::size_t(c)])[i];
    return v;
  };
  auto put = [&](const std::vector<FieldId>& ids, const Eigen::VectorXd& v) {
    for (int c = 0; c < components; ++c)
      for (std::size_t i = 0; i < n; ++i) store.data(ids[std::size_t(c)])[i] = v(c * int(n) + int(i));
  };
  FixedPointProblem<double> problem;
  problem.weights.assign(std::size_t(components), 1.0);
  problem.evaluate = [&] { put(gz, g(get(z))); };
  solver.start(problem);
  put(z, z0);
  std::vector<Eigen::VectorXd> zs{z0};
  bool evaluated = false;
  for (int k = 0; k < iters; ++k) {
    if (!evaluated) problem.evaluate();
    const Eigen::VectorXd zk = get(z);
    evaluated = solver.update(block(z), block(gz), k, (g(zk) - zk).norm());
    if (evaluated) {
      EXPECT_LT((get(gz) - g(get(z))).norm(), 1e-12 * (1 + get(gz).norm())) << "G was not at z";
    }
    zs.push_back(get(z));
  }
  return zs;
}

// Walker & Ni (2011): type-II Anderson with full depth and no damping applied to a linear map
// is GMRES on (I - A) z = b: its iterates are z_k+1 = G(x_k), x_k the GMRES iterates from the
// same start, so its residuals follow GMRES's. Spectrum +-i [0.5, 0.9]: the residual never
// doubles (no safeguard restart) and 12 iterations stay far from the dimension 40 (no column
// dropped for conditioning). The iterates agree to rounding of the two least-squares solves
// (1e-9 relative, conditioning of the Gram matrix included).
TEST(Anderson, ReproducesGmresOnASkewSymmetricMap) {
  const int components = 2, n = 20, iters = 12;
  const LinearMap g = skew_map(components * n, 0.5, 0.9, 3u);
  const Eigen::VectorXd z0 = Eigen::VectorXd::Zero(components * n);
  SolverSettings s;
  s.solver = "anderson";
  s.anderson_depth = 50;
  s.anderson_damping = 1.0;
  PlainStore store(n);
  auto anderson = make_solver<double>(s, store, components);
  const auto zs = iterate(*anderson, store, components, g, z0, iters);
  const auto xs = gmres_iterates(g, z0, iters);
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(components * n, components * n);
  double last = INFINITY;
  for (int k = 0; k < iters; ++k) {
    const Eigen::VectorXd expect = g(xs[std::size_t(k)]);
    EXPECT_LT((zs[std::size_t(k + 1)] - expect).norm(), 1e-9 * expect.norm()) << "iteration " << k;
    // GMRES residuals never grow.
    const double r = (g.b - (I - g.A) * xs[std::size_t(k)]).norm();
    EXPECT_LE(r, last * (1 + 1e-12));
    last = r;
  }
  EXPECT_LT(last, 1e-2 * (g.b - (I - g.A) * z0).norm());  // it did converge
  EXPECT_EQ(anderson->counts().restarts, 0);
  EXPECT_EQ(anderson->counts().dropped, 0);
}

// Relaxation with factor f_k at update k is the stationary iteration z <- f z + (1 - f)(A z + b): after
// k updates the error is (f_k I + (1 - f_k) A) ... (f_1 I + (1 - f_1) A)(z_0 - z*), exactly (up to
// rounding). Checks every iterate against that product; returns the solver's reported last factor.
double expect_relaxation_schedule(const SolverSettings& s, const std::function<double(int)>& factor) {
  const int components = 3, n = 5, iters = 8;
  const LinearMap g = skew_map(components * n, 0.2, 0.6, 9u);
  const int size = components * n;
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(size, size);
  const Eigen::VectorXd zstar = (I - g.A).lu().solve(g.b);
  const Eigen::VectorXd z0 = Eigen::VectorXd::Constant(size, 0.3);
  PlainStore store(n);
  auto relax = make_solver<double>(s, store, components);
  const auto zs = iterate(*relax, store, components, g, z0, iters);
  Eigen::VectorXd e = z0 - zstar;
  for (int k = 1; k <= iters; ++k) {
    const double f = factor(k);
    e = (f * I + (1 - f) * g.A) * e;
    EXPECT_LT((zs[std::size_t(k)] - zstar - e).norm(), 1e-13) << k;
  }
  EXPECT_DOUBLE_EQ(relax->relax_factor(), factor(iters));
  return relax->relax_factor();
}

TEST(Relaxation, IsTheStationaryIteration) {
  SolverSettings s;
  s.solver = "relax";
  s.alpha = 0.4;
  EXPECT_DOUBLE_EQ(expect_relaxation_schedule(s, [](int) { return 0.4; }), 0.4);
}

// The geometric schedule: f_k = 1 - (1 - f_0) ratio^(k - 1) at update k.
TEST(Relaxation, GeometricScheduleShrinksOneMinusAlphaEachIteration) {
  SolverSettings s;
  s.solver = "relax";
  s.relax = Relaxation::geometric;
  s.alpha = 0.4;
  s.alpha_ratio = 0.5;
  const double last = expect_relaxation_schedule(
      s, [&](int k) { return 1 - (1 - s.alpha) * std::pow(s.alpha_ratio, k - 1); });
  EXPECT_GT(last, 0.99);  // 1 - 0.6 / 2^7: the schedule did move
}

// Newton on the 20-unknown affine map from zero: the iterates' errors against its fixed point.
std::vector<double> newton_errors(int krylov_dim, int iters) {
  const int components = 2, n = 10, size = components * n;
  const LinearMap g = skew_map(size, 0.5, 3.0, 5u);
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(size, size);
  const Eigen::VectorXd zstar = (I - g.A).lu().solve(g.b);
  SolverSettings s;
  s.solver = "newton";
  s.krylov_dim = krylov_dim;
  PlainStore store(n);
  auto newton = make_solver<double>(s, store, components);
  const auto zs = iterate(*newton, store, components, g, Eigen::VectorXd::Zero(size), iters);
  EXPECT_EQ(newton->counts().restarts, 0);  // every line search accepted a trial
  std::vector<double> e;
  for (const auto& z : zs) e.push_back((z - zstar).norm());
  return e;
}

// Newton-Krylov on a linear map: F is affine and the directional differences are exact up to
// rounding (eps ~ 1.5e-8: relative error ~ 1e-16 / 1.5e-8 ~ 1e-8 in J v), so each Newton step
// reduces |F| by its forcing term: 0.3 first, then 0.9 (|F_k| / |F_k-1|)^2 (Eisenstat-Walker):
// the convergence is superlinear, and six steps take the error below 1e-9 of its start.
TEST(NewtonKrylov, ConvergesSuperlinearlyOnALinearMap) {
  const std::vector<double> e = newton_errors(20, 6);  // a Krylov space of the full size
  for (std::size_t k = 1; k < e.size(); ++k) {
    if (e[k - 1] > 1e-12 * e[0]) {
      EXPECT_LT(e[k], e[k - 1]) << k;  // above rounding
    }
  }
  EXPECT_LT(e[3] / e[2], e[2] / e[1]);  // the rate improves step by step
  EXPECT_LT(e[6], 1e-9 * e[0]);
}

// With a Krylov space far smaller than the system (4 of 20), GMRES restarts from the residual of
// the Arnoldi relation; the inexact Newton steps still converge, more slowly: 1e-9 within 12.
TEST(NewtonKrylov, RestartedGmresStillConverges) {
  const std::vector<double> e = newton_errors(4, 12);
  EXPECT_LT(e[12], 1e-9 * e[0]);
  EXPECT_LT(e[4], 0.5 * e[0]);  // progress from the start
}

}  // namespace
}  // namespace impsph

// The skew-adjoint operator pair: adjointness, momentum, lattice consistency, agreement with an
// independent brute force, SIMD against scalar on every arch this CPU has, thread independence,
// ghosts and host views.
#include <cmath>
#include <cstring>

#include <omp.h>

#include "support.hpp"

namespace impsph::test {
namespace {

template <class T>
class OperatorTest : public ::testing::Test {};
TYPED_TEST_SUITE(OperatorTest, Configs, ConfigNames);

template <class Real, int Dim, class Path>
RateArrays<Real, Dim> fused(Path path, const CellList<Real, Dim>& cl, const WendlandC2<Real, Dim>& W,
                            ParticleArrays<Real, Dim>& P) {
  RateArrays<Real, Dim> out(P.n_owned());
  grad_div(path, cl, W, P.view(), out.view());
  return out;
}

// Skew-adjointness: S = sum_i V_i u_i.<grad p>_i + sum_i V_i p_i <div u>_i vanishes in exact
// arithmetic (swap i and j). Each per-particle sum has at most n_nb terms, each formed with
// Dim + 4 roundings, so |error of <grad p>_i| <= gamma_{n_nb + Dim + 4} sum_j |term| (Higham's
// bound for recursive summation; lane-wise partial sums and the horizontal add are a
// re-association that the same bound covers). S itself is summed in long double, whose error is
// negligible. Hence |S| <= gamma * T with T = sum_i V_i (|u_i| grad_abs_i + |p_i| div_abs_i).
template <class Real, int Dim, class Path>
void check_skew_adjoint(Path path, ParticleArrays<Real, Dim>& P, double h) {
  const WendlandC2<Real, Dim> W{Real(h)};
  const auto cl = sorted_cells(P, W.support);
  const auto out = fused(path, cl, W, P);
  const auto ref = brute_force(P.view(), h);
  long double S = 0, T = 0, gp = 0;
  for (std::size_t i = 0; i < P.n_owned(); ++i) {
    long double udotg = 0, unorm = 0;
    for (int d = 0; d < Dim; ++d) {
      udotg += (long double)P.u[d][i] * out.grad[d][i];
      unorm += std::fabs((long double)P.u[d][i]);
    }
    S += (long double)P.vol[i] * (udotg + (long double)P.p[i] * out.div[i]);
    T += (long double)P.vol[i] * (unorm * ref.grad_abs[i] + std::fabs((long double)P.p[i]) * ref.div_abs[i]);
    gp += std::fabs((long double)P.vol[i] * udotg);
  }
  const long double bound = gamma_bound<Real>(ref.max_neighbours, Dim + 4) * T;
  EXPECT_LE(std::fabs(S), bound) << "S = " << double(S) << ", T = " << double(T);
  // The two powers are individually far from zero, so the cancellation is real.
  EXPECT_GT(gp, 1e3 * bound);
}

TYPED_TEST(OperatorTest, SkewAdjointOnRandomConfigurations) {
  using Real = typename TypeParam::Real;
  constexpr int Dim = TypeParam::dim;
  const int n = Dim == 2 ? 24 : 9;
  for (unsigned seed : {1u, 2u, 3u}) {
    auto P = make_particles<Real, Dim>(n, 1.0 / n, 0.45, seed);
    check_skew_adjoint(SimdPath{}, P, 2.0 / n);
    check_skew_adjoint(ScalarPath{}, P, 2.0 / n);
  }
}

TYPED_TEST(OperatorTest, SkewAdjointOnLattice) {
  using Real = typename TypeParam::Real;
  constexpr int Dim = TypeParam::dim;
  const int n = Dim == 2 ? 20 : 8;
  auto P = make_particles<Real, Dim>(n, 1.0 / n, 0.0, 9u);
  check_skew_adjoint(SimdPath{}, P, 1.3 / n);
  check_skew_adjoint(ScalarPath{}, P, 2.0 / n);
}

// Linear momentum: sum_i m_i du_i/dt = -sum_i V_i <grad p>_i (rho_i V_i = m_i) is antisymmetric
// in (i, j) term by term, so it vanishes up to gamma_{n_nb + Dim + 4} sum |terms| (see above).
TYPED_TEST(OperatorTest, ConservesLinearMomentum) {
  using Real = typename TypeParam::Real;
  constexpr int Dim = TypeParam::dim;
  const int n = Dim == 2 ? 24 : 9;
  auto P = make_particles<Real, Dim>(n, 1.0 / n, 0.4, 21u);
  const WendlandC2<Real, Dim> W{Real(2.0 / n)};
  const auto cl = sorted_cells(P, W.support);
  const auto out = fused(SimdPath{}, cl, W, P);
  const auto ref = brute_force(P.view(), 2.0 / n);
  long double T = 0;
  for (std::size_t i = 0; i < P.n_owned(); ++i) T += P.vol[i] * ref.grad_abs[i];
  for (int d = 0; d < Dim; ++d) {
    long double mom = 0;
    for (std::size_t i = 0; i < P.n_owned(); ++i) mom += (long double)P.vol[i] * out.grad[d][i];
    EXPECT_LE(std::fabs(mom), gamma_bound<Real>(ref.max_neighbours, Dim + 4) * T) << "axis " << d;
  }
}

// Agreement with the independent O(N^2) long-double reference, per particle and component, to
// gamma_{n_nb + Dim + 8} times the sum of |terms| (8: the kernel factor's own roundings), on a
// cell list the caller sorted (the particles may have moved since, within skin/2).
template <class Real, int Dim, class Path>
void check_against_brute_force_on(Path path, const CellList<Real, Dim>& cl, const WendlandC2<Real, Dim>& W,
                                  ParticleArrays<Real, Dim>& P, double h, const char* what) {
  const auto out = fused(path, cl, W, P);
  const auto ref = brute_force(P.view(), h);
  const long double g = gamma_bound<Real>(ref.max_neighbours, Dim + 8);
  for (std::size_t i = 0; i < P.n_owned(); ++i) {
    for (int d = 0; d < Dim; ++d)
      ASSERT_LE(std::fabs(out.grad[d][i] - ref.grad[i][d]), g * ref.grad_abs[i]) << what << " i=" << i;
    ASSERT_LE(std::fabs(out.div[i] - ref.div[i]), g * ref.div_abs[i]) << what << " i=" << i;
  }
}

template <class Real, int Dim, class Path>
void check_against_brute_force(Path path, ParticleArrays<Real, Dim>& P, double h, const char* what) {
  const WendlandC2<Real, Dim> W{Real(h)};
  check_against_brute_force_on(path, sorted_cells(P, W.support), W, P, h, what);
}

TYPED_TEST(OperatorTest, MatchesBruteForce) {
  using Real = typename TypeParam::Real;
  constexpr int Dim = TypeParam::dim;
  const int n = Dim == 2 ? 20 : 8;
  auto P = make_particles<Real, Dim>(n, 1.0 / n, 0.45, 4u);
  check_against_brute_force(ScalarPath{}, P, 2.0 / n, "scalar");
  for (const auto& arch : available_simd_archs()) {
    set_simd_arch(arch);
    check_against_brute_force(SimdPath{}, P, 2.0 / n, arch.c_str());
  }
  set_simd_arch("best");
}

// The separate operators equal the fused sweep (same arithmetic per pair, same order).
TYPED_TEST(OperatorTest, SeparateOperatorsEqualFused) {
  using Real = typename TypeParam::Real;
  constexpr int Dim = TypeParam::dim;
  auto P = make_particles<Real, Dim>(Dim == 2 ? 20 : 8, 0.05, 0.4, 8u);
  const WendlandC2<Real, Dim> W{Real(0.1)};
  const auto cl = sorted_cells(P, W.support);
  const auto both = fused(SimdPath{}, cl, W, P);
  RateArrays<Real, Dim> g(P.n_owned()), dv(P.n_owned());
  gradient(SimdPath{}, cl, W, P.view(), g.view());
  divergence(SimdPath{}, cl, W, P.view(), dv.view());
  for (std::size_t i = 0; i < P.n_owned(); ++i) {
    for (int d = 0; d < Dim; ++d) EXPECT_EQ(g.grad[d][i], both.grad[d][i]);
    EXPECT_EQ(dv.div[i], both.div[i]);
  }
}

// Results must not depend on the thread count: compare bit for bit.
TYPED_TEST(OperatorTest, ThreadCountDoesNotChangeBits) {
  using Real = typename TypeParam::Real;
  constexpr int Dim = TypeParam::dim;
  auto P = make_particles<Real, Dim>(Dim == 2 ? 40 : 12, 0.05, 0.4, 5u);
  const WendlandC2<Real, Dim> W{Real(0.1)};
  const auto cl = sorted_cells(P, W.support);
  const int saved = omp_get_max_threads();
  for (auto path_is_simd : {true, false}) {
    omp_set_num_threads(1);
    const auto one = path_is_simd ? fused(SimdPath{}, cl, W, P) : fused(ScalarPath{}, cl, W, P);
    omp_set_num_threads(2);
    const auto two = path_is_simd ? fused(SimdPath{}, cl, W, P) : fused(ScalarPath{}, cl, W, P);
    for (int d = 0; d < Dim; ++d)
      EXPECT_EQ(0, std::memcmp(one.grad[d].data(), two.grad[d].data(), P.n_owned() * sizeof(Real)));
    EXPECT_EQ(0, std::memcmp(one.div.data(), two.div.data(), P.n_owned() * sizeof(Real)));
  }
  omp_set_num_threads(saved);
}

// Lattice interior: with M = sum_j V_j (-F_ij) dx dx^T (dx = r_i - r_j), a linear pressure
// p = a.x gives <grad p>_i = 2 p_i sum_j V_j grad W_ij + M a = M a (the first sum vanishes by
// the lattice's symmetry), a constant field gives zero, and u = B x gives <div u> = tr(M B).
// M is summed here in long double over the lattice offsets; the operator must match it to
// rounding, and M itself must approximate the identity (the SPH consistency of the kernel).
// Returns max |M - I|.
template <class Real, int Dim>
double check_lattice_consistency(double hdx, double identity_tol) {
  const int n = Dim == 2 ? 28 : 14;
  const double dx = 1.0 / 16;  // dyadic spacing: lattice offsets are exact
  const double h = hdx * dx;
  auto P = make_particles<Real, Dim>(n, dx, 0.0, 1u);
  std::array<double, Dim> a;
  std::array<std::array<double, Dim>, Dim> B;
  for (int d = 0; d < Dim; ++d) {
    a[d] = 0.5 + d;
    for (int e = 0; e < Dim; ++e) B[d][e] = (d == e ? 1.0 : 0.0) + 0.25 * (d + 1) * (e - 1);
  }
  for (std::size_t i = 0; i < P.n_total(); ++i) {
    double pi = 0;
    for (int d = 0; d < Dim; ++d) pi += a[d] * P.x[d][i];
    P.p[i] = Real(pi);
    for (int d = 0; d < Dim; ++d) {
      double ud = 0;
      for (int e = 0; e < Dim; ++e) ud += B[d][e] * P.x[e][i];
      P.u[d][i] = Real(ud);
    }
    P.m[i] = Real(std::pow(dx, Dim));
    P.rho[i] = 1;
  }
  P.update_volumes();
  const WendlandC2<Real, Dim> W{Real(h)};
  const auto cl = sorted_cells(P, W.support);
  const auto out = fused(SimdPath{}, cl, W, P);
  const auto ref = brute_force(P.view(), h);

  // M from the lattice offsets.
  std::array<std::array<long double, Dim>, Dim> M{};
  const int reach = int(std::ceil(2 * hdx));
  std::array<int, Dim> o;
  o.fill(-reach);
  for (;;) {
    long double r2 = 0;
    std::array<long double, Dim> off;
    for (int d = 0; d < Dim; ++d) {
      off[d] = o[d] * (long double)dx;
      r2 += off[d] * off[d];
    }
    const long double F = wendland_grad_factor(std::sqrt(r2), h, Dim);
    for (int d = 0; d < Dim; ++d)
      for (int e = 0; e < Dim; ++e) M[d][e] += std::pow((long double)dx, Dim) * (-F) * off[d] * off[e];
    int d = 0;
    for (; d < Dim; ++d) {
      if (++o[d] <= reach) break;
      o[d] = -reach;
    }
    if (d == Dim) break;
  }
  double m_error = 0;
  for (int d = 0; d < Dim; ++d)
    for (int e = 0; e < Dim; ++e) {
      m_error = std::max(m_error, std::fabs(double(M[d][e]) - (d == e ? 1.0 : 0.0)));
      EXPECT_NEAR(double(M[d][e]), d == e ? 1.0 : 0.0, identity_tol) << d << e;
    }

  long double expected_div = 0;
  for (int d = 0; d < Dim; ++d)
    for (int e = 0; e < Dim; ++e) expected_div += M[d][e] * B[e][d];
  const long double g = gamma_bound<Real>(ref.max_neighbours, Dim + 8);
  std::size_t interior = 0;
  for (std::size_t i = 0; i < P.n_owned(); ++i) {
    bool inside = true;
    for (int d = 0; d < Dim; ++d)
      inside = inside && P.x[d][i] > 2 * h + dx && P.x[d][i] < n * dx - 2 * h - dx;
    if (!inside) continue;
    ++interior;
    // Inputs p, u were rounded to Real; the relative input error eps maps into the output
    // through the same sums, adding one more eps * sum|terms|.
    const long double tol_g = (g + std::numeric_limits<Real>::epsilon()) * ref.grad_abs[i];
    const long double tol_d = (g + std::numeric_limits<Real>::epsilon()) * ref.div_abs[i];
    for (int d = 0; d < Dim; ++d) {
      long double Ma = 0;
      for (int e = 0; e < Dim; ++e) Ma += M[d][e] * a[e];
      EXPECT_NEAR(double(out.grad[d][i]), double(Ma), double(tol_g)) << "i=" << i << " d=" << d;
    }
    EXPECT_NEAR(double(out.div[i]), double(expected_div), double(tol_d)) << "i=" << i;
  }
  EXPECT_GE(interior, 16u);

  // Constant fields: <grad c> = 2c sum_j V_j grad W_ij = 0 and <div c> = 0 in the interior.
  for (std::size_t i = 0; i < P.n_total(); ++i) {
    P.p[i] = Real(3);
    for (int d = 0; d < Dim; ++d) P.u[d][i] = Real(d + 1);
  }
  const auto cst = fused(SimdPath{}, cl, W, P);
  const auto ref_c = brute_force(P.view(), h);
  for (std::size_t i = 0; i < P.n_owned(); ++i) {
    bool inside = true;
    for (int d = 0; d < Dim; ++d) inside = inside && P.x[d][i] > 2 * h && P.x[d][i] < n * dx - 2 * h;
    if (!inside) continue;
    for (int d = 0; d < Dim; ++d) EXPECT_LE(std::fabs(cst.grad[d][i]), g * ref_c.grad_abs[i]);
    EXPECT_EQ(cst.div[i], Real(0));  // u_j - u_i is exactly zero
  }
  return m_error;
}

TYPED_TEST(OperatorTest, LatticeInteriorConsistency) {
  using Real = typename TypeParam::Real;
  constexpr int Dim = TypeParam::dim;
  // The second moment M is 1 in the continuum; on a lattice its error falls fast with h/dx
  // (2.6e-2 at 1.3, 8e-4 at 2, 5e-6 at 4 in 2D; the tolerances below sit above those values).
  check_lattice_consistency<Real, Dim>(1.3, 3e-2);
  const double at2 = check_lattice_consistency<Real, Dim>(2.0, 1e-3);
  if (Dim == 2) {
    const double at4 = check_lattice_consistency<Real, Dim>(4.0, 1e-5);
    EXPECT_LT(at4, at2 / 10);  // convergence of the lattice quadrature with h/dx
  }
}

// Ghosts contribute as neighbours only: splitting a configuration into owned + ghosts gives the
// owned particles the same rates as computing everything as owned.
TYPED_TEST(OperatorTest, GhostsContributeButAreNotComputed) {
  using Real = typename TypeParam::Real;
  constexpr int Dim = TypeParam::dim;
  const int n = Dim == 2 ? 20 : 8;
  std::size_t slab = 1;
  for (int d = 0; d + 1 < Dim; ++d) slab *= std::size_t(n);
  auto P = make_particles<Real, Dim>(n, 0.05, 0.4, 6u, 4 * slab);
  check_against_brute_force(SimdPath{}, P, 0.1, "with ghosts");
  // Out-of-range writes would show up here: the output arrays are sized n_owned exactly.
  const WendlandC2<Real, Dim> W{Real(0.1)};
  const auto cl = sorted_cells(P, W.support);
  RateArrays<Real, Dim> out(P.n_owned());
  grad_div(SimdPath{}, cl, W, P.view(), out.view());
  SUCCEED();
}

// A host code's own arrays, wrapped in a view without a copy, sorted in place; results are
// mapped back with the permutation and compared with the reference on the original order.
TYPED_TEST(OperatorTest, HostArraysThroughAView) {
  using Real = typename TypeParam::Real;
  constexpr int Dim = TypeParam::dim;
  const int n = Dim == 2 ? 16 : 7;
  auto P = make_particles<Real, Dim>(n, 0.05, 0.4, 10u);
  const std::size_t N = P.n_total();
  std::vector<std::vector<Real>> x(Dim), u(Dim);
  std::vector<Real> vol(P.vol.begin(), P.vol.end()), p(P.p.begin(), P.p.end());
  std::vector<long> id(N);
  for (std::size_t i = 0; i < N; ++i) id[i] = long(i);
  for (int d = 0; d < Dim; ++d) {
    x[d].assign(P.x[d].begin(), P.x[d].end());
    u[d].assign(P.u[d].begin(), P.u[d].end());
  }
  const auto ref = brute_force(P.view(), 0.1);

  ParticleView<Real, Dim> v;
  v.n_owned = v.n_total = N;
  for (int d = 0; d < Dim; ++d) {
    v.x[d] = x[d].data();
    v.u[d] = u[d].data();
  }
  v.vol = vol.data();
  v.p = p.data();
  const WendlandC2<Real, Dim> W{Real(0.1)};
  CellListOptions<Real, Dim> o;
  o.radius = W.support;
  CellList<Real, Dim> cl(o);
  cl.sort(v);
  cl.permute(id.data());  // a host field the view does not know about
  std::vector<std::vector<Real>> grad(Dim, std::vector<Real>(N));
  std::vector<Real> div(N);
  RateView<Real, Dim> out;
  for (int d = 0; d < Dim; ++d) out.grad[d] = grad[d].data();
  out.div = div.data();
  grad_div(SimdPath{}, cl, W, v, out);
  const long double g = gamma_bound<Real>(ref.max_neighbours, Dim + 8);
  for (std::size_t i = 0; i < N; ++i) {
    const std::size_t orig = cl.permutation()[i];
    ASSERT_EQ(id[i], long(orig));
    ASSERT_EQ(x[0][i], P.x[0][orig]);
    for (int d = 0; d < Dim; ++d) EXPECT_LE(std::fabs(grad[d][i] - ref.grad[orig][d]), g * ref.grad_abs[orig]);
    EXPECT_LE(std::fabs(div[i] - ref.div[orig]), g * ref.div_abs[orig]);
  }
}

TYPED_TEST(OperatorTest, RejectsInconsistentInput) {
  using Real = typename TypeParam::Real;
  constexpr int Dim = TypeParam::dim;
  auto P = make_particles<Real, Dim>(6, 0.05, 0.2, 1u);
  const WendlandC2<Real, Dim> W{Real(0.1)};
  auto cl = sorted_cells(P, W.support);
  RateArrays<Real, Dim> out(P.n_owned());
  auto v = P.view();
  v.n_total -= 1;
  v.n_owned -= 1;
  EXPECT_THROW(grad_div(SimdPath{}, cl, W, v, out.view()), std::invalid_argument);
  v = P.view();
  v.vol = nullptr;
  EXPECT_THROW(grad_div(SimdPath{}, cl, W, v, out.view()), std::invalid_argument);
  v = P.view();
  v.u[Dim - 1] = nullptr;
  EXPECT_THROW(divergence(ScalarPath{}, cl, W, v, out.view()), std::invalid_argument);
  auto cl_small = sorted_cells(P, Real(0.1));  // radius below the kernel support
  EXPECT_THROW(grad_div(SimdPath{}, cl_small, W, P.view(), out.view()), std::invalid_argument);
  EXPECT_THROW(set_simd_arch("mmx"), std::invalid_argument);
  // Non-finite input: a clear error instead of silent garbage.
  for (int field = 0; field < 4; ++field) {
    auto Q = P;
    Real* target[] = {Q.p.data(), Q.vol.data(), Q.u[0].data(), Q.x[Dim - 1].data()};
    target[field][3] = field == 1 ? Real(-1) : std::numeric_limits<Real>::quiet_NaN();
    try {
      grad_div(SimdPath{}, cl, W, Q.view(), out.view());
      ADD_FAILURE() << "field " << field << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("particle 3"), std::string::npos) << e.what();
    }
  }
  // A zero or negative volume is named as such, a NaN one as non-finite.
  for (const Real bad : {Real(0), Real(-1), std::numeric_limits<Real>::quiet_NaN()}) {
    auto Q = P;
    Q.vol[2] = bad;
    try {
      grad_div(SimdPath{}, cl, W, Q.view(), out.view());
      ADD_FAILURE() << "volume " << bad << " accepted";
    } catch (const std::invalid_argument& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("particle 2"), std::string::npos) << what;
      if (std::isnan(bad)) {
        EXPECT_NE(what.find("non-finite volume"), std::string::npos) << what;
      } else {
        EXPECT_NE(what.find("volume <= 0"), std::string::npos) << what;
        EXPECT_EQ(what.find("non-finite"), std::string::npos) << what;
      }
    }
  }
}

// The checked mode detects positions that moved more than skin/2 since the sort and names the
// particle; within skin/2 the results stay right (the pair list of the sort still holds every
// pair); InputCheck::structure skips the check.
TYPED_TEST(OperatorTest, MovedPositionsWithinAndBeyondTheSkin) {
  using Real = typename TypeParam::Real;
  constexpr int Dim = TypeParam::dim;
  const int n = Dim == 2 ? 20 : 8;
  auto P = make_particles<Real, Dim>(n, 1.0 / n, 0.4, 12u);
  const double h = 2.0 / n;
  const WendlandC2<Real, Dim> W{Real(h)};
  const Real skin = Real(0.25 * h);
  const auto cl = sorted_cells(P, W.support, 1, skin);
  RateArrays<Real, Dim> out(P.n_owned());
  grad_div(SimdPath{}, cl, W, P.view(), out.view());  // builds the pair list at the sorted positions
  std::mt19937 gen(3);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (std::size_t i = 0; i < P.n_total(); ++i)
    for (int d = 0; d < Dim; ++d) P.x[d][i] = Real(double(P.x[d][i]) + 0.49 * double(skin) / std::sqrt(double(Dim)) * uni(gen));
  check_against_brute_force_on(SimdPath{}, cl, W, P, h, "moved within skin/2");
  check_against_brute_force_on(ScalarPath{}, cl, W, P, h, "moved within skin/2, scalar");
  P.x[Dim - 1][7] = Real(double(P.x[Dim - 1][7]) + 0.8 * double(skin));
  try {
    grad_div(SimdPath{}, cl, W, P.view(), out.view());
    ADD_FAILURE() << "a particle beyond skin/2 was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("particle 7 moved"), std::string::npos) << e.what();
  }
  EXPECT_THROW(gradient(ScalarPath{}, cl, W, P.view(), out.view()), std::invalid_argument);
  EXPECT_NO_THROW(grad_div(SimdPath{}, cl, W, P.view(), out.view(), InputCheck::structure));
}

// Lists of a smaller reach (CellList::set_list_skin) hold every pair while the particles stay
// within list_skin/2 of their sorted positions, hold fewer candidates, and give the same sums bit
// for bit as the lists of the whole skin, on every arch and on the scalar path: a dropped
// candidate would have added an exact zero, and the kept ones keep their order (and, in the
// windows of the pair list, their lanes). A particle beyond list_skin/2 but within skin/2 is
// refused by the checked mode until the lists are widened.
TYPED_TEST(OperatorTest, TightListsKeepTheSumsBitForBit) {
  using Real = typename TypeParam::Real;
  constexpr int Dim = TypeParam::dim;
  const int n = Dim == 2 ? 20 : 8;
  auto P = make_particles<Real, Dim>(n, 1.0 / n, 0.4, 12u);
  const double h = 2.0 / n;
  const WendlandC2<Real, Dim> W{Real(h)};
  const Real skin = Real(0.25 * h), tight = skin / Real(8);
  auto cl = sorted_cells(P, W.support, 1, skin);
  std::mt19937 gen(7);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (std::size_t i = 0; i < P.n_total(); ++i)
    for (int d = 0; d < Dim; ++d) P.x[d][i] = Real(double(P.x[d][i]) + 0.49 * double(tight) / std::sqrt(double(Dim)) * uni(gen));
  std::array<const Real*, Dim> x;
  for (int d = 0; d < Dim; ++d) x[d] = P.x[d].data();
  // Candidates the SIMD sweeps evaluate: the cluster list's (2D), the pair list's unmasked lanes.
  const auto candidates = [&]() {
    const std::size_t w = simd_width<Real>();
    std::size_t lanes = cl.cluster_list(w).j.size();
    for (const PairItem& it : cl.pair_list(w).items) lanes += std::size_t(it.hi - it.lo);
    return lanes;
  };
  const auto expect_same_bits = [&](const RateArrays<Real, Dim>& a, const RateArrays<Real, Dim>& b, const std::string& what) {
    for (std::size_t i = 0; i < P.n_owned(); ++i) {
      for (int d = 0; d < Dim; ++d) ASSERT_EQ(a.grad[d][i], b.grad[d][i]) << what << ", particle " << i;
      ASSERT_EQ(a.div[i], b.div[i]) << what << ", particle " << i;
    }
  };
  const std::size_t full_candidates = candidates();
  std::vector<std::string> paths = available_simd_archs();
  for (const auto& arch : paths) {
    set_simd_arch(arch);
    cl.set_list_skin(skin);
    const auto full = fused(SimdPath{}, cl, W, P);
    cl.set_list_skin(tight);
    ASSERT_TRUE(cl.lists_valid(x));
    expect_same_bits(fused(SimdPath{}, cl, W, P), full, arch);
  }
  set_simd_arch("best");
  cl.set_list_skin(skin);
  const auto scalar_full = fused(ScalarPath{}, cl, W, P);
  cl.set_list_skin(tight);
  expect_same_bits(fused(ScalarPath{}, cl, W, P), scalar_full, "scalar");
  EXPECT_LT(candidates(), full_candidates);
  check_against_brute_force_on(SimdPath{}, cl, W, P, h, "tight lists");
  check_against_brute_force_on(ScalarPath{}, cl, W, P, h, "tight lists, scalar");

  P.x[Dim - 1][7] = Real(double(P.x[Dim - 1][7]) + 0.8 * double(tight));
  EXPECT_TRUE(cl.still_valid(x));
  EXPECT_FALSE(cl.lists_valid(x));
  RateArrays<Real, Dim> out(P.n_owned());
  try {
    grad_div(SimdPath{}, cl, W, P.view(), out.view());
    ADD_FAILURE() << "a particle beyond list_skin/2 was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("particle 7 moved more than list_skin/2"), std::string::npos) << e.what();
  }
  cl.set_list_skin(skin);
  EXPECT_TRUE(cl.lists_valid(x));
  check_against_brute_force_on(SimdPath{}, cl, W, P, h, "widened lists");
  for (Real bad : {Real(-1e-3) * skin, Real(1.01) * skin, std::numeric_limits<Real>::quiet_NaN()})
    EXPECT_THROW(cl.set_list_skin(bad), std::invalid_argument) << bad;
  EXPECT_EQ(cl.list_skin(), skin);
}

// A kernel whose factor is a polynomial in r^2 with dyadic coefficients, on dyadic data, keeps
// every product and sum exact in double: skew-adjointness then holds bit for bit, through the
// same neighbour loop (header-only path, custom kernel evaluator).
struct DyadicKernel {
  double radius2;  // a power of two
  double support2() const { return radius2; }
  template <class T>
  T grad_factor(const T& r2) const {
    return r2 * T(1.0 / radius2) - T(1.0);
  }
};

template <int Dim>
void check_bit_exact() {
  const int n = Dim == 2 ? 10 : 5;
  auto P = make_particles<double, Dim>(n, 0.125, 0.0, 3u);
  std::mt19937 gen(42);
  std::uniform_int_distribution<int> small(-4, 4);
  for (std::size_t i = 0; i < P.n_total(); ++i) {
    for (int d = 0; d < Dim; ++d) {
      P.x[d][i] += small(gen) / 64.0;
      P.u[d][i] = small(gen) / 4.0;
    }
    P.p[i] = small(gen) / 4.0;
    P.vol[i] = (8 + small(gen)) / 64.0;
  }
  const DyadicKernel K{0.25};
  CellListOptions<double, Dim> o;
  o.radius = 0.5;
  CellList<double, Dim> cl(o);
  auto v = P.view();
  cl.sort(v);
  RateArrays<double, Dim> out(P.n_owned());
  const auto rv = out.view();
  PositionArrays<double, Dim> x;
  for (int d = 0; d < Dim; ++d) x[d] = v.x[d];
  std::array<const double*, Dim> u;
  for (int d = 0; d < Dim; ++d) u[d] = v.u[d];
  const GradDivEvaluator<double, Dim> ev{v.vol, v.p, u, rv.grad, rv.div};
  for (bool simd : {false, true}) {
    if (simd)
      SimdSweep{}(xsimd::default_arch{}, cl, K, x, ev);
    else
      sweep_scalar(cl, K, x, ev);
    long double S = 0, G = 0;
    for (std::size_t i = 0; i < P.n_owned(); ++i) {
      long double udotg = 0;
      for (int d = 0; d < Dim; ++d) udotg += (long double)P.u[d][i] * out.grad[d][i];
      S += (long double)P.vol[i] * (udotg + (long double)P.p[i] * out.div[i]);
      G += std::fabs((long double)P.vol[i] * udotg);
    }
    EXPECT_EQ(S, 0.0L) << (simd ? "simd" : "scalar");
    EXPECT_GT(G, 0.1L);  // the powers themselves are far from zero
  }
}

TEST(OperatorExact, BitExactSkewAdjointness2D) { check_bit_exact<2>(); }
TEST(OperatorExact, BitExactSkewAdjointness3D) { check_bit_exact<3>(); }

}  // namespace
}  // namespace impsph::test

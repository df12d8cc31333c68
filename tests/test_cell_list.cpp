// Cell list against brute force: identical neighbour sets (open, periodic, ghosts, faces),
// 2D and 3D, after the reorder, for several subdivisions k.
#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "support.hpp"

namespace impsph::test {
namespace {

template <class T>
class CellListTest : public ::testing::Test {};
TYPED_TEST_SUITE(CellListTest, Configs, ConfigNames);

// Neighbour sets from the cell list's candidate ranges: for every owned i, the j within radius
// (using the range's periodic shift), with a count of how often each (i, j) was offered.
template <class Real, int Dim>
std::vector<std::map<std::size_t, int>> neighbours_from_cells(const CellList<Real, Dim>& cl,
                                                              const ParticleView<Real, Dim>& v,
                                                              long double radius) {
  std::vector<std::map<std::size_t, int>> nb(v.n_owned);
  std::vector<CellRange<Real, Dim>> ranges;
  for (std::size_t c = 0; c < cl.num_cells(); ++c) {
    cl.candidate_ranges(c, ranges);
    EXPECT_LE(ranges.size(), cl.max_ranges());
    const auto [b, e] = cl.owned_particles(c);
    for (std::size_t i = b; i < e; ++i) {
      EXPECT_EQ(cl.cell_of(i), c);
      for (const auto& r : ranges)
        for (std::size_t j = r.begin; j < r.end; ++j) {
          long double r2 = 0;
          for (int d = 0; d < Dim; ++d) {
            const long double dx = (long double)v.x[d][i] - r.shift[d] - v.x[d][j];
            r2 += dx * dx;
          }
          if (r2 < radius * radius) ++nb[i][j];
        }
    }
  }
  return nb;
}

// Brute force with the minimum image on periodic axes.
template <class Real, int Dim>
std::vector<std::set<std::size_t>> neighbours_brute(const ParticleView<Real, Dim>& v, long double radius,
                                                    const CellListOptions<Real, Dim>& o) {
  std::vector<std::set<std::size_t>> nb(v.n_owned);
  for (std::size_t i = 0; i < v.n_owned; ++i)
    for (std::size_t j = 0; j < v.n_total; ++j) {
      long double r2 = 0;
      for (int d = 0; d < Dim; ++d) {
        long double dx = (long double)v.x[d][i] - v.x[d][j];
        if (o.boundary[d] == Boundary::periodic) {
          const long double L = (long double)o.hi[d] - o.lo[d];
          dx -= L * std::round(dx / L);
        }
        r2 += dx * dx;
      }
      if (r2 < radius * radius) nb[i].insert(j);
    }
  return nb;
}

template <class Real, int Dim>
void expect_same_neighbours(ParticleArrays<Real, Dim>& P, CellListOptions<Real, Dim> o) {
  const auto before = P;  // to check the permutation maps back
  CellList<Real, Dim> cl(o);
  auto v = P.view();
  cl.sort(v);
  // The reorder is a permutation that keeps owned in [0, n_owned) and ghosts after.
  const auto& perm = cl.permutation();
  ASSERT_EQ(perm.size(), P.n_total());
  for (std::size_t i = 0; i < P.n_total(); ++i) {
    ASSERT_EQ(i < P.n_owned(), perm[i] < P.n_owned());
    EXPECT_EQ(P.p[i], before.p[perm[i]]);
    EXPECT_EQ(P.u[0][i], before.u[0][perm[i]]);
    if (o.boundary[0] != Boundary::periodic) {
      EXPECT_EQ(P.x[0][i], before.x[0][perm[i]]);
    }
  }
  const long double radius = o.radius;
  const auto from_cells = neighbours_from_cells(cl, v, radius);
  const auto brute = neighbours_brute(v, radius, o);
  std::size_t pairs = 0;
  for (std::size_t i = 0; i < P.n_owned(); ++i) {
    std::set<std::size_t> got;
    for (const auto& [j, count] : from_cells[i]) {
      EXPECT_EQ(count, 1) << "pair (" << i << ", " << j << ") offered " << count << " times";
      got.insert(j);
    }
    EXPECT_EQ(got, brute[i]) << "particle " << i;
    pairs += got.size();
  }
  EXPECT_GT(pairs, P.n_owned());  // not a vacuous comparison
}

TYPED_TEST(CellListTest, RandomOpenDomainMatchesBruteForce) {
  using Real = typename TypeParam::Real;
  constexpr int Dim = TypeParam::dim;
  for (int k : {1, 2, 3}) {
    const int n = Dim == 2 ? 24 : 9;
    auto P = make_particles<Real, Dim>(n, 0.1, 0.45, 7u + unsigned(k));
    CellListOptions<Real, Dim> o;
    o.radius = Real(0.4);
    o.cells_per_radius = k;
    SCOPED_TRACE("k = " + std::to_string(k));
    expect_same_neighbours(P, o);
  }
}

TYPED_TEST(CellListTest, SkinWidensTheCandidatesButNotTheNeighbours) {
  using Real = typename TypeParam::Real;
  constexpr int Dim = TypeParam::dim;
  auto P = make_particles<Real, Dim>(Dim == 2 ? 20 : 8, 0.1, 0.3, 3u);
  CellListOptions<Real, Dim> o;
  o.radius = Real(0.25);
  o.skin = Real(0.1);
  expect_same_neighbours(P, o);
}

// A lattice whose spacing equals the cell edge puts particles exactly on cell faces, and pairs at
// exactly the radius (which must be excluded: the support is open). Dyadic values make every
// distance exact in float and double.
TYPED_TEST(CellListTest, ParticlesOnCellFaces) {
  using Real = typename TypeParam::Real;
  constexpr int Dim = TypeParam::dim;
  for (int k : {1, 2}) {
    auto P = make_particles<Real, Dim>(Dim == 2 ? 16 : 7, 0.25, 0.0, 1u);
    for (int d = 0; d < Dim; ++d)
      for (std::size_t i = 0; i < P.n_total(); ++i) P.x[d][i] -= Real(0.125);  // onto multiples of 1/4
    CellListOptions<Real, Dim> o;
    o.radius = Real(0.5);
    o.cells_per_radius = k;
    SCOPED_TRACE("k = " + std::to_string(k));
    expect_same_neighbours(P, o);
  }
}

TYPED_TEST(CellListTest, PeriodicWrap) {
  using Real = typename TypeParam::Real;
  constexpr int Dim = TypeParam::dim;
  for (int k : {1, 2}) {
    const int n = Dim == 2 ? 20 : 8;
    auto P = make_particles<Real, Dim>(n, 0.1, 0.45, 11u);
    // Push some particles out of the box: sort() must wrap them.
    for (std::size_t i = 0; i < P.n_total(); i += 7) P.x[0][i] += Real(n * 0.1);
    for (std::size_t i = 3; i < P.n_total(); i += 11) P.x[1][i] -= Real(n * 0.1);
    CellListOptions<Real, Dim> o;
    o.radius = Real(0.3);
    o.cells_per_radius = k;
    for (int d = 0; d < Dim; ++d) {
      o.boundary[d] = d == Dim - 1 ? Boundary::open : Boundary::periodic;
      o.lo[d] = 0;
      o.hi[d] = Real(n * 0.1);
    }
    SCOPED_TRACE("k = " + std::to_string(k));
    expect_same_neighbours(P, o);
    for (int d = 0; d + 1 < Dim; ++d)
      for (std::size_t i = 0; i < P.n_total(); ++i) {
        EXPECT_GE(P.x[d][i], o.lo[d]);
        EXPECT_LT(P.x[d][i], o.hi[d]);
      }
  }
}

// The smallest periodic box allowed (length = 2 search radii): every stencil offset wraps.
TYPED_TEST(CellListTest, SmallPeriodicBox) {
  using Real = typename TypeParam::Real;
  constexpr int Dim = TypeParam::dim;
  auto P = make_particles<Real, Dim>(Dim == 2 ? 6 : 4, 0.1, 0.4, 5u);
  CellListOptions<Real, Dim> o;
  o.radius = Real(0.2);
  o.cells_per_radius = 2;
  for (int d = 0; d < Dim; ++d) {
    o.boundary[d] = Boundary::periodic;
    o.lo[d] = 0;
    o.hi[d] = Real(Dim == 2 ? 0.6 : 0.4);
  }
  expect_same_neighbours(P, o);
}

TYPED_TEST(CellListTest, GhostsAreNeighboursButNotOwned) {
  using Real = typename TypeParam::Real;
  constexpr int Dim = TypeParam::dim;
  const int n = Dim == 2 ? 20 : 8;
  std::size_t slab = 1;
  for (int d = 0; d + 1 < Dim; ++d) slab *= std::size_t(n);
  auto P = make_particles<Real, Dim>(n, 0.1, 0.3, 13u, 3 * slab);  // top three layers are ghosts
  CellListOptions<Real, Dim> o;
  o.radius = Real(0.25);
  expect_same_neighbours(P, o);
  CellList<Real, Dim> cl(o);
  auto v = P.view();
  cl.sort(v);
  std::size_t ghost_total = 0;
  for (std::size_t c = 0; c < cl.num_cells(); ++c) {
    const auto [b, e] = cl.ghost_particles(c);
    EXPECT_GE(b, P.n_owned());
    ghost_total += e - b;
  }
  EXPECT_EQ(ghost_total, 3 * slab);
}

TYPED_TEST(CellListTest, ValidityTracksDisplacement) {
  using Real = typename TypeParam::Real;
  constexpr int Dim = TypeParam::dim;
  auto P = make_particles<Real, Dim>(6, 0.1, 0.2, 2u);
  auto cl = sorted_cells(P, Real(0.2), 1, Real(0.04));
  std::array<const Real*, Dim> x;
  for (int d = 0; d < Dim; ++d) x[d] = P.x[d].data();
  EXPECT_TRUE(cl.still_valid(x));
  P.x[0][5] += Real(0.019);
  EXPECT_TRUE(cl.still_valid(x));
  P.x[0][5] += Real(0.002);
  EXPECT_FALSE(cl.still_valid(x));
  P.x[0][5] = std::numeric_limits<Real>::quiet_NaN();
  EXPECT_FALSE(cl.still_valid(x));
}

TYPED_TEST(CellListTest, RejectsBadInput) {
  using Real = typename TypeParam::Real;
  constexpr int Dim = TypeParam::dim;
  CellListOptions<Real, Dim> o;
  o.radius = 0;
  EXPECT_THROW((CellList<Real, Dim>{o}), std::invalid_argument);
  o.radius = Real(0.2);
  o.skin = -1;
  EXPECT_THROW((CellList<Real, Dim>{o}), std::invalid_argument);
  o.skin = 0;
  o.cells_per_radius = 0;
  EXPECT_THROW((CellList<Real, Dim>{o}), std::invalid_argument);
  o.cells_per_radius = 1;
  o.boundary[0] = Boundary::periodic;
  o.hi[0] = Real(0.3);  // shorter than two radii
  EXPECT_THROW((CellList<Real, Dim>{o}), std::invalid_argument);
  o.hi[0] = -1;  // lo >= hi
  EXPECT_THROW((CellList<Real, Dim>{o}), std::invalid_argument);

  CellListOptions<Real, Dim> ok;
  ok.radius = Real(0.2);
  {
    auto P = make_particles<Real, Dim>(4, 0.1, 0.0, 1u);
    P.x[1][2] = std::numeric_limits<Real>::infinity();
    CellList<Real, Dim> cl(ok);
    auto v = P.view();
    // A non-finite position is bad input: std::invalid_argument (NonFinitePosition), naming the
    // particle and the axis; sort() and build() alike.
    try {
      cl.sort(v);
      ADD_FAILURE() << "inf position accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("particle 2"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("axis 1"), std::string::npos) << e.what();
    }
    P.x[1][2] = std::numeric_limits<Real>::quiet_NaN();
    std::array<const Real*, Dim> xc;
    for (int d = 0; d < Dim; ++d) xc[d] = P.x[d].data();
    EXPECT_THROW(cl.build(xc, P.n_owned(), P.n_total()), NonFinitePosition);
    EXPECT_THROW(cl.build(xc, P.n_owned(), P.n_total()), std::invalid_argument);
  }
  {
    auto P = make_particles<Real, Dim>(4, 0.1, 0.0, 1u);
    P.x[0][1] = Real(1e7);  // a stray particle: far too many cells (a property of the data)
    CellList<Real, Dim> cl(ok);
    auto v = P.view();
    EXPECT_THROW(cl.sort(v), std::domain_error);
  }
  {
    auto P = make_particles<Real, Dim>(4, 0.1, 0.0, 1u);
    CellListOptions<Real, Dim> bounded = ok;
    bounded.boundary[0] = Boundary::bounded;
    bounded.lo[0] = 0;
    bounded.hi[0] = Real(0.3);  // the lattice reaches 0.35
    CellList<Real, Dim> cl(bounded);
    auto v = P.view();
    EXPECT_THROW(cl.sort(v), std::domain_error);
  }
  {
    auto P = make_particles<Real, Dim>(4, 0.1, 0.0, 1u);
    CellList<Real, Dim> cl(ok);
    auto v = P.view();
    v.n_owned = v.n_total + 1;
    EXPECT_THROW(cl.sort(v), std::invalid_argument);
  }
}

// build() bins without touching the positions and returns the order sort() applies: a host
// that permutes its own fields with it gets the same arrays as sort(), and the list is valid
// for them. Periodic positions outside the box are refused (they would meet the wrong images).
TYPED_TEST(CellListTest, BuildReturnsThePermutationSortApplies) {
  using Real = typename TypeParam::Real;
  constexpr int Dim = TypeParam::dim;
  const int n = Dim == 2 ? 16 : 6;
  auto P = make_particles<Real, Dim>(n, 0.1, 0.4, 5u, 7);
  auto Q = P;
  CellListOptions<Real, Dim> o;
  o.radius = Real(0.25);
  o.skin = Real(0.02);
  CellList<Real, Dim> by_sort(o), by_build(o);
  auto v = P.view();
  by_sort.sort(v);
  std::array<const Real*, Dim> xq;
  for (int d = 0; d < Dim; ++d) xq[d] = Q.x[d].data();
  const auto before = Q.x[0];
  const std::vector<std::size_t> perm = by_build.build(xq, Q.n_owned(), Q.n_total());
  EXPECT_EQ(Q.x[0], before);  // untouched
  EXPECT_EQ(perm, by_sort.permutation());
  for (int d = 0; d < Dim; ++d) by_build.permute(Q.x[d].data());
  for (int d = 0; d < Dim; ++d) {
    EXPECT_EQ(Q.x[d], P.x[d]);
    xq[d] = Q.x[d].data();
  }
  EXPECT_TRUE(by_build.still_valid(xq));
  EXPECT_EQ(by_build.max_displacement(xq), Real(0));

  CellListOptions<Real, Dim> periodic = o;
  periodic.boundary[0] = Boundary::periodic;
  periodic.lo[0] = 0;
  periodic.hi[0] = Real(n * 0.1);
  CellList<Real, Dim> cl(periodic);
  auto R = make_particles<Real, Dim>(n, 0.1, 0.0, 5u);
  R.x[0][3] = Real(n * 0.1 + 0.01);
  std::array<const Real*, Dim> xr;
  for (int d = 0; d < Dim; ++d) xr[d] = R.x[d].data();
  EXPECT_THROW(cl.build(xr, R.n_owned(), R.n_total()), std::invalid_argument);
  std::array<Real*, Dim> xw;
  for (int d = 0; d < Dim; ++d) xw[d] = R.x[d].data();
  cl.wrap_into_box(xw, R.n_total());
  EXPECT_NEAR(double(R.x[0][3]), 0.01, 1e-6);
  EXPECT_NO_THROW(cl.build(xr, R.n_owned(), R.n_total()));
}

// The list tests' options: radius 0.25, skin 0.06, periodic along x over n particles 0.1 apart.
template <class Real, int Dim>
CellListOptions<Real, Dim> periodic_in_x(int n) {
  CellListOptions<Real, Dim> o;
  o.radius = Real(0.25);
  o.skin = Real(0.06);
  o.boundary[0] = Boundary::periodic;
  o.lo[0] = 0;
  o.hi[0] = Real(n * 0.1);
  return o;
}

// The pair list (and the cluster list) holds every pair within radius for positions that moved up to skin/2 since the
// sort (the validity contract), for every SIMD width, and is rebuilt by the next sort.
TYPED_TEST(CellListTest, PairListHoldsEveryPairWithinTheSkin) {
  using Real = typename TypeParam::Real;
  constexpr int Dim = TypeParam::dim;
  const int n = Dim == 2 ? 16 : 7;
  auto P = make_particles<Real, Dim>(n, 0.1, 0.4, 11u, 2 * std::size_t(n));
  const CellListOptions<Real, Dim> o = periodic_in_x<Real, Dim>(n);
  CellList<Real, Dim> cl(o);
  auto v = P.view();
  cl.sort(v);
  // Move every particle by up to skin/2 (in a random direction).
  std::mt19937 gen(5);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (std::size_t i = 0; i < P.n_total(); ++i) {
    std::array<double, Dim> dir;
    double norm = 0;
    for (int d = 0; d < Dim; ++d) norm += (dir[d] = uni(gen)) * dir[d];
    const double len = 0.5 * double(o.skin) * 0.999 * std::fabs(uni(gen)) / std::sqrt(norm);
    for (int d = 0; d < Dim; ++d) P.x[d][i] = Real(double(P.x[d][i]) + len * dir[d]);
  }
  std::array<const Real*, Dim> x;
  for (int d = 0; d < Dim; ++d) x[d] = P.x[d].data();
  ASSERT_TRUE(cl.still_valid(x));
  EXPECT_EQ(cl.first_displaced(x, Real(0.5) * o.skin), P.n_total());
  const auto brute = neighbours_brute(v, (long double)o.radius, o);
  // Candidate j of particle i with periodic shift s: counted in seen[j] if within radius.
  const auto count_pair = [&](std::size_t i, std::size_t j, const std::array<Real, Dim>& s,
                              std::map<std::size_t, int>& seen) {
    long double r2 = 0;
    for (int d = 0; d < Dim; ++d) {
      const long double dx = (long double)P.x[d][i] - s[d] - P.x[d][j];
      r2 += dx * dx;
    }
    if (r2 < (long double)o.radius * o.radius) ++seen[j];
  };
  const auto expect_each_pair_once = [&](std::size_t i, const std::map<std::size_t, int>& seen, const char* what,
                                         std::size_t W) {
    std::set<std::size_t> got;
    for (const auto& [j, count] : seen) {
      EXPECT_EQ(count, 1) << "pair (" << i << ", " << j << ") listed " << count << " times";
      got.insert(j);
    }
    EXPECT_EQ(got, brute[i]) << "particle " << i << ", " << what << " " << W;
  };
  for (std::size_t W : {std::size_t(1), std::size_t(4), std::size_t(16)}) {
    const auto& list = cl.pair_list(W);
    EXPECT_EQ(&list, &cl.pair_list(W));  // cached
    for (std::size_t i = 0; i < P.n_owned(); ++i) {
      std::map<std::size_t, int> seen;
      for (std::size_t k = list.start[i]; k < list.start[i + 1]; ++k) {
        const PairItem& it = list.items[k];
        ASSERT_LE(std::size_t(it.j0) + (W == 1 ? it.hi : W), P.n_total());  // reads stay inside
        ASSERT_LE(it.lo, it.hi);
        for (std::size_t j = std::size_t(it.j0) + it.lo; j < std::size_t(it.j0) + it.hi; ++j)
          count_pair(i, j, list.shifts[it.shift], seen);
      }
      expect_each_pair_once(i, seen, "width", W);
    }
  }
  // The cluster list: clusters cut the owned range into consecutive pieces of at most W, and
  // every particle of a cluster finds each of its pairs exactly once among the candidates.
  for (std::size_t W : {std::size_t(1), std::size_t(4), std::size_t(16)}) {
    const auto& list = cl.cluster_list(W);
    EXPECT_EQ(&list, &cl.cluster_list(W));  // cached
    ASSERT_EQ(list.first.front(), 0u);
    ASSERT_EQ(list.first.back(), P.n_owned());
    for (std::size_t c = 0; c < list.num_clusters(); ++c) {
      ASSERT_LT(list.first[c], list.first[c + 1]);
      ASSERT_LE(list.first[c + 1] - list.first[c], W);
      for (std::size_t i = list.first[c]; i < list.first[c + 1]; ++i) {
        std::map<std::size_t, int> seen;
        for (std::size_t g = list.group_start[c]; g < list.group_start[c + 1]; ++g) {
          const ClusterGroup& grp = list.groups[g];
          for (std::size_t k = grp.begin; k < grp.end; ++k) {
            ASSERT_LT(list.j[k], P.n_total());
            count_pair(i, list.j[k], list.shifts[grp.shift], seen);
          }
        }
        expect_each_pair_once(i, seen, "cluster width", W);
      }
    }
  }
  P.x[0][3] = Real(double(P.x[0][3]) + 0.07);  // now >= 0.04 from its sorted position: beyond skin/2
  const std::size_t far = cl.first_displaced(x, Real(0.5) * o.skin);
  EXPECT_EQ(far, 3u);
  const auto* before = &cl.pair_list(4);
  cl.sort(v);
  EXPECT_EQ(cl.first_displaced(x, Real(0.5) * o.skin), P.n_total());
  EXPECT_GT(cl.pair_list(4).items.size(), 0u);
  (void)before;
  EXPECT_THROW(cl.pair_list(P.n_total() + 1), std::invalid_argument);
  EXPECT_THROW(cl.cluster_list(P.n_total() + 1), std::invalid_argument);
  EXPECT_THROW(cl.cluster_list(0), std::invalid_argument);
}

// The cluster list's candidate test is compiled per SIMD arch (cluster_scan.cpp): the list must
// come out the same on every arch, candidate for candidate. (A candidate more or less would not
// show in the sweeps' results when it is out of reach, so the golden tables cannot catch it.)
TYPED_TEST(CellListTest, ClusterListIsTheSameOnEveryArch) {
  using Real = typename TypeParam::Real;
  constexpr int Dim = TypeParam::dim;
  const int n = Dim == 2 ? 24 : 8;
  auto P = make_particles<Real, Dim>(n, 0.1, 0.45, 3u, 2 * std::size_t(n));
  CellList<Real, Dim> cl(periodic_in_x<Real, Dim>(n));
  auto v = P.view();
  const auto archs = available_simd_archs();
  for (std::size_t W : {std::size_t(3), std::size_t(16)}) {
    set_simd_arch(archs.back());
    cl.sort(v);
    const ClusterList<Real, Dim> ref = cl.cluster_list(W);
    ASSERT_GT(ref.j.size(), 0u);
    for (const auto& arch : archs) {
      set_simd_arch(arch);
      cl.sort(v);  // drops the lists of the last sort
      const auto& list = cl.cluster_list(W);
      EXPECT_EQ(list.first, ref.first) << arch;
      EXPECT_EQ(list.group_start, ref.group_start) << arch;
      ASSERT_EQ(list.j.size(), ref.j.size()) << arch << ", width " << W;
      EXPECT_TRUE(std::equal(list.j.begin(), list.j.end(), ref.j.begin())) << arch << ", width " << W;
      ASSERT_EQ(list.groups.size(), ref.groups.size()) << arch;
      for (std::size_t g = 0; g < ref.groups.size(); ++g) {
        EXPECT_EQ(list.groups[g].begin, ref.groups[g].begin) << arch << ", group " << g;
        EXPECT_EQ(list.groups[g].end, ref.groups[g].end) << arch << ", group " << g;
        EXPECT_EQ(list.groups[g].shift, ref.groups[g].shift) << arch << ", group " << g;
      }
    }
  }
  set_simd_arch("best");
}

}  // namespace
}  // namespace impsph::test

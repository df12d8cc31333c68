#pragma once
// A balanced space partition by recursive coordinate bisection (RCB), on particle counts.
//
// The ranks [r0, r1) of a node are split into (r1 - r0) / 2 on the left and the rest on the
// right; the node's particles are cut along the axis of the node's longest extent at the value
// of the k-th smallest coordinate, k = count (left ranks) / (ranks), found exactly
// (select_kth_grouped): a particle goes left iff its coordinate is below the cut. Every level is
// one collective selection for all its nodes at once, so building a partition for R ranks costs
// ceil(log2 R) selections. The root box is the space's box on periodic axes and the particles'
// bounding box on the others (positions must be wrapped into the box on periodic axes).
//
// owner(p) walks the tree, and works for any position: beyond the root box a point belongs to the
// nearest leaf along the cuts. The partition depends only on the positions and the rank count
// (not on how the particles are spread over the ranks), is the same on every rank, and is stored
// as a flat array of numbers (state()) to be restored exactly (from_state()).
#include <mpi.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <stdexcept>
#include <vector>

#include "impsph/mpi/reduce.hpp"
#include "impsph/mpi/space.hpp"

namespace impsph::mpi {

template <class Real, int Dim>
class Partition {
 public:
  struct Node {
    int axis = -1;  // -1: a leaf
    Real cut = 0;
    int left = -1, right = -1;
    int r0 = 0, r1 = 1;  // ranks [r0, r1); a leaf is rank r0
    Box<Real, Dim> box;
  };

  Partition() = default;

  // Collective: the partition of the n positions x of this rank (and those of the others) over
  // the ranks of comm.
  static Partition bisect(MPI_Comm comm, const std::array<const Real*, Dim>& x, std::size_t n,
                          const Space<Real, Dim>& space) {
    const int ranks = comm_size(comm);
    Partition p;
    Node root;
    root.r0 = 0;
    root.r1 = ranks;
    // The root box: the space's on periodic axes, the global bounding box on the others.
    std::array<double, 2 * Dim> ext;
    for (int d = 0; d < Dim; ++d) {
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (std::size_t i = 0; i < n; ++i) {
        lo = std::min(lo, double(x[d][i]));
        hi = std::max(hi, double(x[d][i]));
      }
      ext[std::size_t(2 * d)] = -lo;
      ext[std::size_t(2 * d + 1)] = hi;
    }
    std::array<double, 2 * Dim> gext;
    MPI_Allreduce(ext.data(), gext.data(), 2 * Dim, MPI_DOUBLE, MPI_MAX, comm);
    for (int d = 0; d < Dim; ++d) {
      root.box.lo[d] = space.periodic[d] ? space.lo[d] : Real(-gext[std::size_t(2 * d)]);
      root.box.hi[d] = space.periodic[d] ? space.hi[d] : Real(gext[std::size_t(2 * d + 1)]);
      if (!std::isfinite(double(root.box.lo[d]))) root.box.lo[d] = root.box.hi[d] = 0;  // no particles at all
    }
    p.nodes_.push_back(root);
    std::vector<int> node(n, 0);  // the leaf each local particle is in
    std::vector<int> active{0};
    while (!active.empty()) {
      // Counts per active node, then one selection for all of them.
      std::vector<int> slot(p.nodes_.size(), -1);
      for (std::size_t a = 0; a < active.size(); ++a) slot[std::size_t(active[a])] = int(a);
      std::vector<long long> count(active.size(), 0), gcount(active.size(), 0);
      std::vector<int> axis(active.size());
      for (std::size_t a = 0; a < active.size(); ++a) {
        const Node& nd = p.nodes_[std::size_t(active[a])];
        int best = 0;
        for (int d = 1; d < Dim; ++d)
          if (double(nd.box.hi[d]) - double(nd.box.lo[d]) > double(nd.box.hi[best]) - double(nd.box.lo[best])) best = d;
        axis[a] = best;
      }
      for (std::size_t i = 0; i < n; ++i)
        if (slot[std::size_t(node[i])] >= 0) ++count[std::size_t(slot[std::size_t(node[i])])];
      MPI_Allreduce(count.data(), gcount.data(), int(count.size()), MPI_LONG_LONG, MPI_SUM, comm);
      std::vector<unsigned long long> k(active.size());
      std::vector<int> group_of_slot(active.size(), -1);
      std::vector<unsigned long long> kk;
      for (std::size_t a = 0; a < active.size(); ++a) {
        const Node& nd = p.nodes_[std::size_t(active[a])];
        const long long nl = (nd.r1 - nd.r0) / 2, nr = nd.r1 - nd.r0;
        k[a] = (unsigned long long)(gcount[a] * nl / nr);
        if (gcount[a] > 0) {
          group_of_slot[a] = int(kk.size());
          kk.push_back(k[a]);
        }
      }
      std::vector<Real> cuts;
      if (!kk.empty())
        cuts = select_kth_grouped<Real>(
            comm, n,
            [&](std::size_t i) {
              const int s = slot[std::size_t(node[i])];
              if (s < 0) return std::pair<Real, int>(Real(0), -1);
              return std::pair<Real, int>(x[axis[std::size_t(s)]][i], group_of_slot[std::size_t(s)]);
            },
            kk);
      std::vector<int> next;
      for (std::size_t a = 0; a < active.size(); ++a) {
        const int id = active[a];
        Node nd = p.nodes_[std::size_t(id)];
        nd.axis = axis[a];
        const int ax = nd.axis;
        nd.cut = group_of_slot[a] >= 0 ? cuts[std::size_t(group_of_slot[a])]
                                       : Real(0.5) * (nd.box.lo[ax] + nd.box.hi[ax]);
        Node left, right;
        left.r0 = nd.r0;
        left.r1 = nd.r0 + (nd.r1 - nd.r0) / 2;
        right.r0 = left.r1;
        right.r1 = nd.r1;
        left.box = right.box = nd.box;
        left.box.hi[ax] = nd.cut;
        right.box.lo[ax] = nd.cut;
        nd.left = int(p.nodes_.size());
        nd.right = nd.left + 1;
        p.nodes_[std::size_t(id)] = nd;
        p.nodes_.push_back(left);
        p.nodes_.push_back(right);
        for (const int c : {nd.left, nd.right})
          if (p.nodes_[std::size_t(c)].r1 - p.nodes_[std::size_t(c)].r0 > 1) next.push_back(c);
      }
      for (std::size_t i = 0; i < n; ++i) {
        const Node& nd = p.nodes_[std::size_t(node[i])];
        if (nd.axis < 0) continue;
        node[i] = x[nd.axis][i] < nd.cut ? nd.left : nd.right;
      }
      active.swap(next);
    }
    return p;
  }

  bool empty() const { return nodes_.empty(); }
  int ranks() const { return nodes_.empty() ? 0 : nodes_[0].r1; }

  // The rank whose domain holds p.
  int owner(const std::array<Real, Dim>& p) const {
    int id = 0;
    while (nodes_[std::size_t(id)].axis >= 0) {
      const Node& nd = nodes_[std::size_t(id)];
      id = p[nd.axis] < nd.cut ? nd.left : nd.right;
    }
    return nodes_[std::size_t(id)].r0;
  }

  // The domain box of a rank (within the root box).
  Box<Real, Dim> domain(int rank) const {
    for (const Node& nd : nodes_)
      if (nd.axis < 0 && nd.r0 == rank) return nd.box;
    return Box<Real, Dim>::empty();
  }

  const std::vector<Node>& nodes() const { return nodes_; }

  // The tree as numbers (exact for the cuts: Real in double), and back.
  std::vector<double> state() const {
    std::vector<double> s;
    for (const Node& nd : nodes_) {
      s.insert(s.end(), {double(nd.axis), double(nd.cut), double(nd.left), double(nd.right), double(nd.r0), double(nd.r1)});
      for (int d = 0; d < Dim; ++d) s.insert(s.end(), {double(nd.box.lo[d]), double(nd.box.hi[d])});
    }
    return s;
  }
  static Partition from_state(const std::vector<double>& s) {
    constexpr std::size_t per = 6 + 2 * Dim;
    if (s.size() % per != 0) throw std::invalid_argument("a partition state of the wrong length");
    Partition p;
    for (std::size_t o = 0; o < s.size(); o += per) {
      Node nd;
      nd.axis = int(s[o]);
      nd.cut = Real(s[o + 1]);
      nd.left = int(s[o + 2]);
      nd.right = int(s[o + 3]);
      nd.r0 = int(s[o + 4]);
      nd.r1 = int(s[o + 5]);
      for (int d = 0; d < Dim; ++d) {
        nd.box.lo[d] = Real(s[o + 6 + 2 * std::size_t(d)]);
        nd.box.hi[d] = Real(s[o + 7 + 2 * std::size_t(d)]);
      }
      p.nodes_.push_back(nd);
    }
    // Children come after their parent: owner() always ends at a leaf.
    const int count = int(p.nodes_.size());
    for (int id = 0; id < count; ++id) {
      const Node& nd = p.nodes_[std::size_t(id)];
      if (nd.axis >= Dim || (nd.axis >= 0 && (nd.left <= id || nd.left >= count || nd.right <= id || nd.right >= count)))
        throw std::invalid_argument("a partition state that is not a tree");
    }
    return p;
  }

 private:
  std::vector<Node> nodes_;
};

}  // namespace impsph::mpi

#pragma once
// The exact solves of the line smoother (acoustic_schur.cpp): a line's block of the Schur
// complement, banded, with the couplings across a periodic line's seam.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Dense>

namespace impsph {

// A symmetric positive definite band matrix, its lower band row by row (a(i, i - k), k = 0..bw),
// Cholesky-factorised in place.
struct BandCholesky {
  std::size_t n = 0, bw = 0;
  std::vector<double> a;

  double& at(std::size_t i, std::size_t k) { return a[i * (bw + 1) + k]; }
  double at(std::size_t i, std::size_t k) const { return a[i * (bw + 1) + k]; }

  bool factorise() {
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t lmin = i >= bw ? i - bw : 0;
      for (std::size_t j = lmin; j < i; ++j) {
        double s = at(i, i - j);
        for (std::size_t l = lmin; l < j; ++l) s -= at(i, i - l) * at(j, j - l);
        at(i, i - j) = s / at(j, 0);
      }
      double d = at(i, 0);
      for (std::size_t l = lmin; l < i; ++l) d -= at(i, i - l) * at(i, i - l);
      if (!(d > 0) || !std::isfinite(d)) return false;
      at(i, 0) = std::sqrt(d);
    }
    return true;
  }

  void solve(double* x) const {
    for (std::size_t i = 0; i < n; ++i) {
      double s = x[i];
      for (std::size_t l = i >= bw ? i - bw : 0; l < i; ++l) s -= at(i, i - l) * x[l];
      x[i] = s / at(i, 0);
    }
    for (std::size_t i = n; i-- > 0;) {
      double s = x[i];
      const std::size_t lmax = std::min(n - 1, i + bw);
      for (std::size_t l = i + 1; l <= lmax; ++l) s -= at(l, l - i) * x[l];
      x[i] = s / at(i, 0);
    }
  }
};

// A line's block of K: a band matrix A, plus, on a periodic line, the couplings across its seam
// (between ranks near its two ends) as E = U S U^T, U the columns of identity at those ranks J.
// (A + U S U^T)^-1 b = y - Z (I + S U^T Z)^-1 S U^T y with y = A^-1 b and Z = A^-1 U (Woodbury),
// so that the band stays as narrow as the support instead of the whole line.
struct LineBlock {
  BandCholesky band;
  std::vector<std::uint32_t> seam;  // J, ascending
  Eigen::MatrixXd S, Z;             // |J| x |J|, n x |J|
  Eigen::PartialPivLU<Eigen::MatrixXd> capacitance;

  bool factorise() {
    if (!band.factorise()) return false;
    if (seam.empty()) return true;
    const Eigen::Index m = Eigen::Index(seam.size());
    Z.setZero(Eigen::Index(band.n), m);
    for (Eigen::Index c = 0; c < m; ++c) {
      Z(Eigen::Index(seam[std::size_t(c)]), c) = 1.0;
      band.solve(Z.col(c).data());
    }
    Eigen::MatrixXd UtZ(m, m);
    for (Eigen::Index r = 0; r < m; ++r) UtZ.row(r) = Z.row(Eigen::Index(seam[std::size_t(r)]));
    capacitance.compute(Eigen::MatrixXd::Identity(m, m) + S * UtZ);
    const double det = capacitance.determinant();
    return std::isfinite(det) && det != 0.0;
  }

  void solve(double* x) const {
    band.solve(x);
    if (seam.empty()) return;
    const Eigen::Index m = Eigen::Index(seam.size());
    Eigen::VectorXd t(m);
    for (Eigen::Index r = 0; r < m; ++r) t(r) = x[seam[std::size_t(r)]];
    const Eigen::VectorXd c = capacitance.solve(S * t);
    Eigen::Map<Eigen::VectorXd>(x, Eigen::Index(band.n)) -= Z * c;
  }
};

}  // namespace impsph

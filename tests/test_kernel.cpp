// Wendland C2: normalisation and gradient constants checked numerically.
#include <cmath>

#include <gtest/gtest.h>

#include "impsph/wendland.hpp"

namespace {

const double pi = 3.14159265358979323846;

// int W dV over the support by the midpoint rule in r (W is radial): 2 pi int W r dr (2D),
// 4 pi int W r^2 dr (3D). W is a degree-5 polynomial in r on [0, 2h]; with 20000 midpoint
// intervals the quadrature error is ~ (2h)^2 / (24 n^2) * max|W''| relative, below 1e-9.
template <int Dim>
double integral_of_w(double h) {
  const impsph::WendlandC2<double, Dim> W(h);
  const int n = 20000;
  const double dr = 2 * h / n;
  double s = 0;
  for (int k = 0; k < n; ++k) {
    const double r = (k + 0.5) * dr;
    s += W.value(r * r) * (Dim == 2 ? 2 * pi * r : 4 * pi * r * r) * dr;
  }
  return s;
}

TEST(Wendland, NormalisedIn2D) {
  for (double h : {0.01, 0.5, 3.0}) EXPECT_NEAR(integral_of_w<2>(h), 1.0, 1e-8) << "h = " << h;
}

TEST(Wendland, NormalisedIn3D) {
  for (double h : {0.01, 0.5, 3.0}) EXPECT_NEAR(integral_of_w<3>(h), 1.0, 1e-8) << "h = " << h;
}

// grad_i W_ij = F (r_i - r_j) means dW/dr = F r: compare with a central difference. W behaves
// like t^4 with t = 2h - r near the support, so the step is 1e-4 min(r, t): the truncation error
// is then ~ 1e-8 relative to |W'| and rounding ~ eps / 1e-4 ~ 1e-12. A 1e-6 relative tolerance is
// above both and far below what any wrong constant or exponent would give.
template <int Dim>
void check_gradient(double h) {
  const impsph::WendlandC2<double, Dim> W(h);
  for (double q : {0.05, 0.3, 0.9, 1.0, 1.5, 1.9, 1.99}) {
    const double r = q * h;
    const double step = 1e-4 * std::min(r, 2 * h - r);
    const double fd = (W.value((r + step) * (r + step)) - W.value((r - step) * (r - step))) / (2 * step);
    const double analytic = W.grad_factor(r * r) * r;
    EXPECT_NEAR(analytic, fd, 1e-6 * std::fabs(fd)) << "q = " << q;
  }
}

TEST(Wendland, GradientMatchesDerivative2D) { check_gradient<2>(0.37); }
TEST(Wendland, GradientMatchesDerivative3D) { check_gradient<3>(0.37); }

TEST(Wendland, VanishesAtTheSupport) {
  const impsph::WendlandC2<double, 2> W(1.0);
  EXPECT_DOUBLE_EQ(W.value(4.0), 0.0);
  EXPECT_DOUBLE_EQ(W.grad_factor(4.0), 0.0);
  EXPECT_LT(W.grad_factor(1.0), 0.0);  // attractive towards the centre: W decreases with r
  EXPECT_DOUBLE_EQ(W.support, 2.0);
}

TEST(Wendland, RejectsBadSmoothingLength) {
  EXPECT_THROW((impsph::WendlandC2<double, 2>(0.0)), std::invalid_argument);
  EXPECT_THROW((impsph::WendlandC2<double, 2>(-1.0)), std::invalid_argument);
  EXPECT_THROW((impsph::WendlandC2<float, 3>(std::nanf(""))), std::invalid_argument);
  EXPECT_THROW((impsph::WendlandC2<double, 3>(INFINITY)), std::invalid_argument);
}

// Constants that overflow or underflow in Real (alpha ~ h^-Dim, grad_coef ~ h^-(Dim+2),
// support^2 ~ h^2) are refused with a message naming h, at both ends, float and double.
template <class Real, int Dim>
void expect_out_of_range(Real h) {
  try {
    impsph::WendlandC2<Real, Dim> W(h);
    ADD_FAILURE() << "h = " << h << " accepted, grad_coef " << W.grad_coef;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("h = "), std::string::npos) << e.what();
  }
}

TEST(Wendland, RejectsSmoothingLengthsWhoseConstantsAreNotNormal) {
  expect_out_of_range<float, 2>(2e-10f);  // grad_coef -inf: grad_div returned all NaN
  expect_out_of_range<float, 3>(1e-8f);
  expect_out_of_range<float, 2>(1e19f);   // alpha subnormal, support^2 overflows
  expect_out_of_range<float, 3>(1e13f);   // alpha ~ 1e-40: subnormal
  expect_out_of_range<double, 2>(1e-91);
  expect_out_of_range<double, 3>(1e-70);
  expect_out_of_range<double, 2>(1e80);   // grad_coef ~ 1e-321: subnormal
  expect_out_of_range<double, 3>(1e100);
  // Well inside the range: accepted, and the constants are what the formula says.
  EXPECT_NO_THROW((impsph::WendlandC2<float, 2>(1e-5f)));
  EXPECT_NO_THROW((impsph::WendlandC2<float, 3>(1e4f)));
  EXPECT_NO_THROW((impsph::WendlandC2<double, 3>(1e-50)));
  EXPECT_NO_THROW((impsph::WendlandC2<double, 2>(1e50)));
  const impsph::WendlandC2<float, 2> W(1e-5f);
  EXPECT_TRUE(std::isnormal(W.grad_coef));
  EXPECT_NEAR(W.grad_coef / (-5.0 * 7.0 / (4.0 * pi * 1e-20)), 1.0, 1e-6);
}

}  // namespace

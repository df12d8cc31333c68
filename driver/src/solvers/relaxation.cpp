// Relaxation, as published: z <- f z + (1 - f) G(z). With --relax auto, AQUAgpusph's rule: after
// an iteration whose residual fell by less than the factor mindec, f <- inc + (1 - inc) f.
// With --relax geometric, the schedule the paper describes ("begins at 0.99 and is increased
// geometrically"): 1 - f <- ratio (1 - f) after every iteration, whatever the residual did.
// For the acoustic map (Jacobian skew-adjoint, spectrum i beta, |beta| up to B ~ CFL) it
// converges for 1 - f < 2 / (1 + B^2), at best by B / sqrt(1 + B^2) per iteration.
#include <limits>

#include "solvers/fixed_point.hpp"

namespace impsph {

namespace {

template <class Real>
class RelaxationSolver final : public FixedPointSolver<Real> {
 public:
  explicit RelaxationSolver(const SolverSettings& s) : s_(s) {}

  void start(const FixedPointProblem<Real>&) override {
    f_ = s_.alpha;
    prev_ = std::numeric_limits<double>::infinity();
  }

  bool update(const Block<Real>& z, const Block<Real>& g, int iteration, double residual) override {
    if (s_.relax == Relaxation::automatic && iteration > 0 && residual > s_.mindec * prev_)
      f_ = s_.inc + (1 - s_.inc) * f_;
    if (s_.relax == Relaxation::geometric && iteration > 0) f_ = 1 - s_.alpha_ratio * (1 - f_);
    prev_ = residual;
    const Real f = Real(f_), keep = Real(1) - f;
    const long long n = (long long)z.n;
#pragma omp parallel
    for (std::size_t c = 0; c < z.c.size(); ++c) {
      Real* zc = z.c[c];
      const Real* gc = g.c[c];
#pragma omp for schedule(static) nowait
      for (long long i = 0; i < n; ++i) zc[i] = f * zc[i] + keep * gc[i];
    }
    return false;
  }

  double relax_factor() const override { return f_; }

 private:
  SolverSettings s_;
  double f_ = 0, prev_ = 0;
};

}  // namespace

template <class Real>
std::unique_ptr<FixedPointSolver<Real>> make_relaxation(const SolverSettings& s, FieldStore<Real>&, int) {
  return std::make_unique<RelaxationSolver<Real>>(s);
}

template std::unique_ptr<FixedPointSolver<float>> make_relaxation(const SolverSettings&, FieldStore<float>&, int);
template std::unique_ptr<FixedPointSolver<double>> make_relaxation(const SolverSettings&, FieldStore<double>&, int);

}  // namespace impsph

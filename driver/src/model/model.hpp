#pragma once
// The model: weakly-compressible SPH with pressure forces only,
//   du/dt = -<grad p> / rho,  drho/dt = -rho <div u>,  p = p(rho),  V = m / rho,
// with the kinetic and compression powers of a state,
//   P_k = -sum V <grad p>.u,  P_c = -sum V p <div u>   (P_k + P_c = 0 by skew-adjointness),
// and its energies E_k = sum m |u|^2 / 2, E_c = sum m e_c(rho).
//
// PressureModel bundles what the integrators need as one policy: the EOS, the kernel and the
// rates of the operator pair. Integrators are templates over it and never name a concrete EOS;
// they run the sweep (<grad p>, <div u>) with the bundle's kernel through their own
// Neighbourhood, which the model does not know of (as a pair evaluator knows nothing of the
// neighbour list). with_model() picks the bundle for a ModelSpec, and Model is the same bundle
// behind a virtual interface for the run loop and the output.
#include <array>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>

#include "impsph/reduce.hpp"
#include "parallel/communicator.hpp"
#include "impsph/operators.hpp"
#include "model/eos.hpp"
#include "model/rates.hpp"
#include "model/terms.hpp"
#include "particles/particles.hpp"

namespace impsph {

// Everything a model is built from: the EOS's parameters (the scene's reference values and the
// model's options), the smoothing length and the forces the scene needs.
struct ModelSpec {
  EosParams eos;
  double h = 0;
  Terms terms;
};

// Raised when the state stops being physical; the run loop reports it with the step.
struct Diverged : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Powers {
  double kinetic = 0;
  double compression = 0;
};

struct Energies {
  double kinetic = 0;
  double compression = 0;
  double total() const { return kinetic + compression; }
};

template <class Real, int Dim, class Eos>
struct PressureModel {
  using real_type = Real;
  static constexpr int dim = Dim;
  using Kernel = SphKernel<Real, Dim>;

  PressureModel(const Eos& e, Real h) : eos(e), kernel(h) {}

  double sound_speed() const { return double(eos.c0); }
  double reference_density() const { return double(eos.rho0); }

  // The rates and powers at particle i (model/rates.hpp).
  static void rates(const std::array<Real*, Dim>& grad, const Real* div, const Real* rho, std::size_t i,
                    const std::array<Real*, Dim>& a, Real* d) {
    for (int k = 0; k < Dim; ++k) a[k][i] = impsph::rates::acceleration(grad[k][i], rho[i]);
    d[i] = impsph::rates::density_rate(div[i], rho[i]);
  }

  static std::array<double, 2> powers(const std::array<Real*, Dim>& grad, const Real* div,
                                      const std::array<const Real*, Dim>& u, const Real* vol, const Real* p,
                                      std::size_t i) {
    double gu = 0;
    for (int k = 0; k < Dim; ++k) gu += double(grad[k][i]) * double(u[k][i]);
    return {impsph::rates::kinetic_power(gu, double(vol[i])),
            impsph::rates::compression_power(double(div[i]), double(vol[i]), double(p[i]))};
  }

  Eos eos;
  Kernel kernel;
};

// Throws Diverged if any density is not positive or any position or velocity is not finite; on
// every rank when one has such a particle (comm), with that rank's message.
template <class Real, int Dim>
void check_physical(const std::array<const Real*, Dim>& x, const std::array<const Real*, Dim>& u, const Real* rho,
                    std::size_t n, const std::string& where, const Communicator& comm = serial_communicator()) {
  long long bad = -1;
#pragma omp parallel for schedule(static) reduction(max : bad)
  for (std::size_t i = 0; i < n; ++i) {
    bool ok = rho[i] > Real(0) && std::isfinite(rho[i]);
    for (int k = 0; k < Dim; ++k) ok = ok && std::isfinite(x[k][i]) && std::isfinite(u[k][i]);
    if (!ok) bad = std::max(bad, (long long)i);
  }
  Failure f;
  if (bad >= 0) {
    const std::size_t i = std::size_t(bad);
    f = {1, where + ": particle state no longer physical (density " + std::to_string(double(rho[i])) +
                (std::isfinite(x[0][i]) && std::isfinite(u[0][i]) ? "" : ", non-finite position or velocity") + ")"};
  }
  if (comm.distributed()) f = comm.agree(f);
  if (f) throw Diverged(f.message);
}

// The model as the run loop and the output see it.
template <class Real, int Dim>
class Model {
 public:
  virtual ~Model() = default;
  virtual Energies energies(const Particles<Real, Dim>& P) const = 0;
  virtual Real pressure(Real rho) const = 0;
  // The EOS's density at pressure p (NaN where there is none).
  virtual double density(double p) const = 0;
  virtual double sound_speed() const = 0;
  virtual double reference_density() const = 0;
};

template <class Real, int Dim, class Eos>
class ModelOf final : public Model<Real, Dim> {
 public:
  explicit ModelOf(const PressureModel<Real, Dim, Eos>& m) : m_(m) {}
  Energies energies(const Particles<Real, Dim>& P) const override {
    const auto u = P[P.u()];
    const Real* rho = P[P.rho()];
    const Real* m = P[P.m()];
    const auto s = global_sums<2>(P.comm(), P.size(), [&](std::size_t i) {
      double u2 = 0;
      for (int k = 0; k < Dim; ++k) u2 += double(u[k][i]) * double(u[k][i]);
      return std::array<double, 2>{0.5 * double(m[i]) * u2, double(m[i]) * m_.eos.specific_energy(double(rho[i]))};
    });
    return {s[0], s[1]};
  }
  Real pressure(Real rho) const override { return m_.eos.pressure(rho); }
  double density(double p) const override { return m_.eos.density(p); }
  double sound_speed() const override { return m_.sound_speed(); }
  double reference_density() const override { return m_.reference_density(); }

 private:
  PressureModel<Real, Dim, Eos> m_;
};

// Throws std::invalid_argument for terms the model does not have.
void check_supported(const Terms& t);

// Calls f(PressureModel<Real, Dim, Eos>) for the spec's EOS.
template <class Real, int Dim, class F>
decltype(auto) with_model(const ModelSpec& spec, F&& f) {
  check_supported(spec.terms);
  return with_eos<Real>(spec.eos.settings.eos, spec.eos, [&](auto eos) -> decltype(auto) {
    return f(PressureModel<Real, Dim, decltype(eos)>(eos, Real(spec.h)));
  });
}

template <class Real, int Dim>
std::unique_ptr<Model<Real, Dim>> make_model(const ModelSpec& spec) {
  return with_model<Real, Dim>(spec, [](const auto& m) -> std::unique_ptr<Model<Real, Dim>> {
    using Eos = std::decay_t<decltype(m.eos)>;
    return std::make_unique<ModelOf<Real, Dim, Eos>>(m);
  });
}

}  // namespace impsph

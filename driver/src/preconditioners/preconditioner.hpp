#pragma once
// A preconditioner of the IMP's step (docs/solver.md): set up from the state at the step's start
// and its neighbour pairs, then applied to residuals; and the registry of them.
//
// To add one: its class (a StepPreconditioner) in preconditioners/NAME.*, and one line in
// IMPSPH_EACH_PRECONDITIONER below; --preconditioner's choices, its help and the IMP's factory
// are made from that line.
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "impsph/operators.hpp"
#include "particles/neighbourhood.hpp"

namespace impsph {

// What a preconditioner is built from: the state at the linearisation point.
template <class Real, int Dim>
struct SchurState {
  std::size_t n = 0;
  std::array<const Real*, Dim> x{};
  const Real* rho = nullptr;
  const Real* m = nullptr;
  std::vector<double> c2;  // dp/drho of every particle
  double theta = 0;        // dt / 2
  double spacing = 0;      // the particle spacing
};

template <class Real, int Dim>
class StepPreconditioner {
 public:
  virtual ~StepPreconditioner() = default;
  // The pair list is kept: pairs gets the previous one's buffers back, to be filled again.
  // Throws std::domain_error when the set-up fails (the step then ends as a divergence).
  virtual void setup(const SchurState<Real, Dim>& s, NeighbourPairs<Dim>& pairs, const SphKernel<Real, Dim>& kernel) = 0;
  // out = P^-1 r, r = (r_u, r_d) in the unknowns' units (rates); out may not alias r.
  virtual void apply(const std::array<const Real*, Dim>& r_u, const Real* r_d, const std::array<Real*, Dim>& out_u,
                     Real* out_d) = 0;
  virtual long setups() const = 0;
  virtual long applies() const = 0;
  virtual double seconds() const = 0;  // in setup() and apply()
  // Whether it runs with the particles spread over MPI ranks.
  virtual bool distributed() const = 0;
};

// The preconditioners, one line each: X(name (--preconditioner), class template, description).
#define IMPSPH_EACH_PRECONDITIONER(X) \
  X("schur", AcousticSchur, "the acoustic Schur complement, by one line-smoothed two-level cycle (preconditioners/)")

struct PreconditionerEntry {
  const char* name;
  const char* description;
};
// "none" (the fixed-point map as it is) first, then the registry's.
const std::vector<PreconditionerEntry>& preconditioners();
std::vector<std::string> preconditioner_names();

// nullptr for "none"; throws std::invalid_argument for an unknown name.
template <class Real, int Dim>
std::unique_ptr<StepPreconditioner<Real, Dim>> make_preconditioner(const std::string& name);

}  // namespace impsph

#include <stdexcept>

#include "options/options.hpp"
#include "preconditioners/acoustic_schur.hpp"
#include "preconditioners/preconditioner.hpp"

namespace impsph {

const std::vector<PreconditionerEntry>& preconditioners() {
#define IMPSPH_PRECONDITIONER_ENTRY_(NAME, CLASS, DESCRIPTION) {NAME, DESCRIPTION},
  static const std::vector<PreconditionerEntry> list = {
      {"none", "the fixed-point map as it is"}, IMPSPH_EACH_PRECONDITIONER(IMPSPH_PRECONDITIONER_ENTRY_)};
#undef IMPSPH_PRECONDITIONER_ENTRY_
  return list;
}

std::vector<std::string> preconditioner_names() { return options::names_of(preconditioners()); }

template <class Real, int Dim>
std::unique_ptr<StepPreconditioner<Real, Dim>> make_preconditioner(const std::string& name) {
  if (name == "none") return nullptr;
#define IMPSPH_PRECONDITIONER_MAKE_(NAME, CLASS, DESCRIPTION) \
  if (name == NAME) return std::make_unique<CLASS<Real, Dim>>();
  IMPSPH_EACH_PRECONDITIONER(IMPSPH_PRECONDITIONER_MAKE_)
#undef IMPSPH_PRECONDITIONER_MAKE_
  throw std::invalid_argument("unknown preconditioner '" + name + "'");
}

template std::unique_ptr<StepPreconditioner<float, 2>> make_preconditioner<float, 2>(const std::string&);
template std::unique_ptr<StepPreconditioner<float, 3>> make_preconditioner<float, 3>(const std::string&);
template std::unique_ptr<StepPreconditioner<double, 2>> make_preconditioner<double, 2>(const std::string&);
template std::unique_ptr<StepPreconditioner<double, 3>> make_preconditioner<double, 3>(const std::string&);

}  // namespace impsph

// The Python module impsph: version, SIMD arch, and the kernels (kernels.cpp).
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "impsph/operators.hpp"

namespace py = pybind11;

namespace impsph::python {
void bind_kernels(py::module_& m);
void bind_simulation(py::module_& m);
}

PYBIND11_MODULE(impsph, m) {
  m.doc() = "impsph: the skew-adjoint SPH operators on NumPy arrays, without copies, and the driver as impsph.Simulation";
  m.attr("__version__") = IMPSPH_VERSION;
  m.def("simd_arch", &impsph::simd_arch,
        "The SIMD arch the kernels dispatch to: 'avx512', 'avx2+fma', 'sse2' or the build's default");
  m.def("available_simd_archs", &impsph::available_simd_archs, "The SIMD archs this CPU supports");
  m.def("set_simd_arch", &impsph::set_simd_arch, py::arg("name"),
        "Select a SIMD arch by name ('best' restores the default); ValueError for an unknown one");
  impsph::python::bind_kernels(m);
  impsph::python::bind_simulation(m);
}

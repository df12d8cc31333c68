// The C++ side of the Python module's bit-for-bit test: impsph::grad_div called directly on the
// particles of a raw file, as a host code embedding the library calls it.
//
//   grad_div_reference DIM f|d N N_OWNED H SKIN BOUNDARY LO HI PATH IN OUT [REPS]
//
// BOUNDARY: open|periodic|bounded (every axis), LO/HI the box's corner (one value, every axis),
// PATH simd|scalar. IN holds x (DIM columns), u (DIM columns), vol, p, N values each, in that
// order; OUT gets the same fields after the sort, then the gradient (DIM columns) and the
// divergence of the N_OWNED owned particles. With REPS, the call is timed REPS more times after
// the first and each call's nanoseconds printed, one a line (tools/python_overhead.py).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "impsph/impsph.hpp"

namespace {

template <class Real, int Dim>
int run(int argc, char** a) {
  const std::size_t n = std::stoul(a[3]), n_owned = std::stoul(a[4]);
  impsph::WendlandC2<Real, Dim> kernel(Real(std::stod(a[5])));
  impsph::CellListOptions<Real, Dim> opt;
  opt.radius = kernel.support;
  opt.skin = Real(std::stod(a[6]));
  const std::string b = a[7];
  opt.boundary.fill(b == "periodic" ? impsph::Boundary::periodic
                    : b == "bounded" ? impsph::Boundary::bounded
                                     : impsph::Boundary::open);
  opt.lo.fill(Real(std::stod(a[8])));
  opt.hi.fill(Real(std::stod(a[9])));

  std::vector<Real> in((2 * Dim + 2) * n);
  std::ifstream(a[11], std::ios::binary).read(reinterpret_cast<char*>(in.data()), std::streamsize(in.size() * sizeof(Real)));
  impsph::ParticleView<Real, Dim> v;
  v.n_owned = n_owned;
  v.n_total = n;
  for (int d = 0; d < Dim; ++d) {
    v.x[d] = in.data() + d * n;
    v.u[d] = in.data() + (Dim + d) * n;
  }
  v.vol = in.data() + 2 * Dim * n;
  v.p = in.data() + (2 * Dim + 1) * n;
  impsph::CellList<Real, Dim> cells(opt);
  cells.sort(v);
  std::vector<Real> out((Dim + 1) * n_owned);
  impsph::RateView<Real, Dim> r;
  for (int d = 0; d < Dim; ++d) r.grad[d] = out.data() + d * n_owned;
  r.div = out.data() + Dim * n_owned;
  const auto call = [&] {
    if (std::string(a[10]) == "scalar")
      impsph::grad_div(impsph::ScalarPath{}, cells, kernel, v, r);
    else
      impsph::grad_div(impsph::SimdPath{}, cells, kernel, v, r);
  };
  call();
  for (int k = 0, reps = argc > 13 ? std::stoi(a[13]) : 0; k < reps; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    call();
    const auto t1 = std::chrono::steady_clock::now();
    std::printf("%lld\n", (long long)std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count());
  }
  std::ofstream f(a[12], std::ios::binary);
  f.write(reinterpret_cast<const char*>(in.data()), std::streamsize(in.size() * sizeof(Real)));
  f.write(reinterpret_cast<const char*>(out.data()), std::streamsize(out.size() * sizeof(Real)));
  return f ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 13 && argc != 14) {
    std::cerr << "usage: grad_div_reference DIM f|d N N_OWNED H SKIN BOUNDARY LO HI PATH IN OUT [REPS]\n";
    return 2;
  }
  const std::string dim = argv[1], real = argv[2];
  try {
    if (dim == "2") return real == "f" ? run<float, 2>(argc, argv) : run<double, 2>(argc, argv);
    return real == "f" ? run<float, 3>(argc, argv) : run<double, 3>(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << e.what() << "\n";
    return 2;
  }
}

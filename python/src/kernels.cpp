// impsph.CellList and impsph.grad_div on the caller's NumPy arrays.
//
// The kernels read structure-of-arrays fields (ParticleView: one contiguous array per axis), so an
// (N, d) array is taken as it is only when each of its columns is contiguous: Fortran order. Its
// buffer goes to the C++ views as it is (no copy, no cast); anything else is refused with a
// TypeError (not an ndarray, wrong dtype) or a ValueError (shape, layout, read-only, overlapping
// buffers). Errors of the library itself (std::invalid_argument, std::domain_error) reach Python
// as ValueError with the library's message.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <shared_mutex>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "impsph/cell_list.hpp"
#include "impsph/operators.hpp"
#include "impsph/wendland.hpp"

namespace py = pybind11;

namespace impsph::python {

namespace {

std::string shape_of(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t k = 0; k < a.ndim(); ++k) s += (k ? ", " : "") + std::to_string(a.shape(k));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

std::string text(const py::handle& h) { return py::str(h).cast<std::string>(); }

// One argument: its name, the array, and the byte range of its buffer (for the overlap check).
struct Arg {
  const char* name;
  py::array array;
};

// The array behind argument `name`, checked: an ndarray of dtype T, shape (rows,) for cols == 0
// or (rows, cols), each column contiguous, aligned, writeable if `write`. rows < 0: any count.
template <class T>
py::array checked_array(const std::string& op, const char* name, const py::handle& obj, long long rows, int cols,
                        bool write) {
  const std::string what = op + ": " + name;
  if (!py::isinstance<py::array>(obj))
    throw py::type_error(what + " must be a NumPy array, got " + text(py::type::of(obj).attr("__name__")));
  auto a = py::reinterpret_borrow<py::array>(obj);
  if (!py::isinstance<py::array_t<T>>(a))
    throw py::type_error(what + " has dtype " + text(a.dtype()) + "; expected " +
                         text(py::dtype::of<T>()));
  const bool shape_ok = cols == 0 ? a.ndim() == 1 : a.ndim() == 2 && a.shape(1) == cols;
  if (!shape_ok || (rows >= 0 && a.shape(0) != rows)) {
    const std::string n = rows >= 0 ? std::to_string(rows) : "N";
    throw py::value_error(what + " has shape " + shape_of(a) + "; expected (" + n +
                          (cols ? ", " + std::to_string(cols) + ")" : ",)"));
  }
  if (!(a.flags() & py::array::f_style)) {
    if (cols > 1 && (a.flags() & py::array::c_style))
      throw py::value_error(what + " is in C order: the kernels read each axis as one contiguous array, so an (N, " +
                            std::to_string(cols) + ") array must be in Fortran order (np.asfortranarray(" + name +
                            "), or the transpose of a C-ordered (" + std::to_string(cols) + ", N) array)");
    throw py::value_error(what + " is not contiguous (a strided view); pass a contiguous array");
  }
  if (!(a.flags() & py::detail::npy_api::NPY_ARRAY_ALIGNED_)) throw py::value_error(what + " is not aligned");
  if (write && !a.writeable()) throw py::value_error(what + " is read-only, but " + op + " writes into it");
  return a;
}

// Buffers that one call writes must not overlap any other buffer of the call.
void check_no_overlap(const std::string& op, const std::vector<Arg>& args, const std::vector<bool>& written) {
  for (std::size_t i = 0; i < args.size(); ++i)
    for (std::size_t k = i + 1; k < args.size(); ++k) {
      if (!written[i] && !written[k]) continue;
      const auto* a0 = static_cast<const char*>(args[i].array.data());
      const auto* b0 = static_cast<const char*>(args[k].array.data());
      const auto* a1 = a0 + args[i].array.nbytes();
      const auto* b1 = b0 + args[k].array.nbytes();
      if (a0 < b1 && b0 < a1 && a1 > a0 && b1 > b0)
        throw py::value_error(op + ": " + args[i].name + " and " + args[k].name + " share memory (" +
                              (written[i] ? args[i].name : args[k].name) + " is written)");
    }
}

template <class Real, int Dim>
std::array<Real*, Dim> columns(const py::array& a) {
  auto* p = static_cast<Real*>(const_cast<void*>(a.data()));
  std::array<Real*, Dim> c;
  for (int d = 0; d < Dim; ++d) c[d] = p + std::size_t(d) * std::size_t(a.shape(0));
  return c;
}

template <class Real>
Real* data(const py::array& a) {
  return static_cast<Real*>(const_cast<void*>(a.data()));
}

// A double argument as Real: values beyond Real's range become +-inf (the conversion itself would
// be undefined), which the library's checks then name.
template <class Real>
Real to_real(double v) {
  if (std::isfinite(v) && std::fabs(v) > double(std::numeric_limits<Real>::max()))
    return std::copysign(std::numeric_limits<Real>::infinity(), Real(v > 0 ? 1 : -1));
  return Real(v);
}

Boundary boundary_by_name(const std::string& s) {
  if (s == "open") return Boundary::open;
  if (s == "periodic") return Boundary::periodic;
  if (s == "bounded") return Boundary::bounded;
  throw py::value_error("CellList: boundary must be 'open', 'periodic' or 'bounded', got '" + s + "'");
}

using AnyCellList = std::variant<CellList<float, 2>, CellList<float, 3>, CellList<double, 2>, CellList<double, 3>>;

template <class Real, int Dim>
CellListOptions<Real, Dim> cell_list_options(double radius, double skin, int cells_per_radius, const py::object& boundary,
                                             const py::object& lo, const py::object& hi) {
  CellListOptions<Real, Dim> o;
  o.radius = to_real<Real>(radius);
  o.skin = to_real<Real>(skin);
  o.cells_per_radius = cells_per_radius;
  if (py::isinstance<py::str>(boundary)) {
    o.boundary.fill(boundary_by_name(boundary.cast<std::string>()));
  } else if (!boundary.is_none()) {
    const auto names = boundary.cast<std::vector<std::string>>();
    if (names.size() != std::size_t(Dim))
      throw py::value_error("CellList: boundary needs " + std::to_string(Dim) + " entries (one per axis), got " +
                            std::to_string(names.size()));
    for (int d = 0; d < Dim; ++d) o.boundary[d] = boundary_by_name(names[d]);
  }
  const auto box = [](const char* name, const py::object& v, std::array<Real, Dim>& out) {
    if (v.is_none()) return;
    const auto values = v.cast<std::vector<double>>();
    if (values.size() != std::size_t(Dim))
      throw py::value_error(std::string("CellList: ") + name + " needs " + std::to_string(Dim) + " entries, got " +
                            std::to_string(values.size()));
    for (int d = 0; d < Dim; ++d) out[d] = to_real<Real>(values[d]);
  };
  box("lo", lo, o.lo);
  box("hi", hi, o.hi);
  return o;
}

// The Python CellList: one of the four instantiations, and a lock so that a sort from one thread
// never runs under a sweep of another (both run without the GIL).
class PyCellList {
 public:
  PyCellList(double radius, int dim, const py::object& dtype, double skin, int cells_per_radius,
             const py::object& boundary, const py::object& lo, const py::object& hi)
      : cells_(make(radius, dim, dtype, skin, cells_per_radius, boundary, lo, hi)) {}

  template <class F>
  decltype(auto) visit(F&& f) {
    return std::visit(std::forward<F>(f), cells_);
  }

  std::shared_mutex& mutex() { return mutex_; }

 private:
  static AnyCellList make(double radius, int dim, const py::object& dtype, double skin, int cells_per_radius,
                          const py::object& boundary, const py::object& lo, const py::object& hi) {
    const py::dtype dt = py::dtype::from_args(dtype);
    if (dt.kind() != 'f' || (dt.itemsize() != 4 && dt.itemsize() != 8))
      throw py::type_error("CellList: dtype must be float32 or float64, got " + text(dt));
    if (dim != 2 && dim != 3) throw py::value_error("CellList: dim must be 2 or 3, got " + std::to_string(dim));
    const auto one = [&](auto real, auto dimc) -> AnyCellList {
      using Real = decltype(real);
      constexpr int Dim = decltype(dimc)::value;
      return CellList<Real, Dim>(cell_list_options<Real, Dim>(radius, skin, cells_per_radius, boundary, lo, hi));
    };
    using D2 = std::integral_constant<int, 2>;
    using D3 = std::integral_constant<int, 3>;
    if (dt.itemsize() == 4) return dim == 2 ? one(float{}, D2{}) : one(float{}, D3{});
    return dim == 2 ? one(double{}, D2{}) : one(double{}, D3{});
  }

  AnyCellList cells_;
  std::shared_mutex mutex_;
};

template <class C>
struct CellListTraits;
template <class R, int D>
struct CellListTraits<CellList<R, D>> {
  using Real = R;
  static constexpr int dim = D;
};
template <class C>
using real_of = typename CellListTraits<std::decay_t<C>>::Real;
template <class C>
constexpr int dim_of = CellListTraits<std::decay_t<C>>::dim;

void sort(PyCellList& self, const py::object& x, const py::object& u, const py::object& vol, const py::object& p,
          const py::object& rho, const py::object& m, std::optional<long long> n_owned) {
  self.visit([&](auto& cells) {
    using Real = real_of<decltype(cells)>;
    constexpr int Dim = dim_of<decltype(cells)>;
    const std::string op = "CellList.sort";
    std::vector<Arg> args{{"x", checked_array<Real>(op, "x", x, -1, Dim, true)}};
    const long long n = args[0].array.shape(0);
    for (auto [name, obj, cols] : {std::tuple{"u", &u, Dim}, {"vol", &vol, 0}, {"p", &p, 0}, {"rho", &rho, 0}, {"m", &m, 0}})
      if (!obj->is_none()) args.push_back({name, checked_array<Real>(op, name, *obj, n, cols, true)});
    check_no_overlap(op, args, std::vector<bool>(args.size(), true));
    if (n_owned && *n_owned < 0)
      throw py::value_error(op + ": n_owned must be >= 0, got " + std::to_string(*n_owned));
    ParticleView<Real, Dim> v;
    v.n_total = std::size_t(n);
    v.n_owned = n_owned ? std::size_t(*n_owned) : v.n_total;
    for (const Arg& a : args) {
      const std::string name = a.name;
      if (name == "x") v.x = columns<Real, Dim>(a.array);
      if (name == "u") v.u = columns<Real, Dim>(a.array);
      if (name == "vol") v.vol = data<Real>(a.array);
      if (name == "p") v.p = data<Real>(a.array);
      if (name == "rho") v.rho = data<Real>(a.array);
      if (name == "m") v.m = data<Real>(a.array);
    }
    py::gil_scoped_release release;
    std::unique_lock lock(self.mutex());
    cells.sort(v);
  });
}

template <class T, class Cells>
void permute_as(Cells& cells, const py::array& a) {
  auto* p = static_cast<T*>(const_cast<void*>(a.data()));
  const std::size_t n = std::size_t(a.shape(0));
  const std::size_t cols = a.ndim() == 2 ? std::size_t(a.shape(1)) : 1;
  for (std::size_t c = 0; c < cols; ++c) cells.permute(p + c * n);
}

void permute(PyCellList& self, const py::object& obj) {
  self.visit([&](auto& cells) {
    const std::string op = "CellList.permute";
    if (!py::isinstance<py::array>(obj)) throw py::type_error(op + ": the field must be a NumPy array");
    const auto a = py::reinterpret_borrow<py::array>(obj);
    const long long n = (long long)cells.n_total();
    const int cols = a.ndim() == 2 ? int(a.shape(1)) : 0;
    const auto run = [&](auto t) {
      using T = decltype(t);
      checked_array<T>(op, "the field", a, n, cols, true);
      py::gil_scoped_release release;
      std::shared_lock lock(self.mutex());
      permute_as<T>(cells, a);
    };
    if (py::isinstance<py::array_t<double>>(a)) return run(double{});
    if (py::isinstance<py::array_t<float>>(a)) return run(float{});
    if (py::isinstance<py::array_t<std::int64_t>>(a)) return run(std::int64_t{});
    if (py::isinstance<py::array_t<std::int32_t>>(a)) return run(std::int32_t{});
    throw py::type_error(op + ": the field has dtype " + text(a.dtype()) +
                         "; expected float64, float32, int64 or int32");
  });
}

// The views grad_div hands to the library, from the caller's arrays (out: allocated when None).
template <class Real, int Dim>
struct GradDivArgs {
  ParticleView<Real, Dim> in;
  RateView<Real, Dim> out;
  py::array grad, div;
};

template <class Real, int Dim>
GradDivArgs<Real, Dim> grad_div_args(const CellList<Real, Dim>& cells, const py::object& x, const py::object& u,
                                     const py::object& vol, const py::object& p, const py::object& out) {
  const std::string op = "grad_div";
  GradDivArgs<Real, Dim> r;
  std::vector<Arg> args{{"x", checked_array<Real>(op, "x", x, -1, Dim, false)}};
  const long long n = args[0].array.shape(0);
  args.push_back({"u", checked_array<Real>(op, "u", u, n, Dim, false)});
  args.push_back({"vol", checked_array<Real>(op, "vol", vol, n, 0, false)});
  args.push_back({"p", checked_array<Real>(op, "p", p, n, 0, false)});
  // The owned particles are those of the cell list's last sort. Inputs of another size are handed
  // to the library as they are, without outputs: its first check names the mismatch.
  const std::size_t n_owned = cells.n_owned();
  if (std::size_t(n) != cells.n_total()) {
  } else if (out.is_none()) {
    r.grad = py::array_t<Real, py::array::f_style>({py::ssize_t(n_owned), py::ssize_t(Dim)});
    r.div = py::array_t<Real>(py::ssize_t(n_owned));
  } else {
    const auto pair = out.cast<std::pair<py::object, py::object>>();
    r.grad = checked_array<Real>(op, "out[0] (the gradient)", pair.first, (long long)n_owned, Dim, true);
    r.div = checked_array<Real>(op, "out[1] (the divergence)", pair.second, (long long)n_owned, 0, true);
    args.push_back({"out[0]", r.grad});
    args.push_back({"out[1]", r.div});
    check_no_overlap(op, args, {false, false, false, false, true, true});
  }
  r.in.n_total = std::size_t(n);
  r.in.n_owned = n_owned;
  r.in.x = columns<Real, Dim>(args[0].array);
  r.in.u = columns<Real, Dim>(args[1].array);
  r.in.vol = data<Real>(args[2].array);
  r.in.p = data<Real>(args[3].array);
  if (std::size_t(n) == cells.n_total()) {
    r.out.grad = columns<Real, Dim>(r.grad);
    r.out.div = data<Real>(r.div);
  }
  return r;
}

py::tuple grad_div(PyCellList& self, const py::object& x, const py::object& u, const py::object& vol,
                   const py::object& p, double h, const std::string& kernel, const py::object& out,
                   const std::string& path, const std::string& check) {
  if (kernel != "wendland-c2") throw py::value_error("grad_div: kernel must be 'wendland-c2', got '" + kernel + "'");
  if (path != "simd" && path != "scalar")
    throw py::value_error("grad_div: path must be 'simd' or 'scalar', got '" + path + "'");
  if (check != "full" && check != "structure")
    throw py::value_error("grad_div: check must be 'full' or 'structure', got '" + check + "'");
  return self.visit([&](auto& cells) {
    using Real = real_of<decltype(cells)>;
    constexpr int Dim = dim_of<decltype(cells)>;
    const WendlandC2<Real, Dim> k(to_real<Real>(h));
    auto a = grad_div_args(cells, x, u, vol, p, out);
    {
      py::gil_scoped_release release;
      std::shared_lock lock(self.mutex());
      const InputCheck c = check == "full" ? InputCheck::full : InputCheck::structure;
      if (path == "simd")
        impsph::grad_div(SimdPath{}, cells, k, a.in, a.out, c);
      else
        impsph::grad_div(ScalarPath{}, cells, k, a.in, a.out, c);
    }
    return py::make_tuple(a.grad, a.div);
  });
}

// The addresses grad_div would hand to the library for these arguments (the zero-copy test).
py::dict grad_div_buffers(PyCellList& self, const py::object& x, const py::object& u, const py::object& vol,
                          const py::object& p, const py::object& out) {
  return self.visit([&](auto& cells) {
    using Real = real_of<decltype(cells)>;
    constexpr int Dim = dim_of<decltype(cells)>;
    const auto a = grad_div_args(cells, x, u, vol, p, out);
    const auto addr = [](const Real* q) { return std::uintptr_t(q); };
    py::dict d;
    py::list xs, us, gs;
    for (int k = 0; k < Dim; ++k) {
      xs.append(addr(a.in.x[k]));
      us.append(addr(a.in.u[k]));
      gs.append(addr(a.out.grad[k]));
    }
    d["x"] = xs;
    d["u"] = us;
    d["vol"] = addr(a.in.vol);
    d["p"] = addr(a.in.p);
    d["grad"] = gs;
    d["div"] = addr(a.out.div);
    return d;
  });
}

// f(cell list, its positions x as column pointers), x checked against the list's dtype and size.
template <class F>
bool at_positions(PyCellList& s, const py::object& x, const char* what, F f) {
  return s.visit([&](auto& c) {
    using Real = real_of<decltype(c)>;
    constexpr int Dim = dim_of<decltype(c)>;
    const auto a = checked_array<Real>(what, "x", x, (long long)c.n_total(), Dim, false);
    const auto cols = columns<Real, Dim>(a);
    std::array<const Real*, Dim> cx;
    for (int d = 0; d < Dim; ++d) cx[d] = cols[d];
    return f(c, cx);
  });
}

}  // namespace

void bind_kernels(py::module_& m) {
  py::class_<PyCellList>(m, "CellList", R"(Cell-list neighbour search (impsph::CellList).

radius: the interaction radius (the kernel support, 2 h); skin: extra search radius for positions
that move after sort(); boundary: 'open', 'periodic' or 'bounded', one for all axes or one per
axis; lo, hi: the box of periodic and bounded axes. dtype float32 or float64 and dim 2 or 3 fix
the arrays the list accepts.)")
      .def(py::init<double, int, const py::object&, double, int, const py::object&, const py::object&,
                    const py::object&>(),
           py::arg("radius"), py::kw_only(), py::arg("dim") = 2, py::arg("dtype") = py::str("float64"),
           py::arg("skin") = 0.0, py::arg("cells_per_radius") = 1, py::arg("boundary") = py::none(),
           py::arg("lo") = py::none(), py::arg("hi") = py::none())
      .def("sort", &sort, py::arg("x"), py::kw_only(), py::arg("u") = py::none(), py::arg("vol") = py::none(),
           py::arg("p") = py::none(), py::arg("rho") = py::none(), py::arg("m") = py::none(),
           py::arg("n_owned") = py::none(),
           R"(Bins the particles and reorders the given arrays in place into cell order (periodic axes:
positions are wrapped into the box first). x, u: (N, dim) in Fortran order; vol, p, rho, m: (N,).
Particles [0, n_owned) are owned (default all), the rest ghosts: read-only neighbours.)")
      .def("permute", &permute, py::arg("field"),
           "Applies the last sort's reordering in place to another (N,) or (N, k) Fortran-order array")
      .def_property_readonly("permutation",
                             [](PyCellList& s) {
                               return s.visit([](auto& c) {
                                 const auto& perm = c.permutation();
                                 return py::array_t<std::int64_t>(py::ssize_t(perm.size()),
                                                                  reinterpret_cast<const std::int64_t*>(perm.data()));
                               });
                             },
                             "permutation[new] = old index of the last sort (a copy)")
      .def(
          "still_valid",
          [](PyCellList& s, const py::object& x) {
            return at_positions(s, x, "CellList.still_valid", [](auto& c, const auto& cx) { return c.still_valid(cx); });
          },
          py::arg("x"), "True while every particle is within skin/2 of its position at the last sort")
      .def(
          "lists_valid",
          [](PyCellList& s, const py::object& x) {
            return at_positions(s, x, "CellList.lists_valid", [](auto& c, const auto& cx) { return c.lists_valid(cx); });
          },
          py::arg("x"), "True while every particle is within list_skin/2 of its position at the last sort")
      .def_property(
          "list_skin", [](PyCellList& s) { return s.visit([](auto& c) { return double(c.list_skin()); }); },
          [](PyCellList& s, double v) {
            s.visit([&](auto& c) { c.set_list_skin(real_of<decltype(c)>(v)); });
          },
          R"(The candidate lists' reach beyond the radius, 0 <= list_skin <= skin (default skin): lists
of a smaller reach skip candidates that cannot come within the radius while every particle stays
within list_skin/2 of its sorted position (lists_valid), with the same results bit for bit.)")
      .def_property_readonly("n_owned", [](PyCellList& s) { return s.visit([](auto& c) { return c.n_owned(); }); })
      .def_property_readonly("n_total", [](PyCellList& s) { return s.visit([](auto& c) { return c.n_total(); }); })
      .def_property_readonly("num_cells", [](PyCellList& s) { return s.visit([](auto& c) { return c.num_cells(); }); })
      .def_property_readonly("dim", [](PyCellList& s) { return s.visit([](auto& c) { return dim_of<decltype(c)>; }); })
      .def_property_readonly("dtype", [](PyCellList& s) {
        return s.visit([](auto& c) { return py::dtype::of<real_of<decltype(c)>>(); });
      })
      .def_property_readonly("radius", [](PyCellList& s) {
        return s.visit([](auto& c) { return double(c.options().radius); });
      })
      .def_property_readonly("skin", [](PyCellList& s) {
        return s.visit([](auto& c) { return double(c.options().skin); });
      });

  m.def("grad_div", &grad_div, py::arg("cells"), py::arg("x"), py::arg("u"), py::arg("vol"), py::arg("p"),
        py::kw_only(), py::arg("h"), py::arg("kernel") = "wendland-c2", py::arg("out") = py::none(),
        py::arg("path") = "simd", py::arg("check") = "full",
        R"(The skew-adjoint pair in one sweep (impsph::grad_div):
  <grad p>_i = sum_j V_j (p_i + p_j) grad_i W_ij,  <div u>_i = sum_j V_j (u_j - u_i) . grad_i W_ij
on arrays in the cell list's order (sort them with cells.sort first). x, u: (N, dim) in Fortran
order, vol, p: (N,), of the cell list's dtype, read in place. Returns (grad, div) of the owned
particles, (n_owned, dim) in Fortran order and (n_owned,), written into out=(grad, div) if given.
h: the smoothing length; path: 'simd' or 'scalar' (the reference loop); check: 'full' (finite
inputs, volumes > 0, no particle moved more than skin/2 since the sort) or 'structure'.)");
  m.def("_grad_div_buffers", &grad_div_buffers, py::arg("cells"), py::arg("x"), py::arg("u"), py::arg("vol"),
        py::arg("p"), py::kw_only(), py::arg("out") = py::none(),
        "Debugging: the addresses grad_div hands to the library for these arguments");
}

}  // namespace impsph::python

// impsph.Simulation: the command line's run as a Python object (app/stepped_run.hpp). Its options
// are the command's rows (run_config.cpp all_options) by their JSON keys (cfl, t_end, solver),
// read by the rows' own parsers, so the defaults, the checks and the messages are the command's.
//
// Compute runs with the GIL released. After every fixed-point iteration and every step the run
// asks the interpreter for pending signals (PyErr_CheckSignals, with the GIL): a Ctrl-C stops the
// step there, the driver rolls it back to the last completed step, and the interpreter's
// exception (KeyboardInterrupt) is raised.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdlib>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "app/run_config.hpp"
#include "app/stepped_run.hpp"

namespace py = pybind11;

namespace impsph::python {

namespace {

PyObject* diverged_error = nullptr;

const options::Row<RunConfig>* row_by_key(const std::string& key) {
  for (const auto& r : all_options())
    if (r.key() == key) return &r;
  return nullptr;
}

// The options given as keywords, set on config as the command line would; given gets their flags.
void apply_options(RunConfig& config, std::vector<std::string>& given, const py::kwargs& kw, const char* what) {
  for (const auto& [k, v] : kw) {
    const std::string key = py::str(k).cast<std::string>();
    const options::Row<RunConfig>* row = row_by_key(key);
    if (!row) throw py::type_error(std::string(what) + " got an unexpected keyword argument '" + key +
                                   "' (the options: impsph.Simulation.options())");
    const bool is_bool = PyBool_Check(v.ptr());
    options::Value value;
    if (row->kind == options::Kind::flag) {
      if (!is_bool) throw py::type_error(key + " must be True or False, got " + py::repr(v).cast<std::string>());
      value = options::Value(v.cast<bool>());
      if (!v.cast<bool>()) continue;  // the default: as the flag not given
    } else {
      std::string text;
      if (py::isinstance<py::str>(v))
        text = v.cast<std::string>();
      else if (!is_bool && (py::isinstance<py::int_>(v) || py::isinstance<py::float_>(v)))
        text = py::repr(v).cast<std::string>();  // a float's repr reads back to the same double
      else
        throw py::type_error(key + " must be a number or a string, got " + py::repr(v).cast<std::string>());
      value = options::parse(*row, text);  // the command's message (std::invalid_argument: ValueError)
    }
    row->set(config, value);
    if (!row->positional) given.push_back(row->flag());
  }
}

// A table's CSV text as {column: array}: integer columns as int64, the others float64 (the CSV's
// 17 digits read back to the same doubles).
py::dict table_dict(const std::string& text) {
  std::vector<std::string> names;
  std::vector<std::vector<std::string>> cells;
  std::size_t at = 0;
  bool header = true;
  while (at < text.size()) {
    std::size_t end = text.find('\n', at);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(at, end - at);
    at = end + 1;
    std::vector<std::string> tokens;
    for (std::size_t b = 0;;) {
      const std::size_t e = line.find(',', b);
      tokens.push_back(line.substr(b, e == std::string::npos ? std::string::npos : e - b));
      if (e == std::string::npos) break;
      b = e + 1;
    }
    if (header) {
      names = tokens;
      cells.resize(names.size());
      header = false;
    } else {
      for (std::size_t c = 0; c < names.size() && c < tokens.size(); ++c) cells[c].push_back(tokens[c]);
    }
  }
  py::dict d;
  for (std::size_t c = 0; c < names.size(); ++c) {
    bool integer = true;
    for (const auto& s : cells[c])
      if (s.find_first_not_of("-0123456789") != std::string::npos) integer = false;
    const auto n = py::ssize_t(cells[c].size());
    if (integer) {
      py::array_t<long long> a(n);
      for (py::ssize_t i = 0; i < n; ++i) a.mutable_at(i) = std::strtoll(cells[c][std::size_t(i)].c_str(), nullptr, 10);
      d[py::str(names[c])] = a;
    } else {
      py::array_t<double> a(n);
      for (py::ssize_t i = 0; i < n; ++i) a.mutable_at(i) = std::strtod(cells[c][std::size_t(i)].c_str(), nullptr);
      d[py::str(names[c])] = a;
    }
  }
  return d;
}

class Simulation {
 public:
  explicit Simulation(std::unique_ptr<SteppedRun> run) : run_(std::move(run)) {
    run_->set_stop_check([this] {
      py::gil_scoped_acquire gil;
      if (PyErr_CheckSignals() == 0) return false;
      pending_.emplace();  // the interpreter's exception, raised once the step is rolled back
      return true;
    });
  }
  ~Simulation() {
    try {
      run_->close();
    } catch (...) {  // a destructor cannot raise; close() wrote the reason into summary.json
    }
  }

  void step() { advance(1, false); }

  void run(std::optional<double> t_end, std::optional<long> steps) {
    if (t_end && steps) throw py::value_error("run() takes t_end or steps, not both");
    if (steps && *steps < 0) throw py::value_error("run(steps=...) must be >= 0, got " + std::to_string(*steps));
    if (t_end) run_->set_t_end(*t_end);
    advance(steps ? *steps : -1, true);
  }

  SteppedRun& stepped() { return *run_; }

 private:
  // n steps (n < 0: to the end), with the GIL released; the outcome raised as Python's.
  void advance(long n, bool to_end_ok) {
    Advance a = Advance::stepped;
    std::string why;
    {
      py::gil_scoped_release nogil;
      for (long k = 0; n < 0 || k < n; ++k) {
        if (to_end_ok && run_->finished()) break;
        a = run_->step(&why);
        if (a != Advance::stepped) break;
      }
      if (!run_->closed()) run_->flush();
    }
    if (a == Advance::interrupted) {
      if (pending_) {
        pending_->restore();
        pending_.reset();
        throw py::error_already_set();
      }
      throw std::runtime_error(why);
    }
    if (a == Advance::ended) {
      if (run_->status() == "diverged") {
        PyErr_SetString(diverged_error, run_->message().c_str());
        throw py::error_already_set();
      }
      throw std::runtime_error(run_->message());
    }
  }

  std::unique_ptr<SteppedRun> run_;
  std::optional<py::error_already_set> pending_;
};

py::list option_list() {
  py::list l;
  const RunConfig defaults;
  for (const auto& g : option_groups())
    for (const auto& r : g.rows) {
      py::dict d;
      d["name"] = r.key();
      d["flag"] = r.flag();
      d["group"] = g.name;
      d["help"] = r.help;
      d["default"] = options::format(r.get(defaults));
      static const char* kinds[] = {"flag", "integer", "real", "text", "choice"};
      d["kind"] = kinds[int(r.kind)];
      d["choices"] = r.choices;
      d["restartable"] = r.restart_may_change;
      l.append(d);
    }
  return l;
}

std::string class_doc() {
  std::string s =
      "Simulation(scene='normal-impact', **options): a run of the impsph command, stepped from Python.\n\n"
      "The options are the command line's (impsph run --help), as keywords: --t-end 3 is t_end=3,\n"
      "--overwrite is overwrite=True. Without out= nothing is written; with out= the run writes the\n"
      "command's files there. Bad values raise ValueError with the command's message, divergence\n"
      "impsph.DivergedError, Ctrl-C KeyboardInterrupt (the step rolled back).\n";
  const RunConfig defaults;
  for (const auto& g : option_groups()) {
    s += "\n" + g.description + ":\n";
    for (const auto& r : g.rows)
      s += "  " + r.key() + " (default " + options::format(r.get(defaults)) + "): " + r.help + "\n";
  }
  return s;
}

}  // namespace

void bind_simulation(py::module_& m) {
  diverged_error = PyErr_NewExceptionWithDoc("impsph.DivergedError",
                                             "The run diverged: the command's message and what may help.",
                                             PyExc_RuntimeError, nullptr);
  m.attr("DivergedError") = py::handle(diverged_error);

  py::class_<Simulation>(m, "Simulation", class_doc().c_str())
      .def(py::init([](const std::string& scene, py::kwargs kw) {
             RunConfig config;
             std::vector<std::string> given;
             py::dict all(kw);
             all["scene"] = scene;
             apply_options(config, given, all, "Simulation()");
             return std::make_unique<Simulation>(open_run(config, given));
           }),
           py::arg("scene") = RunConfig{}.scene.name)
      .def_static(
          "restart",
          [](const std::string& path, py::kwargs kw) {
            RunConfig overrides;
            std::vector<std::string> given;
            if (kw.contains("scene")) throw py::value_error("restart takes the scene from the checkpoint; give no scene");
            apply_options(overrides, given, kw, "Simulation.restart()");
            return std::make_unique<Simulation>(open_restart(path, overrides, given));
          },
          py::arg("path"),
          "Simulation.restart(path, **options): the run saved in a checkpoint, continued (the options a restart "
          "may change, as the command's --restart; with out= the run continues the files of the checkpoint's "
          "directory there, without it writes nothing)")
      .def_static("options", &option_list, "Every option: name, flag, group, help, default, kind, choices, restartable")
      .def("step", &Simulation::step, "One accepted step")
      .def("run", &Simulation::run, py::arg("t_end") = py::none(), py::arg("steps") = py::none(),
           "Run to the end (t_end=..., in t c0, moves it), or steps=n more steps")
      .def_property_readonly("time", [](Simulation& s) { return s.stepped().time(); }, "t c0")
      .def_property_readonly("steps", [](Simulation& s) { return s.stepped().steps(); })
      .def_property_readonly("finished", [](Simulation& s) { return s.stepped().finished(); })
      .def_property_readonly("status", [](Simulation& s) { return s.stepped().status(); })
      .def_property_readonly(
          "fields",
          [](py::object self) {
            SteppedRun& r = self.cast<Simulation&>().stepped();
            const py::dtype real = r.single_precision() ? py::dtype::of<float>() : py::dtype::of<double>();
            py::dict d;
            for (const FieldRef& f : r.fields()) {
              py::array a(real, {py::ssize_t(f.n)}, {py::ssize_t(real.itemsize())}, f.data, self);
              // The state: writing it would break the energy ledger, rollback and checkpoints.
              if (f.state) a.attr("flags").attr("writeable") = false;
              d[py::str(f.name)] = a;
            }
            const auto& ids = r.ids();
            py::array id(py::dtype::of<std::uint32_t>(), {py::ssize_t(ids.size())}, {py::ssize_t(sizeof(std::uint32_t))},
                         ids.data(), self);
            id.attr("flags").attr("writeable") = false;
            d["id"] = id;
            py::array p(real, std::vector<py::ssize_t>{py::ssize_t(ids.size())});
            r.pressures(p.mutable_data());
            d["p"] = p;
            return d;
          },
          "The particle fields as NumPy views (x0, x1, u0, u1, rho, m, each module's by name; id: the scene's "
          "index; the state read-only), in the particles' present order; p: the EOS's pressures (a new array)")
      .def_property_readonly("energy", [](Simulation& s) { return table_dict(s.stepped().table("energy.csv")); },
                             "energy.csv's columns")
      .def_property_readonly("solver", [](Simulation& s) { return table_dict(s.stepped().table("solver.csv")); },
                             "solver.csv's columns")
      .def_property_readonly(
          "summary",
          [](Simulation& s) {
            py::dict d = py::module_::import("json").attr("loads")(s.stepped().summary_json());
            PyDict_DelItemString(d.ptr(), "pid");
            return d;
          },
          "summary.json's keys (without pid)")
      .def(
          "checkpoint",
          [](Simulation& s, const std::string& path) {
            py::gil_scoped_release nogil;
            s.stepped().checkpoint(path);
          },
          py::arg("path"), "Write a checkpoint of the last completed step to path")
      .def("close", [](Simulation& s) { s.stepped().close(); },
           "End the run: the final status (ok at its end, else interrupted) and, with out=, summary.json")
      .def("__enter__", [](py::object self) { return self; })
      .def("__exit__", [](Simulation& s, py::args) { s.stepped().close(); });
}

}  // namespace impsph::python

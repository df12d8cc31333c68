#!/usr/bin/python3
"""Checks docs/architecture.md's "To add ..." table by doing it.

  tools/add_variants.py [--work DIR] [--omit ROW ...] [--jobs N]

Copies the source tree to DIR/src, adds a scratch variant for each row it covers (an EOS, a
scene, a fixed-point solver, a scheme and an output file), touching only the files that row of
the table names (checked against the table's text), builds the `impsph` target there (Release;
ccache when it is installed, so only the touched translation units and the ones that include
them are compiled) and runs the scratch scene with the scratch EOS, solver and scheme for a few
steps: the new names must be in `impsph run --help` and summary.json, and the new output file
must be written. Then, for each row whose registration is one line of one translation unit (the
scene, the solver, the scheme), it builds again without that line and checks that the run fails:
a row that named too few places would fail the first part, a check that could not see a missing
registration would fail the second. --omit ROW leaves that row's registration out of the first
part (it must then fail: exit 1).

Exit 0 when every row holds, 1 when one does not (what failed is printed), 2 for bad arguments.
"""
import argparse
import json
import os
import re
import shutil
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SRC = "driver/src/"

EOS_HEADER = """#pragma once
// A scratch EOS (tools/add_variants.py): the linear one under another name.
#include "model/eos/linear.hpp"

namespace impsph {

template <class Real>
struct ScratchEos : LinearEos<Real> {
  static constexpr const char* name = "scratch-eos";
  using LinearEos<Real>::LinearEos;
};

}  // namespace impsph
"""

SCENE = """// A scratch scene (tools/add_variants.py): the normal impact, slowed down.
#include "scenes/scene.hpp"

namespace impsph {

Scene normal_impact(const SceneParams&);

Scene scratch_scene(const SceneParams& p) {
  Scene s = normal_impact(p);
  const auto base = s.particle;
  s.particle = [base](std::size_t q) {
    ParticleInit init = base(q);
    for (double& u : init.u) u *= 0.5;
    return init;
  };
  return s;
}

}  // namespace impsph
"""

SOLVER = """// A scratch fixed-point solver (tools/add_variants.py): Picard's z <- G(z).
#include "solvers/fixed_point.hpp"

namespace impsph {

namespace {
template <class Real>
class ScratchPicard final : public FixedPointSolver<Real> {
 public:
  void start(const FixedPointProblem<Real>&) override {}
  bool update(const Block<Real>& z, const Block<Real>& g, int, double) override {
    for (std::size_t c = 0; c < z.c.size(); ++c)
      for (std::size_t i = 0; i < z.n; ++i) z.c[c][i] = g.c[c][i];
    return false;
  }
};
}  // namespace

template <class Real>
std::unique_ptr<FixedPointSolver<Real>> make_scratch_solver(const SolverSettings&, FieldStore<Real>&, int) {
  return std::make_unique<ScratchPicard<Real>>();
}
template std::unique_ptr<FixedPointSolver<float>> make_scratch_solver(const SolverSettings&, FieldStore<float>&, int);
template std::unique_ptr<FixedPointSolver<double>> make_scratch_solver(const SolverSettings&, FieldStore<double>&, int);

}  // namespace impsph
"""

SCHEME = """// A scratch scheme (tools/add_variants.py): symplectic Euler, one sweep a step.
#include "integrators/integrator.hpp"

namespace impsph {

namespace {
template <class M>
class ScratchEuler final : public Integrator<typename M::real_type, M::dim> {
 public:
  using Real = typename M::real_type;
  static constexpr int Dim = M::dim;
  ScratchEuler(const M& model, const IntegratorSpec& spec, Particles<Real, Dim>& P)
      : model_(model), nb_(model.kernel.support, spec.model.h, spec.neighbours) {
    vol_ = P.add("scratch.vol", Keep::scratch);
    p_ = P.add("scratch.p", Keep::scratch);
    div_ = P.add("scratch.div_u", Keep::scratch);
    grad_ = P.add_vector("scratch.grad_p", Keep::scratch);
  }
  long sweeps() const override { return nb_.sweeps(); }
  long sorts() const override { return nb_.sorts(); }
  StepReport step(Particles<Real, Dim>& P, double dt_d) override {
    const long sweeps0 = nb_.sweeps(), sorts0 = nb_.sorts();
    nb_.start_step();
    for (std::size_t i = 0; i < P.size(); ++i) {
      P[vol_][i] = P[P.m()][i] / P[P.rho()][i];
      P[p_][i] = model_.eos.pressure(P[P.rho()][i]);
    }
    nb_.prepare(P, P.x());
    nb_.sweep(model_.kernel, P, P.x(), P.u(), vol_, p_, grad_, div_);
    const Real dt = Real(dt_d);
    const auto x = P[P.x()], u = P[P.u()], grad = P[grad_];
    Real *rho = P[P.rho()], *div = P[div_];
    for (std::size_t i = 0; i < P.size(); ++i) {
      for (int k = 0; k < Dim; ++k) {
        u[k][i] += dt * rates::acceleration(grad[k][i], rho[i]);
        x[k][i] += dt * u[k][i];
      }
      rho[i] += dt * rates::density_rate(div[i], rho[i]);
    }
    StepReport r;
    r.sweeps = nb_.sweeps() - sweeps0;
    r.sorts = nb_.sorts() - sorts0;
    return r;
  }

 private:
  M model_;
  Neighbourhood<Real, Dim> nb_;
  FieldId vol_, p_, div_;
  VectorId<Dim> grad_;
};
}  // namespace

IMPSPH_SCHEME(make_scratch_scheme, ScratchEuler)

}  // namespace impsph
"""

TABLE = """
// A scratch output file (tools/add_variants.py): scratch.csv, the step and the time.
template <class Real, int Dim>
class ScratchTable final : public Table, public RunObserver<Real, Dim> {
 public:
  explicit ScratchTable(const TableInputs&) : Table(RunFile::scratch, "step,t") {}
  void start(const RunLoop<Real, Dim>& loop) { on_step(loop, StepReport{}, 0); }
  void on_step(const RunLoop<Real, Dim>& loop, const StepReport&, double) override {
    add_row(fmt::format("{},{:.17g}", loop.clock.step, loop.clock.t));
  }
};
"""


def edit(text, old, new, what):
    if old not in text:
        raise SystemExit(f"add_variants: cannot register the scratch {what}: {old!r} is not where the table says")
    return text.replace(old, new, 1)


def registry_line(pattern, line):
    """An edit that puts line after the first line matching pattern (a registry's X-macro)."""
    def apply(text, what):
        m = re.search(pattern, text, re.M)
        if not m:
            raise SystemExit(f"add_variants: no {pattern!r} to register the scratch {what} in")
        at = text.index("\n", m.end()) + 1
        return text[:at] + line + "\n" + text[at:]
    return apply


def one_file_row(row, path, text, registry, pattern, line):
    """A row that is one new translation unit and one registry line: leaving the line out rebuilds
    one translation unit (part 2)."""
    return {"row": row, "new": {path: text}, "edits": {registry: registry_line(pattern, line)}, "cheap": True}


# Each row: the table's "to add" text, new files (path: text), edits of existing files (path: fn),
# and whether leaving its registration out is one translation unit's rebuild (checked in part 2).
ROWS = {
    "eos": {
        "row": "an equation of state",
        "new": {SRC + "model/eos/scratch.hpp": EOS_HEADER},
        "edits": {SRC + "model/eos.hpp": lambda t, w: edit(
            edit(t, '#include "model/eos/tait.hpp"\n', '#include "model/eos/tait.hpp"\n#include "model/eos/scratch.hpp"\n', w),
            "#define IMPSPH_EACH_EOS(X) X(LinearEos) X(TaitEos)", "#define IMPSPH_EACH_EOS(X) X(LinearEos) X(TaitEos) X(ScratchEos)", w)},
        "cheap": False,
    },
    "scene": one_file_row("a scene", SRC + "scenes/scratch.cpp", SCENE, SRC + "scenes/registry.cpp",
                          r"^#define IMPSPH_EACH_SCENE\(X\)",
                          '  X(scratch_scene, "scratch", "a scratch scene (tools/add_variants.py)", ()) \\'),
    "solver": one_file_row("a fixed-point solver", SRC + "solvers/scratch.cpp", SOLVER, SRC + "solvers/registry.cpp",
                           r"^#define IMPSPH_EACH_SOLVER\(X\)",
                           '  X("scratch-solver", make_scratch_solver, "Picard (tools/add_variants.py)") \\'),
    "scheme": one_file_row("a scheme", SRC + "integrators/scratch.cpp", SCHEME, SRC + "integrators/registry.cpp",
                           r"^#define IMPSPH_EACH_SCHEME\(X\)",
                           '  X("scratch-scheme", false, make_scratch_scheme, "symplectic Euler (tools/add_variants.py)") \\'),
    "output": {
        "row": "an output file",
        "new": {},
        "edits": {
            SRC + "io/writers.hpp": lambda t, w: edit(
                edit(t, "// The run's tables, the one list of them", TABLE.lstrip("\n") + "\n// The run's tables, the one list of them", w),
                "ErrorTable<Real, Dim>>;", "ErrorTable<Real, Dim>, ScratchTable<Real, Dim>>;", w),
            SRC + "io/output.hpp": registry_line(r"^#define IMPSPH_EACH_RUN_FILE\(X\)", '  X(scratch, "scratch.csv") \\'),
        },
        "cheap": False,
    },
}


def table_rows(architecture_md):
    """{first cell: the row's text} of the "To add ..." table."""
    part = architecture_md.split("## To add", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for line in part.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and len(cells) >= 3 and not set(cells[0]) <= set("-"):
            rows[cells[0]] = line
    return rows


def as_named(path, new):
    """The path as the table names it: under driver/src/, a new file's scratch name as NAME."""
    rel = path[len(SRC):] if path.startswith(SRC) else path
    return rel.replace("scratch", "NAME") if new else rel


def unnamed_files(rows_text, rows):
    """(row, path) of every file a row touches that the table's row does not name."""
    missing = []
    for key in rows:
        r = ROWS[key]
        text = next((t for first, t in rows_text.items() if first.startswith(r["row"])), None)
        if text is None:
            missing.append((key, f"no row '{r['row']}'"))
            continue
        for path in r["new"]:
            if f"`{as_named(path, True)}`" not in text:
                missing.append((key, as_named(path, True)))
        for path in r["edits"]:
            if f"`{as_named(path, False)}`" not in text:
                missing.append((key, as_named(path, False)))
    return missing


def put(path, text):
    """Writes text to path unless it holds it already (so that make rebuilds only what changed)."""
    if os.path.exists(path):
        with open(path, "rb") as f:
            if f.read() == text:
                return
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "wb") as f:
        f.write(text)


def copy_tree(dest):
    files = subprocess.run(["git", "-C", ROOT, "ls-files", "-co", "--exclude-standard", "-z"], check=True,
                           capture_output=True).stdout.decode().split("\0")
    for rel in files:
        if rel and os.path.isfile(os.path.join(ROOT, rel)):
            restore(dest, [rel])


def apply_rows(src, keys, omit=()):
    """Writes the rows' files and registrations into src (the registrations of omit left out)."""
    for key in keys:
        r = ROWS[key]
        for path, text in r["new"].items():
            put(os.path.join(src, path), text.encode())
        if key in omit:
            continue
        for path, fn in r["edits"].items():
            with open(os.path.join(ROOT, path)) as f:
                text = f.read()
            put(os.path.join(src, path), fn(text, key).encode())


def restore(src, paths):
    """src's copies of paths as the repository has them."""
    for path in paths:
        with open(os.path.join(ROOT, path), "rb") as f:
            put(os.path.join(src, path), f.read())


def build(src, jobs):
    b = os.path.join(src, "build")
    env = dict(os.environ)
    args = ["cmake", "-S", src, "-B", b, "-DCMAKE_BUILD_TYPE=Release", "-DIMPSPH_BUILD_TESTS=OFF",
            "-DIMPSPH_BUILD_BENCHMARKS=OFF"]
    if shutil.which("ccache"):
        args.append("-DCMAKE_CXX_COMPILER_LAUNCHER=ccache")
        env.setdefault("CCACHE_BASEDIR", ROOT)  # the same relative paths as the tree's own build
    for cmd in (args, ["cmake", "--build", b, "-j", str(jobs), "--target", "impsph"]):
        res = subprocess.run(cmd, env=env, capture_output=True, text=True)
        if res.returncode != 0:
            return None, (res.stdout + res.stderr)[-4000:]
    return os.path.join(b, "driver", "impsph"), ""


def run_checks(exe, out, keys):
    """What fails when the scratch variants of keys are run (empty: nothing)."""
    failures = []
    env = dict(os.environ, OMP_NUM_THREADS="1")
    helptext = subprocess.run([exe, "run", "--help"], capture_output=True, text=True, env=env).stdout
    names = {"eos": "scratch-eos", "scene": "scratch", "solver": "scratch-solver", "scheme": "scratch-scheme"}
    for key in keys:
        if key in names and not re.search(r"[{|]" + re.escape(names[key]) + r"[|}]", helptext):
            failures.append(f"{key}: '{names[key]}' is not among the choices of `impsph run --help`")
    shutil.rmtree(out, ignore_errors=True)
    cmd = [exe, "run", names["scene"] if "scene" in keys else "normal-impact", "--nx", "10", "--steps", "3",
           "--cfl", "0.5", "--out", out, "--quiet"]
    if "eos" in keys:
        cmd += ["--eos", names["eos"]]
    if "solver" in keys:
        cmd += ["--solver", names["solver"], "--tol", "1e-4"]
    res = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if res.returncode != 0:
        failures.append(f"`{' '.join(cmd[1:])}` exited {res.returncode}: {res.stderr.strip()[-600:]}")
        return failures
    with open(os.path.join(out, "summary.json")) as f:
        summary = json.load(f)
    params = json.dumps(summary.get("params", {}))
    for key in ("eos", "solver", "scene"):
        if key in keys and f'"{names[key]}"' not in params:
            failures.append(f"{key}: '{names[key]}' is not in summary.json's params")
    if "scheme" in keys:
        res = subprocess.run([exe, "run", "normal-impact", "--nx", "10", "--steps", "3", "--scheme", names["scheme"],
                              "--cfl", "0.2", "--out", out, "--overwrite", "--quiet"], capture_output=True, text=True, env=env)
        if res.returncode != 0:
            failures.append(f"scheme: the run with --scheme {names['scheme']} exited {res.returncode}: "
                            f"{res.stderr.strip()[-600:]}")
        else:
            with open(os.path.join(out, "summary.json")) as f:
                summary = json.load(f)
            if summary.get("scheme") != names["scheme"] or summary.get("steps") != 3:
                failures.append(f"scheme: summary.json says scheme {summary.get('scheme')}, {summary.get('steps')} steps")
    if "output" in keys:
        path = os.path.join(out, "scratch.csv")
        rows = open(path).read().splitlines() if os.path.exists(path) else []
        if rows[:1] != ["step,t"] or len(rows) != 1 + 4:
            failures.append(f"output: scratch.csv holds {len(rows)} lines, not its header and steps 0 to 3")
    return failures


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--work", default=os.path.join(ROOT, "build", "add_variants"), help="where to copy and build")
    p.add_argument("--omit", action="append", default=[], choices=sorted(ROWS), help="leave this row's registration out")
    p.add_argument("--jobs", type=int, default=2)
    a = p.parse_args()
    keys = list(ROWS)
    with open(os.path.join(ROOT, "docs", "architecture.md")) as f:
        missing = unnamed_files(table_rows(f.read()), keys)
    for key, path in missing:
        print(f"{key}: {path}" if path.startswith("no row") else
              f"{key}: the table's row does not name {path}, which adding one touches")
    if missing:
        return 1
    src = os.path.join(os.path.abspath(a.work), "src")
    copy_tree(src)  # into the copy of an earlier run, if any: make and ccache rebuild only what changed
    apply_rows(src, keys, a.omit)
    exe, log = build(src, a.jobs)
    out = os.path.join(os.path.abspath(a.work), "out")
    failures = [f"the build with every scratch variant failed:\n{log}"] if exe is None else run_checks(exe, out, keys)
    for f in failures:
        print(f)
    if failures:
        return 1
    print(f"every row holds: {', '.join(ROWS[k]['row'] for k in keys)}")
    if a.omit:
        return 0
    # Part 2: without one registration line the run must fail (the check can see it).
    for key in [k for k in keys if ROWS[k]["cheap"]]:
        restore(src, ROWS[key]["edits"])
        exe, log = build(src, a.jobs)
        found = [f"{key}: the build failed"] if exe is None else run_checks(exe, out, [key])
        apply_rows(src, [key])
        if not found:
            print(f"{key}: without its registration line the scratch {key} still ran: the check does not see it")
            return 1
        print(f"{key}: without its registration line: {found[0][:160]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

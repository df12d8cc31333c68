"""Accuracy against cost on a scene (the 2D normal impact by default), for every scheme over CFL, tolerance and iteration caps.

Accuracy of a run:
  energy_error  max over the run of |E - E0| / E0, E the state energy (energy.csv),
  velocity_l2   ||u - u_ref|| / ||u_ref||,
  density_l2    ||rho - rho_ref|| / ||rho_ref - rho0||,
both at t c0 = t_end. A scene with an exact solution (it writes error.csv: acoustic-wave,
taylor-green) is measured against it (the last row of error.csv). Otherwise (the normal impact)
against a reference run at a much smaller time step (rk4), particle by particle (Lagrangian:
particle id against particle id; the positions differ between runs).
Cost: rate-operator sweeps and wall time (summary.json), also per unit t c0.
"""
import math
import os
import re

import numpy as np

from . import batch, figures, runs

CSV_HEADER = ["scheme", "solver", "cfl", "tol", "max_iters", "status", "steps", "sweeps", "wall_s", "energy_error",
              "velocity_l2", "density_l2", "series", "alpha", "unconverged_steps", "sweeps_per_t_c0", "wall_per_t_c0",
              "cfl_mean", "dt_control", "positions"]
REFERENCE = "reference"
ONLY_LAST_SNAPSHOT = 1 << 30  # --vtk-every: snapshots at step 0 and at the last step only
RHO0 = 1.0
CAP_SERIES_TOL = 1e-20  # below rounding: in the cap sweep the cap ends every step

COLOURS = {batch.Line("imp-geometric", "relax"): "tab:blue", batch.Line("imp-arithmetic", "relax"): "tab:red",
           batch.ANDERSON: "tab:cyan", batch.START_POSITIONS: "tab:brown", batch.ANDERSON_START: "tab:olive", batch.Line("symplectic"): "tab:green",
           batch.Line("heun"): "tab:orange", batch.Line("rk4"): "tab:purple",
           batch.DEFAULTS: "tab:pink", batch.defaults_line("imp-arithmetic"): "tab:gray",
           batch.defaults_line("imp-geometric", "start"): "gold", batch.defaults_line("rk4"): "darkgreen"}
LINESTYLES = {batch.Line("imp-arithmetic", "relax"): "--", batch.Line("heun"): "--"}
SERIES_MARKERS = {"cfl": ("o", "CFL sweep"), "tol": ("s", "tolerance sweep"), "iters": ("^", "iteration-cap sweep")}
LEGEND_COLUMNS = 3
COST_LABELS = {"sweeps": "cost: rate-operator sweeps", "wall_s": "cost: wall time [s] (one thread per run)"}


def plan(lines, cfls, tols, tol_cfls, caps, cap_cfl, reference_cfl, cfl_tol=1e-8, exact=False):
    """The runs: the rk4 reference, every line at every CFL, and for the IMP lines the tolerance and cap sweeps.

    CFL sweep: tolerance cfl_tol, the relaxation rule's alpha and cap (batch.relaxation).
    Tolerance sweep at each of tol_cfls: ten times the rule's cap, so the tolerance ends the steps.
    Cap sweep at cap_cfl: a tolerance no cap reaches, so the cap ends the steps.
    """
    specs = [] if exact else [batch.Run(name=REFERENCE, line=batch.Line("rk4"), cfl=reference_cfl, series=REFERENCE)]
    for line in lines:
        if not line.solver:
            specs += [batch.Run(name=batch.run_name(line, c), line=line, cfl=c) for c in cfls]
            continue
        specs += [batch.imp_run(batch.run_name(line, c, cfl_tol), line, c, cfl_tol) for c in cfls]
        adaptive = line.dt_control == "adaptive"  # the driver's cap; a cap that ends every step would reject it
        for c in tol_cfls:
            cap = None if adaptive else 10 * batch.relaxation(c)[1]
            specs += [batch.imp_run(batch.run_name(line, c, t, cap), line, c, t, cap, series="tol") for t in tols]
        if not adaptive:
            specs += [batch.imp_run(batch.run_name(line, cap_cfl, CAP_SERIES_TOL, n), line, cap_cfl, CAP_SERIES_TOL,
                                    n, series="iters") for n in caps]
    return specs


def read_vtp(path):
    """The appended-raw arrays of an impsph .vtp (header_type UInt64) by name, as numpy arrays."""
    with open(path, "rb") as f:
        data = f.read()
    marker = data.index(b'<AppendedData encoding="raw">')
    start = data.index(b"_", marker) + 1
    header = data[:marker].decode()
    if 'header_type="UInt64"' not in header:
        raise ValueError(f"{path}: expected header_type UInt64")
    order = "<" if 'byte_order="LittleEndian"' in header else ">"
    types = {"Float32": "f4", "Float64": "f8", "UInt32": "u4", "Int64": "i8", "UInt64": "u8"}
    arrays = {}
    for tag in re.findall(r"<DataArray ([^>]*)/>", header):
        a = dict(re.findall(r'(\w+)="([^"]*)"', tag))
        offset = start + int(a["offset"])
        nbytes = int(np.frombuffer(data, order + "u8", 1, offset)[0])
        dtype = np.dtype(order + types[a["type"]])
        values = np.frombuffer(data, dtype, nbytes // dtype.itemsize, offset + 8)
        comps = int(a.get("NumberOfComponents", 1))
        arrays[a["Name"]] = values.reshape(-1, comps) if comps > 1 else values
    return arrays


def final_fields(result, t_end):
    """Velocity and density by particle id at t c0 = t_end, or None when the run did not get there."""
    s = result.summary
    if not runs.finished(s) or not math.isclose(s["t_c0"], t_end, rel_tol=1e-9):
        return None
    with open(os.path.join(result.directory, "particles.pvd")) as f:
        last = re.findall(r'file="([^"]+)"', f.read())[-1]
    if last != f"vtk/particles_{s['steps']:06d}.vtp":
        return None
    a = read_vtp(os.path.join(result.directory, last))
    order = np.argsort(a["id"], kind="stable")
    return {"velocity": a["velocity"][order].astype(float), "density": a["density"][order].astype(float)}


def energy_error(result):
    return runs.max_state_drift(result.directory)


def field_errors(fields, ref):
    """Relative L2 errors (velocity, density) of one run's fields against the reference's, id by id."""
    if fields is None:
        return math.nan, math.nan
    du = np.linalg.norm(fields["velocity"] - ref["velocity"]) / np.linalg.norm(ref["velocity"])
    drho = np.linalg.norm(fields["density"] - ref["density"]) / np.linalg.norm(ref["density"] - RHO0)
    return float(du), float(drho)


def exact_errors(result, t_end):
    """(velocity, density) relative L2 errors against the scene's exact solution at t c0 = t_end (error.csv)."""
    s = result.summary
    if not runs.finished(s) or not math.isclose(s["t_c0"], t_end, rel_tol=1e-9):
        return math.nan, math.nan
    e = runs.read_csv(os.path.join(result.directory, "error.csv"))
    return e["u_l2"][-1], e["rho_l2"][-1]


def measure(results, t_end, exact=False):
    """One row (dict with CSV_HEADER keys) per non-reference run."""
    ref = None
    if not exact:
        ref_result = next(r for r in results if r.run.name == REFERENCE)
        ref = final_fields(ref_result, t_end)
        if ref is None:
            raise RuntimeError(f"the reference run did not reach t c0 = {t_end}: {ref_result.summary['message']}")
    rows = []
    for r in results:
        if r.run.name == REFERENCE:
            continue
        s = r.summary
        vel, rho = exact_errors(r, t_end) if exact else field_errors(final_fields(r, t_end), ref)
        rows.append({"line": r.run.line, "positions": r.run.line.positions, "scheme": r.run.line.scheme, "solver": r.run.line.solver, "cfl": r.run.cfl,
                     "tol": r.run.tol, "max_iters": r.run.max_iters, "status": s["status"], "steps": s["steps"],
                     "sweeps": s["sweeps"], "wall_s": s["wall_s"], "energy_error": energy_error(r),
                     "velocity_l2": vel, "density_l2": rho, "series": r.run.series, "alpha": r.run.alpha,
                     "unconverged_steps": s["unconverged_steps"], "sweeps_per_t_c0": s["sweeps"] / t_end,
                     "wall_per_t_c0": s["wall_s"] / t_end, "cfl_mean": s.get("cfl_mean", r.run.cfl),
                     "dt_control": r.run.line.dt_control})
    return rows


def pareto_front(points):
    """The (cost, error) points no cheaper point beats, by increasing cost."""
    front, best = [], math.inf
    for cost, err in sorted(points):
        if err < best:
            front.append((cost, err))
            best = err
    return front


def _usable(row, metric):
    return runs.finished(row) and math.isfinite(row[metric]) and row[metric] > 0


def _panel(ax, rows, lines, metric, cost):
    for line in lines:
        mine = [r for r in rows if r["line"] == line]
        good = [r for r in mine if _usable(r, metric)]
        diverged = sum(not runs.finished(r) for r in mine)
        colour = COLOURS.get(line, "black")
        for series, (marker, _) in SERIES_MARKERS.items():
            pts = [(r[cost], r[metric]) for r in good if r["series"] == series]
            if pts:
                ax.scatter(*zip(*pts), marker=marker, s=22, facecolors="none", edgecolors=colour, linewidths=1.0)
        front = pareto_front([(r[cost], r[metric]) for r in good])
        name = line.label + (f" ({diverged} diverged)" if diverged else "")
        style = dict(color=colour, lw=1.4, ls=LINESTYLES.get(line, "-"), label=name, zorder=3 if line.solver else 2)
        ax.plot(*(zip(*front) if front else ([], [])), **style)
        for r in good:
            if r["series"] == "cfl" and (r[cost], r[metric]) in front:
                ax.annotate(f"{r['cfl']:g}", (r[cost], r[metric]), textcoords="offset points", xytext=(3, 3),
                            fontsize=6, color=colour)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)


def _series_legend(ax):
    return [ax.scatter([], [], marker=m, facecolors="none", edgecolors="grey", label=text)
            for m, text in SERIES_MARKERS.values()]


def plot(rows, lines, out, plt, nx, t_end, scene="normal-impact", mach=batch.MACH, exact=False):
    """accuracy_energy.png (energy error) and accuracy_fields.png (velocity, density L2) against cost."""
    charts = [("accuracy_energy.png", [("energy_error", "max |E - E0| / E0 (state energy)")],
               f"Energy error against cost, 2D {scene}, nx = {nx}, Ma {mach:g}, to t c0 = {t_end:g}"),
              ("accuracy_fields.png", [("velocity_l2", "velocity: relative L2 error"),
                                       ("density_l2", "density: relative L2 error")],
               f"Field errors at t c0 = {t_end:g} against cost, " +
               ("against the exact solution" if exact else "particle by particle against the rk4 reference") +
               f", 2D {scene}, nx = {nx}, Ma {mach:g}")]
    files = []
    for name, metrics, title in charts:
        fig, axes = plt.subplots(len(metrics), 2, figsize=(11, 4.3 * len(metrics) + 0.6), squeeze=False)
        for i, (metric, ylabel) in enumerate(metrics):
            for j, cost in enumerate(("sweeps", "wall_s")):
                ax = axes[i][j]
                _panel(ax, rows, lines, metric, cost)
                ax.set_xlabel(COST_LABELS[cost])
                ax.set_ylabel(ylabel)
        handles, labels = axes[0][0].get_legend_handles_labels()
        series = _series_legend(axes[0][0])
        fig.legend(handles + series, labels + [h.get_label() for h in series], loc="lower center",
                   ncol=LEGEND_COLUMNS, fontsize=8, frameon=False)
        fig.suptitle(title + "\nlines: Pareto front of each scheme; markers: every run that reached the end; "
                     "numbers: CFL of the front's CFL-sweep runs", fontsize=10)
        rows_of_legend = math.ceil((len(handles) + len(series)) / LEGEND_COLUMNS)
        files.append(figures.save(plt, fig, out, name, rect=(0, 0.035 * rows_of_legend / len(metrics) + 0.01, 1, 1)))
    return files


TARGETS = [("energy_error", 1e-3), ("energy_error", 1e-6), ("velocity_l2", 1e-1), ("velocity_l2", 1e-2),
           ("density_l2", 1e-1), ("density_l2", 1e-2)]


def cheapest(rows, line, metric, target):
    """The run of this line with the fewest sweeps whose metric is at most target, or None."""
    fits = [r for r in rows if r["line"] == line and _usable(r, metric) and r[metric] <= target]
    return min(fits, key=lambda r: r["sweeps"], default=None)


def _describe(r):
    text = f"{r['sweeps']} (CFL {r['cfl']:g}"
    if r["solver"]:
        text += f", tol {r['tol']:g}, cap {r['max_iters'] or 'default'}"
    return text + ")"


def report(rows, lines, header):
    """Markdown: the method, and the sweeps each line needs to reach each error target (its Pareto front)."""
    out = [header, "", __doc__.strip(), "", batch.RELAXATION_RULE, "",
           "Wall times are measured with one thread per run, other runs (and whatever else runs on the machine) "
           "in parallel: sweeps are the robust cost measure.", "",
           "Cheapest run reaching each error target, in sweeps (run settings), '-' when none does:", "",
           "| line | " + " | ".join(f"{m} <= {t:g}" for m, t in TARGETS) + " |",
           "|---" * (len(TARGETS) + 1) + "|"]
    for line in lines:
        cells = [cheapest(rows, line, metric, target) for metric, target in TARGETS]
        out.append(f"| {line.label} | " + " | ".join(_describe(c) if c else "-" for c in cells) + " |")
    diverged = [f"{r['line'].label} CFL {r['cfl']:g}" for r in rows if not runs.finished(r)]
    if diverged:
        out += ["", "Diverged (listed in accuracy.csv, left out of the charts): " + ", ".join(diverged) + "."]
    return "\n".join(out) + "\n"


WHEN_TARGETS = [("velocity_l2", 1e-2, "velocity error <= 1 %"), ("energy_error", 1e-6, "state-energy error <= 1e-6")]
ERRORS = ("velocity_l2", "density_l2", "energy_error")
# The errors a run chosen for a target must also keep: a field target keeps the other field (the state
# energy is a conservation property no explicit scheme has; it is shown, not required); the energy
# target keeps both fields, so a conserving run that is far off the flow is not chosen.
OTHER_ERRORS = {"velocity_l2": ("density_l2",), "energy_error": ("velocity_l2", "density_l2")}
CANCEL = 0.9        # exact scenes: an error below CANCEL x the time-converged one is error cancellation
OTHER_FACTOR = 3.0  # a chosen run's other errors: at most this times the best at about its cost
RIVAL_COST = 2.0    # "about its cost": at most this times its sweeps


def _run_text(r):
    text = f"{r['line'].label} at CFL {r['cfl']:g}"
    if r["dt_control"] == "adaptive" and r["cfl_mean"] < r["cfl"] * (1 - 1e-9):
        text += f" (mean {r['cfl_mean']:.2g})"
    if r["solver"]:
        text += f", tol {r['tol']:g}"
    return text


def floors(rows):
    """{metric: the time-converged error}: the field errors of the finished rk4 run at the smallest CFL
    (against an exact solution that error is the scene's spatial floor)."""
    rk4 = [r for r in rows if r["scheme"] == "rk4" and r["dt_control"] == "fixed" and runs.finished(r)]
    if not rk4:
        return {}
    finest = min(rk4, key=lambda r: r["cfl"])
    return {m: finest[m] for m in ("velocity_l2", "density_l2")}


def rivals(rows, r, cost):
    """The runs at about r's cost: those at up to RIVAL_COST times it, and the next dearer run (so that
    the cheapest run of all is still compared with something)."""
    near = [q for q in rows if q[cost] <= RIVAL_COST * r[cost]]
    dearer = [q for q in rows if q[cost] > RIVAL_COST * r[cost]]
    return near + ([min(dearer, key=lambda q: q[cost])] if dearer else [])


def fair_candidates(rows, metric, target, floor):
    """The runs that reach target in metric, are below CANCEL x the floor in no field error, and whose
    other errors (OTHER_ERRORS) are within OTHER_FACTOR of the best any such run reaches at about its
    cost; by sweeps."""
    def cancelled(r):  # below the floor in any field error
        return any(r[m] < CANCEL * f for m, f in floor.items())

    usable = [r for r in rows if all(_usable(r, m) or m == "energy_error" and runs.finished(r) for m in ERRORS)
              and not cancelled(r)]

    meets = [r for r in usable if r[metric] <= target]  # equal accuracy: the runs that reach the target

    def fair(r):
        near = rivals(meets, r, "sweeps")
        return all(r[m] <= OTHER_FACTOR * min(q[m] for q in near) for m in OTHER_ERRORS[metric])

    return sorted((r for r in meets if fair(r)), key=lambda r: r["sweeps"])


def _errors_text(r):
    return f"velocity {r['velocity_l2']:.2g}, density {r['density_l2']:.2g}, energy {r['energy_error']:.1g}"


def which_scheme_when(studies, exact_scenes=("acoustic-wave", "taylor-green")):
    """Markdown: for each (scene, Mach, rows) and target, the cheapest fair run (fair_candidates: sweeps
    per t c0) with all its errors, and the cheapest fair run of the next best scheme."""
    out = ["| scene | Ma | target | floor | cheapest fair run | its errors | sweeps / t c0 | next best scheme | "
           "cost ratio |", "|---|---|---|---|---|---|---|---|---|"]
    for scene, mach, rows in studies:
        floor = floors(rows) if scene in exact_scenes else {}
        for metric, target, text in WHEN_TARGETS:
            f = floor.get(metric)
            floor_text = f"{f:.3g}" if f is not None else "-"
            per_scheme = {}
            for c in fair_candidates(rows, metric, target, floor):
                per_scheme.setdefault(c["scheme"], c)
            best = sorted(per_scheme.values(), key=lambda r: r["sweeps"])
            if not best:
                why = f" (the floor is {f / target:.2g} x the target)" if f is not None and f > target else ""
                out.append(f"| {scene} | {mach:g} | {text} | {floor_text} | none of the runs{why} | | | | |")
                continue
            b = best[0]
            nxt = f"{_run_text(best[1])}: {best[1]['sweeps_per_t_c0']:.0f}" if len(best) > 1 else "no other scheme"
            ratio = f"{best[1]['sweeps'] / b['sweeps']:.1f}x" if len(best) > 1 else "-"
            out.append(f"| {scene} | {mach:g} | {text} | {floor_text} | {_run_text(b)} | {_errors_text(b)} | "
                       f"{b['sweeps_per_t_c0']:.0f} | {nxt} | {ratio} |")
    return "\n".join(out) + "\n"


def read_rows(path):
    """accuracy.csv's rows as measure() returns them (numbers as numbers, the line rebuilt)."""
    import csv
    out = []
    with open(path) as f:
        for r in csv.DictReader(f):
            row = dict(r)
            for k in ("cfl", "tol", "sweeps", "wall_s", "energy_error", "velocity_l2", "density_l2", "alpha",
                      "sweeps_per_t_c0", "wall_per_t_c0", "cfl_mean"):
                row[k] = float(row[k]) if row[k] not in ("", None) else (None if k in ("tol", "alpha") else math.nan)
            for k in ("steps", "unconverged_steps"):
                row[k] = int(row[k])
            row["max_iters"] = int(row["max_iters"]) if row["max_iters"] else None
            row["line"] = batch.Line(row["scheme"], row["solver"], row["positions"] or "mid", row["dt_control"])
            out.append(row)
    return out

"""Where the IMP pays, measured fairly: time schemes compared at equal accuracy, in wall time, on the
Taylor-Green vortex (exact solution), at Ma 0.1, 0.01 and 0.001, inside the window where the
pressure-only vortex still holds and at resolutions whose spatial error floor sits below the target.

The window. The pressure-only vortex breaks down (for every time scheme alike): its window ends
at the last time a time-converged run (rk4 at CFL WINDOW_CFL, nx WINDOW_NX) keeps the velocity
error within WINDOW_ERROR. Every other run of that Mach number ends at WINDOW_FRACTION of it,
where the vortex still holds and the floor sits below the targets.

The floor. At each nx the time-converged velocity error at the window's end (rk4 at CFL
FLOOR_CFL): no time scheme can do better on that lattice. A run whose error is below CANCEL x the
floor got there by error cancellation (a phase error of the time scheme offsetting the lattice's);
it is marked and never chosen.

Which scheme when. For a velocity-error target T: the smallest nx whose floor is at most T /
TARGET_OVER_FLOOR; at that nx the run of least wall time that reaches T, is not marked, and whose
density error is at most OTHER_FACTOR times the least density error of the runs there that also
reach T at about its cost (wall time at most twice its own, and the next dearer run:
accuracy.rivals). Every run is one
thread, one run at a time (a quiet core), to its end: no scaled points.
"""
import math
import os
import platform

from . import accuracy, figures, runs

SCENE = "taylor-green"
MACHS = (0.1, 0.01, 0.001)
NXS = (64, 128, 256)
WINDOW_NX, WINDOW_CFL, WINDOW_ERROR, WINDOW_T_FLOW = 128, 1.0, 0.01, 0.2
WINDOW_FRACTION = 0.5
FLOOR_CFL = 1.0                    # rk4's time error there is 1e-5 of the floor (CFL 1 against 2.5: docs/precond.csv)
RK4_CFLS = (2.0, 2.5, 2.8)         # 2.5 is rk4's largest stable CFL here (2.8 diverges: docs/precond.csv)
ANDERSON_CFLS = (2.5, 5.0)         # the unpreconditioned IMP (and at the preconditioned one's CFLs)
SCHUR_FLOW_CFLS = (0.05, 0.1, 0.25, 0.5)  # the preconditioned IMP at these flow CFLs (CFL Ma), from CFL 5 up
SCHUR_CFL_MIN = 5.0                # below it the preconditioned step costs more than it saves
TOLS = (1e-4, 1e-6, 1e-10)         # beside the 1e-8 of every other IMP run
TOL = 1e-8
TARGETS = (0.003, 0.01, 0.03)
TARGET_OVER_FLOOR = 3.0
EVERY_NX_TARGET = 0.01
CANCEL = 0.9
OTHER_FACTOR = 3.0

CSV_HEADER = ["mach", "nx", "t_flow", "t_c0", "line", "cfl", "tol", "status", "steps", "sweeps",
              "preconditioner_applies", "wall_s", "velocity_error", "density_error", "energy_error", "floor",
              "below_floor"]
WINDOW_HEADER = ["mach", "nx", "cfl", "window_t_flow", "velocity_error_at_window", "velocity_error_after",
                 "study_t_flow"]
LINES = {  # line -> driver arguments (beside --cfl, --tol)
    "rk4": ["--scheme", "rk4", "--dt-control", "fixed"],
    "imp anderson": ["--scheme", "imp-geometric", "--solver", "anderson", "--dt-control", "fixed"],
    "imp schur (positions mid)": ["--scheme", "imp-geometric", "--solver", "newton", "--preconditioner", "schur",
                                  "--dt-control", "fixed"],
    "imp schur (positions start)": ["--scheme", "imp-geometric", "--solver", "newton", "--preconditioner", "schur",
                                    "--positions", "start", "--dt-control", "fixed"],
    "imp defaults": ["--scheme", "imp-geometric"],  # what a user who sets the CFL only gets
}
COLOURS = {"rk4": "tab:purple", "imp anderson": "tab:cyan", "imp schur (positions mid)": "tab:blue",
           "imp schur (positions start)": "tab:brown", "imp defaults": "tab:pink"}


REUSE = False  # study.py fair --reuse: read a run that has its summary.json instead of running it again


def _run(binary, out, name, args, log):
    d = os.path.join(out, "runs", name)
    summary = runs.read_summary(d) if REUSE else None
    if summary is not None:
        return d, summary
    code, summary = runs.run(binary, d, [*args, "--threads", 1], scene=SCENE)
    log(f"{name}: {summary['status'] if summary else code}, {summary['wall_s'] if summary else 0:.1f} s")
    return d, summary


def _round_down(x):
    """x to two significant digits, rounded down."""
    scale = 10 ** math.floor(math.log10(x)) / 10
    return float(f"{math.floor(x / scale + 1e-9) * scale:.2g}")


def window(binary, out, mach, log=print):
    """(the study's end in t U / L, row of windows.csv): the window ends at the last error.csv time
    within WINDOW_ERROR; the study ends at WINDOW_FRACTION of it."""
    name = f"window_ma{mach:g}"
    d, s = _run(binary, out, name, [*LINES["rk4"], "--nx", WINDOW_NX, "--mach", mach, "--cfl", WINDOW_CFL,
                                    "--t-end", WINDOW_T_FLOW / mach], log)
    e = runs.read_csv(os.path.join(d, "error.csv"))
    last = next((k - 1 for k, u in enumerate(e["u_l2"]) if u > WINDOW_ERROR), len(e["u_l2"]) - 1)
    end = _round_down(e["t_c0"][last] * mach)
    study = _round_down(WINDOW_FRACTION * end)
    after = e["u_l2"][last + 1] if last + 1 < len(e["u_l2"]) else math.nan
    return study, [mach, WINDOW_NX, WINDOW_CFL, f"{end:g}", f"{e['u_l2'][last]:.4g}", f"{after:.4g}", f"{study:g}"]


def plan(mach):
    """[(line, cfl, tol)] of one Mach number at one nx (the floor run first)."""
    specs = [("rk4", FLOOR_CFL, None)] + [("rk4", c, None) for c in RK4_CFLS]
    schur = [float(f"{f / mach:.6g}") for f in SCHUR_FLOW_CFLS if f / mach >= SCHUR_CFL_MIN * (1 - 1e-9)]
    # Without the preconditioner too, at the same large steps: where its fixed steps stop converging.
    specs += [("imp anderson", c, TOL) for c in sorted(set(ANDERSON_CFLS) | set(schur))]
    for line in ("imp schur (positions mid)", "imp schur (positions start)"):
        specs += [(line, float(c), TOL) for c in schur]
    specs += [("imp schur (positions mid)", float(schur[-1]), t) for t in TOLS]
    specs += [("imp defaults", 10.0, TOL)]
    return specs


def run_name(mach, nx, line, cfl, tol, t_flow):
    tag = line.replace("imp ", "").replace(" (positions ", "-").replace(")", "")
    return f"ma{mach:g}_t{t_flow:g}_nx{nx}_{tag}_cfl{cfl:g}" + (f"_tol{tol:g}" if tol else "")


def measure(d, summary, t_c0):
    """(velocity, density, energy) errors at the window's end, or NaN where the run did not get there."""
    if not runs.finished(summary) or not math.isclose(summary["t_c0"], t_c0, rel_tol=1e-9):
        return math.nan, math.nan, math.nan
    e = runs.read_csv(os.path.join(d, "error.csv"))
    return e["u_l2"][-1], e["rho_l2"][-1], runs.max_state_drift(d)


def run_mach(binary, out, mach, t_flow, nxs=NXS, log=print):
    rows = []
    t_c0 = t_flow / mach
    for nx in nxs:
        floor = math.nan
        for line, cfl, tol in plan(mach):
            args = [*LINES[line], "--nx", nx, "--mach", mach, "--cfl", cfl, "--t-end", t_c0]
            if tol:
                args += ["--tol", tol]
            d, s = _run(binary, out, run_name(mach, nx, line, cfl, tol, t_flow), args, log)
            u, rho, energy = measure(d, s, t_c0)
            if line == "rk4" and cfl == FLOOR_CFL:
                floor = u
            rows.append({"mach": mach, "nx": nx, "t_flow": t_flow, "t_c0": t_c0, "line": line, "cfl": cfl,
                         "tol": tol or "", "status": s["status"], "steps": s["steps"], "sweeps": s["sweeps"],
                         "preconditioner_applies": s.get("preconditioner_applies", 0), "wall_s": s["wall_s"],
                         "velocity_error": u, "density_error": rho, "energy_error": energy, "floor": floor,
                         "below_floor": bool(math.isfinite(u) and u < CANCEL * floor)})
    return rows


def _ok(r):
    return r["status"] == "ok" and math.isfinite(r["velocity_error"])


def choose(rows, mach, target, nx=None):
    """(nx, chosen row, cheapest rk4 row meeting the target) for one Mach and target (rows of fair.csv,
    numbers as floats) at the given nx, or at the coarsest whose floor is low enough (None if none)."""
    if nx is None:
        floors = {r["nx"]: r["floor"] for r in rows if r["mach"] == mach}
        usable = [n for n in sorted(floors) if math.isfinite(floors[n]) and floors[n] <= target / TARGET_OVER_FLOOR]
        if not usable:
            return None
        nx = usable[0]
    here = [r for r in rows if r["mach"] == mach and r["nx"] == nx and _ok(r) and not r["below_floor"]]

    reach = [r for r in here if r["velocity_error"] <= target]  # equal accuracy

    def fair(r):
        near = [q["density_error"] for q in accuracy.rivals(reach, r, "wall_s")]
        return r["density_error"] <= OTHER_FACTOR * min(near)

    meets = sorted((r for r in reach if fair(r)), key=lambda r: r["wall_s"])
    rk4 = [r for r in meets if r["line"] == "rk4"]
    return nx, (meets[0] if meets else None), (rk4[0] if rk4 else None)


def cpu_name():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def _run_text(r):
    tol = f", tol {r['tol']:g}" if r["tol"] != "" else ""
    return (f"{r['line']} at CFL {r['cfl']:g}{tol}: {r['wall_s']:.3g} s, {r['sweeps']:.0f} sweeps; errors: velocity "
            f"{r['velocity_error']:.3g}, density {r['density_error']:.3g}, state energy {r['energy_error']:.2g}")


def report(rows, windows, header):
    """which_scheme.md: the windows, the floors and, per Mach and target, the chosen run beside rk4's."""
    machs = [m for m in MACHS if any(r["mach"] == m for r in rows)]
    nxs = [n for n in NXS if any(r["nx"] == n for r in rows)]
    text = [header, "", __doc__.strip(), "", "## Windows", "",
            "| Ma | window ends at t U/L | velocity error there (rk4, nx 128) | next output | the study ends at |",
            "|---|---|---|---|---|"]
    text += [f"| {w[0]:g} | {w[3]} | {w[4]} | {w[5]} | {w[6]} |" for w in windows]
    text += ["", f"## Floors (rk4 at CFL {FLOOR_CFL:g}, velocity error at the study's end)", "",
             "| Ma | " + " | ".join(f"nx {nx}" for nx in nxs) + " |", "|---|" + "---|" * len(nxs)]
    for mach in machs:
        f = {r["nx"]: r["floor"] for r in rows if r["mach"] == mach}
        text.append(f"| {mach:g} | " + " | ".join(f"{f.get(nx, math.nan):.3g}" for nx in nxs) + " |")
    text += ["", "## Which scheme when", "",
             "| Ma | target | nx | cheapest that meets it | rk4's cheapest | rk4 / chosen wall time |",
             "|---|---|---|---|---|---|"]
    for mach in machs:
        for target in TARGETS:
            got = choose(rows, mach, target)
            if got is None:
                text.append(f"| {mach:g} | {target:g} | none | no nx of {nxs} has its floor below "
                            f"{target / TARGET_OVER_FLOOR:.3g} | | |")
                continue
            nx, best, rk4 = got
            ratio = f"{rk4['wall_s'] / best['wall_s']:.2f}" if best and rk4 else ""
            text.append(f"| {mach:g} | {target:g} | {nx} | {_run_text(best) if best else 'none'} | "
                        f"{_run_text(rk4) if rk4 else 'none'} | {ratio} |")
    text += ["", "## Tolerance", "",
             f"The preconditioned IMP (positions mid) at its largest CFL, fixed-point tolerance {max(TOLS):g} to "
             f"{min(TOLS):g} (and the {TOL:g} of every other run), at every nx: for a target, the cheapest row "
             "that meets it.", "",
             "| Ma | nx | CFL | tol | status | wall s | velocity error | state energy |", "|---|---|---|---|---|---|---|---|"]
    for mach in machs:
        schur = [r for r in rows if r["mach"] == mach and r["line"] == "imp schur (positions mid)"]
        largest = max((r["cfl"] for r in schur), default=None)
        for nx in nxs:
            sweep = sorted((r for r in schur if r["nx"] == nx and r["cfl"] == largest), key=lambda r: -r["tol"])
            text += [f"| {mach:g} | {nx} | {r['cfl']:g} | {r['tol']:g} | {r['status']} | {r['wall_s']:.3g} | "
                     f"{r['velocity_error']:.4g} | {r['energy_error']:.2g} |" for r in sweep]
    text += ["", f"## At every nx (target {EVERY_NX_TARGET:g}, whatever the floor)", "",
             "| Ma | nx | cheapest that meets it | rk4's cheapest | rk4 / chosen wall time |", "|---|---|---|---|---|"]
    for mach in machs:
        for nx in nxs:
            _, best, rk4 = choose(rows, mach, EVERY_NX_TARGET, nx)
            ratio = f"{rk4['wall_s'] / best['wall_s']:.2f}" if best and rk4 else ""
            text.append(f"| {mach:g} | {nx} | {_run_text(best) if best else 'none'} | "
                        f"{_run_text(rk4) if rk4 else 'none'} | {ratio} |")
    marked = [r for r in rows if r["below_floor"]]
    text += ["", f"Runs below {CANCEL:g} x their floor (error cancellation, never chosen): {len(marked)}" +
             ("".join(f"\n- Ma {r['mach']:g}, nx {r['nx']}: {_run_text(r)} (floor {r['floor']:.3g})" for r in marked))]
    return "\n".join(text) + "\n"


ERROR_LABELS = {"velocity_error": "velocity error (vs exact)", "density_error": "density error (vs exact)",
                "energy_error": "state-energy error max |E - E0| / E0"}


def plot(rows, out, plt):
    """pareto_ERROR.png for each error of ERROR_LABELS: wall time against the error, one panel per Mach
    number (columns) and nx (rows), the Pareto front of each line; the paths."""
    return [_plot_error(rows, out, plt, error) for error in ERROR_LABELS]


def _plot_error(rows, out, plt, error):
    machs = [m for m in MACHS if any(r["mach"] == m for r in rows)]
    nxs = [n for n in NXS if any(r["nx"] == n for r in rows)]
    fig, axes = plt.subplots(len(nxs), len(machs), figsize=(5.2 * len(machs), 3.9 * len(nxs)), squeeze=False)
    for i, nx in enumerate(nxs):
        for j, mach in enumerate(machs):
            ax = axes[i][j]
            here = [r for r in rows if r["mach"] == mach and r["nx"] == nx and _ok(r) and r[error] > 0]
            for line, colour in COLOURS.items():
                pts = sorted((r["wall_s"], r[error], r["below_floor"]) for r in here if r["line"] == line)
                if not pts:
                    continue
                ax.loglog([p[0] for p in pts], [p[1] for p in pts], "o", color=colour, ms=4, label=line)
                marked = [p for p in pts if p[2]]
                if marked:
                    ax.loglog([p[0] for p in marked], [p[1] for p in marked], "x", color="black", ms=7)
                ax.loglog(*zip(*accuracy.pareto_front([(w, u) for w, u, _ in pts])), "-", color=colour, lw=1)
            if error == "velocity_error" and here and math.isfinite(here[0]["floor"]):
                ax.axhline(here[0]["floor"], color="0.4", ls=":", lw=1, label=f"floor (rk4, CFL {FLOOR_CFL:g})")
            t_flow = here[0]["t_flow"] if here else math.nan
            ax.set_title(f"Ma {mach:g}, nx {nx}, to t U/L = {t_flow:g}", fontsize=9)
            ax.set_xlabel("wall time [s], one thread, one run at a time")
            ax.set_ylabel(ERROR_LABELS[error])
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=6)
    fig.suptitle(f"Taylor-Green: {ERROR_LABELS[error]} against wall time (line: each line's Pareto front; "
                 f"x: velocity below {CANCEL:g} x the floor); {cpu_name()}", fontsize=10)
    return figures.save(plt, fig, out, f"pareto_{error.replace('_error', '')}.png")


def read(path):
    """fair.csv's rows with numbers as numbers."""
    import csv
    with open(path) as f:
        out = []
        for r in csv.DictReader(f):
            row = dict(r)
            for k in ("mach", "t_flow", "t_c0", "cfl", "sweeps", "preconditioner_applies", "wall_s", "velocity_error",
                      "density_error", "energy_error", "floor"):
                row[k] = float(row[k]) if row[k] != "" else math.nan
            row["nx"], row["steps"] = int(row["nx"]), int(row["steps"])
            row["tol"] = float(row["tol"]) if row["tol"] != "" else ""
            row["below_floor"] = row["below_floor"] == "True"
            out.append(row)
    return out

#!/usr/bin/python3
"""impsph studies: run the driver and chart the results.

  study.py impact    [SCENE] --out DIR [--full] [--preset aquagpusph] [--jobs N] [--reuse]
                     Fig. 1 and Fig. 2 (old vs new IMP, CFL 10)
  study.py accuracy  [SCENE] --out DIR [--full] [--jobs N]   accuracy against cost of every scheme (CFL, tol, caps)
                     [--scenes A,B --machs 0.1,0.01 --t-flow T]  one study per scene and Mach, and which_scheme.md
  study.py stability [SCENE] --out DIR [--full] [--jobs N]   scheme x CFL stability map through t c0 = 3
  study.py cost      --out DIR [--sizes 100:3,316:1]         sweeps and wall per t c0, defaults against relaxation
  study.py dispersion --out DIR [--nx 32]                    acoustic wave: phase speed and amplitude against CFL
  study.py scaling   --out DIR [--sizes 2:100:3,...]         time to solution against particle count
  study.py fair      --out DIR [--machs 0.1,0.01,0.001] [--nxs 64,128,256] [--docs DIR]
                     Taylor-Green at equal accuracy in wall time: windows, floors, which scheme when
  study.py defaults  --out DIR [--candidate NAME=OPTIONS]    the defaults grid (CFL 0.25-20, rules, positions, sizes)

SCENE is any scene of `impsph run --help` (normal-impact unless given, acoustic-wave, taylor-green, ...).

Runs go to DIR/runs/NAME (one driver output directory each), one thread each, N at a time.
The IMP line "imp-geometric + anderson" is added when the impsph binary offers --solver anderson.
"""
import argparse
import os
import shutil
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from impsph_tools import accuracy, batch, cost, defaults, dispersion, fair, impact, runs, scaling, stability  # noqa: E402,E501


def matplotlib_pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def cmd_fair(a):
    os.makedirs(a.out, exist_ok=True)
    fair.REUSE = a.reuse
    windows, rows = [], []
    for mach in a.machs:
        t_flow, w = fair.window(a.impsph, a.out, mach)
        windows.append(w)
        print(f"Ma {mach:g}: window to t U/L = {t_flow:g}")
        rows += fair.run_mach(a.impsph, a.out, mach, t_flow, a.nxs)
    batch.write_rows(os.path.join(a.out, "fair.csv"), fair.CSV_HEADER, rows)
    runs.write_csv(os.path.join(a.out, "windows.csv"), fair.WINDOW_HEADER, windows)
    rows = fair.read(os.path.join(a.out, "fair.csv"))  # what the report cites is what the table holds
    header = (f"# Where the IMP pays: Taylor-Green at equal accuracy\n\n{len(rows)} runs (and {len(windows)} window "
              f"runs), one thread each, one at a time, on {fair.cpu_name()}; {sum(r['wall_s'] for r in rows):.0f} s "
              "of runs in all. Data: fair.csv, windows.csv (`tools/study.py fair`).")
    with open(os.path.join(a.out, "which_scheme.md"), "w") as f:
        f.write(fair.report(rows, windows, header))
    files = [os.path.join(a.out, n) for n in ("fair.csv", "windows.csv", "which_scheme.md")]
    files += fair.plot(rows, a.out, matplotlib_pyplot())
    if a.docs:
        os.makedirs(a.docs, exist_ok=True)
        for f in files:
            shutil.copy(f, os.path.join(a.docs, os.path.basename(f)))
    for f in files:
        print("wrote", f)
    return 0


def alpha_ratio(text):
    value = float(text)
    if not 0 < value <= 1:  # the driver's own bound for --alpha-ratio
        raise argparse.ArgumentTypeError(f"must be in (0, 1] (got {text})")
    return value


def panel_list(text):
    panels = tuple(text.split(","))
    unknown = [p for p in panels if p not in impact.PANELS]
    if unknown:
        raise argparse.ArgumentTypeError(f"unknown panel {', '.join(unknown)} (panels: {', '.join(impact.PANELS)})")
    return panels


def cmd_impact(a):
    os.makedirs(a.out, exist_ok=True)
    preset = impact.PRESETS.get(a.preset, {})
    nx = a.nx or preset.get("nx") or (200 if a.full else 100)
    hdx = a.hdx or preset.get("hdx", 2.0)
    mach = a.mach or preset.get("mach", 0.1)
    alpha_ratio = a.alpha_ratio if a.alpha_ratio is not None else preset.get("alpha_ratio", 1.0)
    panels = a.panels or preset.get("panels", ("converged", "paper"))
    t0 = time.monotonic()
    results = impact.run_impact(a.impsph, a.out, nx=nx, cfl=a.cfl, iters=a.iters, alpha=a.alpha, mach=mach,
                                hdx=hdx, tol=a.tol, panels=panels, t_end=a.t_end, threads=a.threads, scene=a.scene,
                                alpha_ratio=alpha_ratio, jobs=a.jobs, reuse=a.reuse)
    for panel, (caption, per_scheme) in results.items():
        print(f"{panel}: {caption}")
        for scheme, (d, code, s) in per_scheme.items():
            per_t = s["sweeps"] / s["t_c0"] if s["t_c0"] > 0 else float("nan")
            print(f"  {scheme}: status {s['status']}, steps {s['steps']} (cfl mean {s['cfl_mean']:.3g}), "
                  f"state drift {s['drift_state']:+.3e} (max {runs.max_state_drift(d):.3e}), "
                  f"integrated drift {s['drift_int']:+.3e}, worst residual {s['residual_worst']:.2e}, "
                  f"{s['sweeps']} sweeps ({per_t:.0f} per t c0), {s['wall_s']:.1f} s")
    files = impact.plot_impact(results, a.out, matplotlib_pyplot())
    table = os.path.join(a.out, "impact.csv")
    runs.write_csv(table, impact.CSV_HEADER, [[r[k] for k in impact.CSV_HEADER] for r in impact.summary_rows(results)])
    files.append(table)
    lag = impact.lag_rows(results)
    if lag:
        files.append(os.path.join(a.out, "fig1_lag.csv"))
        runs.write_csv(files[-1], impact.LAG_HEADER, lag)
    if a.docs:  # the figures and numbers the README shows
        os.makedirs(a.docs, exist_ok=True)
        for f in files:
            shutil.copy(f, os.path.join(a.docs, os.path.basename(f)))
        if a.preset:  # and, for a preset, every run's tables and summary.json beside the figures
            for panel, (_, per_scheme) in results.items():
                for scheme, (d, _, _) in per_scheme.items():
                    dest = os.path.join(a.docs, panel, scheme)
                    os.makedirs(dest, exist_ok=True)
                    for name in sorted(os.listdir(d)):
                        if name.endswith((".csv", ".json")):
                            shutil.copy(os.path.join(d, name), os.path.join(dest, name))
                            files.append(os.path.join(dest, name))
    for f in files:
        print("wrote", f)
    print(f"wall time {time.monotonic() - t0:.0f} s")
    verdicts = impact.checks(results)
    for text, holds in verdicts:
        print(("holds: " if holds else "FAILS: ") + text)
    if any(code != 0 for _, per in results.values() for _, code, _ in per.values()):
        return 3
    return 0 if all(holds for _, holds in verdicts) else 1


def study_lines(a, start_positions=False):
    new_imp = "imp-geometric" in a.schemes
    anderson = batch.has_anderson(a.impsph)
    return batch.study_lines(a.schemes, new_imp and anderson, new_imp and start_positions,
                             adaptive=a.adaptive and anderson)


def accuracy_one(a, scene, mach, out):
    """One scene at one Mach: runs, accuracy.csv, the charts and accuracy.md under out; the rows."""
    os.makedirs(out, exist_ok=True)
    nx = a.nx or (120 if a.full else 60)
    t_end = a.t_flow / mach if a.t_flow else a.t_end
    exact = scene != runs.SCENE  # the periodic scenes write error.csv against their exact solution
    lines = study_lines(a, a.start_positions)
    t0 = time.monotonic()
    specs = accuracy.plan(lines, a.cfls, a.tols, a.tol_cfls, a.iter_caps, a.cap_cfl, a.reference_cfl, exact=exact)
    results = batch.run_all(a.impsph, os.path.join(out, "runs"), specs, a.jobs, nx, t_end,
                            vtk_every=0 if exact else accuracy.ONLY_LAST_SNAPSHOT, scene=scene, mach=mach)
    rows = accuracy.measure(results, t_end, exact=exact)
    reference = "the exact solution" if exact else f"rk4 at CFL {a.reference_cfl:g}"
    header = (f"# Accuracy against cost: 2D {scene}, nx = {nx}, Ma {mach:g}, to t c0 = {t_end:g}\n\n"
              f"{len(specs)} runs in {time.monotonic() - t0:.0f} s with {a.jobs} job(s). Reference: {reference}.")
    publish(out, "accuracy", accuracy.CSV_HEADER, rows, accuracy.report(rows, lines, header),
            accuracy.plot(rows, lines, out, matplotlib_pyplot(), nx, t_end, scene, mach, exact))
    return rows


def cmd_accuracy(a):
    os.makedirs(a.out, exist_ok=True)
    scenes = a.scenes or [a.scene]
    machs = a.machs or [batch.MACH]
    if len(scenes) == 1 and len(machs) == 1:
        accuracy_one(a, scenes[0], machs[0], a.out)
        return 0
    def rows(scene, mach):
        out = os.path.join(a.out, f"{scene}_ma{mach:g}")
        if a.from_tables:
            return accuracy.read_rows(os.path.join(out, "accuracy.csv"))
        return accuracy_one(a, scene, mach, out)

    studies = [(scene, mach, rows(scene, mach)) for scene in scenes for mach in machs]
    t_text = f"t U / L = {a.t_flow:g} (t c0 = {a.t_flow:g} / Ma)" if a.t_flow else f"t c0 = {a.t_end:g}"
    text = (f"# Which scheme when\n\nFor each scene and Mach number (2D, to {t_text}), the cheapest fair run "
            "(fewest sweeps per unit t c0) that reaches each target, with all its errors, and the cheapest fair run "
            "of the next best scheme with the ratio of their costs. Fair: not below "
            f"{accuracy.CANCEL:g} x the floor (the error of the rk4 run at the smallest CFL, against the exact "
            "solution: the spatial error no time scheme removes; a run below it got there by error "
            f"cancellation), and its other errors (a velocity target: the density; the energy target: both "
            f"fields) within {accuracy.OTHER_FACTOR:g} times the best of any run at up to "
            f"{accuracy.RIVAL_COST:g} times its sweeps or the next dearer one. Velocity errors against the exact solution "
            "(acoustic-wave, taylor-green) or an rk4 reference at a small step (normal-impact, no floor). Cost in "
            "sweeps: the wall time of these runs (one thread each, two at a time, N = 1024) is mostly overhead; "
            "wall time at equal accuracy, one run at a time, is in docs/fair/which_scheme.md. Per study: "
            "SCENE_maMACH/accuracy.md.\n\n" + accuracy.which_scheme_when(studies))
    write_report(os.path.join(a.out, "which_scheme.md"), text)
    return 0


def scene_list(text):
    return [v for v in text.split(",") if v]


def cmd_stability(a):
    os.makedirs(a.out, exist_ok=True)
    nx = a.nx or (100 if a.full else 60)
    lines = study_lines(a, a.start_positions)
    t0 = time.monotonic()
    specs = stability.plan(lines, a.cfls, a.tol)
    results = batch.run_all(a.impsph, os.path.join(a.out, "runs"), specs, a.jobs, nx, a.t_end, scene=a.scene)
    rows = stability.measure(results)
    header = (f"# Stability map: 2D {a.scene}, nx = {nx}, through t c0 = {a.t_end:g}\n\n"
              f"{len(specs)} runs in {time.monotonic() - t0:.0f} s with {a.jobs} job(s).")
    return publish(a.out, "stability", stability.CSV_HEADER, rows, stability.report(rows, header),
                   [stability.plot(rows, a.out, matplotlib_pyplot(), nx, a.t_end, a.scene)])


def cmd_cost(a):
    os.makedirs(a.out, exist_ok=True)
    t0 = time.monotonic()
    rows = cost.run_all(a.impsph, a.out, a.sizes, a.cfl, a.threads)
    header = (f"# Cost per simulated time: 2D normal impact, requested CFL {a.cfl:g}, Ma {batch.MACH:g}, "
              f"mid-point positions\n\n{len(rows)} runs in {time.monotonic() - t0:.0f} s, {a.threads} thread(s) each.")
    return publish(a.out, "cost", cost.CSV_HEADER, rows, cost.report(rows, "impsph", a.cfl, header))


def colon_tuples(text, types, last_default=None):
    """Comma-separated a:b[:c] items as typed tuples; a missing last field is last_default (if any)."""
    out = []
    for item in (v for v in text.split(",") if v):
        fields = item.split(":")
        if last_default is not None and len(fields) == len(types) - 1:
            fields.append(str(last_default))
        if len(fields) != len(types):
            raise argparse.ArgumentTypeError(f"{item!r}: expected {len(types)} fields separated by ':'")
        out.append(tuple(t(v) for t, v in zip(types, fields)))
    return out


def size_list(text):
    """nx:t_end pairs, e.g. 100:3,316:1 (t_end 3 unless given)."""
    return colon_tuples(text, (int, float), 3)


def cmd_dispersion(a):
    os.makedirs(a.out, exist_ok=True)
    t0 = time.monotonic()
    w_h, rows = dispersion.run_all(a.impsph, a.out, a.nx, a.cfls, a.amplitude, a.jobs)
    header = (f"# Dispersion: acoustic wave, 2D, nx = {a.nx}, amplitude {a.amplitude:g}\n\n"
              f"{len(rows) + 1} runs in {time.monotonic() - t0:.0f} s with {a.jobs} job(s).")
    return publish(a.out, "dispersion", dispersion.CSV_HEADER, rows, dispersion.report(rows, header, w_h),
                   [dispersion.plot(rows, a.out, matplotlib_pyplot(), a.nx, w_h)])


def cmd_scaling(a):
    os.makedirs(a.out, exist_ok=True)
    t0 = time.monotonic()
    rows = scaling.run_all(a.impsph, a.out, a.sizes, a.cfl, a.threads)
    header = (f"# Time to solution: normal impact, requested CFL {a.cfl:g}, Ma {batch.MACH:g}\n\n"
              f"{len(rows)} runs one after the other in {time.monotonic() - t0:.0f} s, {a.threads} thread(s) each, "
              f"on {fair.cpu_name()}.")
    return publish(a.out, "time_to_solution", scaling.CSV_HEADER, rows, scaling.report(rows, header),
                   [scaling.plot(rows, a.out, matplotlib_pyplot(), fair.cpu_name())])


def scaling_sizes(text):
    """dim:nx:t_end triples, e.g. 2:100:3,3:46:1 (t_end 3 unless given)."""
    return colon_tuples(text, (int, int, float), 3)


def cmd_defaults(a):
    import concurrent.futures
    os.makedirs(a.out, exist_ok=True)
    t0 = time.monotonic()
    specs = [spec for name, options in a.candidate
             for spec in defaults.plan(name, options.split(), a.cfls, a.grid_sizes)]

    def one(spec):
        name, cell, args = spec
        code, summary = runs.run(a.impsph, os.path.join(a.out, "runs", name), args, check=False)
        return defaults.row(cell, code, summary)

    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, a.jobs)) as pool:
        rows = list(pool.map(one, specs))
    header = (f"# Defaults grid\n\n{len(rows)} runs in {time.monotonic() - t0:.0f} s with {a.jobs} job(s); "
              "candidates: " + "; ".join(f"{n} = `{o or '(no options)'}`" for n, o in a.candidate) + ".")
    publish(a.out, "defaults", defaults.CSV_HEADER, rows, defaults.report(rows, header))
    return 0 if all(r["passes"] for r in rows if r["candidate"] == a.candidate[0][0]) else 1


def candidate(text):
    name, _, options = text.partition("=")
    return name, options


def publish(out, name, header, rows, report, figures=()):
    """Writes NAME.csv (the rows, with the study's header) and NAME.md (the report) under out; prints every file."""
    csv_path = os.path.join(out, name + ".csv")
    batch.write_rows(csv_path, header, rows)
    files = [csv_path, *figures, write_report(os.path.join(out, name + ".md"), report)]
    for f in files:
        print("wrote", f)
    return 0


def write_report(path, text):
    with open(path, "w") as f:
        f.write(text)
    print(text)
    return path


def float_list(text):
    return [float(v) for v in text.split(",") if v]


def int_list(text):
    return [int(v) for v in text.split(",") if v]


def scheme_list(text):
    names = [v for v in text.split(",") if v]
    unknown = [n for n in names if n not in batch.ALL_SCHEMES]
    if unknown:
        known = ", ".join(batch.ALL_SCHEMES)
        raise argparse.ArgumentTypeError(f"unknown scheme(s) {', '.join(unknown)} (known: {known})")
    return names


def add_scene(s):
    s.add_argument("scene", nargs="?", default=runs.SCENE, help=f"the scene to run (default {runs.SCENE})")


def add_batch_options(s, cfls, t_end):
    add_scene(s)
    s.add_argument("--out", required=True)
    s.add_argument("--full", action="store_true", help="larger resolution")
    s.add_argument("--jobs", type=int, default=1, help="runs at a time, one thread each (default 1)")
    s.add_argument("--nx", type=int, default=0, help="override the resolution")
    s.add_argument("--t-end", type=float, default=t_end, help=f"end time in t c0 (default {t_end:g})")
    s.add_argument("--cfls", type=float_list, default=cfls, help="comma-separated CFL values")
    s.add_argument("--schemes", type=scheme_list, default=list(batch.ALL_SCHEMES), help="comma-separated schemes")
    s.add_argument("--start-positions", action=argparse.BooleanOptionalAction, default=True,
                   help="add the new IMP with positions held at the step start (default: yes)")
    s.add_argument("--adaptive", action=argparse.BooleanOptionalAction, default=True,
                   help="add the driver's defaults (Anderson, adaptive steps) for each IMP and rk4 (default: yes)")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--impsph", default=runs.default_binary(), help="the impsph binary")
    sub = p.add_subparsers(dest="study", required=True)
    s = sub.add_parser("impact", help="Fig. 1 and Fig. 2 of the paper")
    add_scene(s)
    s.add_argument("--out", required=True)
    s.add_argument("--full", action="store_true", help="paper-scale resolution")
    s.add_argument("--nx", type=int, default=0, help="override the resolution")
    s.add_argument("--cfl", type=float, default=10.0, help="the requested CFL of both panels (default 10)")
    s.add_argument("--tol", type=float, default=1e-8, help="converged panel: the fixed-point tolerance")
    s.add_argument("--iters", type=int, default=1600, help="paper panel: relaxed iterations per step")
    s.add_argument("--alpha", type=float, default=0.99, help="paper panel: relaxation factor (its start)")
    s.add_argument("--alpha-ratio", type=alpha_ratio, default=None,
                   help="paper panel: 1 - alpha shrinks by this factor each iteration (default 1: held, or the preset's)")
    s.add_argument("--panels", type=panel_list,
                   help=f"comma-separated, of {','.join(impact.PANELS)} (default converged,paper, or the preset's)")
    s.add_argument("--jobs", type=int, default=1, help="runs at a time (default 1)")
    s.add_argument("--reuse", action="store_true", help="read runs already in --out instead of running them again")
    s.add_argument("--mach", type=float, default=0, help="U / c0 (default 0.1, or the preset's)")
    s.add_argument("--hdx", type=float, default=0, help="h / dx (default 2, or the preset's)")
    s.add_argument("--t-end", type=float, default=3.0, help="end time in t c0 (default 3)")
    s.add_argument("--threads", type=int, default=0, help="threads per run (default: the driver's)")
    s.add_argument("--preset", choices=sorted(impact.PRESETS),
                   help="aquagpusph: the paper's own runs (nx 400, h = 4 dx, Ma 0.01, alpha raised geometrically) "
                        "and the same set-up converged; half an hour a run on one thread")
    s.add_argument("--docs", help="also copy the figures and impact.csv here (docs/: what the README shows)")
    s.set_defaults(func=cmd_impact)

    s = sub.add_parser("fair", help="Taylor-Green at equal accuracy in wall time, inside the vortex's window")
    s.add_argument("--out", required=True)
    s.add_argument("--machs", type=float_list, default=list(fair.MACHS), help="Mach numbers (default 0.1,0.01,0.001)")
    s.add_argument("--nxs", type=int_list, default=list(fair.NXS), help="resolutions (default 64,128,256)")
    s.add_argument("--reuse", action="store_true", help="read runs already in --out instead of running them again")
    s.add_argument("--docs", help="also copy the tables, the report and the chart here")
    s.set_defaults(func=cmd_fair, scene=fair.SCENE)

    s = sub.add_parser("cost", help="sweeps and wall time per t c0: defaults against the paper's relaxation")
    s.add_argument("--out", required=True)
    s.add_argument("--sizes", type=size_list, default=[(100, 3.0), (316, 1.0)],
                   help="nx:t_end pairs (default 100:3,316:1, i.e. N = 1e4 and 1e5)")
    s.add_argument("--cfl", type=float, default=10.0)
    s.add_argument("--threads", type=int, default=2)
    s.set_defaults(func=cmd_cost, scene=runs.SCENE)

    s = sub.add_parser("accuracy", help="accuracy against cost of every scheme")
    add_batch_options(s, [0.1, 0.2, 0.5, 1, 2, 5, 10], t_end=1.0)
    s.add_argument("--tols", type=float_list, default=[1e-4, 1e-6, 1e-8, 1e-10], help="IMP tolerance sweep")
    s.add_argument("--tol-cfls", type=float_list, default=[0.2, 1.0], help="CFLs of the tolerance sweep")
    s.add_argument("--iter-caps", type=int_list, default=[50, 100, 200, 400, 800, 1600],
                   help="IMP iteration-cap sweep")
    s.add_argument("--cap-cfl", type=float, default=5.0, help="CFL of the iteration-cap sweep")
    s.add_argument("--reference-cfl", type=float, default=0.05, help="CFL of the rk4 reference run")
    s.add_argument("--scenes", type=scene_list, default=[], help="comma-separated scenes (each its own study)")
    s.add_argument("--machs", type=float_list, default=[], help="comma-separated Mach numbers (default 0.1)")
    s.add_argument("--t-flow", type=float, default=0,
                   help="end time in t U / L instead of t c0 (t c0 = t-flow / Ma: the same flow at every Mach)")
    s.add_argument("--from-tables", action="store_true",
                   help="with --scenes/--machs: rewrite which_scheme.md from the accuracy.csv files under --out")
    s.set_defaults(func=cmd_accuracy)

    s = sub.add_parser("dispersion", help="phase speed and amplitude of the acoustic wave against CFL")
    s.add_argument("--out", required=True)
    s.add_argument("--nx", type=int, default=32)
    s.add_argument("--cfls", type=float_list, default=[0.25, 0.5, 1, 2, 5, 10, 20])
    s.add_argument("--amplitude", type=float, default=1e-3)
    s.add_argument("--jobs", type=int, default=1)
    s.set_defaults(func=cmd_dispersion, scene="acoustic-wave")

    s = sub.add_parser("scaling", help="time to solution against particle count (the defaults, CFL 10)")
    s.add_argument("--out", required=True)
    s.add_argument("--sizes", type=scaling_sizes,
                   default=scaling_sizes("2:100:3,2:178:3,2:316:3,2:562:3,3:22:3,3:32:3,3:46:3,3:64:3"),
                   help="dim:nx:t_end triples (a shorter t_end is shown at that end, labelled, never scaled)")
    s.add_argument("--cfl", type=float, default=10.0)
    s.add_argument("--threads", type=int, default=2)
    s.set_defaults(func=cmd_scaling, scene=runs.SCENE)

    s = sub.add_parser("defaults", help="the defaults grid: every CFL, rule, positions and size must pass")
    s.add_argument("--out", required=True)
    s.add_argument("--candidate", type=candidate, action="append",
                   help="NAME=OPTIONS, repeatable (default: defaults= , no options); exit 1 if the first fails a cell")
    s.add_argument("--jobs", type=int, default=1)
    s.add_argument("--cfls", type=float_list, default=list(defaults.CFLS))
    s.add_argument("--grid-sizes", type=lambda t: colon_tuples(t, (int, int)),
                   default=list(defaults.SIZES), help="dim:nx pairs (default 2:20,2:100,3:16)")
    s.set_defaults(func=cmd_defaults, scene=runs.SCENE)

    s = sub.add_parser("stability", help="scheme x CFL stability map")
    add_batch_options(s, [0.25, 0.5, 1, 2, 5, 10, 20], t_end=3.0)
    s.add_argument("--tol", type=float, default=1e-8, help="IMP tolerance")
    s.set_defaults(func=cmd_stability)
    a = p.parse_args(argv)
    if getattr(a, "func", None) is cmd_defaults and not a.candidate:
        a.candidate = [("defaults", "")]
    if not os.path.exists(a.impsph):
        p.error(f"impsph binary not found at {a.impsph} (build first, or pass --impsph)")
    known = runs.scene_names(a.impsph)
    for scene in [a.scene] + list(getattr(a, "scenes", [])):
        if scene not in known:
            p.error(f"unknown scene {scene!r} (this impsph has: {', '.join(known) or 'none'})")
    return a.func(a)


if __name__ == "__main__":
    sys.exit(main())

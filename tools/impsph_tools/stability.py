"""Stability map on a scene (the 2D normal impact by default): every scheme at every CFL through t c0 = t_end.

Two things are marked apart. A cell is stable when the run exits 0: it reached its end with a
bounded state energy (the driver's --energy-bound, |E - E0| / E0 <= 0.1 by default, turns a run
whose energy leaves it into exit 4, "suspect"). A cell conserves when the run reached its end with
a state energy within CONSERVE_DRIFT of E0: |E(t_end) - E0| / E0 <= 1e-6, which only an
energy-conserving scheme solved to its tolerance can pass. A cell holds when it is both, with no
unconverged step. Otherwise it says why: diverged (exit code 3: a non-finite value or a density the
scheme cannot use, at t c0 = t_c0_end), suspect (exit 4), unconverged steps, or the drift. Its colour is the drift |E(t_end) - E0| / E0 (drift_state of summary.json).
Lines marked "adaptive" run with the driver's step control: where it cut steps, the cell shows the
mean CFL the run reached. The fixed-step IMPs run with the relaxation rule below (alpha and
iteration cap per CFL), the adaptive ones with the driver's defaults (Anderson, 50 iterations),
all to the tolerance --tol (default 1e-8).
"""

import numpy as np

from . import batch, figures, runs

CSV_HEADER = ["scheme", "cfl", "status", "t_c0_end", "drift_state", "max_state_vs_int", "steps", "sweeps", "wall_s",
              "solver", "positions", "alpha", "max_iters", "unconverged_steps", "residual_worst", "dt_c0",
              "dt_control", "cfl_mean", "rejected_steps", "holds", "stable", "conserving"]
CONSERVE_DRIFT = 1e-6  # |E(t_end) - E0| / E0 of a cell that conserves
DRIFT_FLOOR = 1e-12  # colour-scale floor: drifts below it show as it


def plan(lines, cfls, tol):
    specs = []
    for line in lines:
        for c in cfls:
            name = batch.run_name(line, c)
            specs.append(batch.imp_run(name, line, c, tol) if line.solver else batch.Run(name=name, line=line, cfl=c))
    return specs


def measure(results):
    rows = []
    for r in results:
        s = r.summary
        rows.append({"scheme": r.run.line.label, "cfl": r.run.cfl, "status": s["status"], "t_c0_end": s["t_c0"],
                     "drift_state": s["drift_state"], "max_state_vs_int": s["max_state_vs_int"], "steps": s["steps"],
                     "sweeps": s["sweeps"], "wall_s": s["wall_s"], "solver": r.run.line.solver,
                     "positions": r.run.line.positions if r.run.line.solver else "", "alpha": r.run.alpha,
                     "max_iters": r.run.max_iters, "unconverged_steps": s["unconverged_steps"],
                     "residual_worst": s["residual_worst"], "dt_c0": s["dt"] * s["c0"],
                     "dt_control": r.run.line.dt_control, "cfl_mean": s.get("cfl_mean", r.run.cfl),
                     "rejected_steps": s.get("rejected_steps", 0)})
        rows[-1]["stable"] = stable(rows[-1])
        rows[-1]["conserving"] = conserving(rows[-1])
        rows[-1]["holds"] = holds(rows[-1])
    return rows


def stable(row):
    """Exit 0: the run reached its end and its state energy stayed within the driver's bound."""
    return row["status"] == "ok"


def conserving(row):
    return runs.finished(row) and abs(row["drift_state"]) <= CONSERVE_DRIFT


def holds(row):
    return stable(row) and conserving(row) and row["unconverged_steps"] == 0


def _cut(row):
    """Whether adaptive stepping ran below the requested CFL."""
    return row["dt_control"] == "adaptive" and row["cfl_mean"] < row["cfl"] * (1 - 1e-9)


def _cell_text(row):
    if not runs.finished(row):
        start = row["t_c0_end"]
        return f"diverged\nin step {row['steps'] + 1}\nt c0 {start:.3g} \u2192 {start + row['dt_c0']:.3g}"
    text = ("stable\n" if row["stable"] else f"{row['status']}\n") + ("conserving\n" if row["conserving"] else "") + \
        f"{row['drift_state']:+.1e}"
    if row["unconverged_steps"]:
        text += f"\nres {row['residual_worst']:.0e}"
    if _cut(row):
        text += f"\nCFL mean {row['cfl_mean']:.2g}"
    return text


def plot(rows, out, plt, nx, t_end, scene="normal-impact"):
    """stability.png: schemes (rows) by CFL (columns), colour |drift|, diverged cells hatched."""
    from matplotlib.colors import LogNorm
    from matplotlib.patches import Rectangle

    schemes = list(dict.fromkeys(r["scheme"] for r in rows))
    cfls = sorted(set(r["cfl"] for r in rows))
    cell = {(r["scheme"], r["cfl"]): r for r in rows}
    drift = np.full((len(schemes), len(cfls)), np.nan)
    for (scheme, cfl), r in cell.items():
        if runs.finished(r):
            drift[schemes.index(scheme), cfls.index(cfl)] = max(abs(r["drift_state"]), DRIFT_FLOOR)
    finite = drift[np.isfinite(drift)]
    norm = LogNorm(vmin=max(DRIFT_FLOOR, finite.min() if finite.size else DRIFT_FLOOR),
                   vmax=max(1.0, finite.max() if finite.size else 1.0))

    fig, ax = plt.subplots(figsize=(1.3 * len(cfls) + 4.6, 1.0 * len(schemes) + 2.2))
    image = ax.imshow(np.ma.masked_invalid(drift), cmap="viridis", norm=norm, aspect="auto")
    for (scheme, cfl), r in cell.items():
        i, j = schemes.index(scheme), cfls.index(cfl)
        if not runs.finished(r):
            ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, facecolor="0.85", edgecolor="0.45", hatch="///", lw=0))
            colour = "black"
        else:
            colour = "white" if norm(drift[i, j]) < 0.6 else "black"
        if r["stable"]:
            ax.add_patch(Rectangle((j - 0.47, i - 0.47), 0.94, 0.94, fill=False, edgecolor="white", lw=1.6))
        if r["conserving"]:
            ax.add_patch(Rectangle((j - 0.40, i - 0.40), 0.80, 0.80, fill=False, edgecolor="orange", lw=1.4, ls="--"))
        ax.text(j, i, _cell_text(r), ha="center", va="center", fontsize=7.5, color=colour)
    ax.set_xticks(range(len(cfls)), [f"{c:g}" for c in cfls])
    ax.set_yticks(range(len(schemes)), schemes)
    ax.set_xlabel("CFL (dt = CFL h / c0)")
    ax.set_title(f"Stability of the 2D {scene} (nx = {nx}, Ma {batch.MACH:g}) through t c0 = {t_end:g}\n"
                 "colour and number: state-energy drift (E(t_end) - E0) / E0; "
                 "hatched: diverged (the step that failed);\n"
                 "white frame 'stable': exit 0 (ended, energy within the driver's bound); "
                 f"dashed orange 'conserving': |drift| <= {CONSERVE_DRIFT:g};\n"
                 "res: worst IMP residual of unconverged steps;\nCFL mean: where adaptive steps cut the "
                 "requested CFL", fontsize=9)
    fig.colorbar(image, ax=ax, label="|E(t_end) - E0| / E0")
    return figures.save(plt, fig, out, "stability.png")



def _line_summary(label, rows):
    mine = sorted((r for r in rows if r["scheme"] == label), key=lambda r: r["cfl"])
    ok = [f"{r['cfl']:g} ({r['drift_state']:+.1e}" + (f", CFL mean {r['cfl_mean']:.2g}" if _cut(r) else "") +
          (f", {r['unconverged_steps']} unconverged" if r["unconverged_steps"] else "") + ")"
          for r in mine if runs.finished(r)]
    held = [f"{r['cfl']:g}" for r in mine if r["holds"]]
    steady = [f"{r['cfl']:g}" for r in mine if r["stable"]]
    kept = [f"{r['cfl']:g}" for r in mine if r["conserving"]]
    failed = [f"{r['cfl']:g} (step {r['steps'] + 1}, from t c0 {r['t_c0_end']:.3g})" for r in mine
              if not runs.finished(r)]
    parts = (["stable at CFL " + ", ".join(steady)] if steady else ["stable nowhere"]) + \
            (["conserving at CFL " + ", ".join(kept)] if kept else ["conserving nowhere"]) + \
            (["holds at CFL " + ", ".join(held)] if held else ["holds nowhere"]) + \
            (["reaches the end at CFL " + ", ".join(ok)] if ok else []) + \
            (["diverges at CFL " + ", ".join(failed)] if failed else [])
    return f"- {label}: " + "; ".join(parts) + "."


def report(rows, header):
    """Markdown: the method and, per line, where it reaches the end (with its drift) and where it diverges."""
    labels = list(dict.fromkeys(r["scheme"] for r in rows))
    text = [header, "", __doc__.strip(), "", batch.RELAXATION_RULE, "",
            "In brackets: the state-energy drift (E(t_end) - E0) / E0, or the step that diverged.", ""]
    return "\n".join(text + [_line_summary(label, rows) for label in labels]) + "\n"

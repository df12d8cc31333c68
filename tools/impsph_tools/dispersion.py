"""Dispersion of the time integrators on the acoustic wave: the measured phase speed and amplitude of a
standing sound wave against CFL, for every scheme, with the implicit mid-point theory.

On the periodic lattice the wave is an eigenmode of the linearised SPH operators: it oscillates at
one SPH frequency w_h (measured here with rk4 at a small CFL). A scheme advances it by a factor
lambda(x) per step, x = w_h dt. The modal amplitudes of the density, sum (rho - rho0) cos(k x),
and of the velocity, sum u_x sin(k x), are read from every step's snapshot and fitted by a
two-term linear recurrence (Prony), s_n+1 = c1 s_n + c2 s_n-1, whose roots are lambda and its
conjugate: rotation theta = arg(lambda), amplification |lambda| = sqrt(-c2).
  phase speed  c_num / c_h = theta / x     (the implicit mid-point rule: 2 atan(x / 2) / x)
  amplitude    |lambda|^(steps per period) (the implicit mid-point rule: 1)
"""
import math
import os

import numpy as np

from . import accuracy, batch, figures, runs

SCHEMES = ("imp-geometric", "imp-arithmetic", "symplectic", "heun", "rk4")
CSV_HEADER = ["scheme", "cfl", "status", "steps", "x", "rotation", "amplification", "phase_speed",
              "amplitude_per_period", "theory_phase_speed_imp"]
MIN_STEPS = 12  # steps every run takes at least (its t_end grows with dt)
REFERENCE_CFL = 0.1
RK4_LIMIT = 2 * math.sqrt(2)


def driver_args(scheme, nx, cfl, t_end, amplitude):
    args = ["--scheme", scheme, "--nx", nx, "--cfl", f"{cfl:g}", "--t-end", f"{t_end:.6g}", "--dt-control", "fixed",
            "--amplitude", amplitude, "--vtk-every", 1, "--threads", 1]
    if scheme in batch.IMPS:  # converged far below the wave's amplitude, at every CFL
        args += ["--solver", "anderson", "--tol", "1e-11", "--max-iters", 1000]
    return args


def dt_c0(cfl, nx, hdx=2.0):
    return cfl * hdx / nx


def modal_series(directory):
    """(density amplitudes, velocity amplitudes) of the mode k = 2 pi along x, one per snapshot."""
    with open(os.path.join(directory, "particles.pvd")) as f:
        files = [line.split('file="')[1].split('"')[0] for line in f if 'file="' in line]
    rho_a, u_a = [], []
    for name in files:
        a = accuracy.read_vtp(os.path.join(directory, name))
        x = a["Points"][:, 0].astype(float)
        k = 2 * math.pi
        c, s = np.cos(k * x), np.sin(k * x)
        rho_a.append(float(np.dot(a["density"].astype(float) - 1.0, c) / np.dot(c, c)))
        u_a.append(float(np.dot(a["velocity"][:, 0].astype(float), s) / np.dot(s, s)))
    return np.array(rho_a), np.array(u_a)


def prony(series):
    """(rotation, amplification) per step of the recurrence s_n+1 = c1 s_n + c2 s_n-1 fitted to all series."""
    rows, rhs = [], []
    for s in series:
        for n in range(1, len(s) - 1):
            rows.append([s[n], s[n - 1]])
            rhs.append(s[n + 1])
    (c1, c2), *_ = np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)
    r = math.sqrt(max(-c2, 0.0))
    if r == 0:
        return math.nan, 0.0
    return math.acos(max(-1.0, min(1.0, c1 / (2 * r)))), r


def measure(directory):
    rho_a, u_a = modal_series(directory)
    # The velocity amplitude starts at zero: scale both to the same size for the fit.
    scale = max(np.abs(u_a).max(), 1e-300) / max(np.abs(rho_a).max(), 1e-300)
    return prony([rho_a * scale, u_a])


def imp_phase_speed(x):
    return 2 * np.arctan(x / 2) / x


def rk4_factor(x):
    z = 1j * x
    return 1 + z + z ** 2 / 2 + z ** 3 / 6 + z ** 4 / 24


def run_all(binary, out, nx, cfls, amplitude, jobs, log=print):
    """The rk4 reference (w_h) and every scheme at every CFL; rows for dispersion.csv."""
    def one(scheme, cfl):
        dt = dt_c0(cfl, nx)
        t_end = max(2.0, MIN_STEPS * dt)
        d = os.path.join(out, "runs", f"{scheme}_cfl{cfl:g}")
        code, s = runs.run(binary, d, driver_args(scheme, nx, cfl, t_end, amplitude), scene="acoustic-wave")
        return scheme, cfl, d, code, s

    import concurrent.futures
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        ref = pool.submit(one, "rk4", REFERENCE_CFL).result()
        futures = [pool.submit(one, s, c) for s in SCHEMES for c in cfls]
        done = [f.result() for f in futures]
    theta, _ = measure(ref[2])
    w_h = theta / dt_c0(REFERENCE_CFL, nx)  # per unit t c0; the exact w = 2 pi
    log(f"w_h = {w_h / (2 * math.pi):.6f} c0 k (rk4 at CFL {REFERENCE_CFL:g})")
    rows = []
    for scheme, cfl, d, code, s in done:
        x = w_h * dt_c0(cfl, nx)
        row = {"scheme": scheme, "cfl": cfl, "status": s["status"], "steps": s["steps"], "x": x,
               "theory_phase_speed_imp": float(imp_phase_speed(x))}
        if runs.finished(s) and s["steps"] >= 3:
            rot, amp = measure(d)
            row.update(rotation=rot, amplification=amp, phase_speed=rot / x,
                       amplitude_per_period=amp ** (2 * math.pi / rot) if rot > 0 else math.nan)
        else:
            row.update(rotation=math.nan, amplification=math.nan, phase_speed=math.nan,
                       amplitude_per_period=math.nan)
        rows.append(row)
        log(f"{scheme} CFL {cfl:g}: {s['status']}, x {x:.3f}, phase speed {row['phase_speed']:.6g} "
            f"(IMP theory {row['theory_phase_speed_imp']:.6g}), |lambda| {row['amplification']:.8g}")
    return w_h, rows


COLOURS = {"imp-geometric": "tab:blue", "imp-arithmetic": "tab:red", "symplectic": "tab:green",
           "heun": "tab:orange", "rk4": "tab:purple"}
MARKERS = {"imp-geometric": "o", "imp-arithmetic": "x", "symplectic": "s", "heun": "^", "rk4": "D"}


def plot(rows, out, plt, nx, w_h):
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.6))
    xs = np.geomspace(min(r["x"] for r in rows) * 0.8, max(r["x"] for r in rows) * 1.2, 200)
    ax1.semilogx(xs, imp_phase_speed(xs), color="black", lw=1.2, label="implicit mid-point: 2 atan(x/2) / x")
    stable = xs[xs < RK4_LIMIT]  # rk4's factor leaves the unit disc at x = 2 sqrt(2)
    rk4_rotation = np.unwrap(np.angle(rk4_factor(stable)))
    ax1.semilogx(stable, rk4_rotation / stable, color="0.6", ls=":", lw=1.2,
                 label="rk4 theory (to its limit x = 2.83)")
    ax2.semilogx(xs, np.ones_like(xs), color="black", lw=1.2, label="implicit mid-point: 1")
    ax2.semilogx(stable, np.abs(rk4_factor(stable)) ** (2 * math.pi / rk4_rotation),
                 color="0.6", ls=":", lw=1.2, label="rk4 theory")
    for scheme in SCHEMES:
        mine = [r for r in rows if r["scheme"] == scheme and math.isfinite(r["phase_speed"])]
        if not mine:
            continue
        style = dict(color=COLOURS[scheme], marker=MARKERS[scheme], ls="none", ms=6,
                     mfc="none" if scheme != "imp-arithmetic" else None, label=scheme)
        ax1.plot([r["x"] for r in mine], [r["phase_speed"] for r in mine], **style)
        ax2.plot([r["x"] for r in mine], [r["amplitude_per_period"] for r in mine], **style)
    top = ax1.secondary_xaxis("top", functions=(lambda x: x * nx / (2.0 * w_h), lambda c: c * 2.0 * w_h / nx))
    top.set_xlabel("CFL")
    ax1.set_xlabel("x = w_h dt")
    ax1.set_ylabel("phase speed / SPH sound speed")
    ax2.set_xlabel("x = w_h dt")
    ax2.set_ylabel("amplitude kept per wave period")
    finite = [r["amplitude_per_period"] for r in rows if math.isfinite(r["amplitude_per_period"])]
    ax2.set_ylim(min([0.95] + finite) - 0.02, max([1.05] + finite) + 0.05)
    for ax in (ax1, ax2):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"Acoustic wave (2D, nx = {nx}, h/dx 2, mode 1): each scheme's step factor, measured from the "
                 "modal amplitudes;\nmissing points: the run diverged", fontsize=10)
    return figures.save(plt, fig, out, "dispersion.png")


def report(rows, header, w_h):
    out = [header, "", __doc__.strip(), "", f"Measured w_h = {w_h / (2 * math.pi):.6f} c0 k.", "",
           "| scheme | CFL | x | phase speed | IMP theory | amplitude per period | status |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['scheme']} | {r['cfl']:g} | {r['x']:.3f} | {r['phase_speed']:.6g} | "
                   f"{r['theory_phase_speed_imp']:.6g} | {r['amplitude_per_period']:.6g} | {r['status']} |")
    return "\n".join(out) + "\n"

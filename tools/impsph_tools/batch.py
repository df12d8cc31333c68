"""Batches of independent driver runs for the studies: run specs, the IMP relaxation rule, parallel jobs."""
import collections
import concurrent.futures
import dataclasses
import math
import os
import subprocess
import time

from . import runs

EXPLICIT = ("symplectic", "heun", "rk4")
IMPS = ("imp-geometric", "imp-arithmetic")
ALL_SCHEMES = IMPS + EXPLICIT

# Paper setting (CFL 10: alpha 0.99, 1600 iterations) and the lower bound on the iteration cap.
PAPER_CFL, PAPER_ITERS, MIN_ITERS = 10.0, 1600, 50
BETA_PER_CFL = 1.2
MACH = 0.1  # --mach of every study run (the normal impact's U / c0)


class Line(collections.namedtuple("Line", "scheme solver positions dt_control", defaults=("", "mid", "fixed"))):
    """A chart line: a scheme, its fixed-point solver ("relax", "anderson"; "" when explicit), the
    IMP's mid-point positions ("mid", or "start": held at the step start) and the step control
    ("fixed": every step at the CFL; "adaptive": the driver's rejection and retry)."""

    @property
    def label(self):
        text = self.scheme + (" + anderson" if self.solver == "anderson" else "")
        text += " (positions start)" if self.positions == "start" else ""
        return text + (", adaptive" if self.dt_control == "adaptive" else "")

    @property
    def args(self):
        return (["--scheme", self.scheme] + (["--positions", "start"] if self.positions == "start" else []) +
                ["--dt-control", self.dt_control])


ANDERSON = Line("imp-geometric", "anderson")  # the Anderson line of the studies: new IMP, Anderson solver
START_POSITIONS = Line("imp-geometric", "relax", "start")
ANDERSON_START = Line("imp-geometric", "anderson", "start")
# The driver's defaults (Anderson, adaptive steps) for a scheme.
def defaults_line(scheme, positions="mid"):
    return Line(scheme, "anderson" if scheme in IMPS else "", positions, "adaptive")


DEFAULTS = defaults_line("imp-geometric")


@dataclasses.dataclass
class Run:
    """One driver run: its directory name, line, time step and solver settings, and the study's series."""
    name: str
    line: Line
    cfl: float
    tol: float = None
    max_iters: int = None
    alpha: float = None
    series: str = "cfl"


@dataclasses.dataclass
class Result:
    run: Run
    directory: str
    summary: dict  # the run's summary.json


RELAXATION_RULE = """\
IMP relaxation rule (fixed relaxation): the fixed-point map's Jacobian has a nearly imaginary
spectrum of radius beta ~ 1.2 CFL (docs/method.md, section 3). For such a spectrum
alpha = beta^2 / (1 + beta^2) is the optimal fixed relaxation factor, contracting the error by
beta / sqrt(1 + beta^2) ~ 1 - 1/(2 beta^2) per iteration. The iteration cap, 1600 (CFL / 10)^2 and
at least 50, gives every CFL the same contraction per step as the paper's setting at CFL 10
(1600 iterations, where the rule's alpha is 0.993 against the paper's 0.99). The tolerance ends a
step earlier where it converges; steps that reach the cap end unconverged."""


def relaxation(cfl):
    """(alpha, iteration cap) for an IMP at this CFL: RELAXATION_RULE."""
    beta = BETA_PER_CFL * cfl
    alpha = beta * beta / (1.0 + beta * beta)
    cap = max(MIN_ITERS, math.ceil(PAPER_ITERS * (cfl / PAPER_CFL) ** 2))
    return alpha, cap


def imp_run(name, line, cfl, tol, max_iters=None, series="cfl"):
    """An IMP run: fixed relaxation by the rule's alpha (Anderson: none), the rule's cap unless given
    (adaptive lines: the driver's)."""
    alpha, cap = relaxation(cfl)
    if line.dt_control == "adaptive":
        cap = None  # the driver's cap: the step control rejects what does not converge within it
    return Run(name=name, line=line, cfl=cfl, tol=tol, max_iters=max_iters or cap,
               alpha=None if line.solver == "anderson" else alpha, series=series)


def study_lines(schemes, anderson, start_positions=False, adaptive=False):
    """Every scheme's line at fixed steps; the optional variants of the new IMP (Anderson solver,
    positions held at the step start) follow its own line. adaptive: each IMP's and rk4's line
    with the driver's defaults (Anderson, adaptive steps) too, after the fixed-step lines."""
    lines = []
    for s in schemes:
        lines.append(Line(s, "relax" if s in IMPS else ""))
        if s == "imp-geometric" and anderson:
            lines.append(ANDERSON)
        if s == "imp-geometric" and start_positions:
            lines.append(START_POSITIONS)
            if anderson:
                lines.append(ANDERSON_START)
    if adaptive:
        for s in schemes:
            if s in IMPS or s == "rk4":
                lines.append(defaults_line(s))
            if s == "imp-geometric" and start_positions:
                lines.append(defaults_line(s, "start"))
    return lines


def run_name(line, cfl, tol=None, max_iters=None):
    parts = [line.label.replace(" + ", "-").replace(" (positions start)", "-start").replace(", ", "-"),
             f"cfl{cfl:g}"]
    if tol is not None:
        parts.append(f"tol{tol:g}")
    if max_iters is not None:
        parts.append(f"it{max_iters}")
    return "_".join(parts)


def driver_args(run, nx, t_end, vtk_every=0, mach=MACH):
    args = [*run.line.args, "--nx", nx, "--mach", f"{mach:g}", "--cfl", f"{run.cfl:g}", "--t-end", f"{t_end:g}",
            "--threads", 1]
    if run.line.solver == "relax":
        args += ["--solver", "relax", "--relax", "fixed", "--alpha", f"{run.alpha:.6g}"]
    elif run.line.solver == "anderson":
        args += ["--solver", "anderson"]  # the driver's default depth and damping
    if run.line.solver:
        args += ["--tol", f"{run.tol:g}"] + (["--max-iters", run.max_iters] if run.max_iters else [])
    if vtk_every:
        args += ["--vtk-every", vtk_every]
    return args


def has_anderson(binary):
    """Whether this impsph offers the Anderson fixed-point solver (`--solver anderson`)."""
    proc = subprocess.run([binary, "run", "--help"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    return "anderson" in proc.stdout.lower() and "--anderson-depth" in proc.stdout


def run_all(binary, root, specs, jobs, nx, t_end, vtk_every=0, log=print, scene=runs.SCENE, mach=MACH):
    """Runs every spec on the scene into root/NAME, `jobs` at a time (each with one thread); results in
    spec order."""
    def one(run):
        d = os.path.join(root, run.name)
        t0 = time.monotonic()
        _, summary = runs.run(binary, d, driver_args(run, nx, t_end, vtk_every, mach), scene=scene)
        return Result(run, d, summary), time.monotonic() - t0

    results = {}
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = [pool.submit(one, r) for r in specs]
        for k, fut in enumerate(concurrent.futures.as_completed(futures), 1):
            res, seconds = fut.result()
            results[res.run.name] = res
            log(f"[{k}/{len(specs)}] {res.run.name}: {res.summary['status']}, {res.summary['steps']} steps, "
                f"{res.summary['sweeps']} sweeps, {seconds:.1f} s")
    return [results[r.name] for r in specs]


def _cell(v):
    if v is None:
        return ""
    return f"{v:.6g}" if isinstance(v, float) else v


def write_rows(path, header, rows):
    """Writes dict rows as CSV with the given columns (None as an empty cell, floats to 6 digits)."""
    runs.write_csv(path, header, [[_cell(row[k]) for k in header] for row in rows])

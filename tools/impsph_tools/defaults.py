"""The defaults grid: `impsph run normal-impact --cfl C` with no solver or step option (or a candidate's
options) for every C in 0.25 ... 20, both mid-point rules, both --positions, 2D nx 20 and 100 and
3D nx 16, through t c0 = 3. A cell passes when the run exits 0 with no unconverged step; the
candidate's cost is the sum of its sweeps (and wall times, one thread a run)."""
import itertools

from . import batch

CFLS = (0.25, 0.5, 1, 2, 5, 10, 20)
SIZES = ((2, 20), (2, 100), (3, 16))
CSV_HEADER = ["candidate", "cfl", "scheme", "positions", "dim", "nx", "exit_code", "passes", "steps", "sweeps",
              "rejected_steps", "cfl_mean", "drift_state", "wall_s", "message"]


def plan(candidate, options, cfls=CFLS, sizes=SIZES):
    specs = []
    for cfl, scheme, positions, (dim, nx) in itertools.product(cfls, batch.IMPS, ("mid", "start"), sizes):
        name = f"{candidate}_{scheme}_{positions}_d{dim}_nx{nx}_cfl{cfl:g}"
        args = ["--dim", dim, "--nx", nx, "--cfl", f"{cfl:g}", "--scheme", scheme, "--positions", positions,
                "--threads", 1, *options]
        specs.append((name, dict(candidate=candidate, cfl=cfl, scheme=scheme, positions=positions, dim=dim, nx=nx),
                      args))
    return specs


def row(cell, code, s):
    passes = code == 0 and s is not None and s["unconverged_steps"] == 0 and s["status"] == "ok"
    s = s or {}
    return {**cell, "exit_code": code, "passes": passes, "steps": s.get("steps"), "sweeps": s.get("sweeps"),
            "rejected_steps": s.get("rejected_steps"), "cfl_mean": s.get("cfl_mean"),
            "drift_state": s.get("drift_state"), "wall_s": s.get("wall_s"), "message": s.get("message", "")[:160]}


def report(rows, header):
    out = [header, "", __doc__.strip(), "",
           "| candidate | cells passing | sweeps | wall s | largest state drift of the new IMP |", "|---|---|---|---|---|"]
    for cand in dict.fromkeys(r["candidate"] for r in rows):
        mine = [r for r in rows if r["candidate"] == cand]
        new = [abs(r["drift_state"]) for r in mine if r["scheme"] == "imp-geometric" and r["drift_state"] is not None]
        out.append(f"| {cand} | {sum(r['passes'] for r in mine)} of {len(mine)} | "
                   f"{sum(r['sweeps'] or 0 for r in mine)} | {sum(r['wall_s'] or 0 for r in mine):.0f} | "
                   f"{max(new, default=float('nan')):.1e} |")
        for r in mine:
            if not r["passes"]:
                out.append(f"|   fails: CFL {r['cfl']:g} {r['scheme']} {r['positions']} {r['dim']}D nx {r['nx']} | "
                           f"exit {r['exit_code']} | | | {r['message']} |")
    return "\n".join(out) + "\n"

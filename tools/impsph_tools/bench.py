"""Running impsph_bench, comparing results against a baseline, instruction counts, plots.

Results are Google Benchmark JSON files ({"context": {...}, "benchmarks": [...]}). The
instruction-count mode writes the same shape with an "instructions" field (per benchmark
iteration) in every row, so one comparison routine gates on times, throughputs or instructions.
"""
import glob
import json
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

# Exit codes of `tools/bench.py compare` (and of the other subcommands on bad input).
OK, REGRESSION, BAD_INPUT = 0, 1, 2

TIME_UNITS = {"ns": 1.0, "us": 1e3, "ms": 1e6, "s": 1e9}

# Metrics where a larger value is worse; everything else (items_per_second, *_per_second
# counters, gflops) is a throughput, where a smaller value is worse.
LOWER_IS_BETTER = {"real_time", "cpu_time", "instructions"}

# Instruction mode by default: the small (CI-sized) single-thread cases and the smallest IMP runs.
DEFAULT_INSTRUCTION_FILTER = r"/n:10000/.*omp:1/|ImpIterations/.*nx:100/.*omp:1/|Steps/"


class BenchError(Exception):
    """Bad input: a missing or malformed file, nothing to compare, a tool that failed."""


def default_binary():
    return os.environ.get("IMPSPH_BENCH", os.path.join(ROOT, "build", "bench", "impsph_bench"))


def write_json_atomic(path, doc):
    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=d, prefix=".tmp-", suffix=".json")
    with os.fdopen(fd, "w") as f:
        json.dump(doc, f, indent=2)
        f.write("\n")
    os.replace(tmp, path)


def _output(cmd, cwd=None):
    try:
        return subprocess.run(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


# ---------------------------------------------------------------------------------------------
# Machine context


def machine_context():
    """What a number depends on besides the code: CPU, core count, commit, load."""
    ctx = {}
    lscpu = _output(["lscpu"]) or ""
    for line in lscpu.splitlines():
        key, _, value = line.partition(":")
        if key.strip() == "Model name":
            ctx["lscpu_model"] = value.strip()
        elif key.strip() == "Flags":
            flags = value.split()
            ctx["cpu_avx512f"] = "avx512f" in flags
            ctx["cpu_avx2"] = "avx2" in flags
    ctx["nproc"] = int(_output(["nproc"]) or os.cpu_count() or 0)
    commit = _output(["git", "rev-parse", "HEAD"], cwd=ROOT)
    if commit:
        ctx["git_commit"] = commit
        ctx["git_dirty"] = bool(_output(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT))
    for var in ("IMPSPH_SIMD", "OMP_NUM_THREADS", "OMP_PROC_BIND", "OMP_WAIT_POLICY"):
        if os.environ.get(var):
            ctx["env_" + var] = os.environ[var]
    return ctx


# ---------------------------------------------------------------------------------------------
# Reading and selecting results


def load_results(path):
    """Loads a benchmark JSON file; raises BenchError if it is missing or not benchmark JSON."""
    try:
        with open(path) as f:
            doc = json.load(f)
    except FileNotFoundError:
        raise BenchError(f"{path}: no such file")
    except (OSError, ValueError) as e:
        raise BenchError(f"{path}: not valid JSON ({e})")
    if not isinstance(doc, dict) or not isinstance(doc.get("benchmarks"), list):
        raise BenchError(f"{path}: not Google Benchmark JSON (no 'benchmarks' list)")
    for row in doc["benchmarks"]:
        if not isinstance(row, dict) or not isinstance(row.get("name"), str):
            raise BenchError(f"{path}: a benchmark entry has no name")
    return doc


def metric_value(row, metric):
    """The row's value of metric (times in ns), or None if it has none."""
    v = row.get(metric)
    if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
        return None
    if metric in ("real_time", "cpu_time"):
        unit = row.get("time_unit", "ns")
        if unit not in TIME_UNITS:
            return None
        v = v * TIME_UNITS[unit]
    return float(v)


def representative_rows(doc):
    """One row per benchmark: the "median" aggregate where repetitions were used, else the
    plain row (several plain rows of one benchmark without aggregates: their medians)."""
    aggregates, plain = {}, {}
    for row in doc["benchmarks"]:
        if row.get("error_occurred"):
            continue
        run = row.get("run_name", row["name"])
        if row.get("run_type") == "aggregate":
            if row.get("aggregate_name") == "median":
                aggregates[run] = row
        else:
            plain.setdefault(run, []).append(row)
    out = {}
    for run, rows in plain.items():
        if run in aggregates:
            continue
        if len(rows) == 1:
            out[run] = rows[0]
            continue
        merged = dict(rows[0])
        for key, v in rows[0].items():
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                vals = [r[key] for r in rows if isinstance(r.get(key), (int, float))]
                merged[key] = statistics.median(vals)
        out[run] = merged
    out.update(aggregates)
    return out


# ---------------------------------------------------------------------------------------------
# Comparison


def compare(base_doc, new_doc, metric="real_time", threshold=0.10):
    """Compares every benchmark present in both. Returns (rows, regressions) where each row is
    (name, base, new, change, status): change is new/base - 1, status "REGRESSION", "improved",
    "ok" or "n/a" (metric missing). Raises BenchError if nothing can be compared."""
    if threshold < 0:
        raise BenchError(f"threshold must be >= 0 (got {threshold})")
    base, new = representative_rows(base_doc), representative_rows(new_doc)
    common = [n for n in base if n in new]
    if not common:
        raise BenchError("the two files have no benchmark in common")
    worse_if_larger = metric in LOWER_IS_BETTER
    rows, regressions, compared = [], [], 0
    for name in common:
        b, n = metric_value(base[name], metric), metric_value(new[name], metric)
        if b is None or n is None or b <= 0:
            rows.append((name, b, n, None, "n/a"))
            continue
        compared += 1
        change = n / b - 1.0
        slower = change if worse_if_larger else (b / n - 1.0 if n > 0 else math.inf)
        if slower > threshold:
            status = "REGRESSION"
            regressions.append(name)
        elif slower < -threshold:
            status = "improved"
        else:
            status = "ok"
        rows.append((name, b, n, change, status))
    if compared == 0:
        raise BenchError(f"no common benchmark has the metric '{metric}'")
    return rows, regressions


def _fmt(v, metric):
    if v is None:
        return "-"
    if metric in ("real_time", "cpu_time"):
        for unit, scale in (("s", 1e9), ("ms", 1e6), ("us", 1e3)):
            if v >= scale:
                return f"{v / scale:.4g} {unit}"
        return f"{v:.4g} ns"
    return f"{v:.4g}"


def format_table(rows, metric, threshold):
    width = max([len("benchmark")] + [len(r[0]) for r in rows])
    lines = [f"{'benchmark':<{width}}  {'baseline':>12}  {'new':>12}  {'change':>8}  status",
             "-" * (width + 50)]
    for name, b, n, change, status in rows:
        ch = "-" if change is None else f"{100 * change:+.1f}%"
        lines.append(f"{name:<{width}}  {_fmt(b, metric):>12}  {_fmt(n, metric):>12}  {ch:>8}  {status}")
    direction = "larger" if metric in LOWER_IS_BETTER else "smaller"
    lines.append(f"metric {metric} ({direction} is worse), threshold {100 * threshold:.0f}%")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# Running the suite


def busy_cpu_seconds():
    """CPU seconds all processes spent busy since boot (/proc/stat), or None off Linux."""
    try:
        with open("/proc/stat") as f:
            fields = f.readline().split()[1:]
        ticks = [int(v) for v in fields]
        idle = ticks[3] + (ticks[4] if len(ticks) > 4 else 0)  # idle + iowait
        return (sum(ticks[:8]) - idle) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


def children_cpu_seconds():
    import resource
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _check_binary(binary):
    if not (os.path.isfile(binary) and os.access(binary, os.X_OK)):
        raise BenchError(f"{binary}: benchmark binary not found or not executable "
                         "(build it, or pass --bench / set IMPSPH_BENCH)")


def run(binary, out, filter_regex=None, repetitions=1, extra_args=()):
    """Runs the suite with JSON output into out, adding the machine context. Returns the doc."""
    _check_binary(binary)
    if repetitions < 1:
        raise BenchError(f"repetitions must be >= 1 (got {repetitions})")
    out_dir = os.path.dirname(os.path.abspath(out))
    os.makedirs(out_dir, exist_ok=True)
    fd, raw = tempfile.mkstemp(dir=out_dir, prefix=".raw-", suffix=".json")
    os.close(fd)
    cmd = [binary, f"--benchmark_out={raw}", "--benchmark_out_format=json"]
    if filter_regex:
        cmd.append(f"--benchmark_filter={filter_regex}")
    if repetitions > 1:
        cmd.append(f"--benchmark_repetitions={repetitions}")
    cmd += list(extra_args)
    ctx = machine_context()
    ctx["load_avg_start"] = list(os.getloadavg())
    busy0, own0, wall0 = busy_cpu_seconds(), children_cpu_seconds(), time.monotonic()
    try:
        proc = subprocess.run(cmd)
        if proc.returncode != 0:
            raise BenchError(f"{' '.join(cmd)} exited with {proc.returncode}")
        doc = load_results(raw)
    finally:
        if os.path.exists(raw):
            os.remove(raw)
    ctx["load_avg_end"] = list(os.getloadavg())
    # CPU time other processes took while the suite ran: timings are only trustworthy when
    # this is a small fraction of wall_s (the threaded ones need every core).
    ctx["wall_s"] = time.monotonic() - wall0
    busy1 = busy_cpu_seconds()
    if busy0 is not None and busy1 is not None:
        ctx["foreign_cpu_s"] = max(0.0, (busy1 - busy0) - (children_cpu_seconds() - own0))
        share = ctx["foreign_cpu_s"] / max(1e-9, ctx["wall_s"] * max(1, ctx.get("nproc", 1)))
        if share > 0.05:
            print(f"warning: other processes used {100 * share:.0f}% of the machine during the run; "
                  "timings (threaded ones most) are unreliable", file=sys.stderr)
    doc.setdefault("context", {}).update(ctx)
    if not doc["benchmarks"]:
        raise BenchError(f"no benchmark matched the filter {filter_regex!r}")
    write_json_atomic(out, doc)
    return doc


def list_benchmarks(binary, filter_regex=None, iterations=None):
    """Benchmark names; with iterations, as the fixed-iteration mode names them."""
    _check_binary(binary)
    cmd = [binary, "--benchmark_list_tests=true"]
    if iterations:
        cmd.append(f"--impsph_iterations={iterations}")
    if filter_regex:
        cmd.append(f"--benchmark_filter={filter_regex}")
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if proc.returncode != 0:
        raise BenchError(f"{' '.join(cmd)} failed: {proc.stderr.strip()}")
    return [line.strip() for line in proc.stdout.splitlines() if line.strip()]


def exact_filter(name):
    """A --benchmark_filter matching exactly this name (POSIX extended regex)."""
    return "^" + re.sub(r"([.^$*+?()\[\]{}|\\])", r"\\\1", name) + "$"


def plain_name(name):
    """The name without the "/iterations:N" that a fixed iteration count adds to it."""
    return re.sub(r"/iterations:\d+", "", name)


def callgrind_total(path):
    """Instructions (Ir) in one callgrind output file: its totals/summary line."""
    events, total = None, None
    with open(path) as f:
        for line in f:
            if line.startswith("events:"):
                events = line.split()[1:]
            elif line.startswith("totals:") or (total is None and line.startswith("summary:")):
                values = [int(v) for v in line.split()[1:]]
                idx = events.index("Ir") if events and "Ir" in events else 0
                total = values[idx]
    if total is None:
        raise BenchError(f"{path}: no totals in callgrind output")
    return total


def count_instructions(binary, name, iterations=2, workdir=None, valgrind="valgrind", simd=None, env_extra=None):
    """Runs one benchmark under callgrind for a fixed number of iterations; returns its JSON row
    with "instructions" (per iteration, timed loop only: the benchmark zeroes the counters when
    the loop starts and dumps them when it ends, so set-up is not counted)."""
    work = tempfile.mkdtemp(prefix="impsph-cg-", dir=workdir)
    try:
        raw = os.path.join(work, "row.json")
        cmd = [valgrind, "--tool=callgrind", "--dump-instr=no", "--dump-line=no",
               f"--callgrind-out-file={os.path.join(work, 'cg.out')}", binary,
               f"--benchmark_filter={exact_filter(name)}", f"--impsph_iterations={iterations}",
               f"--benchmark_out={raw}", "--benchmark_out_format=json"]
        env = dict(os.environ)
        # Waiting OpenMP threads must sleep, not spin: spinning would add instructions that
        # depend on timing.
        env["OMP_WAIT_POLICY"] = "PASSIVE"
        if simd:
            env["IMPSPH_SIMD"] = simd
        env.update(env_extra or {})
        proc = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if proc.returncode != 0:
            raise BenchError(f"callgrind run of {name} failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
        doc = load_results(raw)
        rows = [r for r in doc["benchmarks"] if r.get("run_type", "iteration") == "iteration"]
        if len(rows) != 1:
            raise BenchError(f"{name}: expected one result row under callgrind, got {len(rows)}")
        row = rows[0]
        if row.get("error_occurred"):
            raise BenchError(f"{name}: {row.get('error_message', 'error')}")
        # Dumps are cg.out.1, cg.out.2, ...: one per timed loop; the last one is the measured run.
        dumps = sorted(glob.glob(os.path.join(work, "cg.out.*")), key=lambda p: int(p.rsplit(".", 1)[1]))
        if not dumps:
            raise BenchError(f"{name}: no callgrind dump of the timed loop (built without valgrind/callgrind.h?)")
        total = callgrind_total(dumps[-1])
        for key in ("name", "run_name"):
            if key in row:
                row[key] = plain_name(row[key])
        row["instructions"] = total / max(1, int(row.get("iterations", iterations)))
        row["instructions_total"] = total
        return row, doc.get("context", {})
    finally:
        shutil.rmtree(work, ignore_errors=True)


def instructions(binary, out, filter_regex=None, iterations=2, simd=None, log=sys.stderr):
    """Instruction counts of every selected benchmark, as benchmark JSON with "instructions"."""
    if shutil.which("valgrind") is None:
        raise BenchError("valgrind not found (apt-get install valgrind)")
    if iterations < 1:
        raise BenchError(f"iterations must be >= 1 (got {iterations})")
    names = list_benchmarks(binary, filter_regex or DEFAULT_INSTRUCTION_FILTER, iterations)
    if not names:
        raise BenchError(f"no benchmark matched the filter {filter_regex!r}")
    rows, bench_ctx = [], {}
    for k, name in enumerate(names, 1):
        print(f"[{k}/{len(names)}] {plain_name(name)}", file=log, flush=True)
        row, bench_ctx = count_instructions(binary, name, iterations, simd=simd)
        rows.append(row)
    ctx = dict(bench_ctx)
    ctx.update(machine_context())
    ctx["instruction_counter"] = "valgrind --tool=callgrind (Ir, timed loop only, per iteration)"
    ctx["valgrind_version"] = _output(["valgrind", "--version"])
    ctx["fixed_iterations"] = iterations
    doc = {"context": ctx, "benchmarks": rows}
    write_json_atomic(out, doc)
    return doc


# ---------------------------------------------------------------------------------------------
# The instruction-count gate (.ci/run): a fixed subset under callgrind against a committed baseline

GATE_BASELINE = os.path.join(ROOT, "bench", "baseline", "instructions.json")
GATE_THRESHOLD = 0.01
GATE_UPDATE_COMMAND = "tools/bench.py gate --update"
# Counted on every SIMD arch the CPU and valgrind both run: the sweeps.
GATE_PER_ARCH = r"^GradDiv/path:simd/real:(float|double)/dim:2/hdx:2/n:10000/omp:1/|" \
                r"^GradDiv/path:simd/real:float/dim:3/hdx:1\.3/n:10000/omp:1/"
# Counted once, on the first of those arches: a relaxed IMP step, an Anderson step (k = 20
# iterations each), a preconditioned step and the preconditioner's apply.
GATE_ONCE = r"^ImpIterations/real:float/dim:2/nx:100/n:10000/k:20/(solver:anderson/)?omp:1/|" \
            r"^ImpPreconditioned/real:double/dim:2/nx:100/n:10000/cfl:50/omp:1/|" \
            r"^SchurApply/real:double/dim:2/hdx:2/n:10000/omp:1/"
# The kernels' dispatch names (kernels/src/operators.cpp), best first.
SIMD_ARCHES = ("avx512", "avx2+fma", "sse2")


def arch_name(name, arch):
    """The gate's row name: the benchmark's, tagged with the arch it dispatched to."""
    return f"{name}/arch:{arch}"


def countable_arches(binary, valgrind="valgrind", candidates=SIMD_ARCHES):
    """(arches the binary starts with under valgrind, the others): valgrind hides what it cannot
    run (AVX-512) from CPUID, so the kernels refuse that arch there."""
    ok, skipped = [], []
    for arch in candidates:
        env = dict(os.environ, IMPSPH_SIMD=arch)
        proc = subprocess.run([valgrind, "-q", "--tool=none", binary, "--benchmark_list_tests",
                               "--benchmark_filter=^$"], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
        (ok if proc.returncode == 0 else skipped).append(arch)
    return ok, skipped


def gate_measure(binary, per_arch=GATE_PER_ARCH, once=GATE_ONCE, iterations=1, jobs=1, log=sys.stderr):
    """Instruction counts of the gate's set (one-thread benchmarks): per_arch benchmarks on every
    countable arch, once benchmarks on the first. Benchmark JSON whose names carry /arch:NAME."""
    from concurrent.futures import ThreadPoolExecutor
    if shutil.which("valgrind") is None:
        raise BenchError("valgrind not found (apt-get install valgrind)")
    _check_binary(binary)
    if iterations < 1:
        raise BenchError(f"iterations must be >= 1 (got {iterations})")
    arches, skipped = countable_arches(binary)
    if not arches:
        arches = [None]  # not x86: the one arch the build has
    for arch in skipped:
        print(f"gate: {arch} not counted (valgrind cannot run it; the CPU may)", file=log)
    jobs_list = []
    for regex, run_on in ((per_arch, arches), (once, arches[:1])):
        if not regex:
            continue
        names = list_benchmarks(binary, regex, iterations)
        if not names:
            raise BenchError(f"no benchmark matched {regex!r}")
        jobs_list += [(name, arch) for arch in run_on for name in names]
    if not jobs_list:
        raise BenchError("the gate's set is empty (--per-arch and --once both '')")

    def one(job):
        name, arch = job
        # One thread from the start: a set-up on the default team leaves an idle OpenMP thread
        # whose wake-ups and exit land in the counted region when callgrind runs in parallel
        # (measured: sweep counts differing by up to 1e-4 between such runs).
        row, ctx = count_instructions(binary, name, iterations, simd=arch, env_extra={"OMP_NUM_THREADS": "1"})
        print(f"  {plain_name(name)} [{ctx.get('simd_arch', arch)}]: {row['instructions']:.6g}", file=log, flush=True)
        row["name"] = row["run_name"] = arch_name(row.get("run_name", row["name"]), ctx.get("simd_arch", arch))
        return row, ctx

    print(f"gate: {len(jobs_list)} callgrind runs, {jobs} at a time", file=log, flush=True)
    wall0 = time.monotonic()
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        results = list(pool.map(one, jobs_list))
    wall_s = time.monotonic() - wall0
    ctx = dict(results[-1][1])
    ctx.pop("simd_arch", None)
    ctx.update(machine_context())
    ctx["instruction_counter"] = "valgrind --tool=callgrind (Ir, timed loop only, per iteration)"
    ctx["valgrind_version"] = _output(["valgrind", "--version"])
    ctx["fixed_iterations"] = iterations
    ctx["gate_arches"] = [a for a in arches if a]
    ctx["gate_arches_not_counted"] = skipped
    ctx["gate_jobs"] = jobs
    ctx["wall_s"] = wall_s
    return {"context": ctx, "benchmarks": [r for r, _ in results]}


def gate_check(base_doc, new_doc, threshold=GATE_THRESHOLD):
    """The gate's verdict on a measurement against the baseline. Returns (rows, failures): rows
    as compare's; failures the messages, empty when the gate passes. Every baseline benchmark
    must be measured and every measured one must be in the baseline: a renamed or dropped
    benchmark must not pass silently."""
    if threshold < 0:
        raise BenchError(f"threshold must be >= 0 (got {threshold})")
    base, new = representative_rows(base_doc), representative_rows(new_doc)
    failures = []
    common = [name for name in base if name in new]
    try:
        rows, regressions = compare(base_doc, new_doc, "instructions", threshold) if common else ([], [])
    except BenchError:  # no common benchmark has a count: each is reported below
        rows, regressions = [(name, None, None, None, "n/a") for name in common], []
    for name in regressions:
        failures.append(f"{name}: more than {100 * threshold:g}% more instructions than the baseline")
    for name, _, _, _, status in rows:
        if status == "n/a":
            side = "baseline" if metric_value(base[name], "instructions") is None else "measurement"
            failures.append(f"{name}: no instruction count in the {side}")
    for name in sorted(set(base) - set(new)):
        failures.append(f"{name}: in the baseline but not measured (renamed, removed, or its arch not countable here)")
    for name in sorted(set(new) - set(base)):
        failures.append(f"{name}: measured but not in the baseline")
    return rows, failures


# ---------------------------------------------------------------------------------------------
# Plots


def parse_name(name):
    """'GradDiv/path:simd/real:float/n:1000/real_time' -> ('GradDiv', {'path': 'simd', ...})."""
    parts = name.split("/")
    fields = {}
    for p in parts[1:]:
        key, sep, value = p.partition(":")
        if sep:
            fields[key] = value
    return parts[0], fields


def _series(rows, family, metric, x_key="particles", match=None, group=()):
    """{group values: sorted [(x, y)]} for the rows of one family."""
    out = {}
    for name, row in rows.items():
        fam, f = parse_name(name)
        if fam != family or (match and any(f.get(k) != v for k, v in match.items())):
            continue
        x = row.get(x_key)
        y = metric_value(row, metric)
        if x is None or y is None:
            continue
        out.setdefault(tuple(f.get(g, "?") for g in group), []).append((float(x), y))
    return {k: sorted(v) for k, v in sorted(out.items())}


def plot(doc, out_dir):
    """Writes PNG charts of the results into out_dir; returns the paths written."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise BenchError("matplotlib is missing (apt-get install python3-matplotlib; run with /usr/bin/python3)")

    os.makedirs(out_dir, exist_ok=True)
    rows = representative_rows(doc)
    ctx = doc.get("context", {})
    machine = ctx.get("lscpu_model") or ctx.get("cpu_model") or ""
    arch = ctx.get("simd_arch", "")
    written = []

    def save(fig, name):
        path = os.path.join(out_dir, name)
        fig.savefig(path, dpi=120, bbox_inches="tight")
        plt.close(fig)
        written.append(path)

    # Fused sweep: useful pairs/s against N, one panel per configuration.
    configs = sorted({(f.get("dim", "?"), f.get("hdx", "?")) for fam, f in map(parse_name, rows)
                      if fam == "GradDiv"})
    if configs:
        fig, axes = plt.subplots(1, len(configs), figsize=(5 * len(configs), 4), squeeze=False)
        for ax, (dim, hdx) in zip(axes[0], configs):
            series = _series(rows, "GradDiv", "items_per_second", match={"dim": dim, "hdx": hdx, "lists": None},
                             group=("path", "real", "omp"))
            colours = {("simd", "float"): "C0", ("simd", "double"): "C1",
                       ("scalar", "float"): "C2", ("scalar", "double"): "C3"}
            for (path, real, omp), pts in series.items():
                ax.plot([p[0] for p in pts], [p[1] for p in pts],
                        color=colours.get((path, real)), marker="o" if path == "simd" else "s",
                        linestyle="-" if omp == "1" else "--",
                        label=f"{path} {real}, {omp} thr")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("particles N")
            ax.set_ylabel("useful pairs / s")
            ax.set_title(f"grad_div {dim}D, h/dx = {hdx}")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7)
        fig.suptitle(f"Fused gradient+divergence sweep ({machine}, SIMD {arch})")
        save(fig, "sweep_throughput.png")

    # IMP inner iterations/s against N.
    series = _series(rows, "ImpIterations", "items_per_second", group=("real", "omp"))
    if series:
        fig, ax = plt.subplots(figsize=(6, 4))
        for (real, omp), pts in series.items():
            ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o",
                    color="C0" if real == "float" else "C1",
                    linestyle="-" if omp == "2" else ":", label=f"{real}, {omp} thr")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("particles N")
        ax.set_ylabel("IMP iterations / s")
        ax.set_title(f"2D normal impact, IMP inner iterations ({machine})")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        save(fig, "imp_iterations.png")

    # Cell-list sort: particles/s against N.
    series = _series(rows, "CellSort", "items_per_second", group=("dim", "order", "omp"))
    if series:
        fig, ax = plt.subplots(figsize=(6, 4))
        for (dim, order, omp), pts in series.items():
            ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o",
                    linestyle="-" if order == "cell" else ":", label=f"{dim}D, {order} order, {omp} thr")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("particles N")
        ax.set_ylabel("particles / s")
        ax.set_title("Cell list sort + reorder")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
        save(fig, "cell_sort.png")

    # Whole steps/s per scheme.
    steps = [(parse_name(n)[1].get("scheme", n), metric_value(r, "items_per_second"))
             for n, r in rows.items() if parse_name(n)[0] == "Steps"]
    steps = [(s, v) for s, v in steps if v is not None]
    if steps:
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.bar([s for s, _ in steps], [v for _, v in steps])
        ax.set_ylabel("steps / s")
        ax.set_title("Whole steps, 2D normal impact nx = 100, CFL 0.2")
        ax.grid(True, axis="y", alpha=0.3)
        save(fig, "steps.png")

    if not written:
        raise BenchError("nothing to plot: no GradDiv, ImpIterations, CellSort or Steps results")
    return written


# ---------------------------------------------------------------------------------------------
# The performance targets, from one result file


def _find(rows, family, **fields):
    """(name's fields, row) of the first row of the family whose name has these fields, or
    (None, None); a field given as None must be absent (e.g. solver=None: the relaxed
    ImpIterations rows, not the Anderson ones)."""
    for name, row in rows.items():
        fam, f = parse_name(name)
        if fam == family and all((k not in f) if v is None else f.get(k) == str(v) for k, v in fields.items()):
            return f, row
    return None, None


def _lookup(rows, family, **fields):
    return _find(rows, family, **fields)[1]


def _per_iteration_ns(rows, **fields):
    """Wall time of one inner iteration of an ImpIterations row (its time over its k), in ns."""
    f, row = _find(rows, "ImpIterations", **fields)
    t = metric_value(row, "real_time") if row else None
    return t / float(f.get("k", 1)) if t else None


def _sweep_inside_ns(rows, real, omp, lists=None):
    """The sweep inside the relaxed IMP row's steps (its per_sweep_ms), in ns."""
    r = _lookup(rows, "ImpIterations", real=real, nx=316, omp=omp, solver=None, lists=lists)
    v = metric_value(r, "per_sweep_ms") if r else None
    return 1e6 * v if v else None


def _anderson_extra_ns(rows, real, omp):
    """An Anderson iteration's wall time over a relaxed one's (N = 1e5), in ns."""
    a = _per_iteration_ns(rows, real=real, nx=316, omp=omp, solver="anderson")
    r = _per_iteration_ns(rows, real=real, nx=316, omp=omp, solver=None, lists=None)
    return a - r if a and r else None


def _peak(rows, dim, hdx, real="float", omp=1, lists=None):
    """(useful GFLOP/s of the SIMD sweep at N = 1e5, PeakFma's GFLOP/s) of the same file, or None."""
    r = _lookup(rows, "GradDiv", path="simd", real=real, dim=dim, hdx=hdx, n=100000, omp=omp, lists=lists)
    p = _lookup(rows, "PeakFma", real=real, omp=omp)
    u, g = (metric_value(r, "useful_gflops") if r else None), (metric_value(p, "gflops") if p else None)
    return (u, g) if u and g else None


def _product_over_triad(rows, omp):
    """The Schur product's bytes/s over the triad's, N = 1e5."""
    pr = _lookup(rows, "SchurProduct", real="double", dim=2, hdx=2, n=100000, omp=omp)
    tr = _lookup(rows, "Triad", real="double", omp=omp)
    x, y = (metric_value(r, "bytes_per_second") if r else None for r in (pr, tr))
    return x / y if x and y else None


def _assembly_in_sweeps(rows, omp):
    """The Schur set-up's assembly of G over a double GradDiv sweep, N = 1e5."""
    setup = _lookup(rows, "SchurSetup", real="double", dim=2, hdx=2, n=100000, omp=omp)
    s = _lookup(rows, "GradDiv", path="simd", real="double", dim=2, hdx=2, n=100000, omp=omp, lists=None)
    a, t = (metric_value(setup, "assembly_ms") if setup else None), (metric_value(s, "real_time") if s else None)
    return 1e6 * a / t if a and t else None


def targets(doc, base_doc=None):
    """[(description, value, goal, met)] for the performance targets (bench/README.md, "Targets
    and the current numbers") that the file has results for. Fractions of peak use the PeakFma row
    of the same file (same precision and thread count), bandwidths its Triad row; with base_doc (a
    run of the baseline build in the same session), the speed-ups over it."""
    rows = representative_rows(doc)
    base = representative_rows(base_doc) if base_doc else {}
    ips = lambda r: metric_value(r, "items_per_second") if r else None  # noqa: E731
    out = []

    def check(text, value, goal):
        out.append((text, value, goal, value is not None and value >= goal))

    def check_at_most(text, value, goal):
        out.append((text, value, -goal, value is not None and value <= goal))  # a negative goal: "<="

    def info(text, value):
        out.append((text, value, None, True))

    configs = ((2, 2, 0.33), (3, 1.3, 0.25))  # dim, h/dx, fraction of the FMA peak (float, 1 thread)
    n = 100000
    for dim, hdx, peak_goal in configs:
        sweep = dict(family="GradDiv", dim=dim, hdx=hdx, path="simd", n=n, lists=None)
        f1 = ips(_lookup(rows, **sweep, real="float", omp=1))
        if f1 is None:
            continue
        for real in ("float", "double"):
            for omp in (1, 2):
                r = _lookup(rows, **sweep, real=real, omp=omp)
                peak = _peak(rows, dim, hdx, real, omp)
                if peak:
                    ug, pg = peak
                    text = f"{dim}D h/dx={hdx} {real} {omp} thr: useful GFLOP/s {ug:.1f} / peak FMA {pg:.1f} = fraction of peak"
                    if real == "float" and omp == 1:
                        check(text, ug / pg, peak_goal)
                    else:
                        info(text, ug / pg)
                b = ips(_lookup(base, **sweep, real=real, omp=omp))
                if b and r:
                    info(f"{dim}D h/dx={hdx} {real} {omp} thr: useful pairs/s / baseline (same session)", ips(r) / b)
        d1 = ips(_lookup(rows, **sweep, real="double", omp=1))
        f2 = ips(_lookup(rows, **sweep, real="float", omp=2))
        if d1:
            check(f"{dim}D h/dx={hdx}: double / float SIMD, 1 thread", d1 / f1, 0.5)
        if f2:
            check(f"{dim}D h/dx={hdx}: 2 threads / 1 thread, float SIMD", f2 / f1, 1.8)
        s1 = ips(_lookup(rows, "GradDiv", dim=dim, hdx=hdx, path="scalar", real="float", n=n, omp=1))
        if s1 and dim == 2:
            check(f"{dim}D h/dx={hdx}: SIMD / scalar path, float, 1 thread", f1 / s1, 8.0)
    # An IMP iteration in bare sweeps of the same particles (the iteration_in_sweeps counter).
    for omp in (2, 1):
        r = _lookup(rows, "ImpIterations", real="float", nx=316, omp=omp, solver=None, lists=None)
        if r is None:
            continue
        if omp == 2:
            info("IMP iterations/s, 2D N=1e5 float, 2 threads", ips(r))
            b = ips(_lookup(base, "ImpIterations", real="float", nx=316, omp=2, solver=None, lists=None))
            if b:
                info("IMP iterations/s, 2D N=1e5 float, 2 threads / baseline (same session)", ips(r) / b)
        cost = metric_value(r, "iteration_in_sweeps")
        if cost:
            (check_at_most if omp == 2 else lambda t, v, g: info(t, v))(
                f"relaxed IMP iteration / bare sweep of the same particles, 2D N=1e5 float {omp} thr", cost, 1.25)
        full = _lookup(rows, "ImpIterations", real="float", nx=316, omp=omp, solver=None, lists="full")
        if full and ips(full):
            info(f"IMP iterations/s, lists tight / full (same file), {omp} thr", ips(r) / ips(full))
    # Anderson's cost per iteration over a relaxed one, as a fraction of a sweep: the bare sweep
    # inside the relaxed row where it has one (per_sweep_ms), else the GradDiv row of the same size.
    for real in ("float", "double"):
        for omp in (1, 2):
            extra = _anderson_extra_ns(rows, real, omp)
            s = _lookup(rows, "GradDiv", path="simd", real=real, dim=2, hdx=2, n=100000, omp=omp, lists=None)
            ts = _sweep_inside_ns(rows, real, omp) or (metric_value(s, "real_time") if s else None)
            if extra and ts:
                check_at_most(f"Anderson overhead per iteration / sweep, 2D N=1e5 {real} {omp} thr", extra / ts, 0.25)
    # The Schur preconditioner's pieces (bench_precond.cpp) in sweeps of the same particles; its
    # product against the triad's bandwidth, its assembly of G against a sweep.
    for n in (10000, 100000):
        for omp in (1, 2):
            s = _lookup(rows, "GradDiv", path="simd", real="double", dim=2, hdx=2, n=n, omp=omp, lists=None)
            ts = metric_value(s, "real_time") if s else None
            for family, what in (("SchurPairs", "neighbour pairs"), ("SchurSetup", "set-up (G, lines, coarse grid)"),
                                 ("SchurProduct", "product with K"), ("SchurApply", "application")):
                r = _lookup(rows, family, real="double", dim=2, hdx=2, n=n, omp=omp)
                t = metric_value(r, "real_time") if r else None
                if t and ts:
                    info(f"Schur preconditioner {what} / sweep, 2D N={n} double {omp} thr", t / ts)
            assembly, product = (_assembly_in_sweeps(rows, omp), _product_over_triad(rows, omp)) if n == 100000 else (None, None)
            if assembly:
                check_at_most(f"Schur preconditioner assembly of G / sweep, 2D N={n} double {omp} thr", assembly, 1.5)
            if product:
                check(f"Schur product with K, bytes/s / triad's, 2D N={n} double {omp} thr", product, 0.7)
    return out


SIDE_BY_SIDE_BEGIN = "<!-- side-by-side: begin (tools/bench.py sidebyside) -->"
SIDE_BY_SIDE_END = "<!-- side-by-side: end -->"


def _median_range(values):
    v = sorted(x for x in values if x is not None)
    if not v:
        return None
    m = v[len(v) // 2] if len(v) % 2 else 0.5 * (v[len(v) // 2 - 1] + v[len(v) // 2])
    return m, v[0], v[-1]


def _ratio(a, b):
    return a / b if a and b else None


def side_by_side(base_docs, new_docs):
    """The targets measured in interleaved rounds (base_docs[i] and new_docs[i] from one round):
    [(target, goal, base (median, min, max) or None, new (median, min, max) or None)], goal as
    ">= x" or "<= x" or "" (stated only). The base build has no counters of the sweep inside the
    IMP's step: its iteration is set against the new build's sweep with the lists of the whole
    skin (the base build's lists; its sweep is the same code), in the same round."""
    if len(base_docs) != len(new_docs) or not new_docs:
        raise BenchError("sidebyside: give as many --base files as --new files, one pair a round")
    rounds = [(representative_rows(b), representative_rows(n)) for b, n in zip(base_docs, new_docs)]
    ips = lambda r: metric_value(r, "items_per_second") if r else None  # noqa: E731
    imp = dict(real="float", nx=316)
    rows = []

    def row(target, goal, base_fn, new_fn):
        b = _median_range([base_fn(b, n) for b, n in rounds]) if base_fn else None
        rows.append((target, goal, b, _median_range([new_fn(b, n) for b, n in rounds])))

    def iteration(doc, n, omp, inside):
        return _ratio(_per_iteration_ns(doc, **imp, omp=omp, solver=None, lists=None),
                      _sweep_inside_ns(n, "float", omp, inside))

    def anderson(doc, n, omp, inside):  # inside "ms": in milliseconds, not in sweeps
        return _ratio(_anderson_extra_ns(doc, "float", omp), 1e6 if inside == "ms" else _sweep_inside_ns(n, "float", omp, inside))

    def peak(doc, dim, hdx, lists=None):
        p = _peak(doc, dim, hdx, lists=lists)
        return p[0] / p[1] if p else None

    def sweep_ratio(doc, dim, hdx, num, den):
        a, b = (ips(_lookup(doc, "GradDiv", path="simd", dim=dim, hdx=hdx, n=100000, real=r, omp=o, lists=None))
                for r, o in (num, den))
        return a / b if a and b else None

    for omp in (2, 1):
        row(f"relaxed IMP iteration / bare sweep of the same particles, float, {omp} thr", "<= 1.25" if omp == 2 else "",
            lambda b, n, o=omp: iteration(b, n, o, "full"), lambda b, n, o=omp: iteration(n, n, o, None))
    for omp in (2, 1):
        row(f"IMP iterations/s, float, {omp} thr", "",
            lambda b, n, o=omp: ips(_lookup(b, "ImpIterations", **imp, omp=o, solver=None, lists=None)),
            lambda b, n, o=omp: ips(_lookup(n, "ImpIterations", **imp, omp=o, solver=None, lists=None)))
        row(f"IMP iterations/s, float, {omp} thr: lists tight / full (--lists)", "", None,
            lambda b, n, o=omp: _ratio(*(ips(_lookup(n, "ImpIterations", **imp, omp=o, solver=None, lists=k))
                                         for k in (None, "full"))))
    for dim, hdx, goal in ((2, 2, 0.33), (3, 1.3, 0.25)):
        row(f"{dim}D sweep, float, 1 thr: useful FLOP/s / PeakFma", f">= {goal:g}",
            lambda b, n, d=dim, h=hdx: peak(b, d, h), lambda b, n, d=dim, h=hdx: peak(n, d, h))
        row(f"{dim}D sweep, float, 1 thr, the lists of an implicit step (lists:tight): the same", "",
            None, lambda b, n, d=dim, h=hdx: peak(n, d, h, "tight"))
        row(f"{dim}D sweep, float, 1 thr: useful pairs/s, lists:tight / the whole skin", "", None,
            lambda b, n, d=dim, h=hdx: _ratio(*(ips(_lookup(n, "GradDiv", path="simd", real="float", dim=d, hdx=h,
                                                               n=100000, omp=1, lists=k)) for k in ("tight", None))))
    for omp in (1, 2):
        row(f"Anderson (depth 20) overhead per iteration / sweep, float, {omp} thr", "<= 0.25",
            lambda b, n, o=omp: anderson(b, n, o, "full"), lambda b, n, o=omp: anderson(n, n, o, None))
        row(f"Anderson (depth 20) overhead per iteration, ms, float, {omp} thr", "",
            lambda b, n, o=omp: anderson(b, None, o, "ms"), lambda b, n, o=omp: anderson(n, None, o, "ms"))
    for omp in (1, 2):
        row(f"Schur product with K: bytes/s / triad's, double, {omp} thr", ">= 0.7", None,
            lambda b, n, o=omp: _product_over_triad(n, o))
        row(f"Schur assembly of G / sweep of the same particles, double, {omp} thr", "<= 1.5", None,
            lambda b, n, o=omp: _assembly_in_sweeps(n, o))
    for dim, hdx in ((2, 2), (3, 1.3)):
        row(f"{dim}D sweep: double / float, 1 thr", ">= 0.5",
            lambda b, n, d=dim, h=hdx: sweep_ratio(b, d, h, ("double", 1), ("float", 1)),
            lambda b, n, d=dim, h=hdx: sweep_ratio(n, d, h, ("double", 1), ("float", 1)))
        row(f"{dim}D sweep: 2 thr / 1 thr, float", ">= 1.8",
            lambda b, n, d=dim, h=hdx: sweep_ratio(b, d, h, ("float", 2), ("float", 1)),
            lambda b, n, d=dim, h=hdx: sweep_ratio(n, d, h, ("float", 2), ("float", 1)))
    return rows


def format_side_by_side(rows, labels=("base", "now")):
    def cell(v):
        if v is None:
            return "-"
        m, lo, hi = v
        return f"{m:.3g} ({lo:.3g}-{hi:.3g})" if lo != hi else f"{m:.3g}"

    def met(goal, v):
        if not goal or v is None:
            return ""
        bound = float(goal.split()[1])
        return "met" if (v[0] >= bound if goal.startswith(">=") else v[0] <= bound) else "**not met**"

    out = [f"| target (N = 1e5) | goal | {labels[0]} | {labels[1]} | |", "|---|---|---|---|---|"]
    for target, goal, b, n in rows:
        out.append(f"| {target} | {goal} | {cell(b)} | {cell(n)} | {met(goal, n)} |")
    return "\n".join(out)


def format_targets(results):
    lines = []
    for text, value, goal, met in results:
        v = "-" if value is None else f"{value:.4g}"
        if goal is None:
            lines.append(f"         {text}: {v}")
        else:
            bound = f"<= {-goal:g}" if goal < 0 else f">= {goal:g}"
            lines.append(f"{'MET    ' if met else 'NOT MET'}  {text}: {v} (target {bound})")
    return "\n".join(lines)

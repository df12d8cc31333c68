"""Running the impsph driver and reading what it writes."""
import csv
import json
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


SCENE = "normal-impact"  # the studies' scene unless one is given


def default_binary():
    return os.environ.get("IMPSPH", os.path.join(ROOT, "build", "driver", "impsph"))


def scene_names(binary):
    """The scenes this impsph offers, from `impsph run --help` (its positional `scene {a|b|c}`)."""
    proc = subprocess.run([binary, "run", "--help"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    match = re.search(r"^\s*scene \{([^}]*)\}", proc.stdout, re.MULTILINE)
    return match.group(1).split("|") if match else []


# Statuses of a run that reached its end: "suspect" (exit 4) finished too, with unconverged steps or
# a state energy beyond --energy-bound, which the studies measure rather than discard.
FINISHED = ("ok", "suspect")


def finished(summary):
    """Whether the run of this summary.json reached its end (ok or suspect)."""
    return summary is not None and summary.get("status") in FINISHED


def run(binary, out, args, quiet=True, check=True, scene=SCENE):
    """Runs `impsph run SCENE ARGS --out OUT`; returns (exit code, summary dict or None)."""
    # The study owns its run directories: a run again replaces the last one's files.
    cmd = [binary, "run", scene, *[str(a) for a in args], "--out", out, "--overwrite"]
    if quiet:
        cmd.append("--quiet")
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if proc.returncode not in (0, 3, 4):  # ok, diverged, suspect: results to report
        sys.stderr.write(proc.stderr)
        if check:
            raise RuntimeError(f"impsph failed ({proc.returncode}): {' '.join(cmd)}")
    return proc.returncode, read_summary(out)


def read_summary(directory):
    """A run directory's summary.json as a dict, or None when there is none."""
    path = os.path.join(directory, "summary.json")
    if not os.path.exists(path):
        return None
    with open(path) as f:
        return json.load(f)


def read_csv(path):
    """Reads a CSV into a dict of column name -> list of floats."""
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        cols = {name: [] for name in reader.fieldnames}
        for row in reader:
            for k, v in row.items():
                cols[k].append(float(v))
    return cols


def max_state_drift(directory):
    """max over a run's rows of energy.csv of |E - E0| / E0 (E the state energy)."""
    e = read_csv(os.path.join(directory, "energy.csv"))["E"]
    return max(abs(v - e[0]) for v in e) / abs(e[0])


def write_csv(path, header, rows):
    tmp = path + ".tmp"
    with open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)
    os.replace(tmp, path)

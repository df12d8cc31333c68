"""Running the impsph driver and reading what it writes."""
import csv
import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def default_binary():
    return os.environ.get("IMPSPH", os.path.join(ROOT, "build", "driver", "impsph"))


def run(binary, out, args, quiet=True, check=True):
    """Runs `impsph run normal-impact ARGS --out OUT`; returns (exit code, summary dict or None)."""
    # The study owns its run directories: a run again replaces the last one's files.
    cmd = [binary, "run", "normal-impact", *[str(a) for a in args], "--out", out, "--overwrite"]
    if quiet:
        cmd.append("--quiet")
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if proc.returncode not in (0, 3):
        sys.stderr.write(proc.stderr)
        if check:
            raise RuntimeError(f"impsph failed ({proc.returncode}): {' '.join(cmd)}")
    summary_path = os.path.join(out, "summary.json")
    summary = None
    if os.path.exists(summary_path):
        with open(summary_path) as f:
            summary = json.load(f)
    return proc.returncode, summary


def read_csv(path):
    """Reads a CSV into a dict of column name -> list of floats."""
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        cols = {name: [] for name in reader.fieldnames}
        for row in reader:
            for k, v in row.items():
                cols[k].append(float(v))
    return cols


def write_csv(path, header, rows):
    tmp = path + ".tmp"
    with open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)
    os.replace(tmp, path)

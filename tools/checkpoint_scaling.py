#!/usr/bin/python3
"""Checkpoint size, write and read bandwidth under mpirun -np 1, 2, 3, and the model for 1e9
particles: writes docs/checkpoint_scaling.csv (docs/scaling.md, "Checkpoints").

  tools/checkpoint_scaling.py [--build build] [--particles 4000000] [--repeats 3] [--out CSV]

Rows (column kind):
  format     a real checkpoint of impsph (2D and 3D, double and float, a few steps): its bytes
             per particle, from the header (payload minus head, over the particle count)
  measured   build/tests/checkpoint_io bandwidth: PARTICLES particles of the 3D double
             checkpoint's bytes per particle, each rank an even share; write (to a temporary,
             fsync, rename) and read back (every rank its slice, the CRC-32 verified) timed
             between barriers; peak_rss_mib is the largest resident size of any rank,
             rss_beyond_share_mib that less the bytes of a rank's share (bytes_per_rank)
  model      1e9 particles (3D double) on 1000 ranks: file bytes, bytes a rank holds, what a
             restart adds to them (restart_extra_bytes_per_rank: the sorted copy of its ids, 4
             bytes a particle, and one 8 MiB block of the id bitmap), and the time at the stated
             aggregate file-system bandwidth fs_gbps (write and read alike)
The file written is read back at once: reads come from the page cache, not the disk.
"""
import argparse
import csv
import os
import struct
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ENV = dict(os.environ, OMP_NUM_THREADS="1", OMP_WAIT_POLICY="PASSIVE", OMPI_ALLOW_RUN_AS_ROOT="1",
           OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
FORMATS = [("2d_double", ["--nx", "32"]), ("2d_float", ["--nx", "32", "--precision", "float"]),
           ("3d_double", ["--dim", "3", "--nx", "10"]), ("3d_float", ["--dim", "3", "--nx", "10", "--precision", "float"])]
MODEL_PARTICLES, MODEL_RANKS, MODEL_FS_GBPS = 10**9, 1000, (1, 10, 100)
FIELDS = ["kind", "case", "ranks", "particles", "bytes_per_particle", "file_bytes", "write_s", "read_s", "write_mbps",
          "read_mbps", "peak_rss_mib", "rss_beyond_share_mib", "bytes_per_rank", "restart_extra_bytes_per_rank", "fs_gbps"]


def bytes_per_particle(impsph, args, tmp):
    out = Path(tmp) / ("fmt_" + "_".join(args))
    subprocess.run([impsph, "run", "normal-impact", *args, "--steps", "1", "--checkpoint-every", "1", "--quiet",
                    "--out", str(out)], check=True, env=ENV)
    data = (out / "checkpoint_000001.impsph").read_bytes()
    version, = struct.unpack_from("<I", data, 8)
    assert version == 5, version
    payload, particles, head = struct.unpack_from("<QQQ", data, 24)
    return particles, (payload - head) // particles


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default=str(ROOT / "build"))
    ap.add_argument("--particles", type=int, default=4_000_000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "docs" / "checkpoint_scaling.csv"))
    a = ap.parse_args()
    build = Path(a.build)
    impsph, io = build / "driver" / "impsph", build / "tests" / "checkpoint_io"
    rows = []
    with tempfile.TemporaryDirectory(prefix="impsph_ckpt_scaling_", dir=str(build)) as tmp:
        bpp = {}
        for case, args in FORMATS:
            n, b = bytes_per_particle(str(impsph), args, tmp)
            bpp[case] = b
            rows.append({"kind": "format", "case": case, "ranks": 1, "particles": n, "bytes_per_particle": b})
        b = bpp["3d_double"]
        for ranks in (1, 2, 3):
            for _ in range(a.repeats):
                r = subprocess.run(["mpirun", "--oversubscribe", "-np", str(ranks), str(io), "bandwidth", tmp,
                                    str(a.particles), str(b)], check=True, env=ENV, capture_output=True, text=True,
                                   stdin=subprocess.DEVNULL, timeout=600)
                R, n, size, w, rd, rss = r.stdout.strip().split(",")
                size, w, rd = int(size), float(w), float(rd)
                rows.append({"kind": "measured", "case": "3d_double", "ranks": int(R), "particles": int(n),
                             "bytes_per_particle": b, "file_bytes": size, "write_s": w, "read_s": rd,
                             "write_mbps": round(size / w / 1e6, 1), "read_mbps": round(size / rd / 1e6, 1),
                             "peak_rss_mib": float(rss), "bytes_per_rank": size // int(R),
                             "rss_beyond_share_mib": round(float(rss) - size / int(R) / 2**20, 1)})
        size = MODEL_PARTICLES * b
        for gbps in MODEL_FS_GBPS:
            t = round(size / (gbps * 1e9), 1)
            rows.append({"kind": "model", "case": "3d_double", "ranks": MODEL_RANKS, "particles": MODEL_PARTICLES,
                         "bytes_per_particle": b, "file_bytes": size, "write_s": t, "read_s": t,
                         "bytes_per_rank": size // MODEL_RANKS, "fs_gbps": gbps,
                         "restart_extra_bytes_per_rank": 4 * MODEL_PARTICLES // MODEL_RANKS + 2**23})
    with open(a.out, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    print(f"wrote {a.out}: {len(rows)} rows")


if __name__ == "__main__":
    main()

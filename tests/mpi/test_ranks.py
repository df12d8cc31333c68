#!/usr/bin/python3
"""Distributed runs (mpirun -np 1, 2, 3) against each other: the same job on any rank count.

Run by ctest with IMPSPH (the command) and MPIEXEC (mpirun) in the environment. Every run is
small (a few hundred particles, a few steps) and under a timeout, so a rank left waiting fails
the test instead of hanging it.

Bounds: the ranks add their partial sums in rank order, so a rank count changes only the rounding
of the global sums (energies, powers, residual norms, Anderson's Gram matrix); the fixed points
are converged to --tol 1e-10 (or iterated a fixed number of times), so that rounding is not
amplified beyond a few hundred ulps over a few steps: 1e-12 relative in double, 1e-5 in float
(float's epsilon 6e-8 times the same amplification).
"""
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest
from pathlib import Path

IMPSPH = os.environ["IMPSPH"]
MPIEXEC = os.environ.get("MPIEXEC", "mpirun")
TIMEOUT = 120  # s: a hung rank fails the test
ENV = dict(os.environ, OMP_NUM_THREADS="1", OMP_WAIT_POLICY="PASSIVE", OMPI_ALLOW_RUN_AS_ROOT="1",
           OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMPI_MCA_rmaps_base_oversubscribe="1")


def mpirun(ranks, args):
    cmd = [MPIEXEC, "--oversubscribe", "-np", str(ranks), IMPSPH] + args
    # mpirun forwards its stdin to rank 0: never the test runner's.
    return subprocess.run(cmd, env=ENV, capture_output=True, text=True, timeout=TIMEOUT, stdin=subprocess.DEVNULL)


def table(path):
    lines = Path(path).read_text().splitlines()
    return lines[0].split(","), [[float(v) for v in line.split(",")] for line in lines[1:]]


class Ranks(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="impsph_mpi_")
        cls.root = Path(cls.tmp.name)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def run_ok(self, ranks, args, name):
        out = self.root / f"{name}_np{ranks}"
        r = mpirun(ranks, ["run"] + args + ["--quiet", "--out", str(out)])
        self.assertEqual(r.returncode, 0, f"np {ranks}: {r.stderr}")
        return out

    def assert_close(self, a, b, rel, what):
        ha, ra = table(a)
        hb, rb = table(b)
        self.assertEqual(ha, hb)
        self.assertEqual(len(ra), len(rb), what)
        for c, name in enumerate(ha):
            if name == "iters":
                bound = 0.0  # the same iterations: a rank count must not change a convergence decision
            elif name == "residual":
                # The last update of a converged fixed point, a difference of two states of order
                # one: its error is the states' rounding in absolute terms, not relative to it.
                bound = rel
            else:
                # Relative to the column's scale: a power that passes through zero has no
                # relative error of its own.
                bound = rel * max(max(abs(row[c]) for row in ra), 1e-300)
            for k, (x, y) in enumerate(zip(ra, rb)):
                self.assertLessEqual(abs(x[c] - y[c]), bound, f"{what}: {name} in row {k}: {x[c]!r} vs {y[c]!r}")

    def agree(self, name, args, rel, ranks=(2, 3), distributed=()):
        """distributed: options of distributed runs only, given to np > 1 (np 1 refuses them)."""
        one = self.run_ok(1, args, name)
        for r in ranks:
            other = self.run_ok(r, args + list(distributed), name)
            self.assert_close(one / "energy.csv", other / "energy.csv", rel, f"{name} np 1 vs np {r}")
            s = json.loads((other / "summary.json").read_text())
            self.assertEqual(s["status"], "ok")
            self.assertEqual(s["ranks"], r)
            self.assertEqual(s["particles"], json.loads((one / "summary.json").read_text())["particles"])
        return one

    def test_relaxation_cfl1_double(self):
        self.agree("relax", ["normal-impact", "--nx", "20", "--cfl", "1", "--steps", "5", "--solver", "relax",
                             "--tol", "1e-10", "--max-iters", "100", "--dt-control", "fixed"], 1e-12)

    def test_anderson_cfl2_double(self):
        self.agree("anderson", ["normal-impact", "--nx", "20", "--cfl", "2", "--steps", "5", "--solver", "anderson",
                                "--tol", "1e-10", "--max-iters", "200", "--dt-control", "fixed"], 1e-12)

    def test_float_3d(self):
        self.agree("float", ["normal-impact", "--dim", "3", "--nx", "8", "--cfl", "1", "--steps", "4", "--precision",
                             "float", "--tol", "1e-6", "--dt-control", "fixed"], 1e-5)

    def test_periodic_taylor_green(self):
        self.agree("tg", ["taylor-green", "--nx", "16", "--cfl", "1", "--steps", "4", "--tol", "1e-10",
                          "--dt-control", "fixed"], 1e-12)

    def test_rebalance_every_step(self):
        # Threshold 0: a new partition at nearly every step's first sort (any imbalance), so
        # particles migrate between ranks many times; the results must not notice.
        self.agree("rebalance", ["taylor-green", "--nx", "16", "--cfl", "2", "--steps", "6", "--tol", "1e-10",
                                 "--solver", "anderson", "--dt-control", "fixed"], 1e-12,
                   distributed=["--rebalance-threshold", "0"])
        # On one process it would change nothing: refused, once.
        r = mpirun(1, ["run", "taylor-green", "--nx", "8", "--rebalance-threshold", "0", "--quiet", "--out",
                       str(self.root / "one_process_threshold")])
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertEqual(r.stderr.count("--rebalance-threshold applies to distributed runs"), 1, r.stderr)
        r = mpirun(2, ["run", "taylor-green", "--nx", "8", "--rebalance-threshold", "-1", "--quiet", "--out",
                       str(self.root / "bad_threshold")])
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertEqual(r.stderr.count("rebalance-threshold"), 1, r.stderr)

    def test_explicit_rk4(self):
        self.agree("rk4", ["normal-impact", "--nx", "20", "--cfl", "0.5", "--steps", "5", "--scheme", "rk4",
                           "--dt-control", "fixed"], 1e-12)

    def test_newton_adaptive(self):
        self.agree("newton", ["normal-impact", "--nx", "16", "--cfl", "3", "--steps", "4", "--solver", "newton",
                              "--tol", "1e-10", "--max-iters", "60"], 1e-12, ranks=(2,))

    def test_restart_on_other_rank_counts(self):
        args = ["normal-impact", "--nx", "20", "--cfl", "2", "--steps", "8", "--solver", "anderson", "--tol",
                "1e-10", "--max-iters", "200", "--dt-control", "fixed"]
        whole = self.run_ok(2, args, "whole")
        ck = self.run_ok(2, args + ["--checkpoint-every", "4", "--keep-checkpoints", "0"], "ck")
        for r in (1, 2, 3):
            out = self.root / f"cont_np{r}"
            res = mpirun(r, ["run", "--restart", str(ck / "checkpoint_000004.impsph"), "--quiet", "--out", str(out)])
            self.assertEqual(res.returncode, 0, f"restart on np {r}: {res.stderr}")
            self.assert_close(whole / "energy.csv", out / "energy.csv", 1e-12, f"continued on np {r}")
            if r == 2:  # the same rank count: byte for byte
                self.assertEqual((whole / "energy.csv").read_bytes(), (out / "energy.csv").read_bytes())
                self.assertEqual((whole / "solver.csv").read_bytes(), (out / "solver.csv").read_bytes())

    def test_version4_fixture(self):
        # A version-4 checkpoint of two ranks (tests/fixtures/make_checkpoint_v4.sh), read by
        # every rank's slice: on two ranks the tables continue byte for byte, on 1 and 3 within
        # rounding.
        fixture = Path(__file__).resolve().parent.parent / "fixtures" / "checkpoint_v4_np2"
        for r in (1, 2, 3):
            src = self.root / f"v4_src_np{r}"
            shutil.copytree(fixture, src)
            out = self.root / f"v4_cont_np{r}"
            res = mpirun(r, ["run", "--restart", str(src / "checkpoint_000003.impsph"), "--quiet", "--out", str(out)])
            self.assertEqual(res.returncode, 0, f"restart on np {r}: {res.stderr}")
            self.assert_close(fixture / "energy.csv", out / "energy.csv", 1e-12, f"continued on np {r}")
            if r == 2:
                for t in ("energy.csv", "solver.csv", "residuals.csv"):
                    self.assertEqual((fixture / t).read_bytes(), (out / t).read_bytes(), t)

    def test_bad_input_one_message_exit_2(self):
        for r in (2, 3):
            out = self.root / f"bad_np{r}"
            res = mpirun(r, ["run", "normal-impact", "--nx", "10", "--hdx", "0.4", "--quiet", "--out", str(out)])
            self.assertEqual(res.returncode, 2, res.stderr)
            self.assertEqual(res.stderr.count("impsph:"), 1, res.stderr)
            self.assertIn("no neighbour", res.stderr)

    def test_preconditioner_refused_distributed(self):
        # The Schur preconditioner's operators are assembled on one process only: refused, once.
        res = mpirun(2, ["run", "normal-impact", "--nx", "10", "--steps", "1", "--solver", "newton",
                         "--preconditioner", "schur", "--quiet", "--out", str(self.root / "pc_np2")])
        self.assertEqual(res.returncode, 2, res.stderr)
        self.assertEqual(res.stderr.count("impsph:"), 1, res.stderr)
        self.assertIn("--preconditioner schur is not available in distributed runs", res.stderr)

    def test_error_of_one_rank_ends_all(self):
        # Only rank 0 touches the output directory: its failure there must end every rank with
        # the status one process has, and one message.
        blocker = self.root / "a_file"
        blocker.write_text("")
        args = ["run", "normal-impact", "--nx", "10", "--steps", "1", "--quiet", "--out", str(blocker / "out")]
        one = subprocess.run([IMPSPH] + args, env=ENV, capture_output=True, text=True, timeout=TIMEOUT)
        self.assertNotEqual(one.returncode, 0)
        for r in (2, 3):
            res = mpirun(r, args)
            self.assertEqual(res.returncode, one.returncode, res.stderr)
            self.assertEqual(res.stderr.count("impsph:"), 1, res.stderr)
            self.assertIn("cannot create output directory", res.stderr)

    def test_divergence_exit_3_everywhere(self):
        for r in (2, 3):
            out = self.root / f"div_np{r}"
            res = mpirun(r, ["run", "normal-impact", "--nx", "12", "--scheme", "symplectic", "--cfl", "8", "--steps",
                             "200", "--dt-control", "fixed", "--quiet", "--out", str(out)])
            self.assertEqual(res.returncode, 3, res.stderr)
            self.assertEqual(res.stderr.count("impsph:"), 1, res.stderr)
            self.assertIn("diverged at step", res.stderr)
            self.assertEqual(json.loads((out / "summary.json").read_text())["status"], "diverged")

    def test_sigint_interrupts_every_rank(self):
        # Ctrl-C to mpirun reaches the ranks (as SIGTERM, from Open MPI): the run ends
        # "interrupted" with exit code 130 in summary.json, but mpirun itself returns 1, as the
        # README says.
        for r in (2, 3):
            out = self.root / f"sigint_np{r}"
            cmd = [MPIEXEC, "--oversubscribe", "-np", str(r), IMPSPH, "run", "normal-impact", "--nx", "8", "--tol",
                   "1e-150", "--max-iters", "10000000", "--dt-control", "fixed", "--quiet", "--out", str(out)]
            p = subprocess.Popen(cmd, env=ENV, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True)
            try:
                deadline = time.monotonic() + 60
                summary = out / "summary.json"
                while not (summary.exists() and '"running"' in summary.read_text()):
                    self.assertLess(time.monotonic(), deadline, "the run did not start")
                    time.sleep(0.05)
                time.sleep(0.3)  # inside step 1's fixed-point loop
                p.send_signal(signal.SIGINT)
                _, err = p.communicate(timeout=30)
            finally:
                if p.poll() is None:
                    p.kill()
                    p.wait()
            self.assertEqual(p.returncode, 1, err)
            j = json.loads((out / "summary.json").read_text())
            self.assertEqual(j["status"], "interrupted", err)
            self.assertEqual(j["exit_code"], 130)
            self.assertEqual(j["steps"], 0)  # step 1 rolled back
            self.assertIn("interrupted by SIG", j["message"])

    def test_parallel_vtk(self):
        out = self.run_ok(3, ["normal-impact", "--nx", "12", "--cfl", "1", "--steps", "2", "--vtk-every", "1",
                              "--dt-control", "fixed"], "vtk")
        pvd = (out / "particles.pvd").read_text()
        self.assertEqual(pvd.count(".pvtp"), 3)  # steps 0, 1, 2
        doc = (out / "vtk" / "particles_000002.pvtp").read_text()
        for r in range(3):
            piece = f"particles_000002_r{r}.vtp"
            self.assertIn(f'Source="{piece}"', doc)
            self.assertTrue((out / "vtk" / piece).exists())

    def test_info_reports_mpi(self):
        res = subprocess.run([MPIEXEC, "--oversubscribe", "-np", "2", IMPSPH, "info"], env=ENV, capture_output=True,
                             text=True, timeout=TIMEOUT, stdin=subprocess.DEVNULL)
        self.assertEqual(res.returncode, 0, res.stderr)
        self.assertIn("ranks: 2", res.stdout)
        self.assertIn("Open MPI", res.stdout)
        self.assertEqual(res.stdout.count("impsph 0.1.0"), 1)


if __name__ == "__main__":
    unittest.main(verbosity=2)

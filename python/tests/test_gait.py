"""A run with a [gait] from Python carries what `run --json` and trajectory.csv carry: the work
column W and the summary's gait object (docs/model.md §9). Run like test_hydroring.py (after
`cargo build --release` and `pip install ./python`); needs only numpy and pytest."""

import json
import math
import os
import subprocess
from pathlib import Path

import numpy as np

import hydroring

REPO = Path(__file__).resolve().parents[2]
BIN = os.environ.get("HYDRORING_BIN", str(REPO / "target" / "release" / "hydroring"))
LOOP = REPO / "validation" / "gaits" / "loop-free.toml"
T_END = 2 * math.pi  # one cycle


def cli(*args):
    p = subprocess.run([BIN, *map(str, args)], capture_output=True, text=True, cwd=REPO)
    assert p.returncode == 0, p.stderr
    return p.stdout


def test_a_gait_run_has_the_work_column_and_the_gait_object_of_the_cli(tmp_path):
    out = cli("run", LOOP, "--t-end", T_END, "--samples", 41, "--out", tmp_path, "--json")
    with open(tmp_path / "trajectory.csv") as f:
        header = f.readline().strip().split(",")
    expected = np.loadtxt(tmp_path / "trajectory.csv", delimiter=",", skiprows=1)
    summary = json.loads(out)
    r = hydroring.run(LOOP, t_end=T_END, samples=41)
    assert r.columns == header and header[-1] == "W"
    np.testing.assert_allclose(r.data, expected, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(r.work, expected[:, -1], rtol=1e-14, atol=1e-14)
    assert r.gait == summary["gait"] and r.summary["gait"] == summary["gait"]
    assert r.q.shape[1] == 5  # x0, y0, theta1..3: the W column is not a coordinate
    # Independent of the code's bookkeeping: W starts at 0 and balances the energy, E − E0 = W
    # (docs/model.md §9), to the method's tolerance (rk45 at 1e-10).
    e = r.invariants["E"]
    assert r.work[0] == 0.0
    scale = max(np.abs(r.work).max(), abs(e[0]))
    assert np.abs(e - e[0] - r.work).max() / scale < 1e-6
    assert r.gait["cycles"] == 1 and r.gait["rotation_per_cycle"] < -0.005


def test_a_run_without_gait_has_neither():
    r = hydroring.run(REPO / "validation" / "figures" / "fig05.toml", t_end=1.0, samples=11)
    assert r.work is None and r.gait is None and "W" not in r.columns

"""The Python package against the command line: the same trajectories, matrices, messages and
sweep tables. Run from the repository after `cargo build --release` (the CLI binary is
target/release/hydroring, or $HYDRORING_BIN) and `pip install ./python`."""

import json
import multiprocessing
import os
import subprocess
import sys
import threading
import time
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import hydroring
import hydroring.dask

REPO = Path(__file__).resolve().parents[2]
BIN = os.environ.get("HYDRORING_BIN", str(REPO / "target" / "release" / "hydroring"))
FIG = REPO / "validation" / "figures"
SMOKE = REPO / "validation" / "sweeps" / "smoke.toml"


def cli(*args, check=True):
    p = subprocess.run([BIN, *map(str, args)], capture_output=True, text=True, cwd=REPO)
    if check:
        assert p.returncode == 0, p.stderr
    return p


def cli_error(*args):
    """(exit status, message) of a failing command: stderr is 'error: MESSAGE'."""
    p = cli(*args, check=False)
    assert p.stderr.startswith("error: "), p.stderr
    return p.returncode, p.stderr[len("error: ") :].rstrip("\n")


def without_cost(summary):
    s = json.loads(json.dumps(summary))
    del s["stats"]["wall_seconds"]
    return s


@pytest.mark.parametrize(
    "fig, variant, locked",
    [("fig05", "coupled", "total"), ("fig07", "coupled", "total"), ("fig05", "locked", "bodies")],
)
def test_run_equals_the_cli_trajectory(tmp_path, fig, variant, locked):
    path = FIG / f"{fig}.toml"
    cli("run", path, "--variant", variant, "--locked-momentum", locked, "--out", tmp_path)
    with open(tmp_path / "trajectory.csv") as f:
        header = f.readline().strip().split(",")
    expected = np.loadtxt(tmp_path / "trajectory.csv", delimiter=",", skiprows=1)
    r = hydroring.run(path, variant=variant, locked_momentum=locked)
    assert r.columns == header
    np.testing.assert_allclose(r.data, expected, rtol=1e-14, atol=1e-14)
    cols = {c: k for k, c in enumerate(header)}
    np.testing.assert_array_equal(r.t, expected[:, 0])
    np.testing.assert_array_equal(r.com, expected[:, [cols["com_x"], cols["com_y"]]])
    np.testing.assert_array_equal(r.invariants["E_body"], expected[:, cols["E_body"]])
    assert r.q.shape == r.qdot.shape == (len(r.t), 5)  # x0, y0, theta1..3 (free ring, n = 3)
    with open(tmp_path / "summary.json") as f:
        assert without_cost(r.summary) == without_cost(json.load(f))
    df = r.to_pandas()
    assert list(df.columns) == header and len(df) == len(r.t)


def test_run_takes_a_dict_and_overrides(tmp_path):
    with open(FIG / "fig05.toml", "rb") as f:
        scenario = tomllib.load(f)
    scenario["run"]["t_end"] = 3
    a = hydroring.run(scenario, samples=31, rtol=1e-9)
    b = hydroring.run(FIG / "fig05.toml", t_end=3, samples=31, method={"integrator": "rk45", "rtol": 1e-9, "atol": 1e-12})
    np.testing.assert_array_equal(a.data, b.data)
    assert a.summary["method"]["rtol"] == 1e-9 and len(a.t) == 31


@pytest.mark.parametrize("model", ["multipole", "far-field"])
def test_added_mass_equals_the_cli(tmp_path, model):
    cyl = np.array([[0.0, 0.0, 1.0], [2.5, 0.3, 0.8], [-0.4, 2.9, 1.2]])
    layout = tmp_path / "layout.toml"
    layout.write_text("cylinders = [\n" + "".join(f"  {{x = {x!r}, y = {y!r}, r = {r!r}}},\n" for x, y, r in cyl.tolist()) + "]\n")
    out = json.loads(cli("added-mass", "--cylinders", layout, "--added-mass", model, "--json").stdout)
    m = hydroring.added_mass(cyl, model=model)
    assert m.shape == (6, 6)
    np.testing.assert_array_equal(m, np.array(out["added_mass"]))


def test_mass_equals_the_cli():
    out = json.loads(cli("mass", FIG / "fig07.toml", "--json").stdout)
    m = hydroring.mass(FIG / "fig07.toml")
    for k in ("centres", "added_mass", "mass"):
        np.testing.assert_array_equal(m[k], np.array(out[k]))
    assert hydroring.models() == ["far-field", "decoupled", "multipole"]


def test_every_method_file_is_built_in_and_runs_like_the_cli(tmp_path):
    files = sorted(p.stem for p in (REPO / "methods").glob("*.toml"))
    assert sorted(hydroring.methods()) == files
    # A composed method (typed base kind and scheme in its file), by name, against the CLI.
    cli("run", FIG / "fig07.toml", "--method", "triple-jump", "--t-end", 2, "--samples", 5, "--out", tmp_path)
    expected = np.loadtxt(tmp_path / "trajectory.csv", delimiter=",", skiprows=1)
    r = hydroring.run(FIG / "fig07.toml", method="triple-jump", t_end=2, samples=5)
    np.testing.assert_allclose(r.data, expected, rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize(
    "method, fig, variant",
    [
        ("energy-momentum", "fig07", "coupled"),
        ("energy-momentum", "fig05", "locked"),
        ("adaptive-gauss4", "fig07", "coupled"),
        ("adaptive-gauss4", "fig05", "locked"),
    ],
)
def test_energy_momentum_and_adaptive_run_like_the_cli(tmp_path, method, fig, variant):
    """Both kinds of issue 23 by name, coupled and locked (fig. 5 locked total: the run on which
    the energy-momentum method once diverged at t = 9.21), against the CLI; and what theory says
    of them: energy-momentum keeps E, h, p_x, p_y to round-off, adaptive keeps h, p_x, p_y to
    round-off and reports its step range dt_min <= dt_max."""
    path = FIG / f"{fig}.toml"
    args = ["--method", method, "--variant", variant, "--locked-momentum", "total"]
    cli("run", path, *args, "--t-end", 12, "--samples", 13, "--out", tmp_path)
    expected = np.loadtxt(tmp_path / "trajectory.csv", delimiter=",", skiprows=1)
    r = hydroring.run(path, method=method, variant=variant, locked_momentum="total", t_end=12, samples=13)
    np.testing.assert_allclose(r.data, expected, rtol=1e-14, atol=1e-14)
    with open(tmp_path / "summary.json") as f:
        assert without_cost(r.summary) == without_cost(json.load(f))
    inv = r.summary["invariants"]
    drift = inv["max_abs_drift"]
    assert all(drift[k] <= 1e-12 for k in ("h", "px", "py")), drift
    stats = r.summary["stats"]
    if method == "energy-momentum":
        assert inv["max_rel_drift"]["E"] <= 1e-12, inv
    else:
        assert 0 < stats["dt_min"] <= stats["dt_max"], stats


def test_bad_input_raises_with_the_cli_message(tmp_path):
    text = (FIG / "fig05.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("epsilon = 0.5", "epsilon = -1"))
    code, msg = cli_error("run", bad, "--out", tmp_path / "o")
    assert code == 2 and "system.epsilon" in msg
    with pytest.raises(ValueError) as e:
        hydroring.run(bad)
    assert str(e.value) == msg
    typo = tmp_path / "typo.toml"
    typo.write_text(text.replace("[run]", "[run]\nt_ned = 4"))
    code, msg = cli_error("run", typo, "--out", tmp_path / "o")
    with pytest.raises(ValueError) as e:
        hydroring.run(typo)
    assert code == 2 and str(e.value) == msg
    with pytest.raises(OSError):
        hydroring.run(tmp_path / "missing.toml")
    with pytest.raises(ValueError, match="t_end: must be finite and > 0, got -1"):
        hydroring.run(FIG / "fig05.toml", t_end=-1)
    with pytest.raises(ValueError, match="unknown keyword argument"):
        hydroring.run(FIG / "fig05.toml", tend=1)
    with pytest.raises(ValueError, match="expected coupled, decoupled or locked"):
        hydroring.run(FIG / "fig05.toml", variant="rigid")
    with pytest.raises(ValueError, match="dt: does not apply to integrator rk45"):
        hydroring.run(FIG / "fig05.toml", dt=0.01)
    with pytest.raises(ValueError, match="unknown model \"dipole\""):
        hydroring.run(FIG / "fig05.toml", added_mass="dipole")
    with pytest.raises(ValueError, match="cylinders 1 and 2 overlap"):
        hydroring.added_mass([[0, 0, 1], [1.5, 0, 1]])


def test_a_failed_run_raises_run_failed_with_its_time(tmp_path):
    collide = tmp_path / "collide.toml"
    collide.write_text((FIG / "fig05.toml").read_text().replace("epsilon = 0.5", "epsilon = 0.6"))
    code, msg = cli_error("run", collide, "--out", tmp_path / "o")
    assert code == 1 and "overlap" in msg
    with pytest.raises(hydroring.RunFailed) as e:
        hydroring.run(collide)
    assert str(e.value) == msg
    assert f"at t = {e.value.t:.6f}:" in msg and 0 < e.value.t < 100


def _timed(fn):
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def job():
    return hydroring.run(FIG / "fig07.toml", added_mass="multipole", t_end=10, samples=11)


def test_a_run_releases_the_gil():
    """While a run executes, another Python thread keeps running (it would be frozen if the run
    held the GIL)."""
    ticks = []
    worker = threading.Thread(target=job)
    worker.start()
    while worker.is_alive():
        ticks.append(time.perf_counter())
        time.sleep(0.001)
    worker.join()
    assert len(ticks) > 20, f"the main thread ran only {len(ticks)} times during a run"


def _pair(kind):
    ws = [kind(target=job) for _ in range(2)]
    for w in ws:
        w.start()
    for w in ws:
        w.join()


def test_two_threads_take_less_than_one_and_a_half_runs():
    """Two runs in two threads at once against one run alone (best of up to three interleaved
    rounds). Two processes at once show what the machine can give: when even they need 1.5x
    one run (a shared, loaded machine), the threads must do as well as the processes."""
    procs = lambda: _pair(multiprocessing.get_context("fork").Process)
    one, two, two_procs = float("inf"), float("inf"), float("inf")
    for _ in range(3):
        one = min(one, _timed(job))
        two = min(two, _timed(lambda: _pair(threading.Thread)))
        two_procs = min(two_procs, _timed(procs))
        if two < 1.5 * one:
            break
    sys.stderr.write(
        f"\nthreads: one run {one:.3f} s, two threads {two:.3f} s (ratio {two / one:.2f}), "
        f"two processes {two_procs:.3f} s (ratio {two_procs / one:.2f})\n"
    )
    if two_procs < 1.5 * one:
        assert two < 1.5 * one, f"two threads {two:.3f} s vs one run {one:.3f} s"
    else:
        assert two < 1.15 * two_procs, f"two threads {two:.3f} s vs two processes {two_procs:.3f} s"


def table(text_or_path):
    df = hydroring.read_points(Path(text_or_path).read_text())
    return df.drop(columns=["wall_seconds"])


def test_smoke_sweep_on_a_local_dask_cluster_equals_the_cli(tmp_path):
    from dask.distributed import Client, LocalCluster

    cli("sweep", SMOKE, "--out", tmp_path)
    local = table(tmp_path / "points.csv")
    assert 6 <= len(local) <= 20
    t0 = time.perf_counter()
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster, Client(cluster) as client:
        remote = hydroring.dask.sweep(SMOKE, client)
    sys.stderr.write(f"\ndask: smoke sweep on LocalCluster(n_workers=2) in {time.perf_counter() - t0:.1f} s\n")
    pd.testing.assert_frame_equal(remote.drop(columns=["wall_seconds"]), local, check_exact=True)
    pd.testing.assert_frame_equal(hydroring.sweep(SMOKE).drop(columns=["wall_seconds"]), local, check_exact=True)


def test_smoke_shards_merged_equal_the_unsharded_table(tmp_path):
    cli("sweep", SMOKE, "--out", tmp_path / "whole")
    dirs = []
    for k in (1, 2, 3):
        d = tmp_path / f"shard{k}"
        cli("sweep", SMOKE, "--shard", f"{k}/3", "--out", d)
        dirs.append(d)
    cli("sweep", "merge", *dirs, "--out", tmp_path / "merged")
    whole = table(tmp_path / "whole" / "points.csv")
    merged = table(tmp_path / "merged" / "points.csv")
    pd.testing.assert_frame_equal(merged, whole, check_exact=True)
    shard2 = table(tmp_path / "shard2" / "points.csv")
    assert list(shard2["point"]) == list(range(1, len(whole), 3))

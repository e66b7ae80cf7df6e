"""hydroring.dask under change and faults (issue 24, items 5 and 6): the sweep is read once on
the client and shipped, so files edited during the sweep change nothing; submission is in
bounded chunks; a worker process killed mid-sweep costs nothing but time (its chunks are run
again) and the table equals the local sweep."""

import os
import signal
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pytest

import hydroring
import hydroring.dask
from hydroring import _hydroring as _rs

REPO = Path(__file__).resolve().parents[2]
FIG = REPO / "validation" / "figures"


def make_sweep(tmp_path, t_end, steps):
    sc = (FIG / "fig05.toml").read_text().replace("t_end = 100", f"t_end = {t_end}")
    (tmp_path / "base.toml").write_text(sc)
    f = tmp_path / "sweep.toml"
    f.write_text(
        'scenario = "base.toml"\nmeasures = ["net_displacement", "max_energy_error"]\n'
        f"[axes]\nsystem.epsilon = {{ from = 0.4, to = 0.5, steps = {steps} }}\n"
    )
    return f


RING = '[system]\nn = 3\nepsilon = 0.1\nsprings = 1\nring = "fixed"\n[run]\nt_end = 5\nsamples = 3\n'


def make_energy_sweep(tmp_path, steps):
    """A sweep whose scenario starts at rest with the energy of another file (energy_from)."""
    (tmp_path / "energy.toml").write_text(RING + "[initial]\ntheta = [0, 0, 0]\ntheta_dot = [0, 1, -1]\n")
    (tmp_path / "rest.toml").write_text(RING + '[initial]\ngamma = [0, 1, 0]\nenergy_from = "energy.toml"\n')
    f = tmp_path / "rest-sweep.toml"
    f.write_text(
        'scenario = "rest.toml"\nmeasures = ["net_rotation", "max_energy_error"]\n'
        f"[axes]\nsystem.epsilon = {{ from = 0.1, to = 0.2, steps = {steps} }}\n"
    )
    return f


def shipped_table(header, n, shipped):
    """What the workers compute from a shipped sweep (all its points)."""
    lines = _rs.sweep_points_shipped(shipped, 0, n)
    return table(hydroring.read_points(header + "\n" + "".join(x + "\n" for x in lines)))


def table(df):
    return df.drop(columns=["wall_seconds"]).reset_index(drop=True)


def test_output_a_shipped_sweep_ignores_files_edited_after_it_was_read(tmp_path):
    f = make_sweep(tmp_path, 5, 4)
    before = table(hydroring.sweep(f))
    header, n, shipped = _rs.sweep_ship(str(f))
    # Edit the scenario and the sweep file after the sweep was read.
    base = tmp_path / "base.toml"
    base.write_text(base.read_text().replace("springs = [1, 30, 1]", "springs = [1, 3, 1]"))
    f.write_text(f.read_text().replace("from = 0.4", "from = 0.3"))
    pd.testing.assert_frame_equal(shipped_table(header, n, shipped), before, check_exact=True)
    after = table(hydroring.sweep(f))
    assert not after.equals(before), "the edit changes a fresh sweep"


def test_output_a_shipped_sweep_ignores_its_energy_from_file_edited_or_deleted(tmp_path):
    # The scenario's energy_from file is read on the client and shipped too: the workers read
    # no file (they once re-read it at every point).
    f = make_energy_sweep(tmp_path, 4)
    before = table(hydroring.sweep(f))
    header, n, shipped = _rs.sweep_ship(str(f))
    energy = tmp_path / "energy.toml"
    energy.write_text(energy.read_text().replace("theta_dot = [0, 1, -1]", "theta_dot = [0, 2, -2]"))
    after = table(hydroring.sweep(f))
    assert not after.equals(before), "the energy_from edit changes a fresh sweep"
    pd.testing.assert_frame_equal(shipped_table(header, n, shipped), before, check_exact=True)
    for p in tmp_path.iterdir():
        p.unlink()
    pd.testing.assert_frame_equal(shipped_table(header, n, shipped), before, check_exact=True)


def test_output_dask_sweep_in_bounded_chunks_equals_the_local_sweep(tmp_path):
    from dask.distributed import Client, LocalCluster

    f = make_sweep(tmp_path, 2, 30)
    local = table(hydroring.sweep(f))
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster, Client(cluster) as client:
        remote = hydroring.dask.sweep(f, client, chunk=4, max_in_flight=2)
    pd.testing.assert_frame_equal(table(remote), local, check_exact=True)


def test_output_dask_workers_read_no_file(tmp_path, monkeypatch):
    # Every file of the sweep (sweep, scenario, energy_from) is deleted as soon as the client has
    # read it, before any task is submitted: the workers' table still equals the local one.
    from dask.distributed import Client, LocalCluster

    f = make_energy_sweep(tmp_path, 8)
    local = table(hydroring.sweep(f))
    ship = _rs.sweep_ship

    def ship_then_delete(path):
        out = ship(path)
        for p in tmp_path.iterdir():
            p.unlink()
        return out

    monkeypatch.setattr(hydroring.dask._rs, "sweep_ship", ship_then_delete)
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster, Client(cluster) as client:
        remote = hydroring.dask.sweep(f, client, chunk=2, max_in_flight=2)
    assert not any(tmp_path.iterdir())
    pd.testing.assert_frame_equal(table(remote), local, check_exact=True)


def test_output_dask_sweep_survives_a_killed_worker(tmp_path):
    from dask.distributed import Client, LocalCluster

    # Long enough (~0.7 s a point at t_end = 3000 on a quiet core, so ~9 s on two workers) that
    # the kill at 1.5 s falls mid-sweep on a fast machine too: at t_end = 600 a quiet machine
    # finished the whole sweep before the kill.
    f = make_sweep(tmp_path, 6000, 12)
    local = table(hydroring.sweep(f))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, Client(cluster) as client:
        pids = list(client.run(os.getpid).values())
        out = {}
        def sweep():
            try:
                out["df"] = hydroring.dask.sweep(f, client, chunk=1, max_in_flight=2)
            except Exception as e:  # reported by the assertions below
                out["error"] = e

        t = threading.Thread(target=sweep)
        t0 = time.perf_counter()
        t.start()
        time.sleep(1.5)
        assert t.is_alive(), f"the sweep finished before the kill: {out.get('error')}"
        os.kill(pids[0], signal.SIGKILL)
        t.join(timeout=600)
        sys.stderr.write(f"\ndask: 12-point sweep with a worker killed at 1.5 s in {time.perf_counter() - t0:.1f} s\n")
    assert "error" not in out, out.get("error")
    pd.testing.assert_frame_equal(table(out["df"]), local, check_exact=True)


def test_output_dask_sweep_fails_after_its_retries_naming_the_points(tmp_path):
    # No retry (retries=0, and the scheduler gives a task no second worker): a worker killed
    # mid-task fails the sweep with an error naming the task's points, instead of a hang or a
    # partial table.
    import dask
    from dask.distributed import Client, LocalCluster

    f = make_sweep(tmp_path, 6000, 4)
    out = {}
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, Client(cluster) as client:
            pid = list(client.run(os.getpid).values())[0]

            def sweep():
                try:
                    out["df"] = hydroring.dask.sweep(f, client, chunk=4, max_in_flight=1, retries=0)
                except Exception as e:  # the expected failure, checked below
                    out["error"] = e

            t = threading.Thread(target=sweep)
            t.start()
            time.sleep(1.5)
            assert t.is_alive(), f"the sweep finished before the kill: {out}"
            os.kill(pid, signal.SIGKILL)
            t.join(timeout=120)
    assert isinstance(out.get("error"), RuntimeError), out
    assert "points 0 to 3 failed after 0 retries" in str(out["error"]), out["error"]

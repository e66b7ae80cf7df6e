"""Parameter sweeps on a dask.distributed cluster.

    from dask.distributed import Client, LocalCluster
    import hydroring.dask
    with LocalCluster(n_workers=4, threads_per_worker=1) as cluster, Client(cluster) as client:
        table = hydroring.dask.sweep("validation/sweeps/shape-displacement.toml", client)

The table is the one ``hydroring sweep`` writes to points.csv (same columns, rows in point
order, equal values apart from the ``wall_seconds`` cost column).

Consistent: the sweep (its file, base scenario, method, every axis' values and the
``energy_from`` files the scenario and the axes name) is read once, on the client, and shipped
to the workers as one text (scattered once); the workers read no file, and a file edited while
the sweep runs changes nothing of it. Bounded: points are submitted in chunks of ``chunk`` points, at most
``max_in_flight`` chunks at a time, so the client's and the scheduler's memory do not grow with
the number of points (the table itself aside). Under faults: tasks are pure, so a chunk whose
worker dies is run again elsewhere, up to ``retries`` times; after that the sweep fails with an
error naming the points of the chunk.

For Slurm or PBS, start the workers with dask-jobqueue (``SLURMCluster(cores=1, memory="2GB",
...)`` with ``cluster.scale(jobs=N)``) and pass its Client; without Dask, ``hydroring sweep
--shard K/N`` in a job array and ``hydroring sweep merge`` do the same.
"""

import itertools
import os

from . import _hydroring as _rs
from . import read_points


def _points(shipped, start, end):
    return _rs.sweep_points_shipped(shipped, start, end)


def _threads(client):
    try:
        return max(1, sum(w.get("nthreads", 1) for w in client.scheduler_info()["workers"].values()))
    except Exception:
        return 1


def sweep(sweep_file, client, *, chunk=None, max_in_flight=None, retries=3):
    """Map the points of ``sweep_file`` over ``client`` (a dask.distributed Client); returns
    the points.csv table as a pandas DataFrame, ordered by point.

    chunk: points per task (default: about 4 tasks per worker thread over the sweep, at most 64
    points); max_in_flight: tasks submitted at once (default 2 per worker thread); retries: how
    often a task whose worker died is run again."""
    from dask.distributed import as_completed

    path = os.path.abspath(os.fspath(sweep_file))
    header, n, shipped = _rs.sweep_ship(path)
    threads = _threads(client)
    if max_in_flight is None:
        max_in_flight = 2 * threads
    if chunk is None:
        chunk = max(1, min(64, n // (4 * threads)))
    if chunk < 1 or max_in_flight < 1:
        raise ValueError(f"arguments: chunk and max_in_flight must be >= 1, got {chunk} and {max_in_flight}")
    remote = client.scatter(shipped, broadcast=True)
    ranges = ((s, min(s + chunk, n)) for s in range(0, n, chunk))
    lines = [None] * n
    flying = {}

    def submit(r):
        f = client.submit(_points, remote, r[0], r[1], pure=False, retries=retries)
        flying[f.key] = r
        return f

    done = as_completed([submit(r) for r in itertools.islice(ranges, max_in_flight)])
    for f in done:
        start, end = flying.pop(f.key)
        try:
            lines[start:end] = f.result()
        except Exception as e:
            raise RuntimeError(
                f"hydroring.dask.sweep: points {start} to {end - 1} failed after {retries} retries: {e}"
            ) from e
        f.release()
        nxt = next(ranges, None)
        if nxt is not None:
            done.add(submit(nxt))
    return read_points(header + "\n" + "".join(line + "\n" for line in lines))

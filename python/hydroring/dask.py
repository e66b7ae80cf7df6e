"""Parameter sweeps on a dask.distributed cluster.

    from dask.distributed import Client, LocalCluster
    import hydroring.dask
    with LocalCluster(n_workers=4, threads_per_worker=1) as cluster, Client(cluster) as client:
        table = hydroring.dask.sweep("validation/sweeps/shape-displacement.toml", client)

One task per point; the table is the one ``hydroring sweep`` writes to points.csv (same
columns, rows in point order, equal values apart from the ``wall_seconds`` cost column). The
workers read the sweep file and the scenario and method files it names at the same absolute
path, so on a real cluster put them on a shared file system. For Slurm or PBS, start the
workers with dask-jobqueue (``SLURMCluster(cores=1, memory="2GB", ...)`` with
``cluster.scale(jobs=N)``) and pass its Client; without Dask, ``hydroring sweep --shard K/N``
in a job array and ``hydroring sweep merge`` do the same.
"""

import os

from . import _hydroring as _rs
from . import read_points


def _point(sweep_file, i):
    return _rs.sweep_point(sweep_file, i)


def sweep(sweep_file, client):
    """Map the points of ``sweep_file`` over ``client`` (a dask.distributed Client); returns
    the points.csv table as a pandas DataFrame, ordered by point."""
    path = os.path.abspath(os.fspath(sweep_file))
    header, n = _rs.sweep_plan(path)
    futures = client.map(_point, [path] * n, range(n), pure=False)
    lines = client.gather(futures)
    return read_points(header + "\n" + "".join(line + "\n" for line in lines))

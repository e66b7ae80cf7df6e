"""hydroring from Python: the hydrodynamically coupled oscillators of Tiron, Kanso & Newton
(J. Fluid Mech. 2011), computed by the Rust crate of the same name.

    import hydroring
    r = hydroring.run("validation/figures/fig05.toml", method="rk45", t_end=50)
    r.com[-1], r.summary["invariants"]["max_rel_drift"]["E"]
    hydroring.added_mass([[0, 0, 1], [3, 0, 1]])        # 4 x 4, units rho*pi*a^2
    table = hydroring.sweep("validation/sweeps/smoke.toml")   # pandas, all local cores

Errors carry the command line's messages: ValueError for bad input, OSError for a file that
cannot be read, RunFailed (with the simulation time ``t``) for a run that failed. Runs release
the GIL, so threads run them in parallel. ``hydroring.dask.sweep`` runs a sweep on a
dask.distributed cluster.
"""

import io
import json

import numpy as np

from . import _hydroring as _rs
from ._hydroring import RunFailed

__all__ = ["run", "Run", "added_mass", "mass", "methods", "models", "sweep", "RunFailed"]


class Run:
    """A finished run: the columns of ``trajectory.csv`` as numpy arrays and ``summary.json``.

    t: (N,) output times; q, qdot: (N, dof) coordinates (x0, y0 for a free ring, then the arc
    displacements theta_i) and velocities; invariants: dict of (N,) arrays E, h, px, py (total)
    and E_body, h_body, px_body, py_body (the cylinders' parts; px, py only for a free ring);
    com, ring_center: (N, 2) centre of mass of the cylinders and ring centre; summary: dict,
    equal to summary.json; columns, data: the trajectory.csv header and values. For a scenario
    with a [gait]: work, the (N,) actuators' work W since t = 0 (the W column), and gait, the
    summary's gait object (period, cycles, displacement_per_cycle, rotation_per_cycle,
    work_per_cycle, energy_balance_error, ...); both None without a gait.
    """

    def __init__(self, raw):
        self.columns = list(raw["columns"])
        self.data = raw["data"]
        self.summary = json.loads(raw["summary"])
        col = {c: k for k, c in enumerate(self.columns)}
        extra = 1 if "W" in col else 0
        dof = (len(self.columns) - 5 - extra - _n_invariants(col)) // 2
        self.t = self.data[:, 0]
        self.q = self.data[:, 1 : 1 + dof]
        self.qdot = self.data[:, 1 + dof : 1 + 2 * dof]
        names = ["E", "h", "px", "py", "E_body", "h_body", "px_body", "py_body"]
        self.invariants = {n: self.data[:, col[n]] for n in names if n in col}
        self.com = self.data[:, [col["com_x"], col["com_y"]]]
        self.ring_center = self.data[:, [col["ring_x"], col["ring_y"]]]
        self.work = self.data[:, col["W"]] if "W" in col else None
        self.gait = self.summary.get("gait")

    def to_pandas(self):
        """The trajectory as a pandas DataFrame (the columns of trajectory.csv)."""
        import pandas as pd

        return pd.DataFrame(self.data, columns=self.columns)

    def __repr__(self):
        s = self.summary
        return (
            f"<Run {s['scenario']} {s['variant']} {s['added_mass']} {s['method']['name']} "
            f"t_end={s['t_end']} samples={len(self.t)}>"
        )


def _n_invariants(col):
    return sum(1 for c in ("E", "h", "px", "py", "E_body", "h_body", "px_body", "py_body") if c in col)


def run(scenario, *, method="rk45", variant="coupled", added_mass=None, locked_momentum="total", **overrides):
    """Integrate one scenario (a path or a dict with the scenario file's structure).

    method: a built-in method name (see methods()), a path to a method file or a dict of
    method-file fields; variant: coupled | decoupled | locked; added_mass: a model name (see
    models(), default the scenario's); locked_momentum: total | bodies. overrides: rtol, atol,
    dt (method fields), order (series truncation order, an integer or "auto"), t_end, samples,
    max_seconds (wall-clock limit, default 3600). Ctrl-C stops the run within a second
    (KeyboardInterrupt). A dict is converted under the limits of docs/python.md: TypeError for
    a value of the wrong type, ValueError for a bad or too large one, naming the key.
    """
    raw = _rs.run(
        scenario,
        method=method,
        variant=variant,
        added_mass=added_mass,
        locked_momentum=locked_momentum,
        **overrides,
    )
    return Run(raw)


def added_mass(cylinders, order="auto", model="multipole"):
    """The 2n x 2n added-mass matrix (units rho*pi*a^2) of cylinders given as an (n, 3) array
    of x, y, r (lengths in units of a); model: multipole (exact series) or far-field."""
    c = np.asarray(cylinders, dtype=float)
    if c.ndim == 2 and c.shape[0] > 1000:
        raise ValueError(f"arguments: cylinders: at most 1000 cylinders (Limits), got {c.shape[0]}")
    if c.ndim != 2 or c.shape[1] != 3:
        raise ValueError(f"arguments: cylinders: expected an (n, 3) array of x, y, r, got shape {c.shape}")
    return _rs.added_mass_matrix(c.tolist(), order=order, model=model)


def mass(scenario, added_mass=None, order=None):
    """{"centres", "added_mass", "mass"} at the scenario's initial configuration."""
    return _rs.mass(scenario, added_mass=added_mass, order=order)


def methods():
    """Names of the built-in method files (methods/NAME.toml of the repository)."""
    return list(_rs.methods())


def models():
    """Names of the added-mass models."""
    return list(_rs.models())


def read_points(text):
    """A points.csv text as a pandas DataFrame (the parsing every sweep table goes through)."""
    import pandas as pd

    return pd.read_csv(io.StringIO(text), keep_default_na=False, na_values=[""])


def sweep(sweep_file, out=None, shard=None):
    """Run a sweep file on all local cores; write points.csv, summary.json and the SVGs to
    ``out`` if given; returns points.csv as a pandas DataFrame. shard: "K/N" for a slice."""
    return read_points(_rs.sweep_local(str(sweep_file), out=None if out is None else str(out), shard=shard))

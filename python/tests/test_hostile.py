"""Hostile Python input (issue 24, item 1): whatever a caller passes, the package raises an
exception of the documented types (ValueError, TypeError, OSError, RunFailed) or returns a
result; never a crash of the interpreter (SIGSEGV on a dict containing itself or nested
thousands deep, SIGABRT at ~3 GB on an endless iterator or a 10^8-element array, before). And
Ctrl-C stops a run or a sweep within a second. Tests named by class, as tests/robustness.rs."""

import copy
import itertools
import os
import signal
import subprocess
import sys
import threading
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hydroring
from hydroring import _hydroring as _rs

REPO = Path(__file__).resolve().parents[2]
FIG = REPO / "validation" / "figures"
DOCUMENTED = (ValueError, TypeError, OSError, hydroring.RunFailed)


def base():
    sc = tomllib.loads((FIG / "fig05.toml").read_text())
    sc["run"]["t_end"] = 0.5
    sc["run"]["samples"] = 3
    sc.pop("check", None)
    return sc


def with_value(path, value):
    sc = base()
    *head, last = path
    t = sc
    for k in head:
        t = t.setdefault(k, {})
    t[last] = value
    return sc


def test_stack_a_dict_containing_itself_is_a_value_error():
    sc = base()
    sc["system"]["loop"] = sc
    with pytest.raises(ValueError, match=r"system\.loop: contains itself"):
        hydroring.run(sc)
    lst = [1, 2]
    lst.append(lst)
    with pytest.raises(ValueError, match=r"system\.springs\[3\]: contains itself"):
        hydroring.run(with_value(["system", "springs"], lst))
    # Through a tuple, and through a dict inside a list.
    t = ([1.0],)
    t[0].append(t)
    with pytest.raises(ValueError, match="contains itself"):
        hydroring.run(with_value(["system", "springs"], t))
    d = {"a": []}
    d["a"].append(d)
    with pytest.raises(ValueError, match=r"system\.springs\.a\[1\]: contains itself"):
        hydroring.run(with_value(["system", "springs"], d))


@pytest.mark.parametrize("kind", ["list", "dict", "tuple"])
def test_stack_values_nested_thousands_deep_are_value_errors(kind):
    v = 1.0
    for _ in range(5000):
        v = [v] if kind == "list" else {"k": v} if kind == "dict" else (v,)
    with pytest.raises(ValueError, match=f"nested deeper than {_rs.MAX_DEPTH} levels"):
        hydroring.run(with_value(["system", "springs"], v))


def _fast(fn):
    t0 = time.perf_counter()
    fn()
    assert time.perf_counter() - t0 < 2.0


def test_memory_sizes_are_checked_before_conversion():
    limit = _rs.MAX_ITEMS
    cases = [
        (itertools.count(), ValueError, f"more than {limit} items"),
        ((float(i) for i in itertools.count()), ValueError, f"more than {limit} items"),
        (np.broadcast_to(0.0, (10**8,)), ValueError, r"shape \[100000000\]"),
        (np.broadcast_to(0.0, (10**4, 10**4)), ValueError, "more than"),
        (list(range(10**6)), ValueError, f"1000000 items, more than {limit}"),
        ("1" * 20_000, ValueError, "exceeds the limit"),
        ({f"k{i}": 1.0 for i in range(10**6)}, ValueError, f"more than {limit} keys"),
        (np.zeros((1,) * 40), ValueError, "nested deeper than"),
        (tuple(range(10**6)), ValueError, f"more than {limit}"),
    ]
    for value, exc, msg in cases:
        def go():
            with pytest.raises(exc, match=msg):
                hydroring.run(with_value(["system", "springs"], value))
        _fast(go)
    # An iterator is consumed for at most limit + 1 items.
    it = itertools.count()
    with pytest.raises(ValueError):
        hydroring.run(with_value(["system", "springs"], it))
    assert next(it) == limit + 1


@pytest.mark.parametrize(
    "value, exc, msg",
    [
        (float("nan"), ValueError, "must be finite"),
        (float("inf"), ValueError, "must be finite"),
        (np.float64("nan"), ValueError, "must be finite"),
        (2**70, ValueError, "beyond 64 bits"),
        (None, TypeError, "NoneType"),
        (b"1", TypeError, "bytes"),
        (1 + 2j, TypeError, "complex"),
        (object(), TypeError, "object"),
        (np.array(["a", "b", "c"]), TypeError, "dtype"),
        (np.array([1, 2, 3], dtype=object), TypeError, "dtype"),
        (np.array([1j, 2j, 3j]), TypeError, "dtype"),
        ({1: 2}, TypeError, "dict keys must be strings"),
    ],
)
def test_types_wrong_values_name_the_key(value, exc, msg):
    with pytest.raises(exc, match=msg) as e:
        hydroring.run(with_value(["system", "springs"], value))
    assert "system.springs" in str(e.value)


def test_types_numpy_values_of_the_right_dtype_run():
    r = hydroring.run(with_value(["system", "springs"], np.array([1, 30, 1])))
    ref = hydroring.run(base())
    np.testing.assert_array_equal(r.data, ref.data)
    r = hydroring.run(with_value(["system", "springs"], (np.float64(1), 30, np.int32(1))))
    np.testing.assert_array_equal(r.data, ref.data)


def test_types_bad_overrides():
    for kw, exc in [({"rtol": float("nan")}, ValueError), ({"t_end": float("inf")}, ValueError),
                    ({"max_seconds": 0}, ValueError), ({"samples": 10**9}, ValueError)]:
        with pytest.raises(exc):
            hydroring.run(base(), **kw)


def test_memory_sweep_shard_beyond_the_points(tmp_path):
    with pytest.raises(ValueError, match="shard"):
        hydroring.sweep(REPO / "validation" / "sweeps" / "smoke.toml", shard="1/18446744073709551615")


scalars = st.one_of(
    st.none(), st.booleans(), st.integers(), st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=20), st.binary(max_size=5), st.complex_numbers(),
)
values = st.recursive(
    scalars,
    lambda kids: st.one_of(
        st.lists(kids, max_size=5),
        st.tuples(kids, kids),
        st.dictionaries(st.one_of(st.text(max_size=5), st.integers()), kids, max_size=4),
    ),
    max_leaves=30,
)
paths = st.sampled_from([
    ["system", "springs"], ["system", "epsilon"], ["system", "alpha"], ["system", "n"],
    ["initial", "theta"], ["initial", "theta_dot"], ["run", "t_end"], ["run", "samples"],
    ["system", "radii"], ["extra"], ["system"], ["run"],
])


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(paths, values)
def test_property_any_value_anywhere_raises_a_documented_exception_or_runs(path, value):
    sc = with_value(path, value)
    try:
        r = hydroring.run(sc, max_seconds=5)
    except DOCUMENTED:
        return
    # A run that goes has the rows its scenario asks for: base()'s 3, or the integer the case
    # put into run.samples itself (e.g. 2); a case that replaced [run] without samples gets
    # the default grid, at least the start and the end.
    run = sc.get("run")
    if isinstance(run, dict) and "samples" in run:
        assert r.data.shape[0] == run["samples"]
    else:
        assert r.data.shape[0] >= 2


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(paths, values), min_size=2, max_size=4))
def test_property_threads_calling_run_concurrently(cases):
    errors = []

    def go(path, value):
        try:
            hydroring.run(with_value(path, copy.deepcopy(value)), max_seconds=5)
        except DOCUMENTED:
            pass
        except BaseException as e:  # noqa: BLE001 - any other is the failure
            errors.append(e)

    ts = [threading.Thread(target=go, args=c) for c in cases]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert not errors, errors


CHILD = r"""
import sys, time, hydroring
what = sys.argv[1]
print("ready", flush=True)
try:
    if what == "run":
        hydroring.run(sys.argv[2], t_end=1e6, samples=11)
    else:
        hydroring.sweep(sys.argv[2])
except KeyboardInterrupt:
    print("interrupted", flush=True)
    sys.exit(3)
sys.exit(0)
"""


def _slow_sweep(tmp_path):
    sc = (FIG / "fig05.toml").read_text().replace("t_end = 100", "t_end = 100000")
    (tmp_path / "base.toml").write_text(sc)
    f = tmp_path / "slow.toml"
    f.write_text(
        'scenario = "base.toml"\nmeasures = ["net_displacement"]\n[axes]\n'
        "system.epsilon = { from = 0.4, to = 0.5, steps = 40 }\n"
    )
    return f


@pytest.mark.parametrize("what", ["run", "gait", "sweep"])
def test_hang_ctrl_c_stops_a_run_or_sweep_within_a_second(tmp_path, what):
    # A run with a [gait] goes through its own path (the gait system): interrupted too.
    target = {"run": FIG / "fig05.toml", "gait": REPO / "validation" / "gaits" / "loop-free.toml"}
    target = target[what] if what != "sweep" else _slow_sweep(tmp_path)
    call = "sweep" if what == "sweep" else "run"
    p = subprocess.Popen([sys.executable, "-c", CHILD, call, str(target)], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "ready"
    time.sleep(1.5)  # well inside the run
    assert p.poll() is None, "finished before the interrupt"
    t0 = time.perf_counter()
    p.send_signal(signal.SIGINT)
    code = p.wait(timeout=30)
    took = time.perf_counter() - t0
    sys.stderr.write(f"\nCtrl-C: {what} stopped {took:.2f} s after SIGINT\n")
    assert code == 3 and p.stdout.read().strip() == "interrupted"
    assert took < 1.0, f"{took:.2f} s"

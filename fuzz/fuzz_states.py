"""Fuzz harness for the state loaders: ``FastSlam2.__setstate__`` (the pickle path, through the
core's ``set_state``) and ``EkfSlam.set_state`` / ``EkfSlam.__setstate__``.

Each input starts from a valid state (a FastSlam2 or EkfSlam filter a few updates into a
simulated run) and applies up to 8 mutations: a value set to NaN, +-inf, +-1e300, 0, -1 or a
huge integer; a covariance negated (negative definite) or made asymmetric; an array cut,
grown, reshaped, emptied, cast to int or to strings, or replaced by a broadcast array of
10**9 rows; a key removed or replaced by None; map sizes and counters made negative or near
2**63.

The oracle: loading must either succeed, leaving a finite estimate (also after one more
predict and update), or raise ``ValueError`` or ``MemoryError`` with a one-line message.
Any other exception, a multi-line message, a NaN estimate, a crash or a hang is a finding.

Usage::

    python fuzz/fuzz_states.py --cases 2000 --seed 1     # deterministic, no atheris needed
    python fuzz/fuzz_states.py -max_total_time=300 fuzz/work_states   # with atheris

The deterministic mode draws the mutations from ``numpy.random.default_rng(seed)``; atheris
draws them from its input bytes.
"""

from __future__ import annotations

import argparse
import copy
import sys
import traceback
from collections.abc import Callable
from typing import Any

import numpy as np

import lsoslam
from lsoslam import EkfSlam, FastSlam2, Simulator

MAX_MUTATIONS = 8
SPECIAL = (np.nan, np.inf, -np.inf, 1e300, -1e300, 0.0, -1.0, 1e-320)
HUGE_INTS = (-1, 2**31, 2**62, 2**63 - 1, 10**9)


class Draws:
    """Where the mutations come from: a seeded numpy generator or atheris' input bytes."""

    def __init__(self, rng: np.random.Generator | None = None, fdp: Any = None) -> None:
        self.rng, self.fdp = rng, fdp

    def int(self, n: int) -> int:
        """An integer in [0, n)."""
        if self.fdp is not None:
            return self.fdp.ConsumeIntInRange(0, n - 1) if n > 1 else 0
        return int(self.rng.integers(n))

    def pick(self, items: tuple | list) -> Any:
        return items[self.int(len(items))]


def _fresh_log():
    log = Simulator(seed=3).run()
    return log


_LOG = None


def base_states() -> dict[str, Callable[[], Any]]:
    """Builders of the valid starting points, by loader name."""
    global _LOG
    if _LOG is None:
        _LOG = _fresh_log()
    log = _LOG

    def stepped(f):
        steps = np.unique(log.observations[:, 0].astype(int))[:4]
        for k in range(int(steps[-1]) + 1):
            f.predict(log.controls[k], float(log.dts[k]))
            rows = log.observations[log.observations[:, 0] == k]
            if len(rows):
                f.update(rows[:, 1:4] if rows.shape[1] > 3 else rows)
        return f

    fs = stepped(FastSlam2(n_particles=6, seed=1))
    ekf = stepped(EkfSlam())
    fs_state = fs.__getstate__()
    ekf_args = (ekf.state.copy(), ekf.state_covariance.copy(), ekf.landmark_ids.copy())
    return {
        "fastslam2.__setstate__": lambda: copy.deepcopy(fs_state),
        "ekf_slam.set_state": lambda: [a.copy() for a in ekf_args],
    }


def _mutate_array(a: Any, d: Draws) -> Any:
    try:
        return _mutated_array(a, d)
    except (ValueError, OverflowError, TypeError):
        return a  # a mutation this dtype cannot hold (e.g. -1 in uint64): none


def _mutated_array(a: Any, d: Draws) -> Any:
    a = np.asarray(a)
    if a.size > 10**6:
        return a  # an earlier broadcast of 10**9 rows: never materialise it
    a = a.copy()
    op = d.int(12)
    if op == 0 and a.size:
        flat = a.reshape(-1)
        if flat.dtype.kind == "f":
            flat[d.int(flat.size)] = d.pick(SPECIAL)
        else:
            flat[d.int(flat.size)] = d.pick(HUGE_INTS) * (1 if d.int(2) else -1)
        return a
    if op == 1 and a.ndim >= 2:
        return -a  # negative definite covariances
    if op == 2 and a.ndim >= 2 and a.shape[-1] == a.shape[-2] and a.shape[-1] > 1:
        b = a.astype(float)
        b[..., 0, 1] += 1.0  # asymmetric
        return b
    if op == 3 and a.shape and a.shape[0]:
        return a[:-1]
    if op == 4:
        return np.concatenate([a, a[:1]]) if a.shape and a.shape[0] else a
    if op == 5:
        return a.reshape(-1)
    if op == 6:
        return a[:0]
    if op == 7:
        return a.astype(np.int64) if a.dtype.kind == "f" else a.astype(float)
    if op == 8:
        return a.astype(str)
    if op == 9 and a.ndim >= 1:
        return np.broadcast_to(a.reshape(-1)[:1] if a.size else np.zeros(1, a.dtype), (10**9,) + a.shape[1:])
    if op == 10 and a.ndim >= 2:
        return np.swapaxes(a, 0, -1)
    return np.full_like(a, d.pick(SPECIAL)) if a.dtype.kind == "f" else a


def _mutate_value(v: Any, d: Draws) -> Any:
    if isinstance(v, np.ndarray):
        return _mutate_array(v, d)
    op = d.int(4)
    if op == 0:
        return None
    if isinstance(v, bool):
        return not v
    if isinstance(v, int):
        return d.pick(HUGE_INTS) * (1 if d.int(2) else -1)
    if isinstance(v, float):
        return d.pick(SPECIAL)
    if isinstance(v, tuple):
        return tuple(_mutate_value(x, d) for x in v)[: len(v) - d.int(2)]
    if isinstance(v, list):
        return [_mutate_value(x, d) if d.int(2) else x for x in v]
    return "x"


def mutate_fastslam(state: dict, d: Draws) -> dict:
    core = state["_core_state"]
    for _ in range(1 + d.int(MAX_MUTATIONS)):
        where = d.int(10)
        if where == 0:
            # The models the core is rebuilt with (noise, wheelbase, start pose).
            m = state["_models_in_force"]
            key = d.pick(("motion_noise", "observation_noise", "wheelbase", "start_pose"))
            v = _mutate_value(np.asarray(m[key], dtype=float), d) if key != "wheelbase" else d.pick(SPECIAL)
            m[key] = v.tolist() if isinstance(v, np.ndarray) and v.size <= 16 else v
        elif where == 1:
            core.pop(d.pick(sorted(core)), None)
        else:
            key = d.pick(sorted(core))
            core[key] = _mutate_value(core[key], d)
    return state


def mutate_ekf(args: list, d: Draws) -> list:
    for _ in range(1 + d.int(MAX_MUTATIONS)):
        i = d.int(3)
        args[i] = _mutate_array(args[i], d)
    return args


def _finite(f: Any) -> None:
    for name in ("estimate", "P"):
        v = np.asarray(getattr(f, name))
        if not np.all(np.isfinite(v)):
            raise AssertionError(f"{name} not finite after loading: {v}")


def load_fastslam(state: dict) -> None:
    f = FastSlam2.__new__(FastSlam2)
    f.__setstate__(state)
    _finite(f)
    f.predict(np.array([1.0, 0.01]), 0.025)
    f.update(np.array([[5.0, 0.2, 3.0]]))
    _finite(f)


def load_ekf(args: list) -> None:
    f = EkfSlam()
    f.set_state(*args)
    _finite(f)
    if hasattr(f, "__getstate__") and hasattr(f, "__setstate__"):
        g = EkfSlam.__new__(EkfSlam)
        g.__setstate__(f.__getstate__())
        _finite(g)
    f.predict([1.0, 0.01], 0.025)
    f.update([[5.0, 0.2, 3.0]])
    _finite(f)


def check(name: str, value: Any) -> None:
    """The oracle: raises AssertionError (a finding) for anything but a clean outcome."""
    load = load_fastslam if name.startswith("fastslam") else load_ekf
    try:
        load(value)
    except (ValueError, MemoryError) as exc:
        msg = str(exc)
        if "\n" in msg or not msg:
            raise AssertionError(f"{type(exc).__name__} message is not one line: {msg!r}") from exc
    except AssertionError:
        raise
    except Exception as exc:
        raise AssertionError(f"{type(exc).__name__}: {exc}") from exc


def one_case(bases: dict, d: Draws) -> tuple[str, Any]:
    name = d.pick(sorted(bases))
    value = bases[name]()
    value = mutate_fastslam(value, d) if name.startswith("fastslam") else mutate_ekf(value, d)
    return name, value


def run_cases(cases: int, seed: int) -> list[str]:
    """Runs ``cases`` deterministic cases; returns one line per finding."""
    bases = base_states()
    d = Draws(rng=np.random.default_rng(seed))
    findings = []
    for k in range(cases):
        name, value = one_case(bases, d)
        try:
            check(name, value)
        except AssertionError as exc:
            findings.append(f"case {k} ({name}): {exc}")
    return findings


def main(argv: list[str]) -> int:
    if "--cases" in argv:
        p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
        p.add_argument("--cases", type=int, default=1000)
        p.add_argument("--seed", type=int, default=1)
        args = p.parse_args(argv)
        findings = run_cases(args.cases, args.seed)
        for line in findings:
            print(line)
        print(f"{args.cases} cases, {len(findings)} findings (lsoslam {lsoslam.__version__})")
        return 1 if findings else 0
    import atheris

    bases = base_states()

    def test_one(data: bytes) -> None:
        d = Draws(fdp=atheris.FuzzedDataProvider(data))
        name, value = one_case(bases, d)
        try:
            check(name, value)
        except AssertionError:
            traceback.print_exc()
            raise

    atheris.Setup([sys.argv[0], *argv], test_one)
    atheris.Fuzz()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))

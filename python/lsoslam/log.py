"""`Log`: what a run produced, as numpy arrays with documented shapes."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._validate import as_array

MOTION_MODELS = ("bicycle", "unicycle", "ackermann")

# The longest accepted time step (s), the filters' limit: beyond it a prediction overflows.
MAX_DT = 1e6


@dataclass(frozen=True, eq=False)
class Log:
    """A run of the vehicle: the filter's inputs, the ground truth, and the models behind them.

    Step ``k`` applies ``controls[k]`` for ``dts[k]`` seconds and ends at ``true_poses[k]``
    at time ``times[k]``; observation rows whose ``step`` is ``k`` were made there. Arrays are
    read-only views; build a new ``Log`` to change one.

    Attributes
    ----------
    times : ndarray, shape (T,)
        Time at the end of each control step (s).
    dts : ndarray, shape (T,)
        Duration of each control step (s).
    true_poses : ndarray, shape (T, 3)
        True pose ``[x, y, heading]`` after each step (m, m, rad).
    controls : ndarray, shape (T, 2)
        Noisy controls ``[speed, steer]`` as the filter receives them (m/s, rad).
    true_controls : ndarray, shape (T, 2)
        The noise-free controls the true vehicle drove with.
    observations : ndarray, shape (K, 4)
        Rows ``[step, range, bearing, landmark_id]`` ordered by step (m, rad).
    landmarks : ndarray, shape (M, 2)
        True landmark positions; row ``k`` is landmark ``landmark_ids[k]``.
    waypoints : ndarray, shape (W, 2)
        The waypoints driven through.
    start_pose : ndarray, shape (3,)
        The pose before the first step.
    wheelbase : float
        Wheelbase of the bicycle model (m).
    motion_noise : ndarray, shape (2,)
        Standard deviations of the control noise ``[speed (m/s), steer (rad)]`` of a control
        held for ``noise_dt`` seconds. The noise is white: a control held for ``dt`` has
        ``motion_noise * sqrt(noise_dt / dt)``, so a step's pose variance grows with ``dt``
        and cutting a step in pieces changes nothing.
    observation_noise : ndarray, shape (2,)
        Standard deviations of the sensor noise ``[range (m), bearing (rad)]``.
    max_range : float
        Sensor range (m).
    landmark_ids : ndarray, shape (M,)
        Id of each landmark row (default ``0..M-1``).
    metadata : dict
        Free-form description (preset, seed, source).
    motion_model : {"bicycle", "unicycle", "ackermann"}
        The vehicle model of the controls. ``"bicycle"``: ``[speed, steer]`` with
        ``wheelbase`` (paper eq. 14). ``"unicycle"``: ``[speed, turn rate]`` (m/s, rad/s);
        ``wheelbase`` is unused. ``"ackermann"``: ``[encoder speed, steer]`` of a car whose
        pose is that of a sensor mounted off the rear axle (Guivant and Nebot's Victoria Park
        model), with ``wheelbase`` the axle distance and ``motion_params`` holding
        ``encoder_offset`` (m) and ``sensor_offset`` ``(a, b)`` (m ahead of the front axle,
        m to the left).
    motion_params : dict
        Extra parameters of ``motion_model`` (see above).
    field_of_view : float
        Half-angle of the sensor's field of view (rad); pi/2 (the default) is the
        simulator's forward half disc.
    reference : dict, optional
        A pose reference that is not at the control steps, e.g. GPS:
        ``{"name": str, "times": (R,), "positions": (R, 2)}``.
    noise_dt : float
        The period ``motion_noise`` refers to (s). Default 0.025, the paper's control
        period.
    observation_times : ndarray, shape (K,), optional
        The time each observation row was made (s, on the clock of ``times``). A row of step
        ``k`` was made during that step: ``times[k] - dts[k] < t <= times[k]``. The filters
        predict to that time, update, then predict the rest of the step. None (the
        simulator's logs) means every observation was made at the end of its step.
    truth_valid : ndarray of bool, shape (T,), optional
        Where ``true_poses`` is a measured reference: False at steps the reader filled in
        (e.g. held constant after the ground truth ended). The metrics score only the True
        steps and report their share as ``coverage``. None means every step is valid, as
        does any mask when ``true_poses`` is None (then it is dropped).

    ``true_poses`` and ``true_controls`` may be None for real data without pose ground
    truth; ``landmarks`` may be empty (shape (0, 2)) when the map is unknown.

    Raises
    ------
    ValueError
        Naming the field, for a wrong shape or a non-finite value; a time step outside
        ``(0, 1e6]`` s (the filters' limit); an observation row with a step that is not an
        integer in ``[0, T)`` or out of order, a range <= 0, or an id that is not an integer
        >= 0; repeated ``landmark_ids``; a ``max_range`` or ``field_of_view`` that is not a
        finite number > 0; a ``truth_valid`` that is not a boolean (T,) mask. So every consumer (filters, smoother, dead reckoning, bounds)
        gets a Log it can run.
    """

    times: np.ndarray
    dts: np.ndarray
    true_poses: np.ndarray
    controls: np.ndarray
    true_controls: np.ndarray
    observations: np.ndarray
    landmarks: np.ndarray
    waypoints: np.ndarray
    start_pose: np.ndarray
    wheelbase: float
    motion_noise: np.ndarray
    observation_noise: np.ndarray
    max_range: float
    landmark_ids: np.ndarray | None = None
    metadata: dict = field(default_factory=dict)
    motion_model: str = "bicycle"
    motion_params: dict = field(default_factory=dict)
    reference: dict | None = None
    field_of_view: float = math.pi / 2
    observation_times: np.ndarray | None = None
    noise_dt: float = 0.025
    truth_valid: np.ndarray | None = None

    def __post_init__(self) -> None:
        put = object.__setattr__
        t = np.asarray(self.dts).shape[0] if np.ndim(self.dts) == 1 else None
        optional = ("true_poses", "true_controls")
        arrays = {
            "times": (t,),
            "dts": (t,),
            "true_poses": (t, 3),
            "controls": (t, 2),
            "true_controls": (t, 2),
            "observations": (None, 4),
            "landmarks": (None, 2),
            "waypoints": (None, 2),
            "start_pose": (3,),
            "motion_noise": (2,),
            "observation_noise": (2,),
        }
        for name, shape in arrays.items():
            if name in optional and getattr(self, name) is None:
                continue
            arr = as_array(getattr(self, name), f"Log.{name}", shape)
            arr.setflags(write=False)
            put(self, name, arr)
        m = self.landmarks.shape[0]
        ids = np.arange(m, dtype=np.int64) if self.landmark_ids is None else np.asarray(self.landmark_ids)
        if ids.shape != (m,) or ids.dtype.kind not in "iu":
            raise ValueError(f"Log.landmark_ids: expected {m} integer ids, got shape {ids.shape} and dtype {ids.dtype}")
        ids = ids.astype(np.int64)
        _check_distinct(ids)
        ids.setflags(write=False)
        put(self, "landmark_ids", ids)
        _check_dts(self.dts)
        steps = self.observations[:, 0]
        if steps.size and ((np.diff(steps) < 0).any() or steps[-1] >= len(self.dts) or steps[0] < 0):
            raise ValueError("Log.observations: expected rows ordered by step, with steps in [0, T)")
        _check_observations(self.observations)
        if self.observation_times is not None:
            at = as_array(self.observation_times, "Log.observation_times", (self.observations.shape[0],))
            _check_observation_times(at, self.times, self.dts, self.observations)
            at.setflags(write=False)
            put(self, "observation_times", at)
        if self.truth_valid is not None:
            # Without true_poses there is nothing for a mask to qualify (a log copied with
            # true_poses=None stays valid).
            put(self, "truth_valid", None if self.true_poses is None else _check_truth_valid(self.truth_valid, len(self.dts)))
        put(self, "wheelbase", float(self.wheelbase))
        put(self, "max_range", _positive(self.max_range, "Log.max_range", "m"))
        put(self, "noise_dt", _positive(self.noise_dt, "Log.noise_dt", "s"))
        put(self, "metadata", dict(self.metadata))
        if self.motion_model not in MOTION_MODELS:
            raise ValueError(f"Log.motion_model: expected one of {MOTION_MODELS}, got {self.motion_model!r}")
        put(self, "motion_params", dict(self.motion_params))
        put(self, "field_of_view", _positive(self.field_of_view, "Log.field_of_view", "rad"))
        if self.reference is not None:
            ref = dict(self.reference)
            times = as_array(ref.get("times"), "Log.reference['times']", (None,))
            ref["times"] = times
            ref["positions"] = as_array(ref.get("positions"), "Log.reference['positions']", (len(times), 2))
            ref.setdefault("name", "reference")
            put(self, "reference", ref)

    def __len__(self) -> int:
        return int(self.dts.shape[0])

    def __repr__(self) -> str:
        # A summary, not the arrays (a REPL or a notebook shows it in two lines).
        source = self.metadata.get("source", "simulated") if isinstance(self.metadata, dict) else "?"
        span = float(self.times[-1] - self.times[0]) + float(self.dts[-1]) if len(self) else 0.0
        return (f"Log({source!r}, steps={len(self)}, {span:.1f} s, observations={len(self.observations)}, "
                f"landmarks={len(self.landmarks)}, motion_model={self.motion_model!r},\n"
                f"    truth={'yes' if self.true_poses is not None else 'no'}, reference={None if self.reference is None else self.reference.get('name')!r})")

    @property
    def n_steps(self) -> int:
        """Number of control steps ``T``."""
        return len(self)

    def observations_at(self, step: int) -> np.ndarray:
        """The observations made after ``step``, shape (K, 3) rows ``[range, bearing, id]``."""
        steps = self.observations[:, 0]
        lo, hi = np.searchsorted(steps, [step, step + 1])
        return np.ascontiguousarray(self.observations[lo:hi, 1:])

    def observation_lags(self) -> np.ndarray:
        """Time from each observation to the end of its step, shape (K,) (s, >= 0): what the
        filters still predict after updating with that row. Zeros when ``observation_times``
        is None."""
        if self.observation_times is None:
            return np.zeros(self.observations.shape[0])
        steps = self.observations[:, 0].astype(np.int64)
        return np.maximum(self.times[steps] - self.observation_times, 0.0)

    def dead_reckoning(self) -> np.ndarray:
        """The poses from integrating the noisy controls alone, shape (T, 3): what the
        vehicle believes without landmarks (the log's motion model, as the filters use it)."""
        from . import _core

        poses = np.empty((len(self), 3))
        pose = np.array(self.start_pose, dtype=float)
        for k in range(len(self)):
            pose = _core.motion_predict(self.motion_model, self.wheelbase, self.motion_params, pose, self.controls[k], float(self.dts[k]))
            poses[k] = pose
        return poses

    def window(self, start: int, stop: int | None = None, *, start_pose: Any = None) -> "Log":
        """Steps ``start .. stop - 1`` as a log of their own.

        The controls, step lengths, times, ground truth and its mask are those steps'; the
        observations are the rows of those steps, renumbered from 0, with their own times; a
        ``reference`` keeps the samples inside the window's time span. The map, models and
        noise are the log's. ``metadata`` gets ``"window": [start, stop]``.

        Parameters
        ----------
        start, stop : int
            ``0 <= start < stop <= T``; ``stop`` defaults to ``T``.
        start_pose : array_like, shape (3,), optional
            The pose before the window's first step. Default: the log's own start pose for
            ``start = 0``; otherwise ``true_poses[start - 1]``, or the dead-reckoning pose
            there when the log has no ground truth.

        Raises
        ------
        ValueError
            For a ``start`` or ``stop`` that is not an integer in range, or a bad
            ``start_pose``.
        """
        t = len(self)
        stop = t if stop is None else stop
        for name, value in (("start", start), ("stop", stop)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise ValueError(f"window: {name}: expected an integer, got {type(value).__name__}")
        start, stop = int(start), int(stop)
        if not 0 <= start < stop <= t:
            raise ValueError(f"window: expected 0 <= start < stop <= {t}, got start={start}, stop={stop}")
        if start_pose is not None:
            pose = as_array(start_pose, "start_pose", (3,))
        elif start == 0:
            pose = np.array(self.start_pose, dtype=float)
        elif self.true_poses is not None:
            pose = np.array(self.true_poses[start - 1], dtype=float)
        else:
            pose = self.window(0, start).dead_reckoning()[-1]
        steps = self.observations[:, 0]
        lo, hi = np.searchsorted(steps, [start, stop])
        observations = np.array(self.observations[lo:hi], dtype=float)
        observations[:, 0] -= start
        reference = None
        if self.reference is not None:
            begin, end = self.times[start] - self.dts[start], self.times[stop - 1]
            at = np.asarray(self.reference["times"])
            keep = (at >= begin) & (at <= end)
            if keep.any():
                reference = {**self.reference, "times": at[keep], "positions": np.asarray(self.reference["positions"])[keep]}

        def part(a: np.ndarray | None) -> np.ndarray | None:
            return None if a is None else np.array(a[start:stop])

        return dataclasses.replace(
            self,
            times=part(self.times),
            dts=part(self.dts),
            true_poses=part(self.true_poses),
            controls=part(self.controls),
            true_controls=part(self.true_controls),
            observations=observations,
            observation_times=None if self.observation_times is None else np.array(self.observation_times[lo:hi]),
            truth_valid=part(self.truth_valid),
            start_pose=pose,
            reference=reference,
            metadata={**self.metadata, "window": [start, stop]},
        )

    @classmethod
    def _from_core(cls, d: dict, metadata: dict) -> "Log":
        return cls(**d, metadata=metadata)


# Checks of a Log's contents beyond shapes: what every consumer (the filters, the smoother,
# dead reckoning, the bounds) relies on, so a Log that exists can be run.


def _first(mask: np.ndarray) -> int:
    return int(np.argmax(mask))


def _check_dts(dts: np.ndarray) -> None:
    bad = ~((dts > 0) & (dts <= MAX_DT))
    if bad.any():
        k = _first(bad)
        raise ValueError(f"Log.dts: expected time steps in (0, {MAX_DT:g}] s, got {float(dts[k])!r} at index {k}")


def _check_observations(obs: np.ndarray) -> None:
    steps, ranges, ids = obs[:, 0], obs[:, 1], obs[:, 3]
    checks = (
        (steps != np.floor(steps), "a step index that is an integer", steps),
        (~(ranges > 0), "a range > 0 m", ranges),
        ((ids < 0) | (ids != np.floor(ids)), "a landmark id that is an integer >= 0", ids),
    )
    for bad, expected, column in checks:
        if bad.any():
            k = _first(bad)
            raise ValueError(f"Log.observations: row {k}: expected {expected}, got {float(column[k])!r}")


def _check_observation_times(at: np.ndarray, times: np.ndarray, dts: np.ndarray, obs: np.ndarray) -> None:
    steps = obs[:, 0].astype(np.int64)
    end = times[steps]
    bad = ~((at <= end) & (at > end - dts[steps]))
    if at.size > 1 and not bad.any():
        bad = np.concatenate(([False], np.diff(at) < 0))
        if bad.any():
            k = _first(bad)
            raise ValueError(f"Log.observation_times: row {k}: expected times in order, got {float(at[k])!r} after {float(at[k - 1])!r}")
    if bad.any():
        k = _first(bad)
        s = int(steps[k])
        raise ValueError(
            f"Log.observation_times: row {k}: expected a time within its step {s}, "
            f"({float(end[k] - dts[s])!r}, {float(end[k])!r}] s, got {float(at[k])!r}"
        )


def _check_truth_valid(value: object, t: int) -> np.ndarray:
    mask = np.array(value)
    if mask.shape != (t,) or mask.dtype != bool:
        raise ValueError(f"Log.truth_valid: expected a boolean array of shape ({t},), got shape {mask.shape} and dtype {mask.dtype}")
    mask.setflags(write=False)
    return mask


def _check_distinct(ids: np.ndarray) -> None:
    # Sorting finds a repeat in O(M log M); the error names the first repeated row.
    order = np.argsort(ids, kind="stable")
    same = ids[order][1:] == ids[order][:-1]
    if same.any():
        rows = order[1:][same]
        k = int(rows.min())
        first = int(np.flatnonzero(ids == ids[k])[0])
        raise ValueError(f"Log.landmark_ids: expected distinct ids, got id {int(ids[k])} at rows {first} and {k}")


def _positive(value: object, name: str, unit: str) -> float:
    try:
        out = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number, got {value!r}") from None
    if not (math.isfinite(out) and out > 0):
        raise ValueError(f"{name}: expected a finite number > 0 {unit}, got {out!r}")
    return out

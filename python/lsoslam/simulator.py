"""`Simulator`: the paper's simulation (Bailey's vehicle and sensor on the webmap)."""

from __future__ import annotations

from typing import Any

import numpy as np

import math

from . import _core
from ._validate import as_array, as_choice, as_float, as_int, as_noise, as_seed
from .log import Log
from .scenarios import Scenario, line_of_sight

PRESETS = ("paper", "bailey", "mine")

# The "mine" preset: a small rescue robot (wheelbase 0.5 m, 1 m/s, steering up to 35 degrees at
# 90 degrees/s, so it turns within a 4 m gallery) with a 10 m range sensor over the front half
# plane; control noise 0.1 m/s and 2 degrees, sensor noise as the paper's (0.1 m, 1 degree).
# Applied over the core's "paper" preset; the user's keywords override them.
MINE_SETTINGS = {
    "speed": 1.0,
    "wheelbase": 0.5,
    "max_steer": math.radians(35.0),
    "max_steer_rate": math.radians(90.0),
    "max_range": 10.0,
    "motion_noise": [0.1, math.radians(2.0)],
    "observation_noise": [0.1, math.radians(1.0)],
}

_FLOAT_PARAMS = ("speed", "max_steer", "max_steer_rate", "wheelbase", "dt", "noise_dt", "max_range", "waypoint_tolerance")
# Probabilities and rates: (low, high, low open).
_RATE_PARAMS = {"detection_probability": (0.0, 1.0, True), "clutter_rate": (0.0, 1e6, False)}
# Upper bounds keep integers inside what the core accepts (and a run finite).
_INT_PARAMS = {"observe_every": 1_000_000, "loops": 10_000_000, "max_steps_per_waypoint": 10_000_000}


class Simulator:
    """Bailey's FastSLAM simulation, the experiment of the paper's Section 5.

    A bicycle vehicle (paper eq. 14) drives through the waypoints in order, steering toward
    the current one at most ``max_steer_rate`` and ``max_steer``; a range-bearing sensor
    (eq. 15) sees the landmarks within ``max_range`` in front of it. The true vehicle uses
    the noise-free controls; the log holds a noisy copy for the filter, and noisy
    measurements. Control noise and sensor noise use separate random streams.

    Parameters
    ----------
    preset : {"paper", "bailey", "mine"}
        ``"paper"`` (default): Table 1's noise (speed 0.3 m/s, steer 1.5 deg, range 0.1 m,
        bearing 1 deg) with Bailey's steering limits (30 deg, 20 deg/s) and one loop.
        Table 1's own limits (10 deg, 15 deg/s) cannot drive the webmap.
        ``"bailey"``: Bailey's ``configfile.m`` (steer noise 3 deg, two loops).
        ``"mine"``: a rescue robot in :func:`lsoslam.scenarios.mine` (the default
        ``scenario`` of this preset), with :data:`MINE_SETTINGS`.
    seed : int
        Seed of the noise streams (0 <= seed < 2**64).
    landmarks : array_like, shape (M, 2), optional
        Landmark positions (m). Default: the webmap's 35.
    waypoints : array_like, shape (W, 2), optional
        Waypoints (m), at least one. Default: the webmap's 17.
    start_pose : array_like, shape (3,), optional
        Start pose ``[x, y, heading]``. Default the origin, heading 0.
    scenario : Scenario, optional
        Landmarks, waypoints, start pose and walls together (:mod:`lsoslam.scenarios`);
        ``landmarks``, ``waypoints`` and ``start_pose`` given beside it replace its own. A
        landmark behind a wall is not seen (its measurement is dropped from the log, counted
        in ``metadata["n_occluded_dropped"]``); spurious detections (``clutter_rate``) are
        dust in the air and are kept.
    **overrides
        Any preset parameter, in SI units: ``speed`` (m/s), ``max_steer`` (rad),
        ``max_steer_rate`` (rad/s), ``wheelbase`` (m), ``dt`` (s), ``motion_noise``
        ``(sigma_speed, sigma_steer)`` of a control held for ``noise_dt`` seconds (default
        0.025; the noise is white, so a control held for ``dt`` gets ``sigma *
        sqrt(noise_dt / dt)`` and changing ``dt`` leaves the drift per second unchanged),
        ``observation_noise`` ``(sigma_range,
        sigma_bearing)``, ``max_range`` (m), ``observe_every`` (steps),
        ``observation_timing`` (``"accumulated"``: Bailey's floating-point accumulator,
        which observes every 9 steps with the defaults, as behind the paper's numbers;
        ``"exact"``: every ``observe_every`` steps), ``waypoint_tolerance`` (m), ``loops``,
        ``max_steps_per_waypoint`` (the budget after which an unreachable waypoint raises
        :class:`WaypointUnreachableError`), ``detection_probability`` (each visible landmark
        is detected with this probability; default 1), ``clutter_rate`` (expected spurious
        detections per observation instant, Poisson, uniform over the visible half disc,
        with ids from ``M`` upward; default 0).

    Examples
    --------
    >>> import lsoslam
    >>> log = lsoslam.Simulator(preset="paper", seed=1).run()
    >>> log.true_poses.shape
    (8779, 3)
    """

    def __init__(
        self,
        preset: str = "paper",
        *,
        seed: int = 0,
        landmarks: Any = None,
        waypoints: Any = None,
        start_pose: Any = None,
        scenario: Scenario | None = None,
        **overrides: Any,
    ) -> None:
        self.preset = as_choice(preset, "preset", PRESETS)
        self.seed = as_seed(seed)
        if scenario is None and self.preset == "mine":
            from .scenarios import mine

            scenario = mine()
        if scenario is not None and not isinstance(scenario, Scenario):
            raise ValueError(f"scenario: expected an lsoslam.scenarios.Scenario, got {type(scenario).__name__}")
        self.scenario = scenario
        if scenario is None:
            default_landmarks, default_waypoints = _core.webmap()
            default_start = np.zeros(3)
        else:
            default_landmarks, default_waypoints, default_start = scenario.landmarks, scenario.waypoints, scenario.start_pose
        self.landmarks = default_landmarks if landmarks is None else as_array(landmarks, "landmarks", (None, 2))
        self.waypoints = default_waypoints if waypoints is None else as_array(waypoints, "waypoints", (None, 2))
        if self.waypoints.shape[0] == 0:
            raise ValueError("waypoints: expected at least one waypoint, got shape (0, 2)")
        self.start_pose = default_start if start_pose is None else as_array(start_pose, "start_pose", (3,))
        self._overrides = self._check_overrides(overrides)
        self.config: dict = _core.sim_config(self._core_preset, self._core_overrides)

    @property
    def _core_preset(self) -> str:
        return "paper" if self.preset == "mine" else self.preset

    @property
    def _core_overrides(self) -> dict:
        return {**MINE_SETTINGS, **self._overrides} if self.preset == "mine" else self._overrides

    @staticmethod
    def _check_overrides(overrides: dict) -> dict:
        out: dict = {}
        for key, value in overrides.items():
            if key in _FLOAT_PARAMS:
                out[key] = as_float(value, key, low=0.0, low_open=True)
            elif key in _RATE_PARAMS:
                low, high, low_open = _RATE_PARAMS[key]
                out[key] = as_float(value, key, low=low, high=high, low_open=low_open)
            elif key in _INT_PARAMS:
                out[key] = as_int(value, key, minimum=1, maximum=_INT_PARAMS[key])
            elif key in ("motion_noise", "observation_noise"):
                out[key] = [float(v) for v in as_noise(value, key, positive=False)]
            elif key == "observation_timing":
                out[key] = as_choice(value, key, ("accumulated", "exact"))
            else:
                known = ", ".join((*_FLOAT_PARAMS, *_INT_PARAMS, *_RATE_PARAMS, "motion_noise", "observation_noise", "observation_timing"))
                raise ValueError(f"unknown simulator parameter {key!r}; expected one of {known}")
        return out

    def run(self) -> Log:
        """Simulate the whole scenario and return its :class:`Log`.

        Raises
        ------
        WaypointUnreachableError
            A waypoint was not reached within ``max_steps_per_waypoint`` steps.
        """
        d = _core.simulate(self._core_preset, self.seed, self.landmarks, self.waypoints, self.start_pose, self._core_overrides)
        meta = {"source": "lsoslam.Simulator", "preset": self.preset, "seed": self.seed, **self._overrides}
        if self.scenario is None:
            return Log._from_core(d, meta)
        meta["scenario"] = self.scenario.name
        meta["walls"] = self.scenario.walls.tolist()
        obs = d["observations"]
        ids = obs[:, 3].astype(np.int64)
        real = ids < len(self.landmarks)  # clutter ids start at M
        sensors = d["true_poses"][obs[:, 0].astype(np.int64), :2]
        seen = ~real
        seen[real] = line_of_sight(sensors[real], self.landmarks[ids[real]], self.scenario.walls)
        meta["n_occluded_dropped"] = int((~seen).sum())
        d = {**d, "observations": obs[seen]}
        return Log._from_core(d, meta)

    def __repr__(self) -> str:
        extra = "".join(f", {k}={v!r}" for k, v in self._overrides.items())
        return f"Simulator(preset={self.preset!r}, seed={self.seed}{extra})"


__all__ = ["MINE_SETTINGS", "PRESETS", "Simulator"]

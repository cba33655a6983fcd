"""`Simulator`: the paper's simulation (Bailey's vehicle and sensor on the webmap)."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _core
from ._validate import as_array, as_choice, as_float, as_int, as_noise, as_seed
from .log import Log

PRESETS = ("paper", "bailey")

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
    preset : {"paper", "bailey"}
        ``"paper"`` (default): Table 1's noise (speed 0.3 m/s, steer 1.5 deg, range 0.1 m,
        bearing 1 deg) with Bailey's steering limits (30 deg, 20 deg/s) and one loop.
        Table 1's own limits (10 deg, 15 deg/s) cannot drive the webmap.
        ``"bailey"``: Bailey's ``configfile.m`` (steer noise 3 deg, two loops).
    seed : int
        Seed of the noise streams (0 <= seed < 2**64).
    landmarks : array_like, shape (M, 2), optional
        Landmark positions (m). Default: the webmap's 35.
    waypoints : array_like, shape (W, 2), optional
        Waypoints (m), at least one. Default: the webmap's 17.
    start_pose : array_like, shape (3,), optional
        Start pose ``[x, y, heading]``. Default the origin, heading 0.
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
        **overrides: Any,
    ) -> None:
        self.preset = as_choice(preset, "preset", PRESETS)
        self.seed = as_seed(seed)
        default_landmarks, default_waypoints = _core.webmap()
        self.landmarks = default_landmarks if landmarks is None else as_array(landmarks, "landmarks", (None, 2))
        self.waypoints = default_waypoints if waypoints is None else as_array(waypoints, "waypoints", (None, 2))
        if self.waypoints.shape[0] == 0:
            raise ValueError("waypoints: expected at least one waypoint, got shape (0, 2)")
        self.start_pose = np.zeros(3) if start_pose is None else as_array(start_pose, "start_pose", (3,))
        self._overrides = self._check_overrides(overrides)
        self.config: dict = _core.sim_config(self.preset, self._overrides)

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
        d = _core.simulate(self.preset, self.seed, self.landmarks, self.waypoints, self.start_pose, self._overrides)
        meta = {"source": "lsoslam.Simulator", "preset": self.preset, "seed": self.seed, **self._overrides}
        return Log._from_core(d, meta)

    def __repr__(self) -> str:
        extra = "".join(f", {k}={v!r}" for k, v in self._overrides.items())
        return f"Simulator(preset={self.preset!r}, seed={self.seed}{extra})"

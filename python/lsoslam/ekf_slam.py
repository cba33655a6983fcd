"""Joint-state EKF-SLAM (Probabilistic Robotics Table 10.1; Bailey's ``ekfslam`` code)."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from . import _core
from ._validate import as_array, as_float, as_observations
from .filters import check_association
from .log import Log
from .result import RunResult, UpdateReport

# Models assumed when the filter is stepped without a log: the paper preset's.
_PAPER = _core.sim_config("paper", None)
_DEFAULTS = _core.ekf_slam_defaults()

__all__ = ["EkfSlam"]


class EkfSlam:
    """The classic EKF-SLAM: one Gaussian over ``[pose; landmarks]`` with a dense covariance.

    Prediction touches only the pose rows and columns (``P_vv = G P_vv G' + Gu Q Gu'``,
    ``P_vm = G P_vm``); observations update the joint state **sequentially**, one at a time,
    with the Joseph-form covariance update followed by symmetrisation; a new landmark is
    augmented with its full cross covariance (Bailey's ``augment``:
    ``P_mm = Gv P_vv Gv' + Gz R Gz'``, ``P_mx = Gv P_v.``). The start pose is known
    exactly (zero covariance).

    Parameters
    ----------
    motion_noise, observation_noise : array_like, shape (2,), optional
        Std. devs of the control noise ``[speed, steer]`` (>= 0) and of the sensor noise
        ``[range, bearing]`` (> 0). Default: the log's. The control noise is that of a
        control held for ``noise_dt`` seconds (white noise, see :class:`FastSlam2`).
    wheelbase : float, optional
        Bicycle wheelbase (m). Default: the log's.
    start_pose : array_like, shape (3,), optional
        Default: the log's.
    noise_dt : float, optional
        The period ``motion_noise`` refers to (s). Default: the log's (0.025 s without one).
    data_association : {"known", "ml"}
        ``"known"`` (default): by the id column. ``"ml"``: maximum likelihood against the
        joint covariance with Bailey's gates: the landmark with the smallest
        ``NIS + ln det S`` among those with ``NIS < gate_reject``, a new landmark if every
        ``NIS > gate_augment``, otherwise discarded. Every observation of a set is associated
        at the predicted state before any of the set's updates (as Bailey's code does).
    gate_reject, gate_augment : float
        Defaults 4.0 and 25.0.

    Without a log the models default to the paper preset's (see :class:`FastSlam2`).
    """

    algorithm = "ekf-slam"
    n_particles = 1
    seed = 0

    def __init__(
        self,
        *,
        motion_noise: Any = None,
        observation_noise: Any = None,
        wheelbase: float | None = None,
        start_pose: Any = None,
        noise_dt: float | None = None,
        data_association: str = _DEFAULTS["data_association"],
        gate_reject: float = _DEFAULTS["gate_reject"],
        gate_augment: float = _DEFAULTS["gate_augment"],
    ) -> None:
        # The models: None means "the log's" (the paper preset's without a log); the core
        # checks every value.
        self.motion_noise = None if motion_noise is None else as_array(motion_noise, "motion_noise", (2,))
        self.observation_noise = None if observation_noise is None else as_array(observation_noise, "observation_noise", (2,))
        self.wheelbase = None if wheelbase is None else as_float(wheelbase, "wheelbase")
        self.start_pose = None if start_pose is None else as_array(start_pose, "start_pose", (3,))
        self.noise_dt = None if noise_dt is None else as_float(noise_dt, "noise_dt")
        self.data_association = data_association
        self.gate_reject = gate_reject
        self.gate_augment = gate_augment
        self._core = self._build(None)

    def _build(self, log: Log | None) -> Any:
        def pick(explicit: Any, from_log: Any, default: Any) -> Any:
            if explicit is not None:
                return explicit
            return from_log if log is not None else default

        models = (
            [float(v) for v in pick(self.motion_noise, None if log is None else log.motion_noise, _PAPER["motion_noise"])],
            [float(v) for v in pick(self.observation_noise, None if log is None else log.observation_noise, _PAPER["observation_noise"])],
            float(pick(self.wheelbase, None if log is None else log.wheelbase, _PAPER["wheelbase"])),
            [float(v) for v in pick(self.start_pose, None if log is None else log.start_pose, np.zeros(3))],
            log.motion_model if log is not None else "bicycle",
            dict(log.motion_params) if log is not None else {},
            float(pick(self.noise_dt, None if log is None else log.noise_dt, _PAPER["noise_dt"])),
        )
        core = self._core_from_models(models)
        # Kept with the core it built, so a pickle rebuilds the same models without the log.
        self._models_in_force = models
        return core

    def _core_from_models(self, models: tuple) -> Any:
        # models: the six positional models of the core, then noise_dt.
        params = {"data_association": self.data_association, "gate_reject": self.gate_reject, "gate_augment": self.gate_augment, "noise_dt": models[6]}
        return _core.EkfSlam(*models[:6], params)

    def run(self, log: Log) -> RunResult:
        """Run over a whole log from its start pose; returns a :class:`RunResult`.

        ``neff`` and its companions are empty (there are no particles); ``stats`` holds the
        update totals (``n_updated``, ``n_new``, ``n_discarded``, ``n_skipped``) and the NIS
        of every update (``nis``, ``nis_steps``). Known association on a log without landmark
        identities is refused (:func:`lsoslam.filters.check_association`).
        """
        if not isinstance(log, Log):
            raise ValueError(f"log: expected an lsoslam.Log, got {type(log).__name__}")
        check_association(log, self.data_association)
        self._core.check_idle()
        previous = self._core, self._models_in_force
        core = self._build(log)
        # The running core is the filter's from the start, so a call from another thread
        # meets the busy error instead of a core about to be replaced; a failed or
        # interrupted run puts the previous one back.
        self._core = core
        start = time.perf_counter()
        try:
            lags = None if log.observation_times is None else log.observation_lags()
            out = core.run(log.controls, log.dts, log.observations, lags)
        except BaseException:
            self._core, self._models_in_force = previous
            raise
        elapsed = time.perf_counter() - start
        stats = dict(out.pop("totals"))
        stats["nis"] = out.pop("nis")
        stats["nis_steps"] = out.pop("nis_steps")
        return RunResult(
            **out,
            neff=np.zeros(0),
            neff_steps=np.zeros(0, dtype=np.int64),
            resampled=np.zeros(0, dtype=bool),
            algorithm=self.algorithm,
            n_particles=1,
            seed=0,
            elapsed=elapsed,
            data_association=self.data_association,
            stats=stats,
        )

    def reset(self, log: Log | None = None) -> None:
        """Back to the start pose with an empty map (adopting ``log``'s models if given)."""
        if log is not None and not isinstance(log, Log):
            raise ValueError(f"log: expected an lsoslam.Log or None, got {type(log).__name__}")
        if log is not None:
            check_association(log, self.data_association)
        self._core.check_idle()
        self._core = self._build(log)

    def predict(self, control: Any, dt: float) -> None:
        """One control step ``[speed, steer]`` of ``dt`` seconds."""
        self._core.predict(as_array(control, "control", (2,)), as_float(dt, "dt", low=0.0, low_open=True))

    def update(self, observations: Any) -> dict:
        """Incorporate rows ``[range, bearing, landmark_id]``; returns the update's counts (an
        :class:`~lsoslam.result.UpdateReport`, a dict with a one-line repr)."""
        return UpdateReport(self._core.update(as_observations(observations)))

    def set_state(self, state: Any, cov: Any, landmark_ids: Any) -> None:
        """Replace the joint belief: ``state (3 + 2L,)``, ``cov (3 + 2L, 3 + 2L)``, ids (L,)."""
        raw = np.asarray(landmark_ids)
        n = 3 + 2 * raw.size
        if n * n * 8 > 2**40:
            # Before any conversion: the dense joint covariance alone would exceed 1 TiB (a
            # broadcast of 1e9 ids must not be materialised).
            raise MemoryError(f"landmark_ids: {raw.size} landmarks need a {n} x {n} joint covariance, over 1 TiB")
        ids = raw.astype(np.int64).reshape(-1)
        self._core.set_state(as_array(state, "state", (n,)), as_array(cov, "cov", (n, n)), ids)

    @property
    def estimate(self) -> np.ndarray:
        """Pose estimate (3,)."""
        return self._core.estimate

    x = estimate

    @property
    def P(self) -> np.ndarray:
        """Pose covariance (3, 3)."""
        return self._core.covariance

    @property
    def state(self) -> np.ndarray:
        """Joint state ``[pose; landmarks]`` (3 + 2L,)."""
        return self._core.state

    @property
    def state_covariance(self) -> np.ndarray:
        """Joint covariance (3 + 2L, 3 + 2L)."""
        return self._core.state_covariance

    @property
    def landmark_ids(self) -> np.ndarray:
        return self._core.map()[0]

    @property
    def landmarks(self) -> np.ndarray:
        return self._core.map()[1]

    @property
    def landmark_covariances(self) -> np.ndarray:
        return self._core.map()[2]

    # -- pickling and copying ------------------------------------------------------------

    def __getstate__(self) -> dict:
        """Constructor arguments, the models in force and the joint belief (state,
        covariance, landmark ids): an unpickled (or deep-copied) filter continues bit for bit
        where this one is."""
        state = {k: v for k, v in self.__dict__.items() if k != "_core"}
        state["_core_state"] = (self._core.state, self._core.state_covariance, self._core.map()[0])
        return state

    def __setstate__(self, state: dict) -> None:
        """Restore from :meth:`__getstate__`.

        Raises
        ------
        ValueError
            If the saved belief is malformed (the core's ``set_state`` checks: sizes
            ``3 + 2L``, finite values, a symmetric positive semi-definite covariance, distinct
            ids) or the saved models are invalid.
        """
        state = dict(state)
        if "_core_state" not in state or "_models_in_force" not in state:
            raise ValueError("state: expected an EkfSlam state from __getstate__ (missing '_core_state' or '_models_in_force')")
        x, cov, ids = state.pop("_core_state")
        self.__dict__.update(state)
        models = tuple(state["_models_in_force"])
        if len(models) == 6:  # saved before noise_dt existed: the default period
            models = (*models, _PAPER["noise_dt"])
        if len(models) != 7:
            raise ValueError(f"state: expected 7 saved models, got {len(models)}")
        self._models_in_force = models
        self._core = self._core_from_models(models)
        self.set_state(x, cov, ids)

    def __repr__(self) -> str:
        return f"EkfSlam(data_association={self.data_association!r})"

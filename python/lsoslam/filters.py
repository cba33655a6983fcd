"""FastSLAM 1.0 and FastSLAM 2.0, with known or maximum-likelihood data association."""

from __future__ import annotations

import numbers
import time
from typing import Any

import numpy as np

from . import _core
from ._validate import as_array, as_float, as_observations, constructor_keywords
from .log import Log
from .optimizer import SwarmOptimizer
from .result import RunResult, UpdateReport

#: The core's defaults of the filters' parameters (the sensor-dependent ones aside).
_DEFAULTS = _core.filter_defaults("fastslam2")
# Models assumed when a filter is stepped without a log: the paper preset's.
_PAPER = _core.sim_config("paper", None)

#: Accepted resampling schemes, as the core names them.
RESAMPLING_SCHEMES = ("systematic", "stratified", "multinomial", "residual")


class _ParticleFilter:
    """Shared front of the FastSLAM filters (see :class:`FastSlam2`).

    The core validates every parameter and owns every default (read into the signature
    below); this class converts arrays and picks the models in force (explicit, else the
    log's, else the paper preset's).
    """

    _algorithm = ""

    def __init__(
        self,
        n_particles: int = _DEFAULTS["n_particles"],
        *,
        seed: int = _DEFAULTS["seed"],
        resampling: str = _DEFAULTS["resampling"],
        neff_threshold: float = _DEFAULTS["neff_threshold"],
        motion_noise: Any = None,
        noise_dt: float | None = None,
        observation_noise: Any = None,
        observation_noise_scale: float = 1.0,
        wheelbase: float | None = None,
        start_pose: Any = None,
        n_threads: int | None = _DEFAULTS["n_threads"],
        weighting: str = _DEFAULTS["weighting"],
        optimizer: Any = None,
        swarm_fitness: str = _DEFAULTS["swarm_fitness"],
        data_association: str = _DEFAULTS["data_association"],
        gate_reject: float = _DEFAULTS["gate_reject"],
        gate_augment: float = _DEFAULTS["gate_augment"],
        new_landmark_log_likelihood: float | None = _DEFAULTS["new_landmark_log_likelihood"],
        feature_management: bool | dict = False,
        search_radius: float = _DEFAULTS["search_radius"],
        on_degenerate: str = _DEFAULTS["on_degenerate"],
        landmark_map: Any = None,
        landmark_map_covariance: Any = _DEFAULTS["landmark_map_covariance"],
    ) -> None:
        if optimizer is not None and not isinstance(optimizer, SwarmOptimizer):
            raise ValueError(f"optimizer: expected an lsoslam.SwarmOptimizer (LsoOptimizer, PsoOptimizer, ...) or None, got {type(optimizer).__name__}")
        # The models: None means "the log's" (the paper preset's without a log).
        self.motion_noise = None if motion_noise is None else as_array(motion_noise, "motion_noise", (2,))
        self.noise_dt = None if noise_dt is None else as_float(noise_dt, "noise_dt")
        self.observation_noise = None if observation_noise is None else as_array(observation_noise, "observation_noise", (2,))
        self.observation_noise_scale = as_float(observation_noise_scale, "observation_noise_scale", low=0.0, high=_MAX_NOISE_SCALE, low_open=True)
        self.wheelbase = None if wheelbase is None else as_float(wheelbase, "wheelbase")
        self.start_pose = None if start_pose is None else as_array(start_pose, "start_pose", (3,))
        self.optimizer = optimizer
        landmark_map, landmark_map_covariance = _given_map(landmark_map, landmark_map_covariance)
        self._params = {
            "n_particles": n_particles,
            "seed": seed,
            "resampling": resampling,
            "neff_threshold": neff_threshold,
            "n_threads": n_threads,
            "weighting": weighting,
            "swarm_fitness": swarm_fitness,
            "data_association": data_association,
            "gate_reject": gate_reject,
            "gate_augment": gate_augment,
            "new_landmark_log_likelihood": new_landmark_log_likelihood,
            "feature_management": feature_management,
            "search_radius": search_radius,
            "on_degenerate": on_degenerate,
            "landmark_map": landmark_map,
            "landmark_map_covariance": landmark_map_covariance,
        }
        self._core = self._build(None)
        # The parameters as the core read them (plain Python types, defaults filled in).
        for key, value in self._core.parameters.items():
            if key in self._params:
                setattr(self, key, value)
        self.landmark_map = landmark_map
        self.landmark_map_covariance = landmark_map_covariance

    def _models(self, log: Log | None) -> dict:
        """The models in force: explicit arguments, else the log's, else the paper preset's."""

        def pick(explicit: Any, from_log: Any, default: Any) -> Any:
            if explicit is not None:
                return explicit
            return from_log if log is not None else default

        return {
            "motion_noise": [float(v) for v in pick(self.motion_noise, None if log is None else log.motion_noise, _PAPER["motion_noise"])],
            "noise_dt": float(pick(self.noise_dt, None if log is None else log.noise_dt, _PAPER["noise_dt"])),
            "observation_noise": [float(v) * self.observation_noise_scale
                                  for v in pick(self.observation_noise, None if log is None else log.observation_noise, _PAPER["observation_noise"])],
            "wheelbase": float(pick(self.wheelbase, None if log is None else log.wheelbase, _PAPER["wheelbase"])),
            "start_pose": [float(v) for v in pick(self.start_pose, None if log is None else log.start_pose, _DEFAULTS["start_pose"])],
            "motion_model": log.motion_model if log is not None else "bicycle",
            "motion_params": dict(log.motion_params) if log is not None else {},
            "max_range": log.max_range if log is not None else _PAPER["max_range"],
            "field_of_view": log.field_of_view if log is not None else Log.field_of_view,
        }

    def _build(self, log: Log | None) -> Any:
        return self._core_from_models(self._models(log))

    def _core_from_models(self, m: dict) -> Any:
        self._models_in_force = m
        params = {
            **self._params,
            "motion_noise": m["motion_noise"],
            "noise_dt": m.get("noise_dt", _PAPER["noise_dt"]),
            "observation_noise": m["observation_noise"],
            "start_pose": m["start_pose"],
            "optimizer": None if self.optimizer is None else self.optimizer._core,
        }
        return _core.ParticleFilter(
            self._algorithm,
            params,
            m["motion_model"],
            m["wheelbase"],
            m["motion_params"],
            m["max_range"],
            m["field_of_view"],
        )

    # -- pickling and copying ------------------------------------------------------------

    def __getstate__(self) -> dict:
        """Constructor arguments, the models in force and the core's state: an unpickled
        (or deep-copied) filter continues exactly where this one is.

        The core's state carries its format ``version``. FastSLAM 2.0 applies its pending
        prediction to the particles first, so this filter and its copies continue alike.
        """
        state = {k: v for k, v in self.__dict__.items() if k != "_core"}
        state["_core_state"] = self._core.get_state()
        return state

    def __setstate__(self, state: dict) -> None:
        """Restore from :meth:`__getstate__`.

        Raises
        ------
        ValueError
            If the core's state has another format version (a pickle from another version
            of lsoslam); the message names the version found and the one expected.
        """
        core_state = state.pop("_core_state")
        self.__dict__.update(state)
        self._core = self._core_from_models(state["_models_in_force"])
        self._core.set_state(core_state)

    # -- whole runs -------------------------------------------------------------------

    def run(self, log: Log) -> RunResult:
        """Run the filter over a whole log, from its start pose.

        Models not given to the constructor (noise, wheelbase, start pose) are taken from
        the log. Observations with ``log.observation_times`` are applied at their own time:
        the filter predicts to it, updates, and predicts the rest of the step. The filter is reset first and holds the final state afterwards, so
        :meth:`predict` and :meth:`update` can continue from it. Runs in Rust without the
        GIL, parallel over particles for large particle counts, as one call: there is no
        progress bar (a study over many runs shows one; see :mod:`lsoslam.studies`).

        Parameters
        ----------
        log : Log

        Returns
        -------
        RunResult

        Raises
        ------
        ValueError
            With ``data_association="known"`` on a log whose observations carry no landmark
            identity (:func:`check_association`).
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
        stats = {k: out.pop(k) for k in ("resamples", "degenerate_resets", "skipped_ekf_steps")}
        return RunResult(**out, data_association=self.data_association, algorithm=self.algorithm, n_particles=self.n_particles, seed=self.seed, elapsed=elapsed, stats=stats)

    @property
    def algorithm(self) -> str:
        """``"fastslam1"``, ``"fastslam2"``, or ``"{optimizer.name}-fastslam2"`` with a swarm
        step (``"lso-fastslam2"``, ``"gfa-fastslam2"``, ``"pso-fastslam2"``)."""
        if self.optimizer is None:
            return self._algorithm
        return f"{self.optimizer.name}-{self._algorithm}"

    # -- step by step -----------------------------------------------------------------

    def reset(self, log: Log | None = None) -> None:
        """Back to the start: every particle at the start pose, empty maps, streams restarted.

        With ``log``, adopt its models and start pose for the steps that follow (as
        :meth:`run` does), so stepping through the log reproduces ``run(log)`` exactly.
        """
        if log is not None and not isinstance(log, Log):
            raise ValueError(f"log: expected an lsoslam.Log or None, got {type(log).__name__}")
        if log is not None:
            check_association(log, self.data_association)
        self._core.check_idle()
        self._core = self._build(log)

    def predict(self, control: Any, dt: float) -> None:
        """Propagate every particle through one control step.

        Parameters
        ----------
        control : array_like, shape (2,)
            ``[speed (m/s), steer (rad)]``.
        dt : float
            Step duration (s), > 0.
        """
        if type(control) is np.ndarray and control.dtype == np.float64 and control.shape == (2,) and type(dt) is float:
            # Fast path for a step loop: the core checks finiteness and dt > 0 itself and
            # names the argument in its ValueError.
            self._core.predict(control, dt)
            return
        u = as_array(control, "control", (2,))
        dt = as_float(dt, "dt", low=0.0, low_open=True)
        self._core.predict(u, dt)

    def update(self, observations: Any) -> dict:
        """Incorporate one set of observations.

        Parameters
        ----------
        observations : array_like, shape (K, 3)
            Rows ``[range (m), bearing (rad), landmark_id]``; ranges > 0, ids integers >= 0
            and distinct. ``K = 0`` is allowed and changes nothing.

        Returns
        -------
        UpdateReport
            A dict with a one-line repr: ``n_known``, ``n_new``, ``neff`` (None when weights
            did not change), ``resampled``, ``degenerate``.
        """
        if type(observations) is np.ndarray and observations.dtype == np.float64 and observations.ndim == 2 and observations.shape[1] == 3:
            # Fast path: the core checks the shape, finiteness and ids and names the argument.
            return UpdateReport(self._core.update(observations))
        z = as_observations(observations)
        return UpdateReport(self._core.update(z))

    # -- state ------------------------------------------------------------------------

    @property
    def estimate(self) -> np.ndarray:
        """Pose estimate, shape (3,): weighted mean position, circular mean heading."""
        return self._core.estimate

    @property
    def x(self) -> np.ndarray:
        """Alias of :attr:`estimate` (filterpy's name)."""
        return self.estimate

    @property
    def P(self) -> np.ndarray:
        """Covariance of the estimate, shape (3, 3)."""
        return self._core.covariance

    @property
    def particles(self) -> np.ndarray:
        """Particle poses, shape (N, 3)."""
        return self._core.particles

    @property
    def weights(self) -> np.ndarray:
        """Normalised particle weights, shape (N,)."""
        return self._core.weights

    @property
    def log_weights(self) -> np.ndarray:
        """Log weights, shape (N,), up to a common constant."""
        return self._core.log_weights

    @property
    def neff(self) -> float:
        """Effective sample size ``1 / sum(w**2)``."""
        return self._core.neff

    @property
    def landmark_ids(self) -> np.ndarray:
        """Ids of the mapped landmarks, shape (L,), in the order first seen."""
        return self._core.map()[0]

    @property
    def landmarks(self) -> np.ndarray:
        """Map estimate, shape (L, 2): weighted mean over particles per landmark."""
        return self._core.map()[1]

    @property
    def landmark_covariances(self) -> np.ndarray:
        """Covariances of the map estimate, shape (L, 2, 2)."""
        return self._core.map()[2]

    @property
    def stats(self) -> dict:
        """Counters since the last reset."""
        return self._core.stats()

    def __repr__(self) -> str:
        return f"{type(self).__name__}(n_particles={self.n_particles}, seed={self.seed}, resampling={self.resampling!r})"

    def __new__(cls, *args: Any, **kwargs: Any) -> Any:
        # Unknown keywords are refused here, naming the public class (Python's own message
        # would name the private base whose __init__ takes them), with the nearest valid name.
        accepted = constructor_keywords(cls)
        unknown = [k for k in kwargs if k not in accepted]
        if unknown:
            import difflib

            close = difflib.get_close_matches(unknown[0], sorted(accepted), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise TypeError(f"{cls.__name__}() got an unexpected keyword argument {unknown[0]!r}{hint}")
        return super().__new__(cls)


class FastSlam2(_ParticleFilter):
    """FastSLAM 2.0 (Montemerlo et al. 2003), with known or maximum-likelihood data association.

    Between observations each particle predicts its pose mean and accumulates its pose
    covariance. At an observation, per particle: sequential EKF updates of the pose by the
    observed mapped landmarks (the proposal), one sample from it, the importance weight at
    the sample, EKF updates of the observed landmarks, initialisation of new ones; then the
    set is resampled when ``neff < neff_threshold * n_particles``. This is the baseline of
    the paper (its Section 2), as in Bailey's implementation.

    Parameters
    ----------
    n_particles : int
        Number of particles (>= 1). Default 100.
    seed : int
        Seed of the filter's random streams; runs are bit-identical for the same seed
        whatever ``n_threads``.
    resampling : {"stratified", "systematic", "multinomial", "residual"}
        Resampling scheme. Default stratified (Bailey's).
    neff_threshold : float
        Resample when Neff falls below this fraction of ``n_particles``, in [0, 1].
        Default 0.75.
    motion_noise : array_like, shape (2,), optional
        Control noise the filter assumes, std. devs ``[speed (m/s), steer (rad)]`` (>= 0)
        of a control held for ``noise_dt`` seconds. Default: the log's (inflate it here to
        make the filter more cautious).
    noise_dt : float, optional
        The period ``motion_noise`` refers to (s). The noise is white: a step of ``dt``
        gets ``motion_noise * sqrt(noise_dt / dt)``, so the drift per second does not
        depend on the step length. Default: the log's (0.025 s, the paper's control period,
        for simulated logs).
    observation_noise : array_like, shape (2,), optional
        Sensor noise the filter assumes, std. devs ``[range (m), bearing (rad)]`` (> 0).
        Default: the log's.
    observation_noise_scale : float
        Factor on those deviations, in (0, 100]. Default 1. Above 1 the filter trusts each
        measurement less than the sensor deserves: it spreads the weights and the proposal,
        which counters the linearisation and the loss of diversity that make FastSLAM
        overconfident. On the paper preset at 100 particles (100 runs), 2 puts FastSLAM 2.0's
        pose NEES inside its 95% band on 88% of the steps (against 47%) and lowers its mean
        error from 3.04 to 2.82 m; see ``docs/experiment.md``.
    wheelbase : float, optional
        Bicycle wheelbase (m). Default: the log's.
    start_pose : array_like, shape (3,), optional
        Initial pose of every particle. Default: the log's start pose.
    n_threads : int, optional
        Worker threads for this filter. Default: rayon's global pool (all cores).
    weighting : {"sample", "marginal"}
        ``"sample"`` (default): ``likelihood * prior / proposal`` at the sampled pose
        (Bailey's code). ``"marginal"``: the marginal likelihood of Probabilistic Robotics
        Table 13.3.
    optimizer : LsoOptimizer, GfaOptimizer or PsoOptimizer, optional
        A swarm step after importance sampling: LSO-FastSLAM 2.0 (the paper's algorithm),
        GFA-FastSLAM 2.0 or PSO-FastSLAM 2.0. The sampled poses are the population, each particle's fitness is
        the log-likelihood of this update's observations under its own map; after the
        swarm the weights are recomputed at the final poses, then the landmarks are updated
        there and the set resampled. With ``iterations=0`` the filter is FastSLAM 2.0
        exactly.
    swarm_fitness : {"likelihood", "posterior"}
        What the swarm maximises: the likelihood (the paper's; default) or the likelihood
        plus the log motion prior.
    data_association : {"known", "ml"}
        ``"known"`` (default): by the id column of the observations. ``"ml"``: per particle,
        maximum likelihood at its predicted pose against its own map, never reading the id:
        an observation joins the landmark with the smallest ``NIS + ln det S`` among those
        with ``NIS < gate_reject``, starts a new landmark if every ``NIS > gate_augment``,
        and is discarded in between (Bailey's gates); each new landmark credits the
        particle ``new_landmark_log_likelihood`` (default: the sensor density at the augment
        gate). The map estimate is then the highest-weight particle's map.
    gate_reject, gate_augment : float
        The NIS gates of ``"ml"``; defaults 4.0 and 25.0.
    new_landmark_log_likelihood : float, optional
        Montemerlo's ``log p0`` for ``"ml"``.
    on_degenerate : {"reset", "raise"}
        When every weight underflows at an update (observations that no particle explains):
        ``"reset"`` (default) resets the weights to uniform and counts it in ``stats``;
        ``"raise"`` undoes the update and raises :class:`DegenerateWeightsError`.
    search_radius : float
        ``"ml"``: only landmarks within this distance (m) of an observation's implied
        position are candidates, found through each particle's grid index, so association
        costs do not grow with the map; a farther landmark counts as outside both gates.
        Default 10 m.
    feature_management : bool or dict
        With ``"ml"``: per-landmark existence evidence, ``initial`` (1) when created, ``+seen``
        (1) when associated, ``-missed`` (1) when within ``max_range`` and ``field_of_view``
        (the log's sensor) and not seen; deleted below ``delete_below`` (0). ``True`` for the
        defaults, a dict to override some. Default off.

    landmark_map : tuple (ids, positions), optional
        Localisation mode: ``ids`` (M,) distinct integers >= 0 and ``positions`` (M, 2) (m)
        of landmarks known before the run (e.g. ``(log.landmark_ids, log.landmarks)``, or a
        surveyed map). Every particle's map starts with them, so the filter localises against
        them from the first observation; landmarks whose ids are not in the map are still
        mapped as they are seen (SLAM of the rest). With ``"ml"`` association they are
        candidates like any mapped landmark and the ids are not used. The map must be in the
        frame of ``start_pose`` (the log's start pose by default). Default None: SLAM from an
        empty map. See ``docs/localisation.md``.
    landmark_map_covariance : float or array_like, shape (M, 2, 2)
        Uncertainty of ``landmark_map``: one variance (m^2) for every landmark and both axes,
        or a covariance per landmark. Default 0: the given landmarks are fixed (their EKF
        gain is zero, so they never move, and they weigh the particles by the sensor noise
        alone). A small positive value lets observations refine them.

    Without a log (stepping from the start with :meth:`predict` and :meth:`update`), the
    models default to the paper preset's: wheelbase 4 m, noise (0.3 m/s, 1.5 deg) and
    (0.1 m, 1 deg), start at the origin.

    Examples
    --------
    >>> import lsoslam
    >>> log = lsoslam.Simulator(seed=1).run()
    >>> res = lsoslam.FastSlam2(n_particles=100, seed=1).run(log)
    >>> res.estimates.shape
    (8779, 3)
    """

    _algorithm = "fastslam2"


class FastSlam1(_ParticleFilter):
    """FastSLAM 1.0 (Montemerlo et al. 2002), with known or maximum-likelihood data association.

    Each particle samples its own noisy control from the motion model at every step; at an
    observation its weight is the product of ``N(z - h(x, m); 0, Hf Pf Hf' + R)`` over the
    mapped landmarks, which are then EKF-updated. Parameters as :class:`FastSlam2`
    (``weighting`` does not apply).
    """

    _algorithm = "fastslam1"
    #: Constructor keywords of FastSlam2 that FastSLAM 1.0 refuses, even at their defaults.
    FASTSLAM2_ONLY = ("weighting", "optimizer", "swarm_fitness")

    def __init__(self, n_particles: int = 100, **kwargs: Any) -> None:
        for key in self.FASTSLAM2_ONLY:
            if key in kwargs:
                raise ValueError(f"{key}: applies to FastSlam2 only")
        super().__init__(n_particles, **kwargs)


def _given_map(landmark_map: Any, covariance: Any) -> tuple[tuple[np.ndarray, np.ndarray] | None, float | np.ndarray]:
    """``landmark_map`` as ``(ids int64 (M,), positions float64 (M, 2))`` and its covariance
    as a float or an ``(M, 2, 2)`` array; the core checks the values (finite, distinct ids,
    positive semi-definite covariances)."""
    if isinstance(covariance, numbers.Real) and not isinstance(covariance, bool):
        cov: float | np.ndarray = as_float(covariance, "landmark_map_covariance", low=0.0)
    else:
        cov = as_array(covariance, "landmark_map_covariance", (None, 2, 2))
    if landmark_map is None:
        return None, cov
    expected = "landmark_map: expected (ids (M,), positions (M, 2))"
    if isinstance(landmark_map, (str, bytes)) or not hasattr(landmark_map, "__len__") or len(landmark_map) != 2:
        raise ValueError(f"{expected}, got {type(landmark_map).__name__}")
    ids_in, positions_in = landmark_map
    positions = as_array(positions_in, "landmark_map positions", (None, 2))
    ids_f = as_array(ids_in, "landmark_map ids", (positions.shape[0],))
    bad = (ids_f < 0) | (ids_f != np.floor(ids_f)) | (ids_f > 2.0**53)
    if bad.any():
        k = int(np.argmax(bad))
        raise ValueError(f"landmark_map ids: row {k}: expected an integer >= 0, got {ids_f[k]}")
    if isinstance(cov, np.ndarray) and cov.shape[0] != positions.shape[0]:
        raise ValueError(f"landmark_map_covariance: expected shape ({positions.shape[0]}, 2, 2), got {cov.shape}")
    return (ids_f.astype(np.int64), positions), cov


# The largest observation_noise_scale: beyond it the filter ignores its sensor.
_MAX_NOISE_SCALE = 100.0

#: The filters by the name the command line and benchmarks use.
FILTERS = {"fastslam2": FastSlam2, "fastslam1": FastSlam1}


def check_association(log: Log, data_association: str) -> None:
    """Refuse known association on a log whose ids are not landmark identities.

    A reader of data without landmark identities (Victoria Park) says so in
    ``log.metadata["data_association"]``, a string that starts with ``"unknown"``; its ids
    then number the detections, so known association would make every detection a new
    landmark (tens of thousands) without any error. Logs without that key (simulated, MRCLAM,
    Freiburg) have true ids and pass.

    Raises
    ------
    ValueError
        With ``data_association="known"`` on such a log; the message names the fix.
    """
    said = log.metadata.get("data_association") if isinstance(log.metadata, dict) else None
    if data_association == "known" and isinstance(said, str) and said.lower().startswith("unknown"):
        raise ValueError(
            f"data_association: this log's ids are not landmark identities (metadata: {said!r}); "
            "expected data_association=\"ml\" (on the command line --association ml), got \"known\""
        )


"""Readers for real landmark-SLAM data sets, each returning a :class:`~lsoslam.Log`.

- :func:`load_mrclam`: UTIAS MRCLAM (Leung et al., IJRR 2011), one robot of one data set;
  unicycle controls, known data association, landmark and (when present) pose ground truth.
- :func:`load_victoria_park`: ACFR Victoria Park (Guivant and Nebot), Ackermann controls,
  laser tree detections with **unknown** data association, GPS as the only reference.
- :func:`load_freiburg`: the Freiburg robot-mapping course log (``sensor_data.dat`` and
  ``world.dat``), odometry ``(r1, t, r2)`` as three unicycle steps, known association.

Conventions shared by the readers: step ``k`` applies ``controls[k]`` for ``dts[k]`` seconds
and ends at ``times[k]`` (seconds from the start of the log); a measurement is attached to the
latest step that ends at or before the measurement time (earlier ones go to step 0). Every
malformed input is a ``ValueError`` that starts with ``"{path}:{line}:"`` (text files, 1-based
line numbers) or ``"{path}: {variable}[{index}]:"`` (MATLAB files, 1-based sample index).

Only numpy is imported here; scipy (for the ``.mat`` files) is imported by
:func:`load_victoria_park` when it is called.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ..log import Log

# Half-angle of the MRCLAM cameras' field of view (rad): bearings reach +-0.575 rad.
MRCLAM_FIELD_OF_VIEW = 0.6

__all__ = [
    "FREIBURG_MOTION_NOISE",
    "FREIBURG_OBSERVATION_NOISE",
    "MRCLAM_FIELD_OF_VIEW",
    "MRCLAM_MOTION_NOISE",
    "MRCLAM_OBSERVATION_NOISE",
    "VICTORIA_PARK_MAX_RANGE",
    "VICTORIA_PARK_MOTION_NOISE",
    "VICTORIA_PARK_OBSERVATION_NOISE",
    "load_freiburg",
    "load_mrclam",
    "load_victoria_park",
]

# --------------------------------------------------------------------------------------------
# Noise defaults (standard deviations). See the report in each constant's comment.
# --------------------------------------------------------------------------------------------

# MRCLAM, per control step (odometry row, median dt 0.010 s), [v (m/s), omega (rad/s)].
# Measured once on Dataset 7, Robot 1: the odometry commands were integrated over 1 s windows
# and compared with the Vicon ground truth over the same windows (true forward speed = the
# displacement projected on the mid-window heading / 1 s, true turn rate = unwrapped heading
# change / 1 s), 893 windows. Residual std: 0.011 m/s and 0.043 rad/s (robust std from the
# MAD: 0.010 and 0.020; mean offsets +0.005 m/s and +0.004 rad/s). The filters add the noise
# independently at each step, so a per-second error sigma_1s corresponds to a per-step sigma of
# sigma_1s * sqrt(1 s / 0.01 s) = 10 sigma_1s: 0.11 m/s and 0.43 rad/s. (Windows of 0.1 s give
# 0.019 m/s and 0.156 rad/s, i.e. 0.06 and 0.49 per step: the speed error is correlated in
# time, the turn-rate error is close to white.) Rounded: 0.1 m/s and 0.4 rad/s, near the
# sigma_v 0.1-0.2 m/s used by public course EKF/FastSLAM code on MRCLAM and somewhat above
# their sigma_omega 0.2-0.3 rad/s.
MRCLAM_MOTION_NOISE = (0.1, 0.4)

# MRCLAM, [range (m), bearing (rad)]. Measured once on Dataset 7, Robot 1: the 2,578 landmark
# measurements against the ground-truth pose (linearly interpolated at the measurement time)
# and Landmark_Groundtruth.dat. Range residual: median +0.044 m, std 0.125 m, robust std
# (1.4826 MAD) 0.067 m; bearing residual: median -0.001 rad, std 0.027 rad, robust std
# 0.018 rad. The robust std, rounded up: (0.07 m, 0.02 rad).
MRCLAM_OBSERVATION_NOISE = (0.07, 0.02)

# Victoria Park, per 25 ms control sample, [encoder speed (m/s), steering (rad)]. There is no
# pose ground truth to measure against (GPS only). 0.5 m/s and 3 deg: the 3 deg steering sigma
# of Bailey's EKF/FastSLAM simulators (which this project's paper uses) and a speed sigma a
# little above their 0.3 m/s for wheel slip on grass; ezamorag's EKF-SLAM for this data set
# (simEKFSLAM.m) does not use control noise at all but additive pose noise
# diag(0.05, 0.05, 0.001) per sample, which is of the same order.
VICTORIA_PARK_MOTION_NOISE = (0.5, math.radians(3.0))

# Victoria Park, [range (m), bearing (rad)]: ezamorag's Rz = diag(1, 0.01) gives a range sigma
# of 1 m (trunk centres from detectTrees, diameters up to 1.5 m); its bearing sigma of 0.1 rad
# (5.7 deg) is loose for a laser with 0.5 deg resolution, so 3 deg is used.
VICTORIA_PARK_OBSERVATION_NOISE = (1.0, math.radians(3.0))

# Victoria Park detections beyond this range (m) are dropped by default: ezamorag's EKF-SLAM
# and Guivant and Nebot's experiments use trees up to about 30 m; the detector reports up to
# 75 m, where the trunk extraction is unreliable.
VICTORIA_PARK_MAX_RANGE = 30.0

# Freiburg, per 1 s unicycle step, [v (m/s), omega (rad/s)]: the course's FastSLAM exercise
# (fastslam.m) samples the odometry with standard deviations noise = [0.005, 0.01, 0.005] for
# (r1 [rad], t [m], r2 [rad]); a step of dt = 1 s turns r1 as omega = r1 rad/s and drives t as
# v = t m/s, so the same numbers are (0.01 m/s, 0.005 rad/s).
FREIBURG_MOTION_NOISE = (0.01, 0.005)

# Freiburg, [range (m), bearing (rad)]: the course's EKF-SLAM and UKF-SLAM exercises
# (correction_step.m) use the sensor covariance Q = 0.01 * eye(2), a standard deviation of
# 0.1 m and 0.1 rad. The data agree: against dead reckoning over the first 20 odometry steps
# (before drift matters) the residuals have std 0.099 m and 0.048 rad. (The FastSLAM exercise
# inflates this to Q_t = 0.1 * eye(2), sigma 0.32, for the particle weights.)
FREIBURG_OBSERVATION_NOISE = (0.1, 0.1)

_MRCLAM_ROBOT_SUBJECTS = range(1, 6)  # subjects 1..5 are the robots in every MRCLAM data set


# --------------------------------------------------------------------------------------------
# Text parsing
# --------------------------------------------------------------------------------------------


def _read_lines(path: Path) -> list[tuple[int, list[str]]]:
    """The non-comment, non-blank lines of ``path`` as (1-based line number, fields)."""
    with open(path, encoding="utf-8", errors="replace", newline=None) as fh:
        text = fh.read()
    out = []
    for n, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        out.append((n, s.split()))
    return out


# Largest magnitude accepted for any number in a data file: epoch times are about 1e9 s and
# coordinates metres; beyond this differences and squares would overflow downstream.
_MAX_VALUE = 1e12


def _parse_float(path: Path, line: int, token: str, what: str) -> float:
    try:
        value = float(token)
    except ValueError:
        raise ValueError(f"{path}:{line}: expected a number for {what}, got {token!r}") from None
    if not math.isfinite(value) or abs(value) > _MAX_VALUE:
        raise ValueError(f"{path}:{line}: expected a finite number within +-{_MAX_VALUE:g} for {what}, got {token!r}")
    return value


def _parse_int(path: Path, line: int, token: str, what: str) -> int:
    value = _parse_float(path, line, token, what)
    if value != int(value):
        raise ValueError(f"{path}:{line}: expected an integer for {what}, got {token!r}")
    return int(value)


def _read_table(path: Path, columns: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """A whitespace-separated numeric table with exactly ``len(columns)`` fields per line.

    Returns ``(values (n, c), line numbers (n,))``.
    """
    path = Path(path)
    rows = _read_lines(path)
    c = len(columns)
    values = np.empty((len(rows), c))
    lines = np.empty(len(rows), dtype=np.int64)
    for i, (n, fields) in enumerate(rows):
        if len(fields) != c:
            raise ValueError(f"{path}:{n}: expected {c} columns ({' '.join(columns)}), got {len(fields)}")
        try:
            values[i] = [float(f) for f in fields]
        except ValueError:
            for f, name in zip(fields, columns):
                _parse_float(path, n, f, name)  # raises with the offending field
            raise  # pragma: no cover
        bad = ~np.isfinite(values[i]) | (np.abs(values[i]) > _MAX_VALUE)
        if bad.any():
            k = int(np.argmax(bad))
            raise ValueError(f"{path}:{n}: expected a finite number within +-{_MAX_VALUE:g} for {columns[k]}, got {fields[k]!r}")
        lines[i] = n
    return values, lines


def _check_integral(path: Path, values: np.ndarray, lines: np.ndarray, col: int, what: str) -> np.ndarray:
    v = values[:, col]
    bad = v != np.round(v)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"{path}:{lines[i]}: expected an integer for {what}, got {v[i]!r}")
    return v.astype(np.int64)


def _check_increasing(path: Path, t: np.ndarray, lines: np.ndarray, what: str = "time") -> None:
    bad = np.diff(t) <= 0
    if bad.any():
        i = int(np.argmax(bad)) + 1
        raise ValueError(
            f"{path}:{lines[i]}: expected {what} increasing, got {t[i]!r} after {t[i - 1]!r} (line {lines[i - 1]})"
        )


def _wrap(a: np.ndarray | float) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def _attach(step_ends: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Index of the latest step whose end time is <= ``t`` (0 for times before the first end)."""
    return np.maximum(np.searchsorted(step_ends, t, side="right") - 1, 0)


def _noise(value, default) -> np.ndarray:
    arr = np.asarray(default if value is None else value, dtype=float)
    if arr.shape != (2,) or not np.isfinite(arr).all() or (arr < 0).any():
        raise ValueError(f"expected two standard deviations >= 0, got {value!r}")
    return arr


def _window(t_rel: np.ndarray, start: float | None, stop: float | None, path: Path) -> np.ndarray:
    """Boolean mask of the samples with ``start <= t_rel < stop``."""
    lo = -math.inf if start is None else float(start)
    hi = math.inf if stop is None else float(stop)
    if math.isnan(lo) or math.isnan(hi) or hi <= lo:
        raise ValueError(f"expected a time window with start < stop, got start={start!r}, stop={stop!r}")
    mask = (t_rel >= lo) & (t_rel < hi)
    if not mask.any():
        raise ValueError(
            f"{path}: no control in the window [{lo}, {hi}) s; the log spans [0, {float(t_rel[-1])}] s"
        )
    return mask


# --------------------------------------------------------------------------------------------
# UTIAS MRCLAM
# --------------------------------------------------------------------------------------------


def load_mrclam(
    folder: str | os.PathLike,
    robot: int = 1,
    *,
    max_range: float | None = None,
    start_time: float | None = None,
    duration: float | None = None,
    motion_noise=None,
    observation_noise=None,
) -> Log:
    """One robot of a UTIAS MRCLAM data set as a unicycle :class:`~lsoslam.Log`.

    Parameters
    ----------
    folder : path
        A ``MRCLAM_DatasetN`` folder with ``Barcodes.dat``, ``Landmark_Groundtruth.dat``,
        ``Robot{robot}_Odometry.dat``, ``Robot{robot}_Measurement.dat`` and optionally
        ``Robot{robot}_Groundtruth.dat``.
    robot : int
        Robot number (1..5).
    max_range : float, optional
        Drop landmark measurements farther than this (m). Default: keep all, and report the
        largest measured range rounded up to a whole metre as ``Log.max_range``.
    start_time, duration : float, optional
        Keep only the odometry rows in ``[start_time, start_time + duration)`` seconds after
        the first odometry row (and the measurements inside that window).
    motion_noise, observation_noise : array_like (2,), optional
        Override :data:`MRCLAM_MOTION_NOISE` / :data:`MRCLAM_OBSERVATION_NOISE`.

    Returns
    -------
    Log
        ``motion_model="unicycle"``, controls ``[v, omega]``. Odometry row ``k`` is applied over
        ``dts[k] = t[k+1] - t[k]``; the last row of the file gets the median dt (it is kept, so
        there is one step per odometry row). ``times`` are the step end times relative to the
        first kept odometry time (its epoch time is ``metadata["start_time_abs"]``).
        Observations ``[step, range, bearing, subject]``: measurements of landmark subjects
        (6..20) only, at most one per landmark per step (the latest), ordered by step then
        subject. ``landmarks``/``landmark_ids`` from ``Landmark_Groundtruth.dat``.
        ``true_poses``: the Vicon ground truth linearly interpolated at ``times`` (heading
        unwrapped, interpolated, rewrapped to [-pi, pi)), held constant outside its time span,
        or None without a ground-truth file. ``start_pose``: the ground truth at the first
        kept odometry time, else zeros (``metadata["start_pose_source"]``).

    Measurements before the window start or after its end are dropped only when
    ``start_time``/``duration`` are given; without them, measurements before the end of the
    first step go to step 0 and those after the last step to the last step.
    """
    if isinstance(robot, bool) or not isinstance(robot, (int, np.integer)) or robot < 1:
        raise ValueError(f"robot: expected a positive integer, got {robot!r}")
    folder = Path(folder)
    p_bar = folder / "Barcodes.dat"
    p_lm = folder / "Landmark_Groundtruth.dat"
    p_odo = folder / f"Robot{robot}_Odometry.dat"
    p_meas = folder / f"Robot{robot}_Measurement.dat"
    p_gt = folder / f"Robot{robot}_Groundtruth.dat"

    # Barcodes: subject -> barcode.
    bar, bar_lines = _read_table(p_bar, ("subject", "barcode"))
    subjects = _check_integral(p_bar, bar, bar_lines, 0, "subject")
    barcodes = _check_integral(p_bar, bar, bar_lines, 1, "barcode")
    barcode_to_subject: dict[int, int] = {}
    seen_subjects: set[int] = set()
    for s, b, n in zip(subjects.tolist(), barcodes.tolist(), bar_lines.tolist()):
        if b in barcode_to_subject:
            raise ValueError(f"{p_bar}:{n}: expected each barcode once, got barcode {b} again")
        if s in seen_subjects:
            raise ValueError(f"{p_bar}:{n}: expected each subject once, got subject {s} again")
        barcode_to_subject[b] = s
        seen_subjects.add(s)

    # Landmarks: subject x y x_std y_std.
    lm, lm_lines = _read_table(p_lm, ("subject", "x", "y", "x_std", "y_std"))
    if len(lm) == 0:
        raise ValueError(f"{p_lm}: expected at least one landmark row, found none")
    lm_ids = _check_integral(p_lm, lm, lm_lines, 0, "subject")
    for i, (s, n) in enumerate(zip(lm_ids.tolist(), lm_lines.tolist())):
        if s not in seen_subjects or s in _MRCLAM_ROBOT_SUBJECTS:
            raise ValueError(
                f"{p_lm}:{n}: expected a landmark subject listed in {p_bar.name} "
                f"(not a robot, 1..5), got subject {s}"
            )
        if s in lm_ids[:i]:
            raise ValueError(f"{p_lm}:{n}: expected each landmark subject once, got subject {s} again")
    landmark_set = set(lm_ids.tolist())

    # Odometry: time v omega, strictly increasing time.
    odo, odo_lines = _read_table(p_odo, ("time", "v", "omega"))
    if len(odo) == 0:
        raise ValueError(f"{p_odo}: expected odometry rows, got none")
    t_all = odo[:, 0]
    _check_increasing(p_odo, t_all, odo_lines)
    dt_all = np.empty(len(t_all))
    dt_all[:-1] = np.diff(t_all)
    median_dt = float(np.median(dt_all[:-1])) if len(t_all) > 1 else 0.01
    dt_all[-1] = median_dt

    windowed = start_time is not None or duration is not None
    lo = 0.0 if start_time is None else float(start_time)
    hi = None if duration is None else lo + float(duration)
    if duration is not None and not float(duration) > 0:
        raise ValueError(f"duration: expected a positive number of seconds, got {duration!r}")
    keep = _window(t_all - t_all[0], lo if start_time is not None else None, hi, p_odo)
    t_start = t_all[keep]
    dts = dt_all[keep]
    controls = odo[keep, 1:3]
    t0 = float(t_start[0])
    ends_abs = t_start + dts
    times = ends_abs - t0

    # Measurements: time barcode range bearing.
    meas, meas_lines = _read_table(p_meas, ("time", "barcode", "range", "bearing"))
    meas_barcodes = _check_integral(p_meas, meas, meas_lines, 1, "barcode")
    order = np.argsort(meas[:, 0], kind="stable")  # the files are sorted; be lenient if not
    meas, meas_barcodes = meas[order], meas_barcodes[order]
    subj = np.array([barcode_to_subject.get(b, -1) for b in meas_barcodes.tolist()], dtype=np.int64)
    is_robot = np.isin(subj, list(_MRCLAM_ROBOT_SUBJECTS))
    is_landmark = np.isin(subj, list(landmark_set))
    n_unknown = int((~is_robot & ~is_landmark).sum())
    m_t, m_r, m_b, m_s = meas[is_landmark, 0], meas[is_landmark, 2], meas[is_landmark, 3], subj[is_landmark]
    n_landmark_measurements = int(len(m_t))

    inside = np.ones(len(m_t), dtype=bool)
    if windowed:
        inside = (m_t >= t0) & (m_t <= ends_abs[-1])
    n_outside = int((~inside).sum())
    m_t, m_r, m_b, m_s = m_t[inside], m_r[inside], m_b[inside], m_s[inside]

    n_out_of_range = 0
    if max_range is not None:
        max_range = float(max_range)
        if not max_range > 0:
            raise ValueError(f"max_range: expected a positive number, got {max_range!r}")
        near = m_r <= max_range
        n_out_of_range = int((~near).sum())
        m_t, m_r, m_b, m_s = m_t[near], m_r[near], m_b[near], m_s[near]

    steps = _attach(ends_abs, m_t)
    # At most one measurement per (step, landmark): the latest. Rows are in time order, so the
    # last row of each (step, subject) pair wins.
    key = steps * (int(max(landmark_set)) + 1) + m_s
    _, last_rev = np.unique(key[::-1], return_index=True)
    last = len(key) - 1 - last_rev
    n_duplicates = int(len(key) - len(last))
    sel = last[np.lexsort((m_s[last], steps[last]))]
    observations = np.column_stack([steps[sel], m_r[sel], m_b[sel], m_s[sel]]).astype(float)
    if observations.size == 0:
        observations = np.zeros((0, 4))

    if max_range is None:
        max_range = float(math.ceil(observations[:, 1].max())) if len(observations) else 1.0

    # Ground truth.
    true_poses = None
    start_pose = np.zeros(3)
    start_pose_source = "zeros"
    n_extrapolated = 0
    has_gt = p_gt.exists()
    if has_gt:
        gt, gt_lines = _read_table(p_gt, ("time", "x", "y", "theta"))
        if len(gt) < 2:
            raise ValueError(f"{p_gt}: expected at least 2 ground-truth rows, got {len(gt)}")
        _check_increasing(p_gt, gt[:, 0], gt_lines)
        heading = np.unwrap(gt[:, 3])

        def at(t: np.ndarray) -> np.ndarray:
            return np.column_stack(
                [
                    np.interp(t, gt[:, 0], gt[:, 1]),
                    np.interp(t, gt[:, 0], gt[:, 2]),
                    _wrap(np.interp(t, gt[:, 0], heading)),
                ]
            )

        true_poses = at(ends_abs)
        start_pose = at(np.array([t0]))[0]
        start_pose_source = "ground_truth"
        n_extrapolated = int(((ends_abs < gt[0, 0]) | (ends_abs > gt[-1, 0])).sum())

    metadata = {
        "source": "mrclam",
        "path": str(folder),
        "dataset": folder.name,
        "robot": int(robot),
        "start_time_abs": t0,
        "window": (None if start_time is None else float(start_time), None if duration is None else float(duration)),
        "n_odometry_rows": int(len(odo)),
        "n_steps": int(len(dts)),
        "last_step_dt": "median",
        "median_dt": median_dt,
        "n_measurement_rows": int(len(meas)),
        "n_landmark_measurements": n_landmark_measurements,
        "n_robot_measurements_dropped": int(is_robot.sum()),
        "n_unknown_barcodes_dropped": n_unknown,
        "n_outside_window_dropped": n_outside,
        "n_out_of_range_dropped": n_out_of_range,
        "n_duplicates_dropped": n_duplicates,
        "n_observations": int(len(observations)),
        "has_ground_truth": has_gt,
        "n_true_poses_extrapolated": n_extrapolated,
        "start_pose_source": start_pose_source,
        "noise_source": "measured on MRCLAM Dataset 7 Robot 1 against Vicon ground truth (see lsoslam.datasets)",
    }
    return Log(
        times=times,
        dts=dts,
        true_poses=true_poses,
        controls=controls,
        true_controls=None,
        observations=observations,
        landmarks=lm[:, 1:3],
        waypoints=np.zeros((0, 2)),
        start_pose=start_pose,
        wheelbase=float("nan"),
        motion_noise=_noise(motion_noise, MRCLAM_MOTION_NOISE),
        observation_noise=_noise(observation_noise, MRCLAM_OBSERVATION_NOISE),
        max_range=max_range,
        landmark_ids=lm_ids,
        metadata=metadata,
        motion_model="unicycle",
        motion_params={},
        reference=None,
        # The camera sees about +-0.58 rad (README of the data); a little margin.
        field_of_view=MRCLAM_FIELD_OF_VIEW,
    )


# --------------------------------------------------------------------------------------------
# Victoria Park
# --------------------------------------------------------------------------------------------

_VP_WHEELBASE = 2.83  # L, info.txt "CAR parameters"
_VP_ENCODER_OFFSET = 0.76  # H, info.txt
_VP_SENSOR_OFFSET = (0.95, 0.5)  # (a, b), info.txt


def _loadmat(path: Path) -> dict:
    try:
        import scipy.io
    except ImportError as exc:  # pragma: no cover - scipy is a test dependency
        raise ImportError(
            "load_victoria_park reads MATLAB files with scipy; install it with `pip install scipy`"
        ) from exc
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such file")
    try:
        return scipy.io.loadmat(str(path))
    except Exception as exc:  # scipy raises several types for a corrupt file
        raise ValueError(f"{path}: expected a MATLAB .mat file; {exc}") from None


def _mat_vector(path: Path, d: dict, name: str, n: int | None = None) -> np.ndarray:
    if name not in d:
        raise ValueError(f"{path}: expected a variable {name!r}, found {sorted(k for k in d if not k.startswith('__'))}")
    a = np.asarray(d[name])
    if a.dtype.kind not in "fiu" or a.ndim != 2 or 1 not in a.shape:
        raise ValueError(f"{path}: {name}: expected a numeric vector, got shape {a.shape} and dtype {a.dtype}")
    v = a.ravel().astype(float)
    if n is not None and len(v) != n:
        raise ValueError(f"{path}: {name}: expected {n} samples, got {len(v)}")
    bad = ~np.isfinite(v) | (np.abs(v) > _MAX_VALUE)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"{path}: {name}[{i + 1}]: expected a finite number within +-{_MAX_VALUE:g}, got {v[i]!r}")
    return v


def _mat_increasing(path: Path, name: str, t: np.ndarray, strict: bool = True) -> None:
    bad = np.diff(t) <= 0 if strict else np.diff(t) < 0
    if bad.any():
        i = int(np.argmax(bad)) + 1
        raise ValueError(f"{path}: {name}[{i + 1}]: expected {name} increasing, got {t[i]!r} after {t[i - 1]!r}")


def load_victoria_park(
    folder: str | os.PathLike,
    *,
    start: float | None = None,
    stop: float | None = None,
    max_range: float = VICTORIA_PARK_MAX_RANGE,
    motion_noise=None,
    observation_noise=None,
) -> Log:
    """The Victoria Park run as an Ackermann :class:`~lsoslam.Log` with unknown association.

    Parameters
    ----------
    folder : path
        Folder with ``VictoriaParkSinSincronizar.mat`` (``time``, ``u``, ``TLsr``, ``zt``) and
        ``aa3_gpsx.mat`` (``timeGps`` in ms, ``Lo_m``, ``La_m``).
    start, stop : float, optional
        Keep the control samples in ``[start, stop)`` seconds after the first control sample
        (and the scans and GPS fixes inside that window).
    max_range : float
        Drop detections farther than this (m); default :data:`VICTORIA_PARK_MAX_RANGE` (30 m).
    motion_noise, observation_noise : array_like (2,), optional
        Override the defaults.

    Returns
    -------
    Log
        ``motion_model="ackermann"``, controls ``[encoder speed, steering]`` per 25 ms sample,
        ``wheelbase`` 2.83 m, ``motion_params = {"encoder_offset": 0.76, "sensor_offset":
        (0.95, 0.5)}`` (L, H, a, b of the ACFR ``info.txt``, "CAR parameters"). Sample ``k`` is
        applied over ``dts[k] = time[k+1] - time[k]`` (the last sample gets the median, 25 ms);
        ``times`` are relative to the first kept sample (``metadata["start_time_abs"]``).

        Each laser scan is attached to the latest step ending at or before its time (scans
        before the end of step 0 go to step 0). Observations ``[step, range, bearing, id]``:
        bearing in the vehicle frame (``bearing - pi/2``; the laser reports 0 = right,
        pi/2 = ahead), and ``id`` the 0-based index of the detection in the file: the trees
        carry no identity, so **run the filters with data association "ml"** (with known
        association these ids would make every detection a new landmark). The trunk diameter
        of each observation row is ``metadata["diameters"]``.

        ``landmarks`` is empty, ``true_poses`` None. ``reference`` is the GPS:
        ``{"name": "gps", "times": (R,) s relative to the log start, "positions": (R, 2)
        [east, north] m}``. ``start_pose``: the first GPS fix of the window, with the heading
        from it to the first later fix at least 2 m away, so the estimates live in the GPS
        frame (``metadata["start_pose_source"] = "gps"``); zeros if the first fix is more than
        1 s from the log start or no fix is 2 m away.

    Without ``start``/``stop``, all scans and GPS fixes are kept (the first scan and fix
    precede the first control sample by 0.12 s and 0.97 s: the GPS times may be negative);
    with a window, those outside it are dropped.
    """
    folder = Path(folder)
    p_vp = folder / "VictoriaParkSinSincronizar.mat"
    p_gps = folder / "aa3_gpsx.mat"
    d = _loadmat(p_vp)
    g = _loadmat(p_gps)

    t_all = _mat_vector(p_vp, d, "time")
    n = len(t_all)
    if n == 0:
        raise ValueError(f"{p_vp}: time: expected control samples, got none")
    _mat_increasing(p_vp, "time", t_all)
    if "u" not in d:
        raise ValueError(f"{p_vp}: expected a variable 'u' (2 x N: speed; steering)")
    u = np.asarray(d["u"])
    if u.dtype.kind not in "fiu" or u.shape != (2, n):
        raise ValueError(f"{p_vp}: u: expected shape (2, {n}) [speed; steering], got {u.shape}")
    u = u.astype(float)
    bad = ~np.isfinite(u)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise ValueError(f"{p_vp}: u[{r + 1},{c + 1}]: expected a finite number, got {u[r, c]!r}")

    scan_t = _mat_vector(p_vp, d, "TLsr")
    _mat_increasing(p_vp, "TLsr", scan_t, strict=False)
    if "zt" not in d:
        raise ValueError(f"{p_vp}: expected a variable 'zt' (cell of 3 x n detections)")
    zt = np.asarray(d["zt"], dtype=object).ravel()
    if len(zt) != len(scan_t):
        raise ValueError(f"{p_vp}: zt: expected {len(scan_t)} scans (one per TLsr), got {len(zt)}")
    det = []
    det_scan = []
    for k, z in enumerate(zt):
        z = np.asarray(z)
        if z.size == 0:
            continue
        if z.dtype.kind not in "fiu" or z.ndim != 2 or z.shape[0] != 3:
            raise ValueError(
                f"{p_vp}: zt[{k + 1}]: expected a 3 x n matrix [range; bearing; diameter], got shape {z.shape}"
            )
        z = z.astype(float)
        if not np.isfinite(z).all():
            raise ValueError(f"{p_vp}: zt[{k + 1}]: expected finite values")
        if (z[0] < 0).any():
            raise ValueError(f"{p_vp}: zt[{k + 1}]: expected ranges >= 0, got {z[0].min()!r}")
        det.append(z.T)
        det_scan.append(np.full(z.shape[1], k, dtype=np.int64))
    det = np.concatenate(det) if det else np.zeros((0, 3))
    det_scan = np.concatenate(det_scan) if det_scan else np.zeros(0, dtype=np.int64)
    det_id = np.arange(len(det), dtype=np.int64)
    n_scans_with_detections = int(len(np.unique(det_scan)))

    gps_t = _mat_vector(p_gps, g, "timeGps") / 1000.0
    gps_x = _mat_vector(p_gps, g, "Lo_m", len(gps_t))
    gps_y = _mat_vector(p_gps, g, "La_m", len(gps_t))
    _mat_increasing(p_gps, "timeGps", gps_t)

    # Controls and the window.
    dt_all = np.empty(n)
    dt_all[:-1] = np.diff(t_all)
    median_dt = float(np.median(dt_all[:-1])) if n > 1 else 0.025
    dt_all[-1] = median_dt
    keep = _window(t_all - t_all[0], start, stop, p_vp)
    t_start = t_all[keep]
    dts = dt_all[keep]
    controls = u[:, keep].T
    t0 = float(t_start[0])
    ends_abs = t_start + dts
    times = ends_abs - t0
    windowed = start is not None or stop is not None

    def inside(t: np.ndarray) -> np.ndarray:
        if not windowed:
            return np.ones(len(t), dtype=bool)
        return (t >= t0) & (t <= ends_abs[-1])

    scan_in = inside(scan_t)
    n_scans_outside = int((~scan_in).sum())
    d_in = scan_in[det_scan]
    n_det_outside = int((~d_in).sum())
    max_range = float(max_range)
    if not max_range > 0:
        raise ValueError(f"max_range: expected a positive number, got {max_range!r}")
    near = det[:, 0] <= max_range
    n_out_of_range = int((d_in & ~near).sum())
    sel = d_in & near
    steps = _attach(ends_abs, scan_t[det_scan[sel]])
    observations = np.column_stack([steps, det[sel, 0], _wrap(det[sel, 1] - np.pi / 2), det_id[sel]]).astype(float)
    if observations.size == 0:
        observations = np.zeros((0, 4))
    diameters = det[sel, 2].copy()

    gps_in = inside(gps_t)
    ref_t = gps_t[gps_in] - t0
    ref_p = np.column_stack([gps_x[gps_in], gps_y[gps_in]])

    start_pose = np.zeros(3)
    start_pose_source = "zeros"
    start_pose_fixes = None
    if len(ref_t) and abs(ref_t[0]) <= 1.0:
        dist = np.hypot(ref_p[:, 0] - ref_p[0, 0], ref_p[:, 1] - ref_p[0, 1])
        far = np.flatnonzero(dist >= 2.0)
        if far.size:
            j = int(far[0])
            heading = math.atan2(ref_p[j, 1] - ref_p[0, 1], ref_p[j, 0] - ref_p[0, 0])
            start_pose = np.array([ref_p[0, 0], ref_p[0, 1], heading])
            start_pose_source = "gps"
            start_pose_fixes = (float(ref_t[0]), float(ref_t[j]))

    metadata = {
        "source": "victoria_park",
        "path": str(folder),
        "start_time_abs": t0,
        "window": (None if start is None else float(start), None if stop is None else float(stop)),
        "n_controls": int(n),
        "n_steps": int(len(dts)),
        "last_step_dt": "median",
        "median_dt": median_dt,
        "n_scans": int(len(scan_t)),
        "n_scans_with_detections": n_scans_with_detections,
        "n_scans_outside_window_dropped": n_scans_outside,
        "n_detections": int(len(det)),
        "n_outside_window_dropped": n_det_outside,
        "n_out_of_range_dropped": n_out_of_range,
        "n_observations": int(len(observations)),
        "n_gps_fixes": int(len(gps_t)),
        "n_gps_fixes_kept": int(len(ref_t)),
        "diameters": diameters,
        "data_association": "unknown: run the filters with data association 'ml'; ids are detection indices",
        "bearing_frame": "vehicle (laser bearing - pi/2)",
        "start_pose_source": start_pose_source,
        "start_pose_gps_times": start_pose_fixes,
        "noise_source": "Bailey's simulators and ezamorag's EKF-SLAM for Victoria Park (see lsoslam.datasets)",
    }
    return Log(
        times=times,
        dts=dts,
        true_poses=None,
        controls=controls,
        true_controls=None,
        observations=observations,
        landmarks=np.zeros((0, 2)),
        waypoints=np.zeros((0, 2)),
        start_pose=start_pose,
        wheelbase=_VP_WHEELBASE,
        motion_noise=_noise(motion_noise, VICTORIA_PARK_MOTION_NOISE),
        observation_noise=_noise(observation_noise, VICTORIA_PARK_OBSERVATION_NOISE),
        max_range=max_range,
        landmark_ids=np.zeros(0, dtype=np.int64),
        metadata=metadata,
        motion_model="ackermann",
        motion_params={"encoder_offset": _VP_ENCODER_OFFSET, "sensor_offset": _VP_SENSOR_OFFSET},
        reference={"name": "gps", "times": ref_t, "positions": ref_p},
    )


# --------------------------------------------------------------------------------------------
# Freiburg course data
# --------------------------------------------------------------------------------------------


def load_freiburg(folder: str | os.PathLike, *, motion_noise=None, observation_noise=None) -> Log:
    """The Freiburg robot-mapping course log as a unicycle :class:`~lsoslam.Log`.

    Parameters
    ----------
    folder : path
        Folder with ``sensor_data.dat`` (``ODOMETRY r1 t r2`` lines, each followed by zero or
        more ``SENSOR id range bearing`` lines) and ``world.dat`` (``id x y``).
    motion_noise, observation_noise : array_like (2,), optional
        Override :data:`FREIBURG_MOTION_NOISE` / :data:`FREIBURG_OBSERVATION_NOISE`.

    Returns
    -------
    Log
        Each odometry ``(r1, t, r2)`` becomes three unicycle steps of 1 s: ``[0, r1]``,
        ``[t, 0]``, ``[0, r2]`` (turn, drive straight, turn: exact under the unicycle model);
        its SENSOR lines are attached to the third step. ``times`` = cumulative dts (1, 2, ...).
        Observations with range <= 0 are dropped (``metadata["n_nonpositive_range_dropped"]``);
        the rest are ordered by step then id. ``landmarks``/``landmark_ids`` from ``world.dat``;
        ``true_poses`` None (the log has no trajectory ground truth); ``start_pose`` zeros.
    """
    folder = Path(folder)
    p_world = folder / "world.dat"
    p_sens = folder / "sensor_data.dat"

    world, world_lines = _read_table(p_world, ("id", "x", "y"))
    ids = _check_integral(p_world, world, world_lines, 0, "id")
    for i, (s, n) in enumerate(zip(ids.tolist(), world_lines.tolist())):
        if s < 0:
            raise ValueError(f"{p_world}:{n}: expected a landmark id >= 0, got {s}")
        if s in ids[:i]:
            raise ValueError(f"{p_world}:{n}: expected each landmark id once, got id {s} again")
    id_set = set(ids.tolist())

    odometry: list[tuple[float, float, float]] = []
    sensors: list[tuple[int, float, float, int]] = []  # (odometry index, id, range, bearing)
    for n, fields in _read_lines(p_sens):
        kind = fields[0]
        if kind == "ODOMETRY":
            if len(fields) != 4:
                raise ValueError(f"{p_sens}:{n}: expected 'ODOMETRY r1 t r2' (4 fields), got {len(fields)}")
            odometry.append(tuple(_parse_float(p_sens, n, f, w) for f, w in zip(fields[1:], ("r1", "t", "r2"))))
        elif kind == "SENSOR":
            if len(fields) != 4:
                raise ValueError(f"{p_sens}:{n}: expected 'SENSOR id range bearing' (4 fields), got {len(fields)}")
            if not odometry:
                raise ValueError(f"{p_sens}:{n}: expected an ODOMETRY line before the first SENSOR line")
            lid = _parse_int(p_sens, n, fields[1], "id")
            if lid not in id_set:
                raise ValueError(f"{p_sens}:{n}: expected a landmark id from {p_world.name}, got {lid}")
            r = _parse_float(p_sens, n, fields[2], "range")
            b = _parse_float(p_sens, n, fields[3], "bearing")
            sensors.append((len(odometry) - 1, lid, r, b))
        else:
            raise ValueError(f"{p_sens}:{n}: expected a line starting with ODOMETRY or SENSOR, got {kind!r}")
    if not odometry:
        raise ValueError(f"{p_sens}: expected ODOMETRY lines, got none")

    odo = np.asarray(odometry, dtype=float)
    n_odo = len(odo)
    controls = np.zeros((3 * n_odo, 2))
    controls[0::3, 1] = odo[:, 0]
    controls[1::3, 0] = odo[:, 1]
    controls[2::3, 1] = odo[:, 2]
    dts = np.ones(3 * n_odo)
    times = np.cumsum(dts)

    sens = np.asarray(sensors, dtype=float).reshape(-1, 4)
    positive = sens[:, 2] > 0
    n_nonpositive = int((~positive).sum())
    sens = sens[positive]
    steps = 3 * sens[:, 0] + 2
    order = np.lexsort((sens[:, 1], steps))
    observations = np.column_stack([steps, sens[:, 2], sens[:, 3], sens[:, 1]])[order]
    max_range = float(math.ceil(observations[:, 1].max())) if len(observations) else 1.0

    metadata = {
        "source": "freiburg",
        "path": str(folder),
        "n_odometry_lines": int(n_odo),
        "n_steps": int(3 * n_odo),
        "n_sensor_lines": int(len(sensors)),
        "n_nonpositive_range_dropped": n_nonpositive,
        "n_observations": int(len(observations)),
        "steps_per_odometry": 3,
        "start_pose_source": "zeros",
        "noise_source": "Freiburg course exercises: FastSLAM odometry noise [0.005, 0.01, 0.005], EKF-SLAM Q = 0.01 I",
    }
    return Log(
        times=times,
        dts=dts,
        true_poses=None,
        controls=controls,
        true_controls=None,
        observations=observations,
        landmarks=world[:, 1:3],
        waypoints=np.zeros((0, 2)),
        start_pose=np.zeros(3),
        wheelbase=float("nan"),
        motion_noise=_noise(motion_noise, FREIBURG_MOTION_NOISE),
        observation_noise=_noise(observation_noise, FREIBURG_OBSERVATION_NOISE),
        max_range=max_range,
        landmark_ids=ids,
        metadata=metadata,
        motion_model="unicycle",
        motion_params={},
        reference=None,
        # The log's bearings cover the whole circle.
        field_of_view=math.pi,
    )

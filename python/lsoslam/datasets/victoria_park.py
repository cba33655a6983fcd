"""The ACFR Victoria Park reader (Guivant and Nebot): an Ackermann :class:`~lsoslam.Log` of laser
tree detections with unknown data association and GPS as the only reference.

The ``.mat`` files are read by this package's own level-5 reader (:mod:`._mat`), not
``scipy.io.loadmat``, which crashes the interpreter on some corrupt files; scipy is not needed.

What the published files hold and how each case is handled (a refusal is a ``ValueError``
``"{path}: {variable}[{index}]: expected ..."``, 1-based index):

- Laser scans before the first control sample (the first scan is 0.12 s before it) or after
  the last step's end are dropped and counted (``n_before_first_step_dropped``,
  ``n_after_last_step_dropped``); detections beyond ``max_range`` likewise.
- Refused (none occurs in the published files): control times not increasing or more than
  1e6 s apart; scan times going back; a range <= 0 or over 1e6 m; a laser bearing outside
  the scanner's field [0, pi] (the published ones span 0.11-3.09 rad); a negative trunk
  diameter; a speed beyond +-1e6 m/s; a steering angle whose magnitude reaches
  atan(L / H) = 1.31 rad, where the model's speed conversion divides by zero (the published
  ones reach 0.59 rad); non-finite numbers; GPS times not increasing.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ..log import Log
from ..log import MAX_DT
from ._common import MAX_MAGNITUDE, MAX_VALUE, attach, noise, step_times, window, wrap
from ._mat import read_mat

# Noise defaults (standard deviations). See the report in each constant's comment.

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

_VP_WHEELBASE = 2.83  # L, info.txt "CAR parameters"
_VP_ENCODER_OFFSET = 0.76  # H, info.txt
_VP_SENSOR_OFFSET = (0.95, 0.5)  # (a, b), info.txt


def _loadmat(path: Path, names: set[str]) -> dict:
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such file")
    return read_mat(path, names)


def _mat_vector(path: Path, d: dict, name: str, n: int | None = None) -> np.ndarray:
    if name not in d:
        raise ValueError(f"{path}: expected a variable {name!r}, found {sorted(k for k in d if not k.startswith('__'))}")
    a = np.asarray(d[name])
    if a.dtype.kind not in "fiu" or a.ndim != 2 or 1 not in a.shape:
        raise ValueError(f"{path}: {name}: expected a numeric vector, got shape {a.shape} and dtype {a.dtype}")
    v = a.ravel().astype(float)
    if n is not None and len(v) != n:
        raise ValueError(f"{path}: {name}: expected {n} samples, got {len(v)}")
    bad = ~np.isfinite(v) | (np.abs(v) > MAX_VALUE)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"{path}: {name}[{i + 1}]: expected a finite number within +-{MAX_VALUE:g}, got {float(v[i])!r}")
    return v


def _mat_increasing(path: Path, name: str, t: np.ndarray, strict: bool = True) -> None:
    bad = np.diff(t) <= 0 if strict else np.diff(t) < 0
    if bad.any():
        i = int(np.argmax(bad)) + 1
        raise ValueError(f"{path}: {name}[{i + 1}]: expected {name} increasing, got {float(t[i])!r} after {float(t[i - 1])!r}")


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
        ``aa3_gpsx.mat`` (``timeGps`` in ms, ``Lo_m``, ``La_m``). Variables may be row or
        column vectors, ``u`` 2 x N or N x 2. A ``VictoriaParkSinSincronizar.mat`` with only
        the scans (``TLsr``, ``zt``) takes its controls from the original ``aa3_dr.mat``
        (``time`` in ms, ``speed``, ``steering``; ``metadata["controls_source"]``). The raw
        laser file ``aa3_lsr2.mat`` is not read: the tree detections are ``zt``.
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

        Each laser scan goes to the step it was made in, the first step ending at or after
        its time (``times[k] - dts[k] < t <= times[k]``), and its time is kept in
        ``observation_times``; scans before the first step (the first scan precedes the first
        control sample by 0.12 s) or after the last are dropped (module docstring). Observations ``[step, range, bearing, id]``:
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

    Without ``start``/``stop``, all GPS fixes are kept (the first fix precedes the first
    control sample by 0.97 s: the GPS times may be negative); with a window, those outside it
    are dropped.
    """
    folder = Path(folder)
    p_vp = folder / "VictoriaParkSinSincronizar.mat"
    p_gps = folder / "aa3_gpsx.mat"
    d = _loadmat(p_vp, {"time", "u", "TLsr", "zt"})
    g = _loadmat(p_gps, {"timeGps", "Lo_m", "La_m"})

    p_dr = folder / "aa3_dr.mat"
    if "time" not in d and "u" not in d and p_dr.exists():
        # The original dead-reckoning file (time in ms, speed, steering), which the derived
        # file copies as time (s) and u = [speed; steering].
        dr = _loadmat(p_dr, {"time", "speed", "steering"})
        p_ctl = p_dr
        t_all = _mat_vector(p_dr, dr, "time") / 1000.0
        n = len(t_all)
        u = np.vstack([_mat_vector(p_dr, dr, "speed", n), _mat_vector(p_dr, dr, "steering", n)])
        controls_source = "aa3_dr.mat"
    else:
        p_ctl = p_vp
        t_all = _mat_vector(p_vp, d, "time")
        n = len(t_all)
        if "u" not in d:
            raise ValueError(f"{p_vp}: expected a variable 'u' (2 x N: speed; steering)")
        u = np.asarray(d["u"])
        if u.shape == (n, 2) and n != 2:
            u = u.T  # saved as N x 2: unambiguous
        if u.dtype.kind not in "fiu" or u.shape != (2, n):
            raise ValueError(f"{p_vp}: u: expected shape (2, {n}) [speed; steering], got {u.shape}")
        u = u.astype(float)
        controls_source = p_vp.name
    if n == 0:
        raise ValueError(f"{p_ctl}: time: expected control samples, got none")
    _mat_increasing(p_ctl, "time", t_all)
    gap = ~(np.diff(t_all) <= MAX_DT)
    if gap.any():
        i = int(np.argmax(gap)) + 1
        raise ValueError(
            f"{p_ctl}: time[{i + 1}]: expected at most {MAX_DT:g} s after the sample before, "
            f"got {float(t_all[i])!r} after {float(t_all[i - 1])!r}"
        )
    max_steer = math.atan(_VP_WHEELBASE / _VP_ENCODER_OFFSET)
    for r, (what, limit) in enumerate((("a speed (m/s)", MAX_MAGNITUDE), ("a steering angle (rad)", max_steer))):
        bad = ~(np.abs(u[r]) < limit)  # also NaN
        if bad.any():
            c = int(np.argmax(bad))
            raise ValueError(f"{p_ctl}: u[{r + 1},{c + 1}]: expected {what} within +-{limit:.3g}, got {float(u[r, c])!r}")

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
        for row, (what, lo, hi) in enumerate(
            (("ranges in (0, 1e6] m", 0.0, MAX_MAGNITUDE), ("bearings in [0, pi] rad (the laser's field)", 0.0, math.pi),
             ("diameters in [0, 1e6] m", 0.0, MAX_MAGNITUDE))
        ):
            v = z[row]
            bad = ~((v > lo) if row == 0 else (v >= lo)) | (v > hi)
            if bad.any():
                raise ValueError(f"{p_vp}: zt[{k + 1}]: expected {what}, got {float(v[int(np.argmax(bad))])!r}")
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
    median_dt = float(np.median(np.diff(t_all))) if n > 1 else 0.025
    keep = window(t_all - t_all[0], start, stop, p_vp)
    t0, times, dts = step_times(t_all, keep, median_dt)
    controls = u[:, keep].T
    windowed = start is not None or stop is not None

    def inside(t: np.ndarray) -> np.ndarray:
        if not windowed:
            return np.ones(len(t), dtype=bool)
        return (t >= t0) & (t <= t0 + times[-1])

    max_range = float(max_range)
    if not 0 < max_range <= MAX_MAGNITUDE:
        raise ValueError(f"max_range: expected a number in (0, {MAX_MAGNITUDE:g}] m, got {max_range!r}")
    scan_rel = scan_t - t0
    scan_step, scan_before, scan_after = attach(times, dts, scan_rel)
    scan_in = ~scan_before & ~scan_after
    n_scans_outside = int((~scan_in).sum())
    d_in = scan_in[det_scan]
    n_det_before = int(scan_before[det_scan].sum())
    n_det_after = int(scan_after[det_scan].sum())
    near = det[:, 0] <= max_range
    n_out_of_range = int((d_in & ~near).sum())
    sel = d_in & near
    steps = scan_step[det_scan[sel]]
    observations = np.column_stack([steps, det[sel, 0], wrap(det[sel, 1] - np.pi / 2), det_id[sel]]).astype(float)
    observations = observations.reshape(-1, 4)
    observation_times = scan_rel[det_scan[sel]]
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
        "controls_source": controls_source,
        "n_steps": int(len(dts)),
        "last_step_dt": "median",
        "median_dt": median_dt,
        "n_scans": int(len(scan_t)),
        "n_scans_with_detections": n_scans_with_detections,
        "n_scans_outside_window_dropped": n_scans_outside,
        "n_detections": int(len(det)),
        "n_before_first_step_dropped": n_det_before,
        "n_after_last_step_dropped": n_det_after,
        "n_outside_window_dropped": n_det_before + n_det_after,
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
        motion_noise=noise(motion_noise, VICTORIA_PARK_MOTION_NOISE),
        observation_noise=noise(observation_noise, VICTORIA_PARK_OBSERVATION_NOISE),
        max_range=max_range,
        landmark_ids=np.zeros(0, dtype=np.int64),
        metadata=metadata,
        motion_model="ackermann",
        motion_params={"encoder_offset": _VP_ENCODER_OFFSET, "sensor_offset": _VP_SENSOR_OFFSET},
        reference={"name": "gps", "times": ref_t, "positions": ref_p},
        observation_times=observation_times,
    )

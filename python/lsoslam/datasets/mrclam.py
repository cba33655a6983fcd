"""The UTIAS MRCLAM reader (Leung et al., IJRR 2011): one robot of one data set as a unicycle
:class:`~lsoslam.Log` with known data association and landmark and pose ground truth.

What the published files hold and how each case is handled (every refusal is a
``ValueError`` starting ``"{path}:{line}: expected ..."``):

- Odometry rows that repeat the time of the row before (robots 2-5 of Dataset 7 have 4-11
  such pairs): a zero-length step moves nothing, so the rows are merged, keeping the later
  row's command; counted in ``metadata["merged_odometry_rows"]``. Time going back, or a gap
  over 1e6 s, is refused.
- Measurement rows share times (several barcodes in one camera frame); time going back is
  refused. Ground-truth rows with a repeated time keep the later row (counted in
  ``metadata["merged_ground_truth_rows"]``); time going back is refused.
- Measurements of barcodes of the other robots (subjects 1-5) and of barcodes that are not in
  ``Barcodes.dat`` (Dataset 7 robot 3 has 9 rows of barcodes 34 and 52) are in the published
  files: skipped and counted. A landmark measurement with a bearing beyond the camera's field
  of view (:data:`MRCLAM_FIELD_OF_VIEW`; the published files reach 0.592 rad) is skipped and
  counted too (``n_outside_field_of_view_dropped``): a few such rows in runs not checked
  here should not make a run unloadable.
- Refused because no filter can use them (none occurs in the published files): a range <= 0
  or over 1e6 m, a bearing beyond +-pi, a control or coordinate beyond +-1e6, a heading beyond
  +-4 pi, a time beyond +-1e12 s, a subject or barcode that is not an integer, a number that
  is not ASCII decimal (``nan``, ``inf``, ``1_0``, non-ASCII digits).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ..calibration import OdometryModel, apply_odometry_calibration
from ..log import MAX_DT, Log
from ._common import (
    MAX_ANGLE,
    MAX_MAGNITUDE,
    attach,
    check_gaps,
    check_integral,
    check_not_decreasing,
    check_range,
    merge_repeated_times,
    noise,
    read_table,
    step_times,
    window,
    wrap,
)

# Half-angle of the MRCLAM cameras' field of view (rad): bearings reach +-0.575 rad.
MRCLAM_FIELD_OF_VIEW = 0.6

# Noise defaults (standard deviations). See the report in each constant's comment.

# MRCLAM, [v (m/s), omega (rad/s)] of a command held for MRCLAM_NOISE_DT = 1 s (the filters
# treat the noise as white: a step of dt gets sigma * sqrt(1 s / dt), 10 sigma at the odometry's
# median step of 0.010 s). Measured once on Dataset 7, Robot 1: the odometry commands were
# integrated over 1 s windows and compared with the Vicon ground truth over the same windows
# (true forward speed = the displacement projected on the mid-window heading / 1 s, true turn
# rate = unwrapped heading change / 1 s), 893 windows. Residual std: 0.011 m/s and 0.043 rad/s
# (robust std from the MAD: 0.010 and 0.020; mean offsets +0.005 m/s and +0.004 rad/s). (Windows
# of 0.1 s give 0.019 m/s and 0.156 rad/s, i.e. 0.006 and 0.049 at 1 s: the speed error is
# correlated in time, the turn-rate error is close to white.) The robust deviations, as for the
# sensor noise below: 0.01 m/s and 0.02 rad/s at 1 s, i.e. 0.1 m/s and 0.2 rad/s per 10 ms step,
# near the sigma_v 0.1-0.2 m/s and sigma_omega 0.2-0.3 rad/s per step of public course
# EKF/FastSLAM code on MRCLAM. (The plain deviations' heavy tails, 0.043 rad/s, make a Gaussian
# filter too loose between landmarks: with them FastSLAM 2.0 averages 0.68 m over Dataset 7's
# five robots instead of 0.54 m.)
MRCLAM_MOTION_NOISE = (0.01, 0.02)
MRCLAM_NOISE_DT = 1.0

# MRCLAM, [range (m), bearing (rad)]. Measured once on Dataset 7, Robot 1: the 2,578 landmark
# measurements against the ground-truth pose (linearly interpolated at the measurement time)
# and Landmark_Groundtruth.dat. Range residual: median +0.044 m, std 0.125 m, robust std
# (1.4826 MAD) 0.067 m; bearing residual: median -0.001 rad, std 0.027 rad, robust std
# 0.018 rad. The robust std, rounded up: (0.07 m, 0.02 rad).
MRCLAM_OBSERVATION_NOISE = (0.07, 0.02)

# MRCLAM's odometry against Vicon: the robots move 0.91 times the commanded speed, turn 0.95
# times the commanded rate, and follow the commands 0.24 s late. Fitted
# (lsoslam.calibration.fit_odometry) on the whole of each of Dataset 7's five robot-runs and
# taken as the median of the five: speed scales 0.879-0.917, turn scales 0.940-0.960, lags
# 0.203-0.295 s. Left out of the median in turn, no robot's fit moves it by more than 0.004
# (scales) or 0.013 s (lag). A property of the platform (the same robots, drivers and
# Vicon in every MRCLAM data set), used only when asked for (``odometry="platform"``).
MRCLAM_ODOMETRY = OdometryModel(
    speed_scale=0.91,
    turn_scale=0.95,
    lag=0.24,
    source="MRCLAM platform: median of fits on Dataset 7 robots 1-5 against Vicon",
)

_MRCLAM_ROBOT_SUBJECTS = range(1, 6)  # subjects 1..5 are the robots in every MRCLAM data set


def load_mrclam(
    folder: str | os.PathLike,
    robot: int = 1,
    *,
    max_range: float | None = None,
    start_time: float | None = None,
    duration: float | None = None,
    motion_noise=None,
    observation_noise=None,
    noise_dt=None,
    odometry: str | OdometryModel = "recorded",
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
    noise_dt : float, optional
        The period ``motion_noise`` refers to (s). Default :data:`MRCLAM_NOISE_DT` (1 s).
    odometry : {"recorded", "platform"} or OdometryModel
        ``"recorded"`` (default): the commands as in the file. ``"platform"``: corrected by
        :data:`MRCLAM_ODOMETRY` (the platform's speed and turn scales and lag, measured
        against Vicon on Dataset 7), through
        :func:`lsoslam.calibration.apply_odometry_calibration`. An
        :class:`~lsoslam.calibration.OdometryModel` applies that model instead.

    Returns
    -------
    Log
        ``motion_model="unicycle"``, controls ``[v, omega]``. After merging rows with a
        repeated time (see the module docstring), odometry row ``k`` is applied from its
        time to the next row's (``dts[k]``); the last row gets the median dt (it is kept, so
        there is one step per distinct odometry time). ``times`` are the step end times
        relative to the first kept odometry time (its epoch time is
        ``metadata["start_time_abs"]``).

        Observations ``[step, range, bearing, subject]``: measurements of landmark subjects
        only. Each goes to the step it was made in, the first step that ends at or after its
        time (``times[k] - dts[k] < t <= times[k]``), and its time is kept in
        ``observation_times`` (same clock as ``times``). Measurements at or before the start
        of the first step or after the end of the last are dropped
        (``metadata["n_before_first_step_dropped"]``, ``["n_after_last_step_dropped"]``; with
        a window their sum is ``["n_outside_window_dropped"]``). At most one measurement per
        landmark per step (the latest; ``["n_duplicates_dropped"]``); rows ordered by step,
        time, subject. ``landmarks``/``landmark_ids`` from ``Landmark_Groundtruth.dat``.

        ``true_poses``: the Vicon ground truth linearly interpolated at ``times`` (heading
        unwrapped, interpolated, rewrapped to [-pi, pi)), held constant outside its time span
        (``metadata["ground_truth_span"]``, on the clock of ``times``, and
        ``["n_true_poses_extrapolated"]`` say where), or None without a ground-truth file.
        ``start_pose``: the ground truth at the first kept odometry time, else zeros
        (``metadata["start_pose_source"]``).
    """
    if isinstance(robot, bool) or not isinstance(robot, (int, np.integer)) or robot < 1:
        raise ValueError(f"robot: expected a positive integer, got {robot!r}")
    if isinstance(odometry, OdometryModel):
        correction: OdometryModel | None = odometry
    elif odometry == "platform":
        correction = MRCLAM_ODOMETRY
    elif odometry == "recorded":
        correction = None
    else:
        raise ValueError(f"odometry: expected 'recorded', 'platform' or an lsoslam.calibration.OdometryModel, got {odometry!r}")
    folder = Path(folder)
    p_bar = folder / "Barcodes.dat"
    p_lm = folder / "Landmark_Groundtruth.dat"
    p_odo = folder / f"Robot{robot}_Odometry.dat"
    p_meas = folder / f"Robot{robot}_Measurement.dat"
    p_gt = folder / f"Robot{robot}_Groundtruth.dat"
    if duration is not None and not float(duration) > 0:
        raise ValueError(f"duration: expected a positive number of seconds, got {duration!r}")
    if max_range is not None:
        max_range = float(max_range)
        if not 0 < max_range <= MAX_MAGNITUDE:
            raise ValueError(f"max_range: expected a number in (0, {MAX_MAGNITUDE:g}] m, got {max_range!r}")

    # Barcodes: subject -> barcode.
    bar, bar_lines = read_table(p_bar, ("subject", "barcode"), (MAX_MAGNITUDE, MAX_MAGNITUDE))
    subjects = check_integral(p_bar, bar, bar_lines, 0, "subject")
    barcodes = check_integral(p_bar, bar, bar_lines, 1, "barcode")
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
    lm, lm_lines = read_table(p_lm, ("subject", "x", "y", "x_std", "y_std"), (MAX_MAGNITUDE,) * 5)
    if len(lm) == 0:
        raise ValueError(f"{p_lm}: expected at least one landmark row, found none")
    lm_ids = check_integral(p_lm, lm, lm_lines, 0, "subject")
    for i, (s, n) in enumerate(zip(lm_ids.tolist(), lm_lines.tolist())):
        if s not in seen_subjects or s in _MRCLAM_ROBOT_SUBJECTS:
            raise ValueError(
                f"{p_lm}:{n}: expected a landmark subject listed in {p_bar.name} "
                f"(not a robot, 1..5), got subject {s}"
            )
        if s in lm_ids[:i]:
            raise ValueError(f"{p_lm}:{n}: expected each landmark subject once, got subject {s} again")
    landmark_set = set(lm_ids.tolist())

    # Odometry: time v omega; repeated times merged (the later command kept), never back.
    odo, odo_lines = read_table(p_odo, ("time", "v", "omega"), (1e12, MAX_MAGNITUDE, MAX_MAGNITUDE))
    if len(odo) == 0:
        raise ValueError(f"{p_odo}: expected odometry rows, got none")
    distinct = merge_repeated_times(p_odo, odo[:, 0], odo_lines)
    n_merged = int((~distinct).sum())
    odo_kept, odo_kept_lines = odo[distinct], odo_lines[distinct]
    t_all = odo_kept[:, 0]
    check_gaps(p_odo, t_all, odo_kept_lines, MAX_DT)
    median_dt = float(np.median(np.diff(t_all))) if len(t_all) > 1 else 0.01

    windowed = start_time is not None or duration is not None
    lo = 0.0 if start_time is None else float(start_time)
    hi = None if duration is None else lo + float(duration)
    keep = window(t_all - t_all[0], lo if start_time is not None else None, hi, p_odo)
    t0, times, dts = step_times(t_all, keep, median_dt)
    controls = odo_kept[keep, 1:3]
    ends_abs = t0 + times

    # Measurements: time barcode range bearing.
    meas, meas_lines = read_table(
        p_meas, ("time", "barcode", "range", "bearing"), (1e12, MAX_MAGNITUDE, MAX_MAGNITUDE, MAX_ANGLE)
    )
    meas_barcodes = check_integral(p_meas, meas, meas_lines, 1, "barcode")
    check_not_decreasing(p_meas, meas[:, 0], meas_lines)
    check_range(p_meas, meas[:, 2], meas_lines, 0.0, MAX_MAGNITUDE, "a range (m)", open_lo=True)
    check_range(p_meas, meas[:, 3], meas_lines, -math.pi, math.pi, "a bearing (rad)")
    subj = np.array([barcode_to_subject.get(b, -1) for b in meas_barcodes.tolist()], dtype=np.int64)
    is_robot = np.isin(subj, list(_MRCLAM_ROBOT_SUBJECTS))
    is_landmark = np.isin(subj, list(landmark_set))
    n_unknown = int((~is_robot & ~is_landmark).sum())
    in_view = np.abs(meas[:, 3]) <= MRCLAM_FIELD_OF_VIEW
    n_outside_fov = int((is_landmark & ~in_view).sum())
    use = is_landmark & in_view
    m_t, m_r, m_b, m_s = meas[use, 0], meas[use, 2], meas[use, 3], subj[use]
    n_landmark_measurements = int(is_landmark.sum())

    n_out_of_range = 0
    if max_range is not None:
        near = m_r <= max_range
        n_out_of_range = int((~near).sum())
        m_t, m_r, m_b, m_s = m_t[near], m_r[near], m_b[near], m_s[near]

    at = m_t - t0
    steps, before, after = attach(times, dts, at)
    inside = ~before & ~after
    n_before, n_after = int(before.sum()), int(after.sum())
    steps, at, m_r, m_b, m_s = steps[inside], at[inside], m_r[inside], m_b[inside], m_s[inside]
    # At most one measurement per (step, landmark): the latest. Rows are in time order, so the
    # last row of each (step, subject) pair wins.
    key = steps * (int(max(landmark_set)) + 1) + m_s
    _, last_rev = np.unique(key[::-1], return_index=True)
    last = len(key) - 1 - last_rev
    n_duplicates = int(len(key) - len(last))
    sel = last[np.lexsort((m_s[last], at[last], steps[last]))]
    observations = np.column_stack([steps[sel], m_r[sel], m_b[sel], m_s[sel]]).astype(float).reshape(-1, 4)
    observation_times = at[sel]

    if max_range is None:
        max_range = float(math.ceil(observations[:, 1].max())) if len(observations) else 1.0

    # Ground truth.
    true_poses = None
    truth_valid = None
    start_pose = np.zeros(3)
    start_pose_source = "zeros"
    n_extrapolated = 0
    n_gt_merged = 0
    gt_span = None
    has_gt = p_gt.exists()
    if has_gt:
        gt, gt_lines = read_table(p_gt, ("time", "x", "y", "theta"), (1e12, MAX_MAGNITUDE, MAX_MAGNITUDE, MAX_ANGLE))
        distinct_gt = merge_repeated_times(p_gt, gt[:, 0], gt_lines)
        n_gt_merged = int((~distinct_gt).sum())
        gt = gt[distinct_gt]
        if len(gt) < 2:
            raise ValueError(f"{p_gt}: expected at least 2 ground-truth rows with distinct times, got {len(gt)}")
        heading = np.unwrap(gt[:, 3])

        def at_time(t: np.ndarray) -> np.ndarray:
            return np.column_stack(
                [
                    np.interp(t, gt[:, 0], gt[:, 1]),
                    np.interp(t, gt[:, 0], gt[:, 2]),
                    wrap(np.interp(t, gt[:, 0], heading)),
                ]
            )

        true_poses = at_time(ends_abs)
        # Outside the Vicon recording the interpolation holds the end pose: no reference.
        truth_valid = (ends_abs >= gt[0, 0]) & (ends_abs <= gt[-1, 0])
        start_pose = at_time(np.array([t0]))[0]
        start_pose_source = "ground_truth"
        n_extrapolated = int(((ends_abs < gt[0, 0]) | (ends_abs > gt[-1, 0])).sum())
        gt_span = (float(gt[0, 0] - t0), float(gt[-1, 0] - t0))

    metadata = {
        "source": "mrclam",
        "path": str(folder),
        "dataset": folder.name,
        "robot": int(robot),
        "start_time_abs": t0,
        "window": (None if start_time is None else float(start_time), None if duration is None else float(duration)),
        "n_odometry_rows": int(len(odo)),
        "merged_odometry_rows": n_merged,
        "n_steps": int(len(dts)),
        "last_step_dt": "median",
        "median_dt": median_dt,
        "n_measurement_rows": int(len(meas)),
        "n_landmark_measurements": n_landmark_measurements,
        "n_robot_measurements_dropped": int(is_robot.sum()),
        "n_unknown_barcodes_dropped": n_unknown,
        "n_outside_field_of_view_dropped": n_outside_fov,
        "n_before_first_step_dropped": n_before,
        "n_after_last_step_dropped": n_after,
        "n_outside_window_dropped": n_before + n_after,
        "n_out_of_range_dropped": n_out_of_range,
        "n_duplicates_dropped": n_duplicates,
        "n_observations": int(len(observations)),
        "has_ground_truth": has_gt,
        "merged_ground_truth_rows": n_gt_merged,
        "ground_truth_span": gt_span,
        "n_true_poses_extrapolated": n_extrapolated,
        "start_pose_source": start_pose_source,
        "windowed": windowed,
        "noise_source": "measured on MRCLAM Dataset 7 Robot 1 against Vicon ground truth (see lsoslam.datasets)",
        "odometry": "recorded" if correction is None else correction.source,
    }
    log = Log(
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
        motion_noise=noise(motion_noise, MRCLAM_MOTION_NOISE),
        noise_dt=MRCLAM_NOISE_DT if noise_dt is None else noise_dt,
        observation_noise=noise(observation_noise, MRCLAM_OBSERVATION_NOISE),
        max_range=max_range,
        landmark_ids=lm_ids,
        metadata=metadata,
        motion_model="unicycle",
        motion_params={},
        reference=None,
        # The camera sees about +-0.58 rad (README of the data); a little margin.
        field_of_view=MRCLAM_FIELD_OF_VIEW,
        observation_times=observation_times,
        truth_valid=truth_valid,
    )
    return log if correction is None else apply_odometry_calibration(log, correction)

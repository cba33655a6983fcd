"""The Freiburg robot-mapping course reader (``sensor_data.dat`` and ``world.dat``): odometry
``(r1, t, r2)`` as three unicycle steps, known data association.

What the published files hold and how each case is handled (a refusal is a ``ValueError``
``"{path}:{line}: expected ..."``): LF or CRLF, a byte-order mark, ``#`` comments, blank lines
(also trailing ones) and tabs are taken. A SENSOR range <= 0 occurs once in the published log
(-0.035 m): dropped and counted (``metadata["n_nonpositive_range_dropped"]``). Refused: a
SENSOR line before the first ODOMETRY line, an id not in ``world.dat``, a repeated or negative
``world.dat`` id, a range over 1e6 m, a bearing or rotation beyond +-4 pi (the log's bearings
reach 3.21 rad, so they are not wrapped), a translation or coordinate beyond +-1e6, and numbers
that are not ASCII decimals. The log has no timestamps: its observations are made at the end
of each odometry's third step (``observation_times`` is None).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ..log import Log
from ._common import MAX_ANGLE, MAX_MAGNITUDE, check_integral, noise, parse_float, parse_int, read_table, records, show

# Noise defaults (standard deviations). See the report in each constant's comment.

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

    world, world_lines = read_table(p_world, ("id", "x", "y"), (MAX_MAGNITUDE,) * 3)
    ids = check_integral(p_world, world, world_lines, 0, "id")
    for i, (s, n) in enumerate(zip(ids.tolist(), world_lines.tolist())):
        if s < 0:
            raise ValueError(f"{p_world}:{n}: expected a landmark id >= 0, got {s}")
        if s in ids[:i]:
            raise ValueError(f"{p_world}:{n}: expected each landmark id once, got id {s} again")
    id_set = set(ids.tolist())

    odometry: list[tuple[float, float, float]] = []
    sensors: list[tuple[int, float, float, int]] = []  # (odometry index, id, range, bearing)
    limits = {"r1": MAX_ANGLE, "t": MAX_MAGNITUDE, "r2": MAX_ANGLE}
    for n, fields in records(p_sens):
        kind = fields[0]
        if kind == b"ODOMETRY":
            if len(fields) != 4:
                raise ValueError(f"{p_sens}:{n}: expected 'ODOMETRY r1 t r2' (4 fields), got {len(fields)}")
            odometry.append(tuple(parse_float(p_sens, n, f, w, limits[w]) for f, w in zip(fields[1:], ("r1", "t", "r2"))))
        elif kind == b"SENSOR":
            if len(fields) != 4:
                raise ValueError(f"{p_sens}:{n}: expected 'SENSOR id range bearing' (4 fields), got {len(fields)}")
            if not odometry:
                raise ValueError(f"{p_sens}:{n}: expected an ODOMETRY line before the first SENSOR line")
            lid = parse_int(p_sens, n, fields[1], "id", MAX_MAGNITUDE)
            if lid not in id_set:
                raise ValueError(f"{p_sens}:{n}: expected a landmark id from {p_world.name}, got {lid}")
            r = parse_float(p_sens, n, fields[2], "range", MAX_MAGNITUDE)
            b = parse_float(p_sens, n, fields[3], "bearing", MAX_ANGLE)  # the log reaches 3.21 rad
            sensors.append((len(odometry) - 1, lid, r, b))
        else:
            raise ValueError(f"{p_sens}:{n}: expected a line starting with ODOMETRY or SENSOR, got {show(kind)}")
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
        motion_noise=noise(motion_noise, FREIBURG_MOTION_NOISE),
        noise_dt=1.0,  # the course's noise is per odometry motion, one 1 s step here
        observation_noise=noise(observation_noise, FREIBURG_OBSERVATION_NOISE),
        max_range=max_range,
        landmark_ids=ids,
        metadata=metadata,
        motion_model="unicycle",
        motion_params={},
        reference=None,
        # The log's bearings cover the whole circle.
        field_of_view=math.pi,
    )

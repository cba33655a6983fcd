"""Readers for real landmark-SLAM data sets, each returning a :class:`~lsoslam.Log`.

- :func:`load_mrclam`: UTIAS MRCLAM (Leung et al., IJRR 2011), one robot of one data set;
  unicycle controls, known data association, landmark and (when present) pose ground truth.
- :func:`load_victoria_park`: ACFR Victoria Park (Guivant and Nebot), Ackermann controls,
  laser tree detections with **unknown** data association, GPS as the only reference.
- :func:`load_freiburg`: the Freiburg robot-mapping course log (``sensor_data.dat`` and
  ``world.dat``), odometry ``(r1, t, r2)`` as three unicycle steps, known association.

Conventions shared by the readers: step ``k`` applies ``controls[k]`` for ``dts[k]`` seconds
and ends at ``times[k]`` (seconds from the start of the log); a measurement goes to the step it
was made in, the first step that ends at or after its time (``times[k] - dts[k] < t <=
times[k]``), and keeps its time in ``Log.observation_times``; measurements before the first
step or after the last are dropped and counted in ``metadata``. Every malformed input is a
``ValueError`` that starts with ``"{path}:{line}:"`` (text files, 1-based line numbers) or
``"{path}: {variable}[{index}]:"`` (MATLAB files, 1-based sample index), including values
that load but no filter could use. Each reader's module docstring lists what the published
files hold and what is merged, skipped and counted, or refused.

Text files are read as bytes: lines end at ``\n`` or ``\r\n`` only, a UTF-8 byte-order mark
is ignored, ``#`` lines are comments, numbers are ASCII decimals (see ``_text``). MATLAB files
are read by the package's own level-5 reader (``_mat``); only numpy is needed.
"""

from .freiburg import FREIBURG_MOTION_NOISE, FREIBURG_OBSERVATION_NOISE, load_freiburg
from .mrclam import MRCLAM_FIELD_OF_VIEW, MRCLAM_MOTION_NOISE, MRCLAM_NOISE_DT, MRCLAM_OBSERVATION_NOISE, MRCLAM_ODOMETRY, load_mrclam
from .victoria_park import (
    VICTORIA_PARK_MAX_RANGE,
    VICTORIA_PARK_MOTION_NOISE,
    VICTORIA_PARK_OBSERVATION_NOISE,
    load_victoria_park,
)

__all__ = [
    "FREIBURG_MOTION_NOISE",
    "FREIBURG_OBSERVATION_NOISE",
    "MRCLAM_FIELD_OF_VIEW",
    "MRCLAM_MOTION_NOISE",
    "MRCLAM_NOISE_DT",
    "MRCLAM_ODOMETRY",
    "MRCLAM_OBSERVATION_NOISE",
    "VICTORIA_PARK_MAX_RANGE",
    "VICTORIA_PARK_MOTION_NOISE",
    "VICTORIA_PARK_OBSERVATION_NOISE",
    "load_freiburg",
    "load_mrclam",
    "load_victoria_park",
]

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

from .freiburg import FREIBURG_MOTION_NOISE, FREIBURG_OBSERVATION_NOISE, load_freiburg
from .mrclam import MRCLAM_FIELD_OF_VIEW, MRCLAM_MOTION_NOISE, MRCLAM_OBSERVATION_NOISE, load_mrclam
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
    "MRCLAM_OBSERVATION_NOISE",
    "VICTORIA_PARK_MAX_RANGE",
    "VICTORIA_PARK_MOTION_NOISE",
    "VICTORIA_PARK_OBSERVATION_NOISE",
    "load_freiburg",
    "load_mrclam",
    "load_victoria_park",
]

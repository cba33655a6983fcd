"""Readers for real landmark-SLAM data sets (being split into one module per reader)."""

from .victoria_park import (
    FREIBURG_MOTION_NOISE,
    FREIBURG_OBSERVATION_NOISE,
    MRCLAM_FIELD_OF_VIEW,
    MRCLAM_MOTION_NOISE,
    MRCLAM_OBSERVATION_NOISE,
    VICTORIA_PARK_MAX_RANGE,
    VICTORIA_PARK_MOTION_NOISE,
    VICTORIA_PARK_OBSERVATION_NOISE,
    load_freiburg,
    load_mrclam,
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

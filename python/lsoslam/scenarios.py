"""Scenarios shipped with the package."""

from __future__ import annotations

import numpy as np

from . import _core


def webmap() -> tuple[np.ndarray, np.ndarray]:
    """Bailey's ``example_webmap``, the map of the paper's Section 5.

    Returns
    -------
    landmarks : ndarray, shape (35, 2)
        Landmark positions (m); row ``k`` is landmark id ``k``.
    waypoints : ndarray, shape (17, 2)
        Waypoints in driving order, counter-clockwise from the origin.

    Notes
    -----
    From Tim Bailey's SLAM simulations package (``fastslam/example_webmap.mat`` in the
    OpenSLAM.org mirror ``OpenSLAM-org/openslam_bailey-slam``), bit for bit.
    """
    landmarks, waypoints = _core.webmap()
    return landmarks, waypoints

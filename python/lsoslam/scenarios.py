"""Scenarios shipped with the package: the paper's webmap and a mine for a rescue robot."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

import numpy as np

from . import _core
from ._validate import as_array, as_seed

__all__ = ["Scenario", "line_of_sight", "mine", "webmap"]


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


@dataclass(frozen=True, eq=False)
class Scenario:
    """A world for :class:`~lsoslam.Simulator`: landmarks, a route, and walls that block sight.

    Attributes
    ----------
    landmarks : ndarray, shape (M, 2)
        Landmark positions (m); row ``k`` is landmark id ``k``.
    waypoints : ndarray, shape (W, 2)
        Waypoints in driving order (m).
    start_pose : ndarray, shape (3,)
        Pose before the first step ``[x, y, heading]``.
    walls : ndarray, shape (S, 2, 2)
        Wall segments ``[[x0, y0], [x1, y1]]`` (m). A landmark is seen only when the segment
        from the sensor to it crosses none of them.
    name : str
        What the scenario is.
    parameters : dict
        What it was generated from (the layout and the seed).
    """

    landmarks: np.ndarray
    waypoints: np.ndarray
    start_pose: np.ndarray
    walls: np.ndarray = field(default_factory=lambda: np.zeros((0, 2, 2)))
    name: str = ""
    parameters: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name, shape in (("landmarks", (None, 2)), ("waypoints", (None, 2)), ("start_pose", (3,)), ("walls", (None, 2, 2))):
            value = as_array(getattr(self, name), f"Scenario.{name}", shape).copy()
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        if self.waypoints.shape[0] == 0:
            raise ValueError("Scenario.waypoints: expected at least one waypoint, got shape (0, 2)")

    def __repr__(self) -> str:
        return (f"Scenario({self.name!r}, {len(self.landmarks)} landmarks, {len(self.waypoints)} waypoints, "
                f"{len(self.walls)} walls)")


def line_of_sight(sensors: Any, targets: Any, walls: Any) -> np.ndarray:
    """Whether each segment ``sensors[k] -> targets[k]`` crosses none of the walls.

    Parameters
    ----------
    sensors, targets : array_like, shape (K, 2)
        Segment ends (m).
    walls : array_like, shape (S, 2, 2)
        Wall segments (m).

    Returns
    -------
    ndarray of bool, shape (K,)
        True where nothing blocks the view. A segment that only touches a wall (an end on
        it, or collinear with it) is not blocked.
    """
    p = as_array(sensors, "sensors", (None, 2))
    t = as_array(targets, "targets", (p.shape[0], 2))
    w = as_array(walls, "walls", (None, 2, 2))
    out = np.ones(p.shape[0], dtype=bool)
    if w.shape[0] == 0 or p.shape[0] == 0:
        return out
    a, b = w[None, :, 0, :], w[None, :, 1, :]
    # Blocks of segments keep the (K, S) temporaries small on long logs.
    for lo in range(0, p.shape[0], 4096):
        pp, tt = p[lo:lo + 4096, None, :], t[lo:lo + 4096, None, :]
        d1 = _cross(b - a, pp - a)
        d2 = _cross(b - a, tt - a)
        d3 = _cross(tt - pp, a - pp)
        d4 = _cross(tt - pp, b - pp)
        blocked = (d1 * d2 < 0) & (d3 * d4 < 0)
        out[lo:lo + 4096] = ~blocked.any(axis=1)
    return out


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def mine(seed: int = 0, layout: dict | None = None) -> Scenario:
    """A room-and-pillar mine: galleries between rectangular pillars, landmarks on the walls.

    The layout (by default the package's ``data/mine.json``: 3 x 2 pillars of 16 m x 16 m,
    galleries 4 m wide, about 370 m of galleries, a route of 240 m that explores them and
    returns to its start) fixes the geometry and the route; ``seed`` places the landmarks
    along the walls, a gap of ``landmark_spacing`` (uniform between its two values) apart,
    ``landmark_offset`` in front of the wall. The same seed and layout give the same
    scenario on any machine (the draws come from SplitMix64, not numpy's generators).

    Parameters
    ----------
    seed : int
        Seed of the landmark placement (0 <= seed < 2**64).
    layout : dict, optional
        A layout with the keys of ``data/mine.json``: ``pillar_size`` ``[x, y]`` (m),
        ``gallery_width`` (m), ``columns`` and ``rows`` of pillars, ``route`` (gallery
        intersections ``[column line, row line]``, consecutive ones on one gallery),
        ``waypoint_spacing`` (m), ``landmark_spacing`` ``[low, high]`` (m),
        ``landmark_offset`` (m).

    Returns
    -------
    Scenario
        Landmarks on the pillars' faces and the outer wall, the route's waypoints (every
        ``waypoint_spacing`` along the galleries' centre lines), the start pose at the first
        intersection facing the second, and the walls (4 per pillar, 4 outer).

    Examples
    --------
    >>> import lsoslam
    >>> sc = lsoslam.scenarios.mine()
    >>> sc.walls.shape
    (28, 2, 2)
    """
    seed = as_seed(seed)
    spec = _default_layout() if layout is None else dict(layout)
    px, py, width, cols, rows = _geometry(spec)
    pitch_x, pitch_y = px + width, py + width
    half = width / 2.0
    rects = [(i * pitch_x + half, j * pitch_y + half, (i + 1) * pitch_x - half, (j + 1) * pitch_y - half)
             for j in range(rows) for i in range(cols)]
    outer = (-half, -half, cols * pitch_x + half, rows * pitch_y + half)
    walls = [seg for r in (*rects, outer) for seg in _edges(r)]

    rng = _SplitMix64(seed)
    low, high = (float(v) for v in spec["landmark_spacing"])
    if not 0 < low <= high:
        raise ValueError(f"layout['landmark_spacing']: expected 0 < low <= high (m), got {spec['landmark_spacing']!r}")
    offset = float(spec["landmark_offset"])
    if not 0 < offset < half:
        raise ValueError(f"layout['landmark_offset']: expected a distance in (0, {half:g}) m, got {offset!r}")
    landmarks: list[tuple[float, float]] = []
    # Pillar faces look outward into the galleries; the outer wall's faces look inward.
    for r, sign in [*((r, 1.0) for r in rects), (outer, -1.0)]:
        for (x0, y0), (x1, y1) in _edges(r):
            length = math.hypot(x1 - x0, y1 - y0)
            ux, uy = (x1 - x0) / length, (y1 - y0) / length
            # _edges runs counter-clockwise, so the outward normal is the direction turned right.
            nx, ny = uy * sign, -ux * sign
            s = rng.uniform(low, high) / 2.0
            while s < length:
                landmarks.append((x0 + s * ux + offset * nx, y0 + s * uy + offset * ny))
                s += rng.uniform(low, high)

    nodes = [_node(n, cols, rows, pitch_x, pitch_y, k) for k, n in enumerate(spec["route"])]
    if len(nodes) < 2:
        raise ValueError(f"layout['route']: expected at least 2 intersections, got {len(nodes)}")
    spacing = float(spec["waypoint_spacing"])
    if not spacing > 0:
        raise ValueError(f"layout['waypoint_spacing']: expected a distance > 0 m, got {spacing!r}")
    waypoints: list[tuple[float, float]] = []
    for k, (a, b) in enumerate(zip(nodes[:-1], nodes[1:])):
        if a[0] != b[0] and a[1] != b[1]:
            raise ValueError(f"layout['route'][{k + 1}]: expected an intersection on the same gallery as the one before, "
                             f"got {spec['route'][k + 1]!r} after {spec['route'][k]!r}")
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        if length == 0:
            raise ValueError(f"layout['route'][{k + 1}]: expected a different intersection from the one before, got it again")
        pieces = max(1, math.ceil(length / spacing))
        waypoints += [(a[0] + (b[0] - a[0]) * q / pieces, a[1] + (b[1] - a[1]) * q / pieces) for q in range(1, pieces + 1)]
    (x0, y0), (x1, y1) = nodes[0], nodes[1]
    start = np.array([x0, y0, math.atan2(y1 - y0, x1 - x0)])
    return Scenario(
        landmarks=np.array(landmarks).reshape(-1, 2),
        waypoints=np.array(waypoints),
        start_pose=start,
        walls=np.array(walls),
        name=str(spec.get("name", "mine")),
        parameters={"layout": spec, "seed": seed},
    )


def _default_layout() -> dict:
    text = resources.files("lsoslam").joinpath("data", "mine.json").read_text(encoding="utf-8")
    return json.loads(text)


def _geometry(spec: dict) -> tuple[float, float, float, int, int]:
    try:
        px, py = (float(v) for v in spec["pillar_size"])
        width = float(spec["gallery_width"])
        cols, rows = int(spec["columns"]), int(spec["rows"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"layout: expected pillar_size [x, y], gallery_width, columns and rows, got {exc!r}") from None
    if not (px > 0 and py > 0 and width > 0 and math.isfinite(px + py + width)):
        raise ValueError(f"layout: expected positive finite pillar_size and gallery_width (m), got {spec['pillar_size']!r}, {width!r}")
    if not (1 <= cols <= 100 and 1 <= rows <= 100):
        raise ValueError(f"layout: expected 1 to 100 columns and rows of pillars, got {cols} x {rows}")
    return px, py, width, cols, rows


def _node(n: Any, cols: int, rows: int, pitch_x: float, pitch_y: float, k: int) -> tuple[float, float]:
    try:
        i, j = (int(v) for v in n)
    except (TypeError, ValueError):
        raise ValueError(f"layout['route'][{k}]: expected [column line, row line], got {n!r}") from None
    if not (0 <= i <= cols and 0 <= j <= rows):
        raise ValueError(f"layout['route'][{k}]: expected lines 0..{cols} and 0..{rows}, got {n!r}")
    return i * pitch_x, j * pitch_y


def _edges(rect: tuple[float, float, float, float]) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """The four sides of an axis-aligned rectangle, counter-clockwise."""
    x0, y0, x1, y1 = rect
    corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
    return [(corners[k], corners[(k + 1) % 4]) for k in range(4)]


class _SplitMix64:
    """A portable uniform stream (Steele, Lea and Flood 2014), for draws that must not change
    with numpy's version."""

    _MASK = (1 << 64) - 1

    def __init__(self, seed: int) -> None:
        self.state = seed & self._MASK

    def next(self) -> int:
        self.state = (self.state + 0x9E3779B97F4A7C15) & self._MASK
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & self._MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & self._MASK
        return z ^ (z >> 31)

    def uniform(self, low: float, high: float) -> float:
        return low + (high - low) * (self.next() >> 11) * 2.0**-53

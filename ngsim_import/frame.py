"""The one mapping from the NGSIM I-80 section frame to the SUMO net frame.

NGSIM's *local* frame for I-80 (feet in the files, metres after reading):

* ``Local_Y`` runs along the direction of travel from the entry of the study section;
* ``Local_X`` runs laterally from the **left** edge of the section (lane 1, HOV) to the right;
* both give the **front centre** of the vehicle.

The SUMO net ``sumo_nets/i80.net.xml`` is straight along +x (eastbound), built with no
offset normalisation so its coordinates are the ones written in ``sumo_nets/src/i80.nod.xml``.
Its right mainline edge (right of lane 6) lies on ``y = 0``, its left edge (left of lane 1)
on ``y = 6 * LANE_WIDTH``; the on-ramp lane 7 lies below ``y = 0``. SUMO's vehicle
position is also the front centre (front bumper), so the reference point is kept:

    x_sumo = X0 + Local_Y
    y_sumo = Y_LEFT - Local_X,         Y_LEFT = 6 * LANE_WIDTH

This mirrors the lateral axis (Local_X grows to the right, SUMO y grows to the left).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ngsim_import.schema import FT

LANE_WIDTH: float = 12.0 * FT
"""Lane width of the I-80 section, 12 ft [m] (3.6576 m)."""

N_MAIN_LANES: int = 6
"""Mainline lanes (NGSIM Lane_ID 1..6, 1 the leftmost HOV lane)."""

X0: float = 0.0
"""SUMO x of Local_Y = 0 [m]."""

Y_LEFT: float = N_MAIN_LANES * LANE_WIDTH
"""SUMO y of Local_X = 0, the left edge of the section [m]."""

SECTION_LENGTH: float = 1650.0 * FT
"""Length of the study section and of the SUMO net, 1650 ft [m] (502.92 m)."""

RAMP_END: float = 720.0 * FT
"""Local_Y where the on-ramp lane 7 has merged and ends [m] (219.46 m)."""


def local_to_sumo(
    local_x: ArrayLike, local_y: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Map NGSIM local coordinates (already in metres) to the SUMO net frame.

    Parameters
    ----------
    local_x : (n,) float [m]
        Lateral position of the front centre from the left edge of the section.
    local_y : (n,) float [m]
        Longitudinal position of the front centre from the entry of the section.

    Returns
    -------
    x, y : (n,) float [m]
        Front centre in the SUMO net frame.
    """
    lx = np.asarray(local_x, dtype=np.float64)
    ly = np.asarray(local_y, dtype=np.float64)
    return X0 + ly, Y_LEFT - lx


def sumo_to_local(x: ArrayLike, y: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Inverse of :func:`local_to_sumo`: returns ``(local_x, local_y)`` [m]."""
    xs = np.asarray(x, dtype=np.float64)
    ys = np.asarray(y, dtype=np.float64)
    return Y_LEFT - ys, xs - X0


def lane_centre_y(lane_id: ArrayLike) -> NDArray[np.float64]:
    """SUMO y of the centre of NGSIM lane ``lane_id`` (1..7) [m]."""
    lane = np.asarray(lane_id, dtype=np.float64)
    return Y_LEFT - (lane - 0.5) * LANE_WIDTH


def lane_of_y(y: ArrayLike) -> NDArray[np.int64]:
    """NGSIM Lane_ID (1..7) under SUMO y (values outside the road clip to 1 or 7)."""
    ys = np.asarray(y, dtype=np.float64)
    lane = np.floor((Y_LEFT - ys) / LANE_WIDTH).astype(np.int64) + 1
    return np.clip(lane, 1, 7)

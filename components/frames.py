"""Frames and rotations shared by the models: NED world, FRD body, ZYX Euler angles."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["rotation", "euler_of"]


def rotation(phi: float, theta: float, psi: float) -> NDArray[np.float64]:
    """Body-to-NED rotation matrix R(Theta) of ZYX Euler angles (roll, pitch, yaw)."""
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array(
        [
            [cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
            [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
            [-st, ct * sf, ct * cf],
        ]
    )


def euler_of(r: NDArray[np.float64]) -> NDArray[np.float64]:
    """ZYX Euler angles (phi, theta, psi) of a body-to-NED rotation matrix."""
    return np.array(
        [math.atan2(r[2, 1], r[2, 2]), -math.asin(max(-1.0, min(1.0, r[2, 0]))), math.atan2(r[1, 0], r[0, 0])]
    )

"""Thruster geometry parameters shared by the FMUs that need it (thrusters, hydrodynamics)."""

from __future__ import annotations

from components.thrusters import DEFAULT_GEOMETRY

from .runtime import Var

N_THRUSTERS = len(DEFAULT_GEOMETRY)


def geometry_vars() -> tuple[Var, ...]:
    """pos[i].x/y/z (m) and dir[i].x/y/z (unit vector) for each thruster, body frame FRD."""
    out = []
    for i, (pos, d) in enumerate(DEFAULT_GEOMETRY, start=1):
        for axis, value in zip("xyz", pos, strict=True):
            out.append(
                Var(
                    f"pos[{i}].{axis}",
                    "parameter",
                    start=value,
                    unit="m",
                    description=f"thruster {i} position, body frame",
                )
            )
        for axis, value in zip("xyz", d, strict=True):
            out.append(
                Var(
                    f"dir[{i}].{axis}",
                    "parameter",
                    start=value,
                    unit="1",
                    description=f"thruster {i} thrust axis, body frame",
                )
            )
    return tuple(out)


def geometry_arrays(v: dict) -> tuple[list[list[float]], list[list[float]]]:  # type: ignore[type-arg]
    """Positions and directions from an FMU's values."""
    pos = [[v[f"pos[{i}].{a}"] for a in "xyz"] for i in range(1, N_THRUSTERS + 1)]
    dirs = [[v[f"dir[{i}].{a}"] for a in "xyz"] for i in range(1, N_THRUSTERS + 1)]
    return pos, dirs

"""Depth from pressure: the conversions the INS offers, for studying their errors.

- ``naive``: z = p / (rho0 g0), rho0 = 1025 kg/m^3, g0 = 9.81 m/s^2 (1.6 % short at 6000 m);
- ``unesco``: Fofonoff & Millard (1983) eq. 25, a standard ocean;
- ``teos10``: ``gsw.z_from_p`` (TEOS-10 standard ocean);
- ``profile``: the hydrostatic integration of a nominal T/S profile (as from a CTD cast),
  tabulated by latitude and pressure (the table the INS C FMU carries).
"""

from __future__ import annotations

import math
from typing import Any

import casadi as ca
import gsw
import numpy as np
from numpy.typing import NDArray

from .ocean import Ocean, OceanParams

__all__ = ["DEPTH_METHODS", "P_ATM", "depth_from_pressure", "profile_grid", "profile_interpolant"]

DEPTH_METHODS = ("naive", "unesco", "teos10", "profile")
#: standard atmosphere (Pa): absolute pressure minus this is sea pressure
P_ATM = 101325.0

#: the 'profile' conversion's table: sea pressure every 0.1 MPa (about 10 m) to 115 MPa,
#: whole degrees of latitude
PROFILE_P_STEP = 1e5
PROFILE_P_MAX = 1.15e8
_GRID: dict[str, tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]] = {}


def profile_depth_table(latitude: float) -> NDArray[np.float64]:
    """Return the depth (m) at each pressure of the profile grid through the nominal ocean at ``latitude``."""
    o = Ocean(OceanParams(latitude_deg=latitude, seafloor_depth=10800.0))
    p = np.arange(0.0, PROFILE_P_MAX + PROFILE_P_STEP / 2, PROFILE_P_STEP)
    return np.interp(p, o.p, o.z)


def profile_grid() -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(latitudes, sea pressures, depth table latitudes x pressures) of the 'profile' conversion.

    The depth is the hydrostatic integration of the nominal T/S profile (components.ocean,
    TEOS-10) at each whole degree; between grid points it is interpolated bilinearly:
    within 4 mm of the integration at the latitude itself at the scenarios' sites (36 N,
    11.35 N) and 3 cm at 11 km anywhere (where the salinity atlas changes fast between
    degrees); the pressure grid adds 0.05 mm. The INS C FMU carries this table, computed
    when it is built, so it needs no TEOS-10 library at run time.
    """
    if "grid" not in _GRID:
        lat = np.arange(-90.0, 91.0)
        p = np.arange(0.0, PROFILE_P_MAX + PROFILE_P_STEP / 2, PROFILE_P_STEP)
        _GRID["grid"] = (lat, p, np.array([profile_depth_table(x) for x in lat]))
    return _GRID["grid"]


def depth_from_pressure(p_abs: float, method: str, latitude_deg: float) -> float:
    """Depth (m, positive down) from absolute pressure (Pa) by ``method``."""
    p = p_abs - P_ATM
    if method == "naive":
        return p / (1025.0 * 9.81)
    if method == "unesco":
        pd = p / 1e4
        s2 = math.sin(math.radians(latitude_deg)) ** 2
        g = 9.780318 * (1.0 + (5.2788e-3 + 2.36e-5 * s2) * s2) + 1.092e-6 * pd
        return (((-1.82e-15 * pd + 2.279e-10) * pd - 2.2512e-5) * pd + 9.72659) * pd / g
    if method == "teos10":
        return float(-gsw.z_from_p(p / 1e4, latitude_deg))
    if method == "profile":
        return float(profile_interpolant()([latitude_deg, p]))
    raise ValueError(f"unknown depth method '{method}'; use one of {DEPTH_METHODS}")


_PROFILE: dict[str, Any] = {}


def profile_interpolant() -> Any:
    """Return the 'profile' depth as a CasADi interpolant of (latitude, sea pressure) (built once)."""
    if "f" not in _PROFILE:
        lat, p, z = profile_grid()
        _PROFILE["f"] = ca.interpolant("ins_profile", "linear", [lat, p], np.asarray(z).ravel(order="F"))
    return _PROFILE["f"]

"""The hadal ocean at the vehicle.

Pressure, density, temperature, salinity, sound speed, gravity and currents.

Seawater properties come from TEOS-10 through the ``gsw`` package, with the *exact*
Gibbs function (``rho_t_exact``, ``sound_speed_t_exact``), not the 75-term polynomial:
the polynomial is only valid inside the oceanographic funnel (p <= 8000 dbar), and the
vehicle goes deeper than that in the hadal zone. The Gibbs function is fitted to
100 MPa (about 9900 m); from there to 11 000 m (113.7 MPa) its pure-water part is still
inside its validity and the saline part extrapolates smoothly, which is flagged on the
``extrapolated`` output. Deeper than 11 000 m is refused.

Sea pressure is integrated hydrostatically, dp/dz = rho(SA, T, p) g(lat, p), on a
depth grid once at start, with depth-dependent gravity (``gsw.grav``); the result
matches Saunders (1981) to 0.1 % at 6000 m. Per step the properties are interpolated.

Currents: a depth profile (surface-intensified, decaying to a deep mean), the M2 tide
(12.42 h) and first-order Gauss–Markov turbulence from a seeded generator.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import gsw
import numpy as np
from numpy.typing import NDArray

from .noise import Noise

__all__ = ["OceanParams", "Ocean", "OceanState", "saunders_pressure", "temperature_profile", "M2_PERIOD"]

#: Principal lunar semidiurnal tide period, s (12.42 h).
M2_PERIOD = 12.4206012 * 3600.0
MAX_DEPTH = 11_000.0
GIBBS_FIT_LIMIT_DBAR = 10_000.0


def saunders_pressure(depth: float, latitude_deg: float) -> float:
    """Sea pressure in Pa at ``depth`` m (Saunders 1981), for checks and the INS's own use."""
    c1 = 5.92e-3 + 5.25e-3 * math.sin(math.radians(latitude_deg)) ** 2
    p_dbar = ((1 - c1) - math.sqrt((1 - c1) ** 2 - 8.84e-6 * depth)) / 4.42e-6
    return p_dbar * 1e4


@dataclass(frozen=True)
class OceanParams:
    """Ocean parameters (defaults: a deep western-Pacific profile, PHYSICS.md).

    Depth ``z`` is positive down (NED), in m; temperatures in degC; speeds in m/s.
    """

    latitude_deg: float = 36.0
    longitude_deg: float = 142.0
    seafloor_depth: float = 6000.0
    #: (depth m, in-situ temperature degC) knots down to the temperature minimum
    temperature_knots: tuple[tuple[float, float], ...] = (
        (0.0, 20.0),
        (100.0, 18.0),
        (300.0, 10.0),
        (600.0, 5.5),
        (1000.0, 3.5),
        (2000.0, 2.0),
        (4500.0, 1.5),
    )
    #: adiabatic temperature rise below the minimum, degC per MPa
    adiabatic_gradient: float = 0.013
    #: (depth m, practical salinity) knots
    salinity_knots: tuple[tuple[float, float], ...] = (
        (0.0, 34.5),
        (1000.0, 34.4),
        (2000.0, 34.6),
        (4000.0, 34.68),
        (6000.0, 34.69),
        (8000.0, 34.70),
        (11000.0, 34.70),
    )
    current_surface: float = 0.3
    current_deep: float = 0.03
    current_decay_depth: float = 600.0
    current_direction_deg: float = 45.0
    tide_amplitude: float = 0.05
    tide_direction_deg: float = 120.0
    tide_phase_deg: float = 0.0
    turbulence_sigma: float = 0.01
    turbulence_tau: float = 120.0
    grid_step: float = 2.0
    seed: int = 0


def _interp_knots(knots: tuple[tuple[float, float], ...], z: NDArray[np.float64]) -> NDArray[np.float64]:
    zk = np.array([k[0] for k in knots])
    vk = np.array([k[1] for k in knots])
    return np.interp(z, zk, vk)


def temperature_profile(
    p: OceanParams, z: NDArray[np.float64], sea_pressure: NDArray[np.float64]
) -> NDArray[np.float64]:
    """In-situ temperature in degC on depths ``z``: knots, then an adiabatic rise."""
    t = _interp_knots(p.temperature_knots, z)
    z_min, t_min = p.temperature_knots[-1]
    below = z > z_min
    if below.any():
        p_min = np.interp(z_min, z, sea_pressure)
        t[below] = t_min + p.adiabatic_gradient * (sea_pressure[below] - p_min) / 1e6
    return t


@dataclass
class OceanState:
    """The turbulence state (NED, m/s) and the generator that drives it.

    The generator is cosim's shared one (:class:`~components.noise.Noise`), so the C ocean
    (``fmus_src/ocean/ocean.c``) draws the same numbers from the same seed.
    """

    turbulence: NDArray[np.float64]
    rng: Noise

    def normals(self) -> list[float]:
        """Return the next three standard normals."""
        g = self.rng
        return [g.normal(), g.normal(), g.normal()]

    def reseed(self, seed: int) -> None:
        """Drive the turbulence from here on by a new stream (its present value is kept).

        The shared generator's rule: stream 1 of the new seed; the same seed changes nothing.
        """
        self.rng.reseed(seed)


@dataclass
class Ocean:
    """Seawater and currents at a position and time.

    Build once (the depth tables are integrated here), then call :meth:`properties`
    and :meth:`current`.
    """

    params: OceanParams = field(default_factory=OceanParams)

    def __post_init__(self) -> None:
        p = self.params
        if not 0 < p.seafloor_depth <= MAX_DEPTH:
            raise ValueError(f"seafloor_depth = {p.seafloor_depth} m is outside (0, {MAX_DEPTH:g}] m")
        if not -90 <= p.latitude_deg <= 90:
            raise ValueError(f"latitude_deg = {p.latitude_deg} is outside [-90, 90]")
        if not p.grid_step > 0:
            raise ValueError("grid_step must be positive")
        z_max = min(MAX_DEPTH, p.seafloor_depth + 200.0)
        self.z = np.arange(0.0, z_max + p.grid_step, p.grid_step)
        self.sp = _interp_knots(p.salinity_knots, self.z)
        press = np.array([saunders_pressure(d, p.latitude_deg) for d in self.z])
        for _ in range(4):  # fixed point: p -> (SA, T, rho, g) -> p
            dbar = press / 1e4
            sa = gsw.SA_from_SP(self.sp, dbar, p.longitude_deg, p.latitude_deg)
            t = temperature_profile(p, self.z, press)
            rho = gsw.rho_t_exact(sa, t, dbar)
            g = gsw.grav(p.latitude_deg, dbar)
            f = rho * g
            press = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(self.z))])
        dbar = press / 1e4
        self.sa = gsw.SA_from_SP(self.sp, dbar, p.longitude_deg, p.latitude_deg)
        self.t = temperature_profile(p, self.z, press)
        self.rho = gsw.rho_t_exact(self.sa, self.t, dbar)
        self.c = gsw.sound_speed_t_exact(self.sa, self.t, dbar)
        self.g = gsw.grav(p.latitude_deg, dbar)
        self.p = press
        # the tables as lists (one bisection, then plain floats per call: a few us, not the
        # six np.interp calls of ~2 us each), and the run's constant current terms
        self._zl = self.z.tolist()
        self._cols = [a.tolist() for a in (self.p, self.rho, self.t, self.sp, self.c, self.g)]
        a, b = math.radians(p.current_direction_deg), math.radians(p.tide_direction_deg)
        self._dir = (math.cos(a), math.sin(a), math.cos(b), math.sin(b))

    def properties(self, depth: float) -> dict[str, float]:
        """Seawater at ``depth`` m (clamped at the surface): p (Pa), rho, T, S, c, g."""
        if not math.isfinite(depth):
            raise ValueError(f"depth is {depth!r}")
        zl = self._zl
        d = min(max(depth, 0.0), zl[-1])
        if depth > MAX_DEPTH:
            raise ValueError(f"depth {depth:.1f} m is beyond the model's validity ({MAX_DEPTH:g} m)")
        i = bisect.bisect_right(zl, d)
        if i >= len(zl):
            vals = [col[-1] for col in self._cols]
        else:  # np.interp's formula: slope * (x - x0) + y0
            z0, dz = zl[i - 1], d - zl[i - 1]
            span = zl[i] - z0
            vals = [(col[i] - col[i - 1]) / span * dz + col[i - 1] for col in self._cols]
        p, rho, t, s, c, g = vals
        return {
            "p": p,
            "rho": rho,
            "T": t,
            "S": s,
            "c": c,
            "g": g,
            "extrapolated": p / 1e4 > GIBBS_FIT_LIMIT_DBAR,
        }

    def new_state(self) -> OceanState:
        """Return a fresh turbulence state drawn from the seeded generator."""
        rng = Noise(self.params.seed)
        sigma = self.params.turbulence_sigma
        n = [rng.normal() for _ in range(3)]
        return OceanState(np.array([sigma * n[0], sigma * n[1], sigma * n[2] * 0.3]), rng)

    def retune_current(self, surface: float, deep: float, direction_deg: float) -> None:
        """Change the current's profile (m/s at the surface and the seabed, its direction)."""
        import dataclasses

        self.params = dataclasses.replace(
            self.params, current_surface=surface, current_deep=deep, current_direction_deg=direction_deg
        )
        a, b = math.radians(direction_deg), math.radians(self.params.tide_direction_deg)
        self._dir = (math.cos(a), math.sin(a), math.cos(b), math.sin(b))

    def mean_current(self, depth: float, t: float) -> NDArray[np.float64]:
        """Profile plus tide, NED, m/s (no turbulence)."""
        return np.array([*self._mean_current(depth, t), 0.0])

    def _mean_current(self, depth: float, t: float) -> tuple[float, float]:
        p = self.params
        d = max(depth, 0.0)
        speed = p.current_deep + (p.current_surface - p.current_deep) * math.exp(-d / p.current_decay_depth)
        ca, sa, cb, sb = self._dir
        tide = p.tide_amplitude * math.cos(2 * math.pi * t / M2_PERIOD + math.radians(p.tide_phase_deg))
        return speed * ca + tide * cb, speed * sa + tide * sb

    def step_turbulence(self, state: OceanState, dt: float) -> None:
        """Advance the Gauss–Markov turbulence by ``dt`` s (exact discretisation)."""
        p = self.params
        if p.turbulence_sigma <= 0:
            state.turbulence[:] = 0.0
            return
        phi = math.exp(-dt / p.turbulence_tau)
        q = p.turbulence_sigma * math.sqrt(1 - phi * phi)
        n = state.normals()
        w = state.turbulence
        w[0] = w[0] * phi + q * n[0]
        w[1] = w[1] * phi + q * n[1]
        w[2] = w[2] * phi + q * n[2] * 0.3

    def current(self, depth: float, t: float, state: OceanState) -> NDArray[np.float64]:
        """Return the current at ``depth`` and time ``t`` with turbulence, NED, m/s."""
        near_bottom = min(max(self.params.seafloor_depth - depth, 0.0), 1.0)  # no flow into the seabed
        n, e = self._mean_current(depth, t)
        w = state.turbulence.tolist()
        return np.array([n + w[0], e + w[1], (0.0 + w[2]) * near_bottom])

"""Navigation sensors at 10 Hz: IMU (FOG grade), DVL (bottom track), quartz pressure sensor.

The noise comes from cosim's shared generator (``components.noise``: the C FMUs draw the
same numbers). Frames: body
FRD, NED world.

IMU: angular rate and specific force from the true motion, ``f = a - g`` in the body
frame with the true, depth-dependent gravity; white noise given as angle/velocity
random walk (per root-hertz), a first-order Gauss–Markov bias instability (sigma, tau),
a turn-on bias drawn once, and temperature and pressure bias coefficients.

DVL: four Janus beams at 25 deg from vertical; bottom lock only when every beam's
slant range is inside [min_range, max_range]; beam velocity noise; the Doppler and
time-of-flight scale error c_assumed / c_true of a DVL that assumes a sound speed.

Pressure sensor: absolute pressure with a fixed offset within the accuracy class
(fraction of full scale), slow linear drift, white noise and quantization to the
resolution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .noise import Noise

__all__ = ["ImuParams", "Imu", "DvlParams", "Dvl", "PressureParams", "PressureSensor", "specific_force"]

DEG = math.pi / 180.0
MICRO_G = 9.80665e-6


def specific_force(
    nu: NDArray[np.float64], nu_dot: NDArray[np.float64], euler: NDArray[np.float64], g: float
) -> NDArray[np.float64]:
    """Return the true specific force in the body frame (m/s^2): a - g, a = v_dot + w x v."""
    u, v, w, p, q, r = (float(x) for x in nu)
    phi, theta = float(euler[0]), float(euler[1])
    ct = math.cos(theta)
    # the body-frame gravity is g times the last row of R(Theta)
    return np.array(
        [
            float(nu_dot[0]) + q * w - r * v + g * math.sin(theta),
            float(nu_dot[1]) + r * u - p * w - g * ct * math.sin(phi),
            float(nu_dot[2]) + p * v - q * u - g * ct * math.cos(phi),
        ]
    )


@dataclass(frozen=True)
class ImuParams:
    """Navigation-grade FOG IMU (PHYSICS.md). Rates in rad/s, accelerations in m/s^2."""

    gyro_arw: float = 0.005 * DEG / 60.0  # 0.005 deg/sqrt(h) in rad/sqrt(s)
    gyro_bias_sigma: float = 0.01 * DEG / 3600.0  # 0.01 deg/h
    gyro_bias_tau: float = 3600.0
    gyro_turn_on: float = 0.005 * DEG / 3600.0
    accel_vrw: float = 20.0 * MICRO_G  # 20 ug/sqrt(Hz)
    accel_bias_sigma: float = 10.0 * MICRO_G
    accel_bias_tau: float = 3600.0
    accel_turn_on: float = 50.0 * MICRO_G
    #: bias per degC from t_cal, and per MPa (no public numbers: small, documented defaults)
    gyro_temp_coeff: float = 0.001 * DEG / 3600.0
    accel_temp_coeff: float = 2.0 * MICRO_G
    accel_pressure_coeff: float = 0.5 * MICRO_G
    t_cal: float = 20.0
    seed: int = 0
    #: rated ranges: a reading beyond is clipped there and flagged (a FOG's +-500 deg/s, +-10 g)
    rate_range: float = 500.0 * DEG
    accel_range: float = 10.0 * 9.80665


@dataclass
class Imu:
    """An IMU sampled every ``dt`` seconds."""

    params: ImuParams = field(default_factory=ImuParams)

    def __post_init__(self) -> None:
        p = self.params
        if min(p.gyro_arw, p.accel_vrw, p.gyro_bias_sigma, p.accel_bias_sigma) < 0:
            raise ValueError("IMU noise parameters must be non-negative")
        if min(p.gyro_bias_tau, p.accel_bias_tau) <= 0:
            raise ValueError("bias correlation times must be positive")
        # cosim's shared generator: the C IMU (fmus_src/imu) draws the same numbers
        self.rng = Noise(p.seed)
        self.gyro_turn_on = np.array([p.gyro_turn_on * z for z in self.rng.normals(3)])
        self.accel_turn_on = np.array([p.accel_turn_on * z for z in self.rng.normals(3)])
        self.gyro_gm = np.array([p.gyro_bias_sigma * z for z in self.rng.normals(3)])
        self.accel_gm = np.array([p.accel_bias_sigma * z for z in self.rng.normals(3)])

    def biases(self, temperature: float, pressure: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Total gyro and accelerometer bias now (rad/s, m/s^2)."""
        p = self.params
        dt_c = temperature - p.t_cal
        bg = self.gyro_turn_on + self.gyro_gm + p.gyro_temp_coeff * dt_c
        ba = (
            self.accel_turn_on
            + self.accel_gm
            + p.accel_temp_coeff * dt_c
            + p.accel_pressure_coeff * pressure / 1e6
        )
        return bg, ba

    def _coefficients(self, dt: float) -> tuple[float, float, float, float, float, float]:
        if getattr(self, "_dt", None) != dt:
            p = self.params
            pg, pa = math.exp(-dt / p.gyro_bias_tau), math.exp(-dt / p.accel_bias_tau)
            self._dt = dt
            self._c = (
                pg,
                p.gyro_bias_sigma * math.sqrt(1 - pg * pg),
                pa,
                p.accel_bias_sigma * math.sqrt(1 - pa * pa),
                p.gyro_arw / math.sqrt(dt),
                p.accel_vrw / math.sqrt(dt),
            )
        return self._c

    def sample(
        self,
        nu: NDArray[np.float64],
        nu_dot: NDArray[np.float64],
        euler: NDArray[np.float64],
        g: float,
        temperature: float,
        pressure: float,
        dt: float,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Advance the bias processes by ``dt`` and return (rate, specific force), body frame."""
        rate, force = self.sample_floats(
            tuple(map(float, nu)), tuple(map(float, nu_dot)), float(euler[0]), float(euler[1]),
            g, temperature, pressure, dt,
        )  # fmt: skip
        return np.array(rate), np.array(force)

    def sample_floats(
        self,
        nu: tuple[float, ...],
        nu_dot: tuple[float, ...],
        phi: float,
        theta: float,
        g: float,
        temperature: float,
        pressure: float,
        dt: float,
    ) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """Do :meth:`sample` in plain floats (the FMU's path: same draws, same numbers)."""
        p = self.params
        pg, qg, pa, qa, ng, na = self._coefficients(dt)
        n = self.rng.normals(12)
        gg = [b * pg + qg * x for b, x in zip(self.gyro_gm.tolist(), n[0:3], strict=True)]
        ga = [b * pa + qa * x for b, x in zip(self.accel_gm.tolist(), n[3:6], strict=True)]
        self.gyro_gm, self.accel_gm = np.array(gg), np.array(ga)
        dt_c = temperature - p.t_cal
        tg = p.gyro_temp_coeff * dt_c
        tc, pc = p.accel_temp_coeff * dt_c, p.accel_pressure_coeff * pressure / 1e6
        u, v, w, pr, q, r = nu
        ct, st = math.cos(theta), math.sin(theta)
        sf = (
            nu_dot[0] + q * w - r * v + g * st,
            nu_dot[1] + r * u - pr * w - g * ct * math.sin(phi),
            nu_dot[2] + pr * v - q * u - g * ct * math.cos(phi),
        )
        on_g, on_a = self._turn_on
        rate = tuple(nu[3 + i] + ((on_g[i] + gg[i]) + tg) + ng * n[6 + i] for i in range(3))
        force = tuple(sf[i] + (((on_a[i] + ga[i]) + tc) + pc) + na * n[9 + i] for i in range(3))
        return rate, force  # type: ignore[return-value]

    def clip(
        self, rate: tuple[float, ...], force: tuple[float, ...]
    ) -> tuple[tuple[float, ...], tuple[float, ...], bool]:
        """Clip a sample to the rated ranges; return (rate, force, within range)."""
        rr, ar = self.params.rate_range, self.params.accel_range
        ok = max(map(abs, rate)) <= rr and max(map(abs, force)) <= ar
        if ok:
            return rate, force, True
        rate = tuple(min(max(x, -rr), rr) for x in rate)
        force = tuple(min(max(x, -ar), ar) for x in force)
        return rate, force, False

    @property
    def _turn_on(self) -> tuple[list[float], list[float]]:
        t = getattr(self, "_turn_on_lists", None)
        if t is None:
            t = self._turn_on_lists = (self.gyro_turn_on.tolist(), self.accel_turn_on.tolist())
        return t


@dataclass(frozen=True)
class DvlParams:
    """Nortek DVL500-6000 class (PHYSICS.md)."""

    beam_angle_deg: float = 25.0
    min_range: float = 0.3
    max_range: float = 200.0
    beam_noise: float = 0.005
    sound_speed_assumed: float = 1500.0
    #: bound of the instrument's own scale-factor error (fraction; drawn once, uniform)
    scale_accuracy: float = 0.001
    seed: int = 0


@dataclass
class Dvl:
    """Bottom-track velocity and altitude from four Janus beams."""

    params: DvlParams = field(default_factory=DvlParams)

    def __post_init__(self) -> None:
        p = self.params
        if not (0 < p.beam_angle_deg < 60 and 0 <= p.min_range < p.max_range and p.sound_speed_assumed > 0):
            raise ValueError("DVL beam angle must be in (0, 60) deg, 0 <= min_range < max_range, c > 0")
        a = math.radians(p.beam_angle_deg)
        s, c = math.sin(a), math.cos(a)
        az = [math.radians(d) for d in (45.0, 135.0, 225.0, 315.0)]
        self._b = [(s * math.cos(z), s * math.sin(z), c) for z in az]
        # the Janus array's pseudo-inverse in closed form, (B^T B)^-1 B^T with B^T B =
        # diag(2 s^2, 2 s^2, 4 c^2): the numbers the C DVL computes
        self._pinv = [
            tuple(math.cos(z) / (2 * s) for z in az),
            tuple(math.sin(z) / (2 * s) for z in az),
            tuple(0.25 / c for _ in az),
        ]
        self.beams, self.pinv = np.array(self._b), np.array(self._pinv)
        self.rng = Noise(p.seed)  # cosim's shared generator: the C DVL draws the same
        lo, hi = -p.scale_accuracy, p.scale_accuracy
        self.scale_error = lo + (hi - lo) * self.rng.uniform()

    def measure(
        self, nu: NDArray[np.float64], euler: NDArray[np.float64], altitude: float, sound_speed: float
    ) -> tuple[NDArray[np.float64], float, bool]:
        """Return (velocity in the body frame, altitude, valid) for a flat seabed ``altitude`` below."""
        vel, alt, valid = self.measure_floats(
            float(nu[0]), float(nu[1]), float(nu[2]), float(euler[0]), float(euler[1]), altitude, sound_speed
        )
        return np.array(vel), alt, valid

    def measure_floats(
        self, u: float, v: float, w: float, phi: float, theta: float, altitude: float, sound_speed: float
    ) -> tuple[tuple[float, float, float], float, bool]:
        """Do :meth:`measure` in plain floats (the FMU's path)."""
        p = self.params
        noise = self.rng.normals(4)  # drawn every sample, locked or not (as the C DVL draws them)
        ct = math.cos(theta)
        # the down component, in NED, of each beam: the beams dotted with R's last row
        r0, r1, r2 = -math.sin(theta), ct * math.sin(phi), ct * math.cos(phi)
        down = [b0 * r0 + b1 * r1 + b2 * r2 for b0, b1, b2 in self._b]
        if not altitude > 0 or min(down) <= 1e-6:
            return (0.0, 0.0, 0.0), 0.0, False
        ranges = [altitude / d for d in down]
        if min(ranges) < p.min_range or max(ranges) > p.max_range:
            return (0.0, 0.0, 0.0), 0.0, False
        c_ratio = p.sound_speed_assumed / sound_speed
        bn = p.beam_noise
        vb = [b0 * u + b1 * v + b2 * w + bn * n for (b0, b1, b2), n in zip(self._b, noise, strict=True)]
        k = c_ratio * (1.0 + self.scale_error)
        vel = tuple((q0 * vb[0] + q1 * vb[1] + q2 * vb[2] + q3 * vb[3]) * k for q0, q1, q2, q3 in self._pinv)
        return vel, altitude * c_ratio, True  # type: ignore[return-value]


@dataclass(frozen=True)
class PressureParams:
    """Quartz pressure sensor, 70 MPa full scale (PHYSICS.md)."""

    full_scale: float = 70e6
    accuracy: float = 1e-4  # fraction of full scale (0.01 % FS), bound of the fixed offset
    resolution: float = 1e-8  # fraction of full scale
    noise: float = 2e-8  # fraction of full scale, per sample
    drift_per_year: float = 2e-5  # fraction of full scale
    seed: int = 0


@dataclass
class PressureSensor:
    """Absolute pressure in Pa."""

    params: PressureParams = field(default_factory=PressureParams)

    def __post_init__(self) -> None:
        p = self.params
        if not (p.full_scale > 0 and p.resolution >= 0 and p.accuracy >= 0 and p.noise >= 0):
            raise ValueError("pressure sensor parameters must be positive")
        self.rng = Noise(p.seed)  # cosim's shared generator: the C sensor draws the same
        lo, hi = -p.accuracy, p.accuracy
        self.offset = (lo + (hi - lo) * self.rng.uniform()) * p.full_scale

    def measure(self, p_abs: float, t: float) -> float:
        """Return the reading at time ``t`` (s) of absolute pressure ``p_abs`` (Pa).

        Within [0, full_scale]; beyond its rated range the gauge reads its full scale (see
        :meth:`in_range`).
        """
        p = self.params
        drift = p.drift_per_year * p.full_scale * t / (365.25 * 86400)
        x = p_abs + self.offset + drift + p.noise * p.full_scale * self.rng.normal()
        q = p.resolution * p.full_scale
        x = round(x / q) * q if q > 0 else x
        return float(min(max(x, 0.0), p.full_scale))

    def in_range(self, p_abs: float) -> bool:
        """Whether ``p_abs`` lies within the rated range (a reading beyond it is saturated, not valid)."""
        return 0.0 <= p_abs <= self.params.full_scale


@dataclass(frozen=True)
class UsblParams:
    """The support ship's ultra-short-baseline acoustic positioning of the vehicle.

    The ship's transceiver, at ``ship`` (NED, m), pings the vehicle's transponder; a fix
    arrives one acoustic round trip (2 x slant range / sound speed) after the ping, and the
    next ping goes out then, so fixes come about every 8 s at 6000 m. Accuracy is a fraction
    of the slant range (0.2 % for a deep-water USBL, a few metres at 6000 m) with a floor.
    The vehicle receives the fix (modem) with the position at the ping time.
    """

    ship: tuple[float, float, float] = (0.0, 0.0, 0.0)
    accuracy: float = 2e-3  # 1-sigma horizontal error per axis, of slant range
    floor: float = 0.5  # m
    sound_speed: float = 1500.0  # m/s
    min_interval: float = 1.0  # s, the ship's ping rate at short range
    seed: int = 0
    #: rated slant range (m): a full-ocean-depth system's; beyond it no reply comes back
    max_range: float = 11500.0
    #: probability that a ping gets no usable reply (multipath, noise), drawn per ping
    dropout: float = 0.0


@dataclass
class Usbl:
    """Horizontal position fixes (north, east) with their standard deviation."""

    params: UsblParams = field(default_factory=UsblParams)

    def __post_init__(self) -> None:
        p = self.params
        if not (p.accuracy >= 0 and p.floor > 0 and p.sound_speed > 0 and p.min_interval > 0):
            raise ValueError("USBL accuracy >= 0, floor, sound speed and ping interval > 0 are required")
        self.rng = Noise(p.seed)  # cosim's shared generator: the C USBL draws the same
        self.pending: tuple[float, float, float, float] | None = None  # arrival time, n, e, sigma
        self.next_ping = 0.0
        self.in_range = True
        self.dropped = 0  # pings without a fix (out of range or lost)

    def slant(self, position: NDArray[np.float64]) -> float:
        """Return the slant range (m) from the ship's transceiver to ``position``.

        In plain floats, as the C USBL computes it.
        """
        sx, sy, sz = self.params.ship
        dx, dy, dz = float(position[0]) - sx, float(position[1]) - sy, float(position[2]) - sz
        return math.sqrt(dx * dx + dy * dy + dz * dz)

    def sigma(self, position: NDArray[np.float64]) -> float:
        """Return the standard deviation (m, per horizontal axis) of a fix at ``position``."""
        return max(self.params.floor, self.params.accuracy * self.slant(position))

    def step(self, t: float, position: NDArray[np.float64]) -> tuple[float, float, float] | None:
        """Advance to time ``t`` with the true ``position``; return a fix (n, e, sigma) if one arrives."""
        p = self.params
        fix = None
        if self.pending is not None and t >= self.pending[0]:
            fix = self.pending[1:]
            self.pending = None
        if self.pending is None and t >= self.next_ping:
            slant = self.slant(position)
            arrival = t + max(p.min_interval, 2.0 * slant / p.sound_speed)
            self.next_ping = arrival
            self.in_range = slant <= p.max_range
            lost = p.dropout > 0 and self.rng.uniform() < p.dropout
            if self.in_range and not lost:
                s = max(p.floor, p.accuracy * slant)  # self.sigma(position)
                n, e = (float(position[i]) + s * self.rng.normal() for i in (0, 1))
                self.pending = (arrival, n, e, s)
            else:
                self.dropped += 1
        return fix

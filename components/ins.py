"""Inertial navigation: an error-state EKF fusing IMU, DVL and pressure depth.

Nominal state: position and velocity in NED, attitude (rotation body -> NED), gyro
and accelerometer biases, the DVL's scale-factor error and the depth bias of the
pressure channel. The 17-element error state is

    [dp (3), dv (3), dtheta (3, body frame), dbg (3), dba (3), ds, dbz]

with R_true = R_hat Exp(dtheta). The IMU drives the prediction at its rate; the DVL
bottom-track velocity (corrected for sound speed, when a sound-velocity measurement is
given) and the depth from pressure are the measurements; a position fix may be given
at the surface. Depth comes from pressure through a conversion chosen by parameter, so
that the error of a naive rho*g*z conversion can be studied:

- ``naive``: z = p / (rho0 g0), rho0 = 1025 kg/m^3, g0 = 9.81 m/s^2 (1.6 % short at 6000 m);
- ``unesco``: Fofonoff & Millard (1983) eq. 25, a standard ocean;
- ``teos10``: ``gsw.z_from_p`` (TEOS-10 standard ocean);
- ``profile``: the hydrostatic integration of a nominal T/S profile (as from a CTD cast).

Without position fixes, heading and the DVL scale are not observable: the filter's
covariance grows accordingly, and horizontal error grows with distance travelled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .depth import DEPTH_METHODS, depth_from_pressure
from .frames import euler_of, rotation
from .ins_casadi import functions as _functions
from .ins_casadi import param_vector
from .sensors import DEG, MICRO_G

__all__ = ["InsParams", "Ins", "depth_from_pressure", "DEPTH_METHODS", "so3_exp", "so3_log"]

#: process noise multiplier for an IMU sample its sensor flags saturated (clipped)
SATURATED_QSCALE = 1.0e4
N = 17
NX = 23


def skew(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Cross-product matrix: skew(a) @ b == a x b."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def so3_exp(w: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrix of the rotation vector ``w`` (Rodrigues)."""
    th = math.sqrt(float(w @ w))
    k = skew(w)
    if th < 1e-9:
        return np.eye(3) + k + 0.5 * k @ k
    return np.eye(3) + math.sin(th) / th * k + (1 - math.cos(th)) / th**2 * k @ k


def so3_log(r: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation vector of the rotation matrix ``r``."""
    c = min(1.0, max(-1.0, (np.trace(r) - 1) / 2))
    th = math.acos(c)
    v = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    if th < 1e-9:
        return 0.5 * v
    return th / (2 * math.sin(th)) * v


#: ZYX Euler angles to and from rotation matrices (kept under the names the tests use)
euler_to_r = rotation
r_to_euler = euler_of


@dataclass(frozen=True)
class InsParams:
    """Filter tuning: the sensor grades it assumes (defaults match components.sensors)."""

    latitude_deg: float = 36.0
    gyro_noise: float = 0.005 * DEG / 60.0
    accel_noise: float = 20.0 * MICRO_G
    gyro_bias_sigma: float = 0.011 * DEG / 3600.0
    gyro_bias_tau: float = 3600.0
    accel_bias_sigma: float = 51.0 * MICRO_G
    accel_bias_tau: float = 3600.0
    dvl_beam_noise: float = 0.005
    dvl_beam_angle_deg: float = 25.0
    dvl_scale_sigma: float = 0.001 / math.sqrt(3)
    dvl_sound_speed_assumed: float = 1500.0
    correct_sound_speed: bool = True
    pressure_noise: float = 1.4
    #: floor of the depth measurement's standard deviation (m): lever arm, dynamic pressure
    depth_sigma_floor: float = 0.01
    pressure_bias_sigma: float = 7000.0 / math.sqrt(3)
    depth_method: str = "profile"
    init_position_sigma: float = 2.0
    init_velocity_sigma: float = 0.05
    init_roll_pitch_sigma: float = 0.01 * DEG
    init_heading_sigma: float = 0.1 * DEG
    gravity0: float = 9.7982
    gravity_gradient: float = 2.21e-6  # (m/s^2) per m of depth


@dataclass
class Ins:
    """The filter. Call :meth:`initialize`, then :meth:`predict` and the updates."""

    params: InsParams = field(default_factory=InsParams)

    def __post_init__(self) -> None:
        p = self.params
        if p.depth_method not in DEPTH_METHODS:
            raise ValueError(f"unknown depth method '{p.depth_method}'; use one of {DEPTH_METHODS}")
        a = math.radians(p.dvl_beam_angle_deg)
        sxy = p.dvl_beam_noise / (math.sqrt(2.0) * math.sin(a))
        sz = p.dvl_beam_noise / (2.0 * math.cos(a))
        self.r_dvl = np.diag([sxy**2, sxy**2, sz**2])
        #: nominal state: pos (3), vel (3), rot (9, row-major body->NED), bg (3), ba (3), scale, bz
        self.xn = np.zeros(NX)
        self.xn[6:15] = np.eye(3).ravel()
        self.cov = np.eye(N)
        self.dvl_used = False
        self._casadi = _functions() if self.compiled else None
        self._p = param_vector(p)

    #: run the CasADi expressions of the C FMU (components.ins_casadi); False: the numpy reference
    compiled: bool = True

    # views on the nominal state
    pos = property(lambda self: self.xn[0:3], lambda self, v: self.xn.__setitem__(slice(0, 3), v))
    vel = property(lambda self: self.xn[3:6], lambda self, v: self.xn.__setitem__(slice(3, 6), v))
    rot = property(
        lambda self: self.xn[6:15].reshape(3, 3),
        lambda self, v: self.xn.__setitem__(slice(6, 15), np.asarray(v).ravel()),
    )
    bg = property(lambda self: self.xn[15:18], lambda self, v: self.xn.__setitem__(slice(15, 18), v))
    ba = property(lambda self: self.xn[18:21], lambda self, v: self.xn.__setitem__(slice(18, 21), v))
    scale = property(lambda self: float(self.xn[21]), lambda self, v: self.xn.__setitem__(21, v))
    bz = property(lambda self: float(self.xn[22]), lambda self, v: self.xn.__setitem__(22, v))

    def initialize(self, position: NDArray[np.float64], euler: NDArray[np.float64]) -> None:
        """Start at rest at ``position`` (the surface fix), with attitude from the AHRS."""
        p = self.params
        self.pos = np.array(position, dtype=float)
        self.vel = np.zeros(3)
        self.rot = euler_to_r(*euler)
        self.bg = np.zeros(3)
        self.ba = np.zeros(3)
        self.scale = 0.0
        self.bz = 0.0
        dzdp = 1.0 / (1030.0 * 9.8)
        sig = np.concatenate(
            [
                [p.init_position_sigma] * 3,
                [p.init_velocity_sigma] * 3,
                [p.init_roll_pitch_sigma] * 2,
                [p.init_heading_sigma],
                [p.gyro_bias_sigma] * 3,
                [p.accel_bias_sigma] * 3,
                [p.dvl_scale_sigma],
                [p.pressure_bias_sigma * dzdp],
            ]
        )
        self.cov = np.diag(sig**2)

    def gravity(self) -> float:
        """Return the filter's gravity model at its depth estimate."""
        return self.params.gravity0 + self.params.gravity_gradient * min(max(self.pos[2], 0.0), 11000.0)

    def predict(
        self, omega: NDArray[np.float64], force: NDArray[np.float64], dt: float, qscale: float = 1.0
    ) -> None:
        """Propagate with one IMU sample (body rate rad/s, specific force m/s^2) over ``dt`` s.

        ``qscale`` multiplies the process noise (more than 1: a saturated IMU sample, trusted less).
        """
        if self._casadi is not None:
            xn, cov = self._casadi["predict"](self.xn, self.cov.ravel(), omega, force, dt, qscale, self._p)
            self._store(xn, cov)
            return
        p = self.params
        w = omega - self.bg
        f = force - self.ba
        r = self.rot.copy()
        a = r @ f + np.array([0.0, 0.0, self.gravity()])
        self.pos = self.pos + self.vel * dt + 0.5 * a * dt * dt
        self.vel = self.vel + a * dt
        self.rot = r @ so3_exp(w * dt)
        fm = np.zeros((N, N))
        fm[0:3, 3:6] = np.eye(3)
        fm[3:6, 6:9] = -r @ skew(f)
        fm[3:6, 12:15] = -r
        fm[6:9, 6:9] = -skew(w)
        fm[6:9, 9:12] = -np.eye(3)
        fm[9:12, 9:12] = -np.eye(3) / p.gyro_bias_tau
        fm[12:15, 12:15] = -np.eye(3) / p.accel_bias_tau
        fdt = fm * dt
        phi = np.eye(N) + fdt + 0.5 * fdt @ fdt
        q = np.zeros(N)
        q[3:6] = p.accel_noise**2
        q[6:9] = p.gyro_noise**2
        q[9:12] = 2 * p.gyro_bias_sigma**2 / p.gyro_bias_tau
        q[12:15] = 2 * p.accel_bias_sigma**2 / p.accel_bias_tau
        self.cov = phi @ self.cov @ phi.T + np.diag(q * (dt * qscale))
        self.cov = 0.5 * (self.cov + self.cov.T)

    def _update(self, residual: NDArray[np.float64], h: NDArray[np.float64], rm: NDArray[np.float64]) -> None:
        pc = self.cov
        s = h @ pc @ h.T + rm
        k = np.linalg.solve(s, h @ pc).T
        dx = k @ residual
        ikh = np.eye(N) - k @ h
        self.cov = ikh @ pc @ ikh.T + k @ rm @ k.T  # Joseph form
        self.pos = self.pos + dx[0:3]
        self.vel = self.vel + dx[3:6]
        self.rot = self.rot @ so3_exp(dx[6:9])
        self.bg = self.bg + dx[9:12]
        self.ba = self.ba + dx[12:15]
        self.scale = self.scale + dx[15]
        self.bz = self.bz + dx[16]

    def update_dvl(self, v_body: NDArray[np.float64], sound_speed: float | None = None) -> float:
        """Fuse a DVL velocity (body frame, m/s); return its normalized innovation squared."""
        p = self.params
        y = np.asarray(v_body, dtype=float)
        if p.correct_sound_speed and sound_speed:
            y = y * sound_speed / p.dvl_sound_speed_assumed
        self.dvl_used = True
        if self._casadi is not None:
            xn, cov, nis = self._casadi["dvl"](self.xn, self.cov.ravel(), y, self._p)
            self._store(xn, cov)
            return float(nis)
        vb = self.rot.T @ self.vel
        k = 1.0 + self.scale
        h = np.zeros((3, N))
        h[:, 3:6] = k * self.rot.T
        h[:, 6:9] = k * skew(vb)
        h[:, 15] = vb
        res = y - k * vb
        s = h @ self.cov @ h.T + self.r_dvl
        nis = float(res @ np.linalg.solve(s, res))
        self._update(res, h, self.r_dvl)
        self.dvl_used = True
        return nis

    def update_depth(self, p_abs: float) -> float:
        """Fuse a pressure reading (Pa, absolute) as depth; return the depth used (m)."""
        p = self.params
        z = depth_from_pressure(p_abs, p.depth_method, p.latitude_deg)
        sz = p.pressure_noise / (1030.0 * 9.8)
        if self._casadi is not None:
            xn, cov = self._casadi["depth"](self.xn, self.cov.ravel(), z, self._p)
            self._store(xn, cov)
            return z
        h = np.zeros((1, N))
        h[0, 2] = 1.0
        h[0, 16] = 1.0
        self._update(np.array([z - (self.pos[2] + self.bz)]), h, np.array([[sz**2 + p.depth_sigma_floor**2]]))
        return z

    def step(
        self,
        omega: NDArray[np.float64],
        force: NDArray[np.float64],
        dt: float,
        v_body: NDArray[np.float64] | None,
        sound_speed: float | None,
        p_abs: float,
        p_valid: bool = True,
        imu_valid: bool = True,
    ) -> float:
        """Predict, fuse the DVL velocity (None: no bottom lock) and the depth, in one call.

        The same as :meth:`predict`, :meth:`update_dvl` and :meth:`update_depth` in turn;
        returns the depth measured. A pressure reading the sensor flags out of its range
        (``p_valid`` false) is not fused; a saturated IMU sample (``imu_valid`` false) is
        propagated with :data:`SATURATED_QSCALE` times the process noise.
        """
        p = self.params
        z = depth_from_pressure(p_abs, p.depth_method, p.latitude_deg)
        self.dvl_used = v_body is not None
        qscale = 1.0 if imu_valid else SATURATED_QSCALE
        if self._casadi is None:
            self.predict(omega, force, dt, qscale)
            if v_body is not None:
                self.update_dvl(v_body, sound_speed)
            if p_valid:
                self.update_depth(p_abs)
            return z
        if v_body is None:
            y, valid = np.zeros(3), 0.0
        else:
            scale = sound_speed / p.dvl_sound_speed_assumed if p.correct_sound_speed and sound_speed else 1.0
            y, valid = np.asarray(v_body, dtype=float) * scale, 1.0
        step = self._casadi["step"]
        xn, cov, _ = step(
            self.xn, self.cov.ravel(), omega, force, dt, qscale, y, valid, z, float(p_valid), self._p
        )
        self._store(xn, cov)
        return z

    def _store(self, xn: object, cov: object) -> None:
        self.xn[:] = np.asarray(xn, dtype=float).ravel()
        self.cov = np.asarray(cov, dtype=float).reshape(N, N)

    def update_level(self, roll: float, pitch: float, sigma: float) -> None:
        """Fuse roll and pitch from the gravity-referenced AHRS (rad), standard deviation ``sigma``.

        A free-inertial mechanization on a flat Earth has no Schuler loop, so a tilt error
        would grow position errors without bound; levelling against the AHRS keeps the
        tilt at the AHRS's accuracy, as Schuler tuning and level damping do in a real INS.
        """
        if self._casadi is not None:
            self._store(*self._casadi["level"](self.xn, self.cov.ravel(), roll, pitch, sigma))
            return
        r = self.rot
        e0 = r_to_euler(r)
        h = np.zeros((2, N))
        for j in range(3):  # d(roll, pitch) / d(rotation error j): R' = R (I + [e_j]x)
            e = np.zeros(3)
            e[j] = 1.0
            d = r[2, :] @ skew(e)
            h[0, 6 + j] = (r[2, 2] * d[1] - r[2, 1] * d[2]) / (r[2, 1] ** 2 + r[2, 2] ** 2)
            h[1, 6 + j] = -d[0] / math.sqrt(1.0 - r[2, 0] ** 2)
        res = np.array([roll, pitch]) - e0[:2]
        self._update(res, h, np.eye(2) * sigma**2)

    def update_position(self, north: float, east: float, sigma: float) -> None:
        """Fuse a horizontal position fix (m) with standard deviation ``sigma``."""
        if self._casadi is not None:
            self._store(*self._casadi["position"](self.xn, self.cov.ravel(), north, east, sigma))
            return
        h = np.zeros((2, N))
        h[0, 0] = h[1, 1] = 1.0
        self._update(np.array([north, east]) - self.pos[:2], h, np.eye(2) * sigma**2)

    @property
    def euler(self) -> NDArray[np.float64]:
        """Estimated attitude (phi, theta, psi)."""
        return r_to_euler(self.rot)

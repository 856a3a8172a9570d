"""Pressure and temperature compression of the vehicle: volume, buoyancy, CB and CG.

Each material class i has a volume V_i(p, T) = V_i0 (1 - p/K_i)(1 + beta_i (T_v - T0)),
with the vehicle's bulk temperature T_v following the water with a first-order lag.
Buoyancy is rho g sum V_i (plus the descent weight's displaced water while it is
carried); the centre of buoyancy is the volume-weighted centroid, so differential
compression (foam high, oil low) moves it. Releasing the descent weight is a mass
change: the CG moves and the in-water weight drops.

Body frame FRD (z down), positions relative to the body origin (the surface centre of
buoyancy). Nominal values: PHYSICS.md (foam 55 %, 3.0 GPa; housings 20 %, 9 GPa;
oil-compensated 10 %, 1.6 GPa; solid metal 15 %, 80 GPa).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

__all__ = ["Material", "VehicleMass", "Compression", "neutral_volume", "DEFAULT_MATERIALS"]


@dataclass(frozen=True)
class Material:
    """One material class.

    Volume fraction, bulk modulus (Pa), volumetric thermal expansion (1/K) and the
    centroid of its volume in the body frame (m).
    """

    name: str
    fraction: float
    bulk_modulus: float
    thermal_expansion: float
    centroid: tuple[float, float, float]


#: Syntactic foam high in the frame, oil-compensated parts and solid metal low.
DEFAULT_MATERIALS: tuple[Material, ...] = (
    Material("foam", 0.55, 3.0e9, 4.5e-5, (0.0, 0.0, -0.12)),
    Material("housings", 0.20, 9.0e9, 6.9e-5, (0.0, 0.0, 0.05)),
    Material("oil", 0.10, 1.6e9, 7.0e-4, (0.0, 0.0, 0.15)),
    Material("solid", 0.15, 80.0e9, 3.6e-5, (0.0, 0.0, 0.22)),
)


@dataclass(frozen=True)
class VehicleMass:
    """Dry mass and CG, and the droppable descent weight."""

    mass: float = 250.0
    cg: tuple[float, float, float] = (0.0, 0.0, 0.05)
    weight_mass: float = 30.0
    weight_density: float = 7850.0
    weight_position: tuple[float, float, float] = (0.0, 0.0, 0.35)


def neutral_volume(mass: float, rho: float, g: float, surplus: float = 0.0) -> float:
    """Displacement (m^3) that makes a vehicle of ``mass`` buoyant by ``surplus`` N."""
    return (mass * g + surplus) / (rho * g)


@dataclass
class Compression:
    """The compression model of one vehicle.

    Parameters
    ----------
    volume0
        Displaced volume at zero sea pressure and ``t_ref`` (m^3).
    materials
        Material classes; fractions must sum to 1.
    mass
        Masses and positions.
    t_ref
        Temperature at which ``volume0`` holds (degC).
    thermal_tau
        Time constant of the vehicle's bulk temperature following the water (s).
    """

    volume0: float
    materials: tuple[Material, ...] = DEFAULT_MATERIALS
    mass: VehicleMass = field(default_factory=VehicleMass)
    t_ref: float = 20.0
    thermal_tau: float = 900.0

    def __post_init__(self) -> None:
        total = sum(m.fraction for m in self.materials)
        if abs(total - 1.0) > 1e-9:
            raise ValueError(f"material volume fractions sum to {total}, not 1")
        for m in self.materials:
            if not (m.bulk_modulus > 0 and m.fraction >= 0):
                raise ValueError(f"material '{m.name}' needs a positive bulk modulus and fraction >= 0")
        if not (self.volume0 > 0 and self.mass.mass > 0):
            raise ValueError("volume0 and mass must be positive")
        self.fractions = np.array([m.fraction for m in self.materials])
        self.k = np.array([m.bulk_modulus for m in self.materials])
        self.beta = np.array([m.thermal_expansion for m in self.materials])
        self.centroids = np.array([m.centroid for m in self.materials], dtype=float)

    def volumes(self, p: float, t_vehicle: float) -> NDArray[np.float64]:
        """Volume of each material class (m^3) at sea pressure ``p`` (Pa)."""
        return (
            self.volume0 * self.fractions * (1.0 - p / self.k) * (1.0 + self.beta * (t_vehicle - self.t_ref))
        )

    def weight_volume(self) -> float:
        """Displaced volume of the descent weight (m^3); steel is taken as incompressible."""
        return self.mass.weight_mass / self.mass.weight_density

    def evaluate(self, p: float, rho: float, g: float, t_vehicle: float, weight_on: bool) -> dict[str, float]:
        """Buoyancy and mass properties.

        Returns V (m^3), B (N), m (kg), W (N), net (B - W, N, positive = rises),
        r_B and r_G (m, body frame) as ``rB.x`` ... ``rG.z``.
        """
        vols = self.volumes(p, t_vehicle)
        v_total = float(vols.sum())
        moment = vols @ self.centroids
        m = self.mass.mass
        mg = np.array(self.mass.cg) * m
        if weight_on:
            vw = self.weight_volume()
            moment = moment + vw * np.array(self.mass.weight_position)
            v_total += vw
            m += self.mass.weight_mass
            mg = mg + self.mass.weight_mass * np.array(self.mass.weight_position)
        rb = moment / v_total
        rg = mg / m
        b = rho * g * v_total
        w = m * g
        return {
            "V": v_total,
            "B": b,
            "m": m,
            "W": w,
            "net": b - w,
            "rB.x": float(rb[0]),
            "rB.y": float(rb[1]),
            "rB.z": float(rb[2]),
            "rG.x": float(rg[0]),
            "rG.y": float(rg[1]),
            "rG.z": float(rg[2]),
        }

    def step_temperature(self, t_vehicle: float, t_water: float, dt: float) -> float:
        """Return the vehicle's bulk temperature after ``dt`` s (exact first-order lag)."""
        if self.thermal_tau <= 0:
            return t_water
        a = math.exp(-dt / self.thermal_tau)
        return t_water + (t_vehicle - t_water) * a

    def effective_bulk_modulus(self) -> float:
        """Vehicle bulk modulus (Pa): 1/K = sum f_i / K_i."""
        return 1.0 / float(np.sum(self.fractions / self.k))

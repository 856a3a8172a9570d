"""Compression FMU: volume, buoyancy, centre of buoyancy and of gravity vs pressure and temperature."""

from components.compression import DEFAULT_MATERIALS, Compression, Material, VehicleMass, neutral_volume
from fmus_src.common.runtime import ComponentFmu, FmuInputError, Var

_M = VehicleMass()
_IN = ("p", "rho", "T", "g", "release_weight")


def _material_vars():
    out = []
    for m in DEFAULT_MATERIALS:
        out += [
            Var(
                f"{m.name}.fraction",
                "parameter",
                start=m.fraction,
                unit="1",
                min=0.0,
                max=1.0,
                description=f"share of the displacement of the {m.name} class",
            ),
            Var(
                f"{m.name}.K",
                "parameter",
                start=m.bulk_modulus,
                unit="Pa",
                min=1e6,
                description=f"bulk modulus of the {m.name} class",
            ),
            Var(
                f"{m.name}.beta",
                "parameter",
                start=m.thermal_expansion,
                unit="1",
                min=0.0,
                description=f"volumetric thermal expansion of the {m.name} class, 1/K",
            ),
            Var(
                f"{m.name}.z",
                "parameter",
                start=m.centroid[2],
                unit="m",
                description=f"height (z, down) of the {m.name} volume centroid, body frame",
            ),
        ]
    return tuple(out)


#: a full-ocean-depth syntactic foam (11 000 m service, with margin): 120 MPa
FOAM_RATED_PRESSURE = 120e6


class FoamCrushed(FmuInputError):
    """The sea pressure exceeded the foam's rating."""


class CompressionFmu(ComponentFmu):
    """Buoyancy of the compressible vehicle, and the droppable descent weight."""

    STEP_SIZE = 1.0
    VARIABLES = (
        Var("p", "input", start=0.0, unit="Pa", description="sea pressure"),
        Var("rho", "input", start=1024.385, unit="kg/m3", description="water density"),
        Var("T", "input", start=20.0, unit="degC", description="water temperature"),
        Var("g", "input", start=9.798, unit="m/s2", description="gravity"),
        Var("release_weight", "input", type="Boolean", start=False, description="drop the descent weight"),
        Var("V", "output", unit="m3", depends_on=_IN, description="displaced volume"),
        Var("B", "output", unit="N", depends_on=_IN, description="buoyancy force"),
        Var("m", "output", unit="kg", depends_on=("release_weight",), description="mass"),
        Var("W", "output", unit="N", depends_on=("g", "release_weight"), description="weight"),
        Var("net", "output", unit="N", depends_on=_IN, description="B - W, positive rises"),
        Var("rB.x", "output", unit="m", depends_on=_IN),
        Var("rB.y", "output", unit="m", depends_on=_IN),
        Var("rB.z", "output", unit="m", depends_on=_IN),
        Var("rG.x", "output", unit="m", depends_on=("release_weight",)),
        Var("rG.y", "output", unit="m", depends_on=("release_weight",)),
        Var("rG.z", "output", unit="m", depends_on=("release_weight",)),
        Var("T_vehicle", "output", unit="degC", description="bulk temperature of the vehicle"),
        Var("weight_released", "output", type="Boolean", depends_on=("release_weight",)),
        Var("mass", "parameter", start=_M.mass, unit="kg", min=1e-3, description="dry mass"),
        Var("cg.x", "parameter", start=_M.cg[0], unit="m"),
        Var("cg.y", "parameter", start=_M.cg[1], unit="m"),
        Var("cg.z", "parameter", start=_M.cg[2], unit="m"),
        Var(
            "volume0",
            "parameter",
            start=0.0,
            unit="m3",
            min=0.0,
            description="displacement at the surface and t_ref; 0: trim to surplus_buoyancy at the surface",
        ),
        Var(
            "surplus_buoyancy",
            "parameter",
            start=15.0,
            unit="N",
            description="buoyancy minus weight at the surface when volume0 = 0 (without the descent weight)",
        ),
        Var("surface_rho", "parameter", start=1024.385, unit="kg/m3", min=900.0, max=1100.0),
        Var("surface_g", "parameter", start=9.798193, unit="m/s2", min=9.7, max=9.9),
        Var("t_ref", "parameter", start=20.0, unit="degC"),
        Var("thermal_tau", "parameter", start=900.0, unit="s", min=0.0),
        Var("weight_mass", "parameter", start=_M.weight_mass, unit="kg", min=0.0),
        Var("weight_density", "parameter", start=_M.weight_density, unit="kg/m3", min=1.0),
        Var("weight.z", "parameter", start=_M.weight_position[2], unit="m"),
        Var("weight_attached", "parameter", type="Boolean", start=True, description="carry it at the start"),
        Var(
            "foam.rated_pressure",
            "parameter",
            start=FOAM_RATED_PRESSURE,
            unit="Pa",
            min=1e5,
            description="sea pressure the syntactic foam is rated to; beyond it the foam crushes (a failure)",
        ),
        Var(
            "foam_margin", "output", unit="Pa", description="the foam's rated pressure less the sea pressure"
        ),
        *_material_vars(),
    )

    def initialize(self):
        v = self.v
        mats = tuple(
            Material(
                m.name,
                v[f"{m.name}.fraction"],
                v[f"{m.name}.K"],
                v[f"{m.name}.beta"],
                (m.centroid[0], m.centroid[1], v[f"{m.name}.z"]),
            )
            for m in DEFAULT_MATERIALS
        )
        mass = VehicleMass(
            v["mass"],
            (v["cg.x"], v["cg.y"], v["cg.z"]),
            v["weight_mass"],
            v["weight_density"],
            (0.0, 0.0, v["weight.z"]),
        )
        vol = v["volume0"] or neutral_volume(
            v["mass"], v["surface_rho"], v["surface_g"], v["surplus_buoyancy"]
        )
        self.model = Compression(vol, mats, mass, v["t_ref"], v["thermal_tau"])
        self.t_vehicle = v["T"]
        self.released = not v["weight_attached"]
        self._publish()

    def _publish(self):
        v = self.v
        rated = v["foam.rated_pressure"]
        if v["p"] > rated:
            raise FoamCrushed(
                f"the syntactic foam is rated to {rated / 1e6:.1f} MPa and the sea pressure is "
                f"{v['p'] / 1e6:.1f} MPa: it crushes and the vehicle loses its buoyancy (lost). Fit a "
                "foam rated for the dive (compression.foam.rated_pressure) or dive shallower."
            )
        v["foam_margin"] = rated - v["p"]
        self.released = self.released or bool(v["release_weight"])
        out = self.model.evaluate(v["p"], v["rho"], v["g"], self.t_vehicle, not self.released)
        for k, x in out.items():
            v[k] = x
        v["T_vehicle"] = self.t_vehicle
        v["weight_released"] = self.released

    def step(self, t, dt):
        self.t_vehicle = self.model.step_temperature(self.t_vehicle, self.v["T"], dt)
        self._publish()

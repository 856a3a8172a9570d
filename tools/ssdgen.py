"""Write a SystemStructure.ssd from a short Python description, taking every connector's
kind, type and unit from the built FMUs (so the SSD's contract matches them).

Used to (re)write the scenario sources under scenarios/; run after `cosim build`:

    python tools/ssdgen.py descent
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from cosim.fmi import load_model  # noqa: E402
from cosim.units import BASE_UNITS, BUILTIN_UNITS  # noqa: E402


@dataclass
class Scenario:
    """Components (name -> (fmu, step)), connections, experiment and a description."""

    name: str
    description: str
    components: dict[str, tuple[str, float]]
    connections: list[tuple[str, str, str, str]] = field(default_factory=list)
    stop_time: float = 600.0
    base_step: float = 0.1
    #: a Boolean output that ends the run when true (the master annotation's stopWhen)
    stop_when: str | None = None
    #: the summary and plot functions ("module:function") of the master annotation
    summary: str | None = None
    plot: str | None = None
    #: the Foxglove scene ("module:Class") of the master annotation
    scene: str | None = None

    def connect(self, src: str, dst: str, *names: str, rename: dict[str, str] | None = None) -> None:
        """Connect ``src.n`` to ``dst.n`` (or ``dst.rename[n]``) for each name."""
        for n in names:
            self.connections.append((src, n, dst, (rename or {}).get(n, n)))


#: connector name prefix -> the frame its vector is expressed in (the cosim:Contract's frame)
FRAMES = (
    (("eta_hat.", "eta.", "wp.", "vel.", "current.", "fix.", "attitude."), "NED"),
    (
        ("nu_hat.", "nu.", "nudot.", "tau_arm.", "tau.", "omega.", "f.", "v.", "dvl.x", "dvl.y", "dvl.z"),
        "body",
    ),
    (("thrust_sp[", "thrust["), "thruster"),
)


def frame_of(connector: str, description: str = "") -> str | None:
    """The frame of a connector's signal: as its FMU documents it, else by its name (None: a scalar)."""
    if "NED" in description:
        return "NED"
    if "vehicle frame" in description or "body" in description:
        return "body"
    for prefixes, frame in FRAMES:
        if connector.startswith(prefixes):
            return frame
    return None


def write(s: Scenario, fmus: Path, folder: Path) -> Path:
    models = {n: load_model(fmus / f"{f}.fmu") for n, (f, _) in s.components.items()}
    used: dict[str, list[str]] = {n: [] for n in s.components}
    for a, ac, b, bc in s.connections:
        used[a].append(ac)
        used[b].append(bc)
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f"<!-- {s.description} -->",
        '<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"',
        '    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"',
        '    xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations"',
        f'    xmlns:cosim="urn:cosim:ssp:1" name="{s.name}" version="1.0">',
        f'  <ssd:System name="{s.name}">',
    ]
    out.append("    <ssd:Elements>")
    units: set[str] = set()
    for n, (f, step) in s.components.items():
        out.append(f'      <ssd:Component name="{n}" source="resources/{f}.fmu">')
        out.append("        <ssd:Connectors>")
        for c in dict.fromkeys(used[n]):
            v = models[n].by_name[c]
            unit = f' unit="{v.unit}"' if v.unit else ""
            if v.unit:
                units.add(v.unit)
            frame = frame_of(c, v.description or "")
            contract = f' frame="{frame}"' if frame else ""
            out.append(
                f'          <ssd:Connector name={quoteattr(c)} kind="{v.causality}">'
                f"<ssc:{v.signal_type}{unit}/>"
                '<ssd:Annotations><ssc:Annotation type="org.cosim">'
                f'<cosim:Contract rate="{1 / step:g}"{contract}/></ssc:Annotation></ssd:Annotations>'
                "</ssd:Connector>"
            )
        out.append("        </ssd:Connectors>")
        # parameters on the component, names the FMU's own: the form every SSP master reads
        # (OSP's libcosim reads no system-level bindings)
        if (folder / "resources" / f"{n}.ssv").is_file():
            out += [
                "        <ssd:ParameterBindings>",
                f'          <ssd:ParameterBinding source="resources/{n}.ssv"/>',
                "        </ssd:ParameterBindings>",
            ]
        out.append(
            '        <ssd:Annotations><ssc:Annotation type="com.opensimulationplatform">'
            f'<osp:StepSizeHint value="{step}"/></ssc:Annotation></ssd:Annotations>'
        )
        out.append("      </ssd:Component>")
    out.append("    </ssd:Elements>")
    out.append("    <ssd:Connections>")
    for a, ac, b, bc in s.connections:
        out.append(
            f'      <ssd:Connection startElement="{a}" startConnector={quoteattr(ac)} '
            f'endElement="{b}" endConnector={quoteattr(bc)}/>'
        )
    out += ["    </ssd:Connections>", "  </ssd:System>", "  <ssd:Units>"]
    for u in sorted(units):
        d = BUILTIN_UNITS[u]
        attrs = " ".join(f'{b}="{e}"' for b, e in zip(BASE_UNITS, d.exponents, strict=True) if e)
        attrs += f' factor="{d.factor!r}"' if d.factor != 1.0 else ""
        attrs += f' offset="{d.offset!r}"' if d.offset != 0.0 else ""
        out.append(f'    <ssc:Unit name="{u}"><ssc:BaseUnit {attrs.strip()}/></ssc:Unit>')
    stop = f' stopWhen="{s.stop_when}"' if s.stop_when else ""
    stop += f' summary="{s.summary}"' if s.summary else ""
    stop += f' plot="{s.plot}"' if s.plot else ""
    stop += f' scene="{s.scene}"' if s.scene else ""
    out += [
        "  </ssd:Units>",
        f'  <ssd:DefaultExperiment startTime="0" stopTime="{s.stop_time}">',
        "    <ssd:Annotations>",
        '      <ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm>'
        f'<osp:FixedStepAlgorithm baseStepSize="{s.base_step}"/></osp:Algorithm></ssc:Annotation>',
        '      <ssc:Annotation type="org.cosim">'
        f'<cosim:Master algorithm="gauss-seidel"{stop}/></ssc:Annotation>',
        "    </ssd:Annotations>",
        "  </ssd:DefaultExperiment>",
        "</ssd:SystemStructureDescription>",
    ]
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / "SystemStructure.ssd"
    target.write_text("\n".join(out) + "\n")
    return target


#: component name -> (FMU, communication step in s)
VEHICLE_FMUS = {
    "ocean": ("ocean", 0.1),
    "compression": ("compression", 1.0),
    "thrusters": ("thrusters", 0.1),
    "hydrodynamics": ("hydrodynamics", 0.1),
}
NAVIGATION_FMUS = {
    "imu": ("imu", 0.1),
    "dvl": ("dvl", 0.1),
    "pressure_sensor": ("pressure_sensor", 0.1),
    "ins": ("ins", 0.1),
}

NU = ("nu.u", "nu.v", "nu.w", "nu.p", "nu.q", "nu.r")


def vehicle(s: Scenario) -> None:
    """Ocean, compression, thrusters and hydrodynamics, wired together."""
    s.connect("hydrodynamics", "ocean", "eta.x", "eta.y", "eta.z")
    s.connect("ocean", "compression", "p", "rho", "T", "g")
    s.connect("ocean", "thrusters", "rho")
    s.connect("hydrodynamics", "thrusters", *NU)
    s.connect("thrusters", "hydrodynamics", *(f"thrust[{i}]" for i in range(1, 9)))
    s.connect("ocean", "hydrodynamics", "current.n", "current.e", "current.d", "rho", "g")
    s.connect("ocean", "hydrodynamics", "seafloor", rename={"seafloor": "seafloor_depth"})
    s.connect("compression", "hydrodynamics", "m", "B", "rB.x", "rB.y", "rB.z", "rG.x", "rG.y", "rG.z")


def navigation(s: Scenario) -> None:
    """IMU, DVL, pressure sensor and INS on the vehicle's true motion."""
    s.connect(
        "hydrodynamics",
        "imu",
        *NU,
        *(n.replace("nu.", "nudot.") for n in NU),
        "eta.phi",
        "eta.theta",
        "eta.psi",
    )
    s.connect("ocean", "imu", "g", "T", "p")
    s.connect("hydrodynamics", "dvl", "nu.u", "nu.v", "nu.w", "eta.phi", "eta.theta")
    s.connect("ocean", "dvl", "altitude", "c")
    s.connect("ocean", "pressure_sensor", "p_abs")
    s.connect(
        "imu",
        "ins",
        "omega.x",
        "omega.y",
        "omega.z",
        "f.x",
        "f.y",
        "f.z",
        "attitude.phi",
        "attitude.theta",
        "attitude.psi",
    )
    s.connect(
        "dvl",
        "ins",
        "v.x",
        "v.y",
        "v.z",
        "valid",
        rename={"v.x": "dvl.x", "v.y": "dvl.y", "v.z": "dvl.z", "valid": "dvl.valid"},
    )
    s.connect("pressure_sensor", "ins", "p_meas")
    s.connect("pressure_sensor", "ins", "valid", rename={"valid": "p_valid"})
    s.connect("imu", "ins", "valid", rename={"valid": "imu_valid"})
    s.connect("ocean", "ins", "c")


def descent() -> Scenario:
    s = Scenario(
        "descent",
        "The vehicle sinks under its descent weight from the surface, drifting with the current, and "
        "navigates (IMU, DVL, pressure, INS) without bottom lock.",
        {
            **VEHICLE_FMUS,
            **NAVIGATION_FMUS,
        },
        stop_time=600.0,
    )
    vehicle(s)
    navigation(s)
    return s


def vehicle_only() -> Scenario:
    """The four vehicle and ocean FMUs alone (for the benchmark)."""
    s = Scenario(
        "vehicle",
        "Ocean, compression, thrusters and hydrodynamics only.",
        {
            **VEHICLE_FMUS,
        },
        stop_time=600.0,
    )
    vehicle(s)
    return s


def control(s: Scenario, allocation: str = "allocation") -> None:
    """The vehicle controller on the INS estimate, its wrench allocated onto the thrusters."""
    s.connect("ins", "vehicle_controller", "eta_hat.x", "eta_hat.y", "eta_hat.z", "eta_hat.psi")
    s.connect("vehicle_controller", allocation, "tau.X", "tau.Y", "tau.Z", "tau.K", "tau.M", "tau.N")
    s.connect(allocation, "thrusters", *(f"thrust_sp[{i}]" for i in range(1, 9)))
    s.connect("compression", "vehicle_controller", "net", rename={"net": "ff.Z"})


def station_keeping(allocation: str = "allocation") -> Scenario:
    name = "station_keeping" if allocation == "allocation" else f"station_keeping_{allocation}"
    s = Scenario(
        name,
        "The vehicle holds a point 1.4 m above the seabed at 6000 m against the current: INS on IMU, DVL "
        f"and pressure; world-frame PID; thrust allocation by {allocation}. "
        "Parameters: resources/<component>.ssv.",
        {
            **VEHICLE_FMUS,
            **NAVIGATION_FMUS,
            "vehicle_controller": ("vehicle_controller", 0.1),
            allocation: (allocation, 0.1),
        },
        stop_time=120.0,
    )
    vehicle(s)
    navigation(s)
    control(s, allocation)
    return s


ETA = ("eta.x", "eta.y", "eta.z", "eta.phi", "eta.theta", "eta.psi")
TAU_ARM = ("tau_arm.X", "tau_arm.Y", "tau_arm.Z", "tau_arm.K", "tau_arm.M", "tau_arm.N")


def manipulation(s: Scenario) -> None:
    """The mission, camera, arm controller and arm on the vehicle, navigation and control."""
    s.connect("ins", "mission", "eta_hat.x", "eta_hat.y", "eta_hat.z", "eta_hat.psi", "sigma.n", "sigma.e")
    s.connect(
        "dvl",
        "mission",
        "altitude_meas",
        "valid",
        rename={"altitude_meas": "altitude", "valid": "altitude_valid"},
    )
    s.connect("mission", "vehicle_controller", "wp.x", "wp.y", "wp.z", "wp.psi", "free_xy", "free_z")
    s.connect("mission", "compression", "release_weight")
    # the ship's acoustic positioning while the mission wants it
    s.connect("hydrodynamics", "usbl", "eta.x", "eta.y", "eta.z")
    s.connect("mission", "usbl", "usbl", rename={"usbl": "enable"})
    s.connect("usbl", "ins", "fix.n", "fix.e", "fix.sigma", "fix.valid")
    # the camera sees the true scene, places the target with the DVL and the INS attitude
    s.connect("hydrodynamics", "camera", *ETA)
    s.connect(
        "arm",
        "camera",
        "object.x",
        "object.y",
        "object.z",
        rename={"object.x": "target.x", "object.y": "target.y", "object.z": "target.z"},
    )
    s.connect("dvl", "camera", "altitude_meas", rename={"altitude_meas": "altitude"})
    s.connect(
        "ins",
        "camera",
        "eta_hat.phi",
        "eta_hat.theta",
        rename={"eta_hat.phi": "phi_hat", "eta_hat.theta": "theta_hat"},
    )
    s.connect(
        "camera",
        "mission",
        "detected",
        "target_body.x",
        "target_body.y",
        "target_body.z",
        rename={"target_body.x": "target.x", "target_body.y": "target.y", "target_body.z": "target.z"},
    )
    # the arm: commanded by the mission through the arm controller, riding on the vehicle
    s.connect(
        "mission",
        "arm_controller",
        "arm_mode",
        "arm_target.x",
        "arm_target.y",
        "arm_target.z",
        rename={
            "arm_mode": "mode",
            "arm_target.x": "target.x",
            "arm_target.y": "target.y",
            "arm_target.z": "target.z",
        },
    )
    s.connect(
        "arm_controller",
        "arm",
        *(f"q_des[{j}]" for j in (1, 2, 3)),
        *(f"qd_des[{j}]" for j in (1, 2, 3)),
        "t_des",
    )
    s.connect("arm", "arm_controller", *(f"q[{j}]" for j in (1, 2, 3)), *(f"qd[{j}]" for j in (1, 2, 3)))
    s.connect(
        "arm_controller",
        "mission",
        "done",
        "reachable",
        rename={"done": "arm_done", "reachable": "arm_reachable"},
    )
    s.connect(
        "arm",
        "mission",
        "ee_body.x",
        "ee_body.y",
        "ee_body.z",
        "grasped",
        "in_basket",
        rename={"ee_body.x": "ee.x", "ee_body.y": "ee.y", "ee_body.z": "ee.z"},
    )
    s.connect("mission", "arm", "suction")
    s.connect("hydrodynamics", "mission", "seabed_contact")
    s.connect("pressure_sensor", "mission", "valid", rename={"valid": "depth_valid"})
    s.connect("hydrodynamics", "arm", *ETA)
    s.connect("ocean", "arm", "rho", "g")
    s.connect("ocean", "arm", "seafloor", rename={"seafloor": "seafloor_depth"})
    s.connect("ocean", "camera", "seafloor", rename={"seafloor": "seafloor_depth"})
    s.connect("ocean", "camera", "c")
    s.connect("ocean", "mission", "c")
    s.connect("arm", "hydrodynamics", *TAU_ARM)


MISSION_FMUS = {
    **VEHICLE_FMUS,
    **NAVIGATION_FMUS,
    "vehicle_controller": ("vehicle_controller", 0.1),
    "allocation": ("allocation", 0.1),
    "mission": ("mission", 0.1),
    "usbl": ("usbl", 0.1),
    "camera": ("camera", 0.1),
    "arm_controller": ("arm_controller", 0.1),
    "arm": ("arm", 0.1),
}


def mission(name: str, description: str, stop_time: float, stop_when: str = "mission.finished") -> Scenario:
    """Every FMU of the recovery, wired; the run ends when the mission is done or has failed."""
    s = Scenario(
        name,
        description,
        dict(MISSION_FMUS),
        stop_time=stop_time,
        stop_when=stop_when,
        summary="scenarios.observers.summary:summarize",
        plot="scenarios.observers.figures:plot",
        scene="scenarios.observers.scene:MissionScene",
    )
    vehicle(s)
    navigation(s)
    control(s)
    manipulation(s)
    return s


def grasp() -> Scenario:
    return mission(
        "grasp",
        "The manipulation half of the mission at 6000 m: the vehicle starts 3 m above the starfish, the "
        "camera finds it at once, the vehicle goes down and hovers over it, the arm reaches, grasps it by "
        "suction, lifts it and puts it in the sample basket.",
        300.0,
    )


def survey() -> Scenario:
    return mission(
        "survey",
        "One survey leg at 6000 m: 3 m above the seabed the vehicle runs a lane until the camera finds the "
        "starfish 8 m ahead; the run ends at the detection.",
        120.0,
        stop_when="camera.detected",
    )


def recovery() -> Scenario:
    return mission(
        "recovery",
        "The study's mission: from the surface with a position fix the vehicle sinks to the seabed at "
        "6000 m, drops its descent weight, surveys a lawnmower at constant altitude, finds the starfish "
        "with the camera, hovers, grasps it by suction and carries it to the sample basket. "
        "Parameters: resources/<component>.ssv.",
        14400.0,
    )


def challenger() -> Scenario:
    return mission(
        "challenger",
        "The study's mission at the Challenger Deep (10 935 m, 11.37 N, 142.59 E): the same FMUs, "
        "parts rated for the depth (resources/<component>.ssv), the starfish at a fixed site.",
        30000.0,
    )


SCENARIOS = {
    "challenger": challenger,
    "recovery": recovery,
    "grasp": grasp,
    "survey": survey,
    "descent": descent,
    "station_keeping": station_keeping,
    "station_keeping_pinv": lambda: station_keeping("allocation_pinv"),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("names", nargs="+", choices=sorted(SCENARIOS))
    ap.add_argument("--fmus", type=Path, default=REPO / "build" / "fmus")
    args = ap.parse_args()
    for n in args.names:
        print(write(SCENARIOS[n](), args.fmus, REPO / "scenarios" / n))


if __name__ == "__main__":
    main()

"""The C FMUs equal their Python twins and carry no Python.

thrusters, hydrodynamics, ins, vehicle_controller, imu, dvl and pressure_sensor are built in
C by fmus_src/common/casadi_fmu.py (the sensors' noise drawn in C from cosim's shared
generator, components/noise.py, as their Python twins draw it); the ocean
(fmus_src/ocean/ocean.c, TEOS-10 by the GSW C library that the gsw package binds) and the
USBL (fmus_src/usbl/usbl.c, whose draws depend on its state) and the arm controller
(fmus_src/arm_controller/arm_controller.c) are written in C on the same layer
(fmus_src/common/c_model.py). Their Python FMUs (fmus_src/<name>/<name>.py) are the
reference. Both are run through fmpy on the same input sequences, and every output is
compared at every step.
"""

from __future__ import annotations

import math
import subprocess
import zipfile
from ctypes import byref

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    calloc,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    free,
)
from fmpy.logging import addLoggerProxy
from fmpy.validation import validate_fmu

C_FMUS = [
    "thrusters",
    "hydrodynamics",
    "ins",
    "vehicle_controller",
    "imu",
    "dvl",
    "pressure_sensor",
    "ocean",
    "usbl",
]


class Slave:
    """A co-simulation FMU through fmpy, addressed by variable name."""

    def __init__(self, path, params=None, name="a"):
        self.md = read_model_description(str(path))
        self.log: list[str] = []

        def logger(_env, _name, _status, _category, message):
            self.log.append(message.decode())

        self.s = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=extract(str(path)),
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(cb))  # the FMU's printf-style message, formatted
        self._cb = cb
        self.s.instantiate(loggingOn=True, callbacks=cb)
        self.s.fmi2SetDebugLogging(self.s.component, True, 0, None)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.s.setupExperiment(startTime=0.0)
        for k, v in (params or {}).items():
            self.set(k, v)

    def set(self, name, value):
        v = self.vars[name]
        {"Real": self.s.setReal, "Integer": self.s.setInteger, "Boolean": self.s.setBoolean}[v.type](
            [v.valueReference], [value]
        )

    def get_all(self):
        out = []
        for n in self.outputs:
            v = self.vars[n]
            get = {"Real": self.s.getReal, "Integer": self.s.getInteger, "Boolean": self.s.getBoolean}[v.type]
            out.append(float(get([v.valueReference])[0]))
        return out

    def run(self, inputs, dt=0.1):
        self.s.enterInitializationMode()
        self.s.exitInitializationMode()
        rows, t = [self.get_all()], 0.0
        for u in inputs:
            for k, v in u.items():
                self.set(k, v)
            self.s.doStep(t, dt)
            t += dt
            rows.append(self.get_all())
        self.s.terminate()
        self.s.freeInstance()
        return np.array(rows)


def _compare(c_fmu, py_fmu, inputs, params=None, rtol=1e-12):
    a_slave, b_slave = Slave(c_fmu, params), Slave(py_fmu, params)
    assert a_slave.outputs == b_slave.outputs
    a, b = a_slave.run(inputs), b_slave.run(inputs)
    scale = np.maximum(np.abs(b).max(axis=0), 1e-300)
    worst = (np.abs(a - b) / scale).max(axis=0)
    bad = {n: float(w) for n, w in zip(a_slave.outputs, worst, strict=True) if w > rtol}
    assert not bad, f"outputs differ beyond {rtol} of their range: {bad}"
    return a


def _thruster_inputs(rng, n):
    nus = ("nu.u", "nu.v", "nu.w", "nu.p", "nu.q", "nu.r")
    return [
        {
            **{f"thrust_sp[{i}]": float(rng.normal(0, 80)) for i in range(1, 9)},
            "rho": float(1020 + 40 * rng.random()),
            **{n: float(rng.normal(0, 0.3)) for n in nus},
        }
        for _ in range(n)
    ]


def test_thrusters_equal_the_python_fmu(product_fmus, python_twins):
    rng = np.random.default_rng(1)
    inputs = _thruster_inputs(rng, 300)
    inputs[5]["thrust_sp[1]"] = 0.5  # inside the deadband
    a = _compare(product_fmus["thrusters"], python_twins["thrusters"], inputs)
    assert np.abs(a).max() > 50.0  # the rotors did spin up


def test_hydrodynamics_equal_the_python_fmu(product_fmus, python_twins):
    rng = np.random.default_rng(2)
    inputs = []
    for k in range(600):
        u = {f"thrust[{i}]": float(40 * math.sin(0.01 * k * i) + rng.normal(0, 5)) for i in range(1, 9)}
        u.update({"current.n": 0.1, "current.e": -0.05, "current.d": 0.01, "rho": 1030 + 0.001 * k})
        u.update(
            {"B": 2452.5 + 10 * math.sin(0.02 * k), "tau_arm.K": float(rng.normal(0, 2)), "tau_arm.Z": 3.0}
        )
        inputs.append(u)
    # 0.1 s steps in two RK4 substeps of 0.05 s, as the Python model
    params = {"eta0.z": 5.0, "eta0.psi": 0.3}
    _compare(product_fmus["hydrodynamics"], python_twins["hydrodynamics"], inputs, params)
    params["integration_step"] = 0.03  # four substeps of 0.025 s
    a = _compare(product_fmus["hydrodynamics"], python_twins["hydrodynamics"], inputs[:100], params)
    assert abs(a[-1, 0]) > 0.1  # the vehicle moved
    # onto the seabed: 150 N heavy, the sediment 1 m below the keel
    landing = [{**u, "B": 2302.5, "seafloor_depth": 6.45} for u in inputs[:300]]
    a = _compare(product_fmus["hydrodynamics"], python_twins["hydrodynamics"], landing, {"eta0.z": 5.0})
    slave = Slave(product_fmus["hydrodynamics"])
    contact = a[:, slave.outputs.index("seabed_contact")]
    depth = a[:, slave.outputs.index("seabed_penetration")]
    slave.s.freeInstance()
    assert contact.any() and 0 < depth.max() < 0.15  # held by the sediment, the keel a few cm in


def test_vehicle_controller_equals_the_python_fmu_bit_for_bit(product_fmus, python_twins):
    rng = np.random.default_rng(3)
    inputs = []
    for k in range(800):
        inputs.append(
            {
                "wp.x": 10.0 if k > 50 else 0.0,
                "wp.y": 0.01 * k,
                "wp.z": 100.0 if k > 300 else 3.0,
                "wp.psi": 3.1 if k > 100 else -3.1,  # across the +-pi cut
                "eta_hat.x": 10 * (1 - math.exp(-0.01 * k)) + float(rng.normal(0, 0.01)),
                "eta_hat.y": 0.009 * k,
                "eta_hat.z": 3 + 0.2 * k * (k > 300) + float(rng.normal(0, 0.005)),
                "eta_hat.psi": float(np.clip(-3.1 + 0.05 * k, -3.14, 3.14)),
                "ff.Z": 15.0,
                "free_xy": bool(k < 20 or 400 < k < 450),
                "free_z": bool(k < 30),
            }
        )
    a = _compare(product_fmus["vehicle_controller"], python_twins["vehicle_controller"], inputs, rtol=0.0)
    assert np.abs(a).max() == pytest.approx(415.0)  # the heave limit plus the feed-forward


def test_imu_equals_the_python_fmu_bit_for_bit(product_fmus, python_twins):
    """Noise, biases, the AHRS and the rated-range clip: the same bits from the same seed,
    through a seed set while stepping (new noise from there, in both)."""
    rng = np.random.default_rng(8)
    names = [f"nu.{a}" for a in "uvwpqr"] + [f"nudot.{a}" for a in "uvwpqr"]
    names += [f"eta.{a}" for a in ("phi", "theta", "psi")]
    inputs = []
    for k in range(1200):
        u = {n: float(rng.normal(0, 0.5)) for n in names}
        u.update({"eta.psi": float(rng.uniform(-3.2, 3.2)), "g": 9.78 + 0.05 * float(rng.random()),
                  "T": 1.5 + float(rng.normal()), "p": 6e7 * float(rng.random())})  # fmt: skip
        if k % 300 == 17:
            u["nu.p"] = 12.0  # beyond the rated 500 deg/s: clipped, not valid
        if k == 600:
            u["seed"] = 9
        inputs.append(u)
    a = _compare(product_fmus["imu"], python_twins["imu"], inputs, {"seed": 5}, rtol=0.0)
    md = read_model_description(str(product_fmus["imu"]))
    outs = [v.name for v in md.modelVariables if v.causality == "output"]
    valid = a[:, outs.index("valid")]
    assert valid.min() == 0.0 and valid.mean() > 0.99  # the clipped samples, and only those
    assert np.abs(a[:, outs.index("omega.x")]).max() <= 500 * math.pi / 180 + 1e-12
    # the noise is there: the rate about x is the truth plus about 0.005 deg/sqrt(h) / sqrt(0.1 s)
    truth = np.array([0.0] + [u["nu.p"] for u in inputs])
    err = (a[:, outs.index("omega.x")] - truth)[1:][valid[1:] == 1.0]
    assert 0.5 < np.std(err) / (0.005 * math.pi / 180 / 60 / math.sqrt(0.1)) < 2.0


def test_dvl_equals_the_python_fmu_bit_for_bit(product_fmus, python_twins):
    """Bottom lock in and out of range, the sound-speed scale error, the beams' noise."""
    rng = np.random.default_rng(9)
    inputs = []
    for k in range(1200):
        inputs.append({
            "nu.u": float(rng.normal(0, 0.5)), "nu.v": float(rng.normal(0, 0.5)),
            "nu.w": float(rng.normal(0, 0.2)),
            "eta.phi": float(rng.normal(0, 0.3)), "eta.theta": float(rng.normal(0, 0.3)),
            "altitude": float(rng.uniform(-5.0, 250.0)), "c": float(rng.uniform(1450.0, 1550.0)),
            **({"seed": 4} if k == 600 else {}),
        })  # fmt: skip
    a = _compare(product_fmus["dvl"], python_twins["dvl"], inputs, {"seed": 3}, rtol=0.0)
    md = read_model_description(str(product_fmus["dvl"]))
    valid = a[:, [v.name for v in md.modelVariables if v.causality == "output"].index("valid")]
    assert 0.3 < valid.mean() < 0.95  # locked within range, not beyond


def test_pressure_sensor_equals_the_python_fmu_bit_for_bit(product_fmus, python_twins):
    """Offset, drift, noise, quantization to the resolution and the saturation beyond full scale."""
    rng = np.random.default_rng(10)
    inputs = [{"p_abs": float(rng.uniform(0.0, 7.5e7))} for _ in range(1200)]
    inputs[600]["seed"] = 2
    c_fmu, py_fmu = product_fmus["pressure_sensor"], python_twins["pressure_sensor"]
    a = _compare(c_fmu, py_fmu, inputs, {"seed": 1}, rtol=0.0)
    q = 1e-8 * 70e6
    reads = a[1:, 0]
    assert np.allclose(np.round(reads / q) * q, reads, rtol=0, atol=1e-6) and reads.max() == 70e6


def _ocean_inputs(n, floor):
    """A descent to the seabed and below it, then back above the surface, with the current
    retuned and the turbulence re-seeded on the way."""
    rng = np.random.default_rng(2)
    mean = (floor + 150.0) / (0.9 * n)  # below the seabed after 90 % of the steps
    out, z = [], -2.0
    for k in range(n):
        z = min(z + float(rng.uniform(-1.0, 2.0 * mean + 1.0)), floor + 190.0, 10_999.0)
        u = {"eta.x": 0.3 * k, "eta.y": -0.1 * k, "eta.z": z}
        events = {
            n // 3: {"current_surface": 0.6},
            n // 2: {"seed": 8},
            2 * n // 3: {"current_direction": 250.0},
        }
        u.update(events.get(k, {}))
        out.append(u)
    return [*out, {"eta.z": floor - 0.5}, {"eta.z": 3.7}, {"eta.z": 0.0}, {"eta.z": -4.0}]


@pytest.mark.parametrize(
    "params",
    [
        {"seed": 3},
        {
            "seed": 11,
            "latitude": 11.35,
            "longitude": 142.2,
            "seafloor_depth": 6300.0,
            "turbulence_sigma": 0.05,
        },
        {"latitude": -60.0, "seafloor_depth": 10_900.0, "turbulence_sigma": 0.0, "tide_phase": 90.0},
    ],
)
def test_ocean_equals_the_python_fmu_bit_for_bit(product_fmus, python_twins, params):
    """TEOS-10's tables (gsw's C in both), their interpolation, the current and its turbulence."""
    inputs = _ocean_inputs(1500, params.get("seafloor_depth", 6000.0))
    a = _compare(product_fmus["ocean"], python_twins["ocean"], inputs, params, rtol=0.0)
    names = Slave(product_fmus["ocean"]).outputs
    col = {n: a[:, i] for i, n in enumerate(names)}
    assert col["p"].max() > 5.0e7 and col["p"].min() == 0.0  # the whole water column was crossed
    assert col["altitude"].min() < 0.0  # and below the seabed
    assert col["extrapolated"].any() == (params.get("seafloor_depth", 0.0) > 10_000.0)  # beyond 100 MPa


@pytest.mark.parametrize(
    "params",
    [{"seed": 5}, {"seed": 6, "dropout": 0.3, "max_range": 4000.0, "accuracy": 5e-3, "ship.x": 300.0}],
)
def test_usbl_equals_the_python_fmu_bit_for_bit(product_fmus, python_twins, params):
    """Pings, round trips, lost and out-of-range replies, the ship's tracking switched off and
    on, a seed set while stepping."""
    rng = np.random.default_rng(12)
    inputs, z = [], 0.0
    for k in range(6000):
        z = min(z + float(rng.uniform(0.0, 2.0)), 6000.0)
        u = {"eta.x": 0.05 * k + float(rng.normal(0, 0.1)), "eta.y": -0.02 * k, "eta.z": z}
        u.update({1500: {"enable": False}, 1900: {"enable": True}, 3000: {"seed": 9}}.get(k, {}))
        inputs.append(u)
    a = _compare(product_fmus["usbl"], python_twins["usbl"], inputs, params, rtol=0.0)
    col = {n: a[:, i] for i, n in enumerate(Slave(product_fmus["usbl"]).outputs)}
    fixes = col["fix.valid"].sum()
    assert 40 < fixes < 600, fixes  # a fix every round trip (1 s near the ship, 8 s at 6000 m)
    assert col["in_range"].all() == ("max_range" not in params)


def _arm_inputs():
    """Stowed at rest, a reach to moving targets (one out of reach), hold, stow again to rest."""
    rng = np.random.default_rng(13)
    stow = np.array([0.0, -1.2, -2.6])
    reach = np.array([0.2, 0.3, -1.5])
    out = []
    for k in range(900):
        if k < 100:
            mode, q, qd = 2, stow, np.zeros(3)
        elif k < 550:
            mode = 1 if k < 450 else 0
            q = stow + (reach - stow) * min(1.0, (k - 100) / 150) + rng.normal(0, 1e-3, 3)
            qd = rng.normal(0, 1e-2, 3)
        else:
            mode = 2
            q = (
                stow
                + (reach - stow) * max(0.0, 1 - (k - 550) / 120)
                + (rng.normal(0, 1e-4, 3) if k < 700 else 0)
            )
            qd = np.zeros(3) if k >= 700 else rng.normal(0, 1e-3, 3)
        target = (0.6 + 0.1 * math.sin(0.05 * k), 0.1, 0.7) if not 400 <= k < 450 else (3.0, 0.0, 0.0)
        if 300 <= k < 400:
            target = (0.7, -0.2, 0.75)  # held: planned once
        u = {"mode": mode, **{f"target.{a}": float(x) for a, x in zip("xyz", target, strict=True)}}
        u.update({f"q[{j + 1}]": float(q[j]) for j in range(3)})
        u.update({f"qd[{j + 1}]": float(qd[j]) for j in range(3)})
        out.append(u)
    return out


@pytest.mark.parametrize(
    "params",
    [{}, {"measured_feedback": True, "tool": 0.12}, {"feed_forward": False, "substeps": 3, "max_speed": 0.2}],
)
def test_arm_controller_equals_the_python_fmu_bit_for_bit(product_fmus, python_twins, params):
    """IK (reachable and not), the quintic, eq. 4 with its lead limit, hold, the brake and rest."""
    c, py = product_fmus["arm_controller"], python_twins["arm_controller"]
    a = _compare(c, py, _arm_inputs(), params, rtol=0.0)
    col = {n: a[:, i] for i, n in enumerate(Slave(c).outputs)}
    assert not col["reachable"][401:450].any() and col["reachable"][300:400].all()
    assert col["done"][-1] and col["q_des[2]"][-1] == -1.2 and col["qd_des[2]"][-1] == 0.0  # braked at stow
    assert np.ptp(col["q_des[3]"][100:450]) > 0.5  # it moved


def test_the_ocean_refuses_a_depth_beyond_its_model(product_fmus):
    s = Slave(product_fmus["ocean"])
    s.s.enterInitializationMode()
    s.s.exitInitializationMode()
    s.set("eta.z", 11_500.0)
    with pytest.raises(FMICallException):
        s.s.doStep(0.0, 0.1)
    assert any("depth 11500.0 m is beyond the model's validity (11000 m)" in m for m in s.log), s.log


def test_an_ocean_state_restored_elsewhere_remakes_its_tables(product_fmus):
    """The FMU state leaves the tables out (they follow from the parameters): a state
    serialized at one latitude and restored into an instance made at another gives the
    first one's ocean."""
    a, b = (
        Slave(product_fmus["ocean"], {"latitude": 11.35, "seed": 4}),
        Slave(product_fmus["ocean"], {"latitude": 60.0}),
    )
    for s in (a, b):
        s.s.enterInitializationMode()
        s.s.exitInitializationMode()
        s.set("eta.z", 5000.0)
        s.s.doStep(0.0, 0.1)
    g = a.outputs.index("g")
    assert a.get_all()[g] != b.get_all()[g]  # two oceans (gravity at 11.35 and at 60 degrees)
    blob = a.s.serializeFMUstate(a.s.getFMUstate())
    b.s.setFMUstate(b.s.deSerializeFMUstate(blob))
    for s in (a, b):
        s.set("eta.z", 5001.0)
        s.s.doStep(0.1, 0.1)
    assert a.get_all() == b.get_all()


def _ins_inputs(n):
    rng = np.random.default_rng(4)
    out = []
    for k in range(n):
        out.append(
            {
                "omega.x": float(rng.normal(0, 1e-3)),
                "omega.y": float(rng.normal(0, 1e-3)),
                "omega.z": 0.01 * math.sin(0.01 * k),
                "f.x": 0.02 + float(rng.normal(0, 1e-3)),
                "f.y": float(rng.normal(0, 1e-3)),
                "f.z": -9.80 + float(rng.normal(0, 1e-3)),
                "attitude.phi": 0.001,
                "attitude.theta": -0.002,
                "attitude.psi": 0.3,
                "dvl.x": 0.5 + float(rng.normal(0, 0.003)),
                "dvl.y": float(rng.normal(0, 0.003)),
                "dvl.z": 0.01,
                "dvl.valid": bool(k % 7),
                "p_meas": 101325.0 + 6.0e7 + 1e3 * math.sin(0.01 * k),
                "c": 1490.0,
                "fix.n": 1.0,
                "fix.e": 2.0,
                "fix.valid": k % 50 == 0,
                "fix.sigma": 2.0,
            }
        )
    return out


@pytest.mark.parametrize(("method", "latitude"), [(3, 36.0), (3, 11.35), (2, 36.0), (1, -47.3), (0, 36.0)])
def test_ins_equals_the_python_fmu(product_fmus, python_twins, method, latitude):
    # predict, DVL (locked 6 steps in 7), depth, the surface fix every 5 s, levelling at 1 Hz;
    # every depth conversion; TEOS-10 is gsw's C in the Python FMU and CasADi's in the C one
    params = {"depth_method": method, "latitude": latitude, "attitude.psi": 0.3, "init.d": 5990.0}
    # TEOS-10: gsw's compiled z_from_p and the same formula in CasADi differ by up to 2 ulp of
    # the depth (8e-12 m at 6 km), which the vertical channel carries into the vertical
    # velocity (7e-13 m/s, 3.5e-11 of its range); the other conversions are bit-identical
    rtol = 1e-10 if method == 2 else 1e-12
    a = _compare(product_fmus["ins"], python_twins["ins"], _ins_inputs(600), params, rtol)
    assert a[-1, 0] > 10.0  # it navigated (north, on the DVL)


@pytest.mark.parametrize("name", C_FMUS)
def test_the_contract_is_the_python_fmus(product_fmus, python_twins, name):
    a = read_model_description(str(product_fmus[name]))
    b = read_model_description(str(python_twins[name]))
    assert validate_fmu(str(product_fmus[name])) == []

    def contract(md):
        out = {}
        for v in md.modelVariables:
            out[v.name] = (
                v.type,
                v.causality,
                v.variability,
                v.initial,
                v.unit,
                v.min,
                v.max,
                v.start,
                v.description,
            )
        return out

    assert contract(a) == contract(b)
    deps = {u.variable.name: sorted(d.name for d in u.dependencies) for u in a.outputs}
    assert deps == {u.variable.name: sorted(d.name for d in u.dependencies) for u in b.outputs}

    def units(md):
        keys = ("kg", "m", "s", "A", "K", "mol", "cd", "rad", "factor", "offset")
        return [(u.name, tuple(getattr(u.baseUnit, k, None) for k in keys)) for u in md.unitDefinitions]

    assert units(a) == units(b)
    assert a.defaultExperiment.stepSize == b.defaultExperiment.stepSize


@pytest.mark.parametrize("name", [*C_FMUS, "allocation"])
def test_the_c_fmus_carry_no_python(product_fmus, name):
    with zipfile.ZipFile(product_fmus[name]) as z:
        names = z.namelist()
        binary = next(n for n in names if n.startswith("binaries/"))
        data = z.read(binary)
    assert not [n for n in names if n.endswith(".py")]
    assert not [n for n in names if n.startswith("resources/")]
    assert b"libpython" not in data and b"Py_Initialize" not in data
    unpacked = extract(str(product_fmus[name]))
    so = f"{unpacked}/{binary}"
    needed = subprocess.run(["readelf", "-d", so], capture_output=True, text=True, check=True).stdout
    libs = sorted(line.split("[")[1].rstrip("]") for line in needed.splitlines() if "(NEEDED)" in line)
    assert set(libs) <= {"libc.so.6", "libm.so.6"}, libs


def test_a_parameter_out_of_range_is_refused_with_its_name(product_fmus):
    s = Slave(product_fmus["thrusters"], {"diameter": 0.0})
    s.s.enterInitializationMode()
    with pytest.raises(FMICallException):
        s.s.exitInitializationMode()
    assert any("parameter 'diameter' = 0 is outside its range [0.001, inf]" in m for m in s.log), s.log


def test_a_zero_thruster_axis_is_refused(product_fmus):
    s = Slave(product_fmus["hydrodynamics"], {"dir[3].x": 0.0, "dir[3].y": 0.0, "dir[3].z": 0.0})
    s.s.enterInitializationMode()
    with pytest.raises(FMICallException):
        s.s.exitInitializationMode()
    assert any("a thruster direction is the zero vector" in m for m in s.log), s.log


def test_a_nan_input_fails_the_step_naming_the_input(product_fmus):
    s = Slave(product_fmus["ins"])
    s.s.enterInitializationMode()
    s.s.exitInitializationMode()
    s.set("p_meas", float("nan"))
    with pytest.raises(FMICallException):
        s.s.doStep(0.0, 0.1)
    assert any("input 'p_meas' is nan at t = 0 s" in m for m in s.log), s.log


def test_outputs_follow_parameters_in_initialization_mode(product_fmus):
    # the FMI 2.0 initialization contract of the Python FMUs: a get after a set recomputes
    s = Slave(product_fmus["hydrodynamics"])
    s.s.enterInitializationMode()
    s.set("eta0.z", 12.5)
    assert s.get_all()[s.outputs.index("eta.z")] == 12.5
    s.set("eta0.z", 7.0)
    s.s.exitInitializationMode()
    assert s.get_all()[s.outputs.index("eta.z")] == 7.0
    s.s.terminate()
    s.s.freeInstance()

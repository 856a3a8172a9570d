"""Every FMU we ship saves and restores its state (FMI 2.0 section 2.1.8, 3.0 section 2.2.8).

Each is stepped, saved, stepped on; then the saved state is restored into a fresh instance
(and into the same one) and stepped on again: the outputs must be the same bits. A state is
only restored into the FMU that made it, and the HIL bridge refuses, naming why.
"""

import pickle

import numpy as np
import pytest

from cosim.errors import FmiError
from cosim.fmi import Slave, load_model

#: every FMU of fmus_src but the HIL bridge (a board cannot be rewound: tested below)
SHIPPED = [
    "allocation", "allocation_pinv", "arm", "arm_controller", "camera", "compression", "dvl", "hydrodynamics",
    "imu", "ins", "linear", "mission", "ocean", "pressure_gauge", "pressure_sensor", "supplier_thrusters",
    "thrusters", "usbl", "vehicle_controller",
]  # fmt: skip


def _instance(path, name):
    s = Slave(load_model(path), name)
    s.instantiate()
    s.setup(0.0)
    s.enter_initialization()
    s.exit_initialization()
    return s


def _drive(s, k0, k1, rng_seed=0):
    """Step with varying inputs; return every output after each step."""
    m = s.model
    real_in = [v for v in m.variables if v.causality == "input" and v.signal_type == "Real"]
    outs = [v.value_reference for v in m.variables if v.causality == "output" and v.signal_type == "Real"]
    h = m.default_step or 0.1
    rows = []
    for k in range(k0, k1):
        if real_in:  # near each input's start value (a density stays a density), varying smoothly
            vals = []
            for i, v in enumerate(real_in):
                x0 = float(v.start) if v.start is not None else 0.0
                x = x0 * (1 + 0.01 * np.sin(0.3 * k + i)) + 0.05 * np.sin(0.2 * k + 2 * i)
                lo = v.min if v.min is not None else -np.inf
                hi = v.max if v.max is not None else np.inf
                vals.append(min(max(x, lo), hi))
            s.set_reals([v.value_reference for v in real_in], vals)
        s.do_step(k * h, h)
        rows.append(np.array(s.get_reals(outs)).tobytes())
    return rows


@pytest.mark.parametrize("name", SHIPPED)
def test_the_fmu_goes_on_from_its_saved_state_bit_for_bit(product_fmus, name):
    model = load_model(product_fmus[name])
    assert model.can_get_set_state and model.can_serialize_state, "the FMU must declare its state functions"
    a = _instance(product_fmus[name], "a")
    b = _instance(product_fmus[name], "b")
    try:
        _drive(a, 0, 15)
        saved = a.save_state()
        after = _drive(a, 15, 30)
        b.load_state(saved)  # another instance, as another process would
        assert _drive(b, 15, 30) == after
        a.load_state(saved)  # the same state set twice (FMI: the copy stays valid)
        assert _drive(a, 15, 30) == after
    finally:
        a.close()
        b.close()


def test_a_state_goes_only_into_the_fmu_that_made_it(product_fmus):
    thrusters = _instance(product_fmus["thrusters"], "t")
    hydro = _instance(product_fmus["hydrodynamics"], "h")
    try:
        state = thrusters.save_state()
        with pytest.raises(FmiError, match=r"another FMU|bytes, this FMU's are"):
            hydro.load_state(state)
        with pytest.raises(FmiError, match="bytes, this FMU's are"):
            thrusters.load_state(state[:-8])
    finally:
        thrusters.close()
        hydro.close()


def test_a_python_fmus_state_cannot_carry_code(product_fmus, tmp_path):
    """The exporter unpickles a state allowing only the types a model's state is made of."""

    class Evil:
        def __reduce__(self):
            return (open, (str(tmp_path / "pwned"), "w"))

    s = _instance(product_fmus["compression"], "c")
    try:
        with pytest.raises(FmiError):
            s.load_state(pickle.dumps({"v": Evil()}))
        assert not (tmp_path / "pwned").exists()
    finally:
        s.close()


def test_the_hil_bridge_refuses_to_save_a_board_it_cannot_rewind(product_fmus):
    model = load_model(product_fmus["hil_thrusters"])
    assert not model.can_get_set_state
    assert "board cannot be rewound" in model.description.description


@pytest.mark.parametrize("version", [2, 3])
def test_the_c_skeleton_saves_events_and_states_in_both_fmi_versions(cfmu, version):
    path = cfmu("bouncing_ball", version, me=False)
    a, b = _instance(path, "a"), _instance(path, "b")
    try:
        _drive(a, 0, 40)  # a few bounces: event flags and the state machine in the state
        saved = a.save_state()
        after = _drive(a, 40, 120)
        b.load_state(saved)
        assert _drive(b, 40, 120) == after
    finally:
        a.close()
        b.close()

"""The FMI layer against fmpy as an independent reference, for FMI 1.0, 2.0 and 3.0."""

import numpy as np
import pytest
from fmpy import simulate_fmu

import cosim
from cosim.errors import FmiError
from cosim.fmi import Slave, StepOutcome, load_model
from cosim.fmi.logbridge import recent


def test_model_description_is_read_into_cosim_types(fmus):
    m = load_model(fmus["thermal_source"])
    assert m.fmi_version == "2.0" and m.model_identifier == "thermal_source"
    t = m.by_name["T"]
    assert t.unit == "degC" and t.causality == "output" and t.signal_type == "Real"
    assert m.units["degC"].offset == pytest.approx(273.15)
    assert m.output_dependencies["T"] == ()


@pytest.mark.parametrize("name", ["linear1", "linear", "linear3"])
def test_slave_lifecycle_and_vectorized_io_for_each_fmi_version(fmus, name):
    m = load_model(fmus[name])
    s = Slave(m, f"s_{name}")
    with s:
        s.instantiate()
        s.setup(0.0, 1.0)
        k, b, u = (m.by_name[n].value_reference for n in ("k", "b", "u"))
        s.set_reals([k, b], [3.0, 0.5])
        s.enter_initialization()
        s.set_reals([u], [2.0])
        s.exit_initialization()
        assert s.do_step(0.0, 0.1) is StepOutcome.COMPLETE
        assert s.get_reals([m.by_name["y"].value_reference]) == [6.5]
        io = s.io(m.by_name["u"].type, [u])
        io.values[0] = -1.0
        io.set()
        s.do_step(0.1, 0.1)
        assert s.get_reals([m.by_name["y"].value_reference]) == [-2.5]


def test_error_status_raises_typed_exception_with_fmu_messages(fmus):
    m = load_model(fmus["linear"])
    with Slave(m, "failing") as s:
        s.instantiate()
        s.setup(0.0)
        s.set_reals([4], [0.0])  # fail_at = 0
        s.enter_initialization()
        s.exit_initialization()
        with pytest.raises(FmiError) as e:
            s.do_step(0.0, 0.1)
        assert e.value.instance == "failing" and e.value.function == "fmi2DoStep"
        assert e.value.status == "Error"
        assert any("injected failure" in msg for msg in e.value.messages)
        assert any("injected failure" in msg for msg in recent("failing"))


def test_single_fmu_run_matches_fmpy_reference_with_input_table(tmp_path, fmus):
    t = np.linspace(0, 1, 11)
    u = np.sin(3 * t)
    signals = np.array(list(zip(t, u, strict=True)), dtype=[("time", float), ("u", float)])
    ref = simulate_fmu(
        str(fmus["linear"]),
        stop_time=1.0,
        step_size=0.01,
        output_interval=0.01,
        start_values={"k": 2.0, "b": 0.5},
        input=signals,
        output=["y"],
    )
    res = cosim.simulate(
        fmus["linear"],
        stop_time=1.0,
        step_size=0.01,
        params={"linear.k": 2.0, "linear.b": 0.5},
        inputs={"linear.u": (t, u)},
    )
    np.testing.assert_allclose(res["linear.time"], ref["time"], atol=1e-12)
    np.testing.assert_allclose(res["linear.y"], ref["y"], atol=1e-12)


def test_single_python_fmu_matches_fmpy(fmus):
    ref = simulate_fmu(
        str(fmus["integrator"]),
        stop_time=1.0,
        step_size=0.1,
        output_interval=0.1,
        start_values={"u": 0.5, "x0": 1.0},
        output=["y"],
    )
    res = cosim.simulate(
        fmus["integrator"], stop_time=1.0, step_size=0.1, params={"integrator.u": 0.5, "integrator.x0": 1.0}
    )
    np.testing.assert_allclose(res["integrator.y"], ref["y"], atol=1e-12)
    np.testing.assert_allclose(res["integrator.y"], 1.0 + 0.5 * res["integrator.time"], atol=1e-12)


def test_fmi3_integer_and_boolean_outputs(fmus):
    res = cosim.simulate(fmus["linear3"], stop_time=0.5, params={"linear3.b": -1.0})
    assert list(res["linear3.n"]) == [0, 1, 2, 3, 4, 5]
    assert not res["linear3.positive"].any()


def test_extraction_happens_once_per_fmu_file(fmus):
    a, b = load_model(fmus["counter"]), load_model(fmus["counter"])
    assert a.directory == b.directory

"""The master algorithm against analytic and exactly-known discrete results."""

import numpy as np
import pytest
from support import Comp, connection_xml, make_ssp, ssd_text

import cosim
from cosim.errors import SimulationError

SUPPRESS = ' suppressUnitConversion="true"'


def oscillator(tmp_path, fmus, h=0.01, stop=2.0, algorithm="gauss-seidel"):
    """a' = -b, b' = a, split over two integrator FMUs: a = cos t, b = sin t."""
    bind_a = (
        "<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet "
        'version="1.0" name="a"><ssv:Parameters><ssv:Parameter name="k"><ssv:Real value="-1"/>'
        '</ssv:Parameter><ssv:Parameter name="x0"><ssv:Real value="1"/></ssv:Parameter>'
        "</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>"
        "</ssd:ParameterBindings>"
    )
    comps = [Comp("a", "integrator", bindings=bind_a), Comp("b", "integrator")]
    conns = [connection_xml("a.y", "b.u", SUPPRESS), connection_xml("b.y", "a.u", SUPPRESS)]
    ssd = ssd_text("osc", comps, conns, stop=stop, master=f'baseStepSize="{h}" algorithm="{algorithm}"')
    return make_ssp(tmp_path / f"osc_{algorithm}", ssd, {"integrator": fmus["integrator"]})


def reference(h, n, gauss_seidel):
    a, b = [1.0], [0.0]
    for _ in range(n):
        an = a[-1] - h * b[-1]
        bn = b[-1] + h * (an if gauss_seidel else a[-1])
        a.append(an)
        b.append(bn)
    return np.array(a), np.array(b)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_coupled_oscillator_matches_exact_discrete_scheme(tmp_path, fmus, algorithm):
    h, stop = 0.01, 2.0
    res = cosim.simulate(oscillator(tmp_path, fmus, h, stop, algorithm))
    a_ref, b_ref = reference(h, 200, algorithm == "gauss-seidel")
    np.testing.assert_allclose(res["a.y"], a_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res["b.y"], b_ref, rtol=0, atol=1e-12)
    t = res["a.time"]
    np.testing.assert_allclose(t, np.arange(201) * h, atol=1e-12)
    # both converge to the analytic solution at first order in h
    assert np.max(np.abs(res["a.y"] - np.cos(t))) < 2 * h


def test_jacobi_gains_energy_gauss_seidel_does_not(tmp_path, fmus):
    h, stop = 0.05, 20.0
    n = round(stop / h)
    jac = cosim.simulate(oscillator(tmp_path, fmus, h, stop, "jacobi"))
    gs = cosim.simulate(oscillator(tmp_path, fmus, h, stop, "gauss-seidel"))
    r_jac = np.hypot(jac["a.y"], jac["b.y"])
    # explicit Euler on a rotation: |z| grows by sqrt(1 + h^2) per step, exactly
    assert r_jac[-1] == pytest.approx((1 + h * h) ** (n / 2), rel=1e-10)
    r_gs = np.hypot(gs["a.y"], gs["b.y"])
    assert r_gs.max() < 1 + h and r_gs.min() > 1 - h  # symplectic Euler stays bounded


def test_loop_is_broken_and_reported(tmp_path, fmus):
    s = cosim.load(oscillator(tmp_path, fmus))
    from cosim.execution import Execution

    with Execution(s) as ex:
        ex.initialize()
        assert ex.algorithm.order == ["a", "b"]
        assert ex.algorithm.delayed == [("b", "a")]


def test_multirate_component_steps_on_its_own_period(tmp_path, fmus):
    comps = [Comp("fast", "counter", step=0.1), Comp("slow", "counter", step=0.3)]
    ssd = ssd_text("mr", comps, [], stop=0.9, master='baseStepSize="0.1"')
    res = cosim.simulate(make_ssp(tmp_path / "mr", ssd, {"counter": fmus["counter"]}))
    assert list(res["fast.n"]) == list(range(10))
    np.testing.assert_allclose(res["slow.time"], [0.0, 0.3, 0.6, 0.9], atol=1e-12)
    assert list(res["slow.n"]) == [0, 1, 2, 3]
    assert res["slow.h_last"][-1] == pytest.approx(0.3)
    assert res["slow.t_last"][-1] == pytest.approx(0.6)


def test_unit_conversion_with_offset_and_scale_on_connections(tmp_path, fmus):
    comps = [Comp("src", "thermal_source"), Comp("dst", "thermal_sink")]
    conns = [connection_xml("src.T", "dst.T_in"), connection_xml("src.p", "dst.p_in")]
    ssd = ssd_text("thermal", comps, conns, stop=1.0, master='baseStepSize="0.25"')
    res = cosim.simulate(
        make_ssp(
            tmp_path / "th",
            ssd,
            {"thermal_source": fmus["thermal_source"], "thermal_sink": fmus["thermal_sink"]},
        )
    )
    t = res["src.time"]
    np.testing.assert_allclose(res["src.T"], 20.0 + t, atol=1e-12)
    np.testing.assert_allclose(res["dst.T_seen"], 20.0 + t + 273.15, atol=1e-9)  # degC -> K
    np.testing.assert_allclose(res["dst.p_seen"], 1e5, rtol=1e-15)  # bar -> Pa


def test_linear_transformation_applies_after_unit_conversion(tmp_path, fmus):
    comps = [Comp("src", "thermal_source"), Comp("dst", "thermal_sink")]
    lt = '<ssc:LinearTransformation factor="2" offset="1"/>'
    conns = [
        connection_xml("src.T", "dst.T_in", inner=lt),
        connection_xml("src.p", "dst.p_in", SUPPRESS, inner='<ssc:LinearTransformation factor="3"/>'),
    ]
    ssd = ssd_text("thermal", comps, conns, stop=0.5, master='baseStepSize="0.25"')
    res = cosim.simulate(
        make_ssp(
            tmp_path / "lt",
            ssd,
            {"thermal_source": fmus["thermal_source"], "thermal_sink": fmus["thermal_sink"]},
        )
    )
    np.testing.assert_allclose(res["dst.T_seen"], 2 * (20.0 + res["src.time"] + 273.15) + 1, atol=1e-9)
    np.testing.assert_allclose(res["dst.p_seen"], 3.0, atol=1e-15)  # no unit conversion, only x3


def test_connector_unit_differs_from_fmu_unit(tmp_path, fmus):
    # the slot says degC for the sink's input; the FMU works in K: convert at the boundary
    comps = [Comp("src", "thermal_source"), Comp("dst", "thermal_sink", [("T_in", "input", "Real", "degC")])]
    ssd = ssd_text(
        "thermal", comps, [connection_xml("src.T", "dst.T_in")], stop=0.5, master='baseStepSize="0.25"'
    )
    res = cosim.simulate(
        make_ssp(
            tmp_path / "cu",
            ssd,
            {"thermal_source": fmus["thermal_source"], "thermal_sink": fmus["thermal_sink"]},
        )
    )
    np.testing.assert_allclose(res["dst.T_seen"], 20.0 + res["src.time"] + 273.15, atol=1e-9)


def _binding(params, file=None):
    if file:
        return f'<ssd:ParameterBindings><ssd:ParameterBinding source="{file}"/></ssd:ParameterBindings>'
    body = "".join(
        f'<ssv:Parameter name="{k}"><ssv:Real value="{v}"/></ssv:Parameter>' for k, v in params.items()
    )
    return (
        '<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" '
        f'name="p"><ssv:Parameters>{body}</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues>'
        "</ssd:ParameterBinding></ssd:ParameterBindings>"
    )


SSV = (
    '<?xml version="1.0" encoding="UTF-8"?><ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/'
    'SystemStructureParameterValues" version="1.0" name="f"><ssv:Parameters>{}</ssv:Parameters>'
    "</ssv:ParameterSet>"
)


def _param_system(tmp_path, fmus, system_level=False, name="pp"):
    ssv = SSV.format(
        '<ssv:Parameter name="k"><ssv:Real value="2"/></ssv:Parameter>'
        '<ssv:Parameter name="u"><ssv:Real value="1"/></ssv:Parameter>'
    )
    comps = [Comp("lin", "linear", bindings=_binding({}, "resources/lin.ssv"))]
    extra = ""
    if system_level:
        extra = _binding({"lin.k": 4})
    ssd = ssd_text("pp", comps, [], stop=0.1, system_extra=extra, master='baseStepSize="0.1"')
    return make_ssp(tmp_path / name, ssd, {"linear": fmus["linear"]}, {"resources/lin.ssv": ssv})


def test_parameter_precedence(tmp_path, fmus):
    ssp = _param_system(tmp_path, fmus)
    assert cosim.simulate(ssp)["lin.y"][-1] == 2.0  # SSV over the FMU's start (k = 1)
    ssp2 = _param_system(tmp_path, fmus, system_level=True, name="pp2")
    assert cosim.simulate(ssp2)["lin.y"][-1] == 4.0  # the system level over the component level
    assert cosim.simulate(ssp2, params={"lin.k": 5})["lin.y"][-1] == 5.0  # the command line over all


def test_ssm_mapping_and_parameter_units(tmp_path, fmus):
    ssv = SSV.format(
        '<ssv:Parameter name="gain"><ssv:Real value="10"/></ssv:Parameter>'
        '<ssv:Parameter name="p0"><ssv:Real value="250" unit="kPa"/></ssv:Parameter>'
    )
    ssm = (
        '<?xml version="1.0" encoding="UTF-8"?><ssm:ParameterMapping xmlns:ssm="http://ssp-standard.org/'
        'SSP1/SystemStructureParameterMapping" xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"'
        ' version="1.0"><ssm:MappingEntry source="gain" target="rate">'
        '<ssc:LinearTransformation factor="0.5"/>'
        '</ssm:MappingEntry><ssm:MappingEntry source="p0" target="p0"/></ssm:ParameterMapping>'
    )
    b = (
        '<ssd:ParameterBindings><ssd:ParameterBinding source="resources/p.ssv">'
        '<ssd:ParameterMapping source="resources/p.ssm"/></ssd:ParameterBinding></ssd:ParameterBindings>'
    )
    ssd = ssd_text(
        "map", [Comp("src", "thermal_source", bindings=b)], [], stop=1.0, master='baseStepSize="1"'
    )
    ssp = make_ssp(
        tmp_path / "map",
        ssd,
        {"thermal_source": fmus["thermal_source"]},
        {"resources/p.ssv": ssv, "resources/p.ssm": ssm},
    )
    res = cosim.simulate(ssp)
    assert res["src.T"][-1] == pytest.approx(20.0 + 5.0 * 1.0)  # rate = 0.5 * gain
    assert res["src.p"][-1] == pytest.approx(2.5)  # 250 kPa = 2.5 bar
    # SSP: once a mapping is attached, only what it maps applies (p0 unmapped: its start, 1 bar)
    ssm_gain_only = ssm.replace('<ssm:MappingEntry source="p0" target="p0"/>', "")
    ssp2 = make_ssp(
        tmp_path / "map2",
        ssd,
        {"thermal_source": fmus["thermal_source"]},
        {"resources/p.ssv": ssv, "resources/p.ssm": ssm_gain_only},
    )
    res2 = cosim.simulate(ssp2)
    assert res2["src.T"][-1] == pytest.approx(25.0)
    assert res2["src.p"][-1] == pytest.approx(1.0)


def test_stop_when_boolean_output(tmp_path, fmus):
    r = cosim.simulate(fmus["counter"], stop_time=5.0, params={"counter.n_done": 7}, stop_when="counter.done")
    assert r.result.stop_reason == "stop-when counter.done"
    assert r.result.end_time == pytest.approx(0.7)
    assert r["counter.n"][-1] == 7


def test_stop_when_an_fmu_terminates(fmus):
    r = cosim.simulate(fmus["linear3"], stop_time=5.0, params={"linear3.terminate_at": 0.35})
    assert r.result.stop_reason.startswith("terminated by component")
    assert r.result.end_time == pytest.approx(0.4)


def test_stop_time_is_reached_exactly(fmus):
    r = cosim.simulate(fmus["counter"], stop_time=100.0)
    assert r.result.end_time == 100.0 and r.result.steps == 1000


def test_integer_and_boolean_signals_cross_fmi_versions(tmp_path, fmus):
    comps = [Comp("c1", "counter"), Comp("c2", "counter"), Comp("l3", "linear3")]
    conns = [connection_xml("c1.n", "c2.count_in"), connection_xml("l3.positive", "c2.flag_in")]
    bind = _binding({"b": 1.0})
    comps[2] = Comp("l3", "linear3", bindings=bind)
    ssd = ssd_text("ib", comps, conns, stop=0.5, master='baseStepSize="0.1"')
    res = cosim.simulate(
        make_ssp(tmp_path / "ib", ssd, {"counter": fmus["counter"], "linear3": fmus["linear3"]})
    )
    # Gauss-Seidel: c1 steps first, so c2 sees c1's new count, plus 1000 for l3's "positive"
    np.testing.assert_array_equal(res["c2.echo"][1:], np.arange(1, 6) + 1000)
    assert res["l3.positive"].dtype == bool and res["l3.positive"].all()


def test_algebraic_loop_that_plain_iteration_cannot_converge_is_solved(tmp_path, fmus):
    # y1 = 2 u1 + 1, u1 = y2 = y1: sweeping diverges (gain 2), Anderson's acceleration solves it
    comps = [Comp("l1", "linear", bindings=_binding({"k": 2.0, "b": 1.0})), Comp("l2", "linear")]
    conns = [connection_xml("l1.y", "l2.u"), connection_xml("l2.y", "l1.u")]
    ssd = ssd_text("loop", comps, conns, stop=0.1, master='baseStepSize="0.1"')
    res = cosim.simulate(make_ssp(tmp_path / "loop", ssd, {"linear": fmus["linear"]}))
    assert res["l1.y"][0] == pytest.approx(-1.0, abs=1e-12)


def test_algebraic_loop_broken_by_a_delay_that_cannot_converge_is_reported_by_name(tmp_path, fmus):
    from cosim.coupling import Coupling

    comps = [Comp("l1", "linear", bindings=_binding({"k": 2.0, "b": 1.0})), Comp("l2", "linear")]
    conns = [connection_xml("l1.y", "l2.u"), connection_xml("l2.y", "l1.u")]
    ssd = ssd_text("loop", comps, conns, stop=0.1, master='baseStepSize="0.1"')
    with pytest.raises(SimulationError, match=r"l1\.u -> l1\.y -> l2\.u -> l2\.y"):
        cosim.simulate(
            make_ssp(tmp_path / "loop", ssd, {"linear": fmus["linear"]}),
            coupling=Coupling(algebraic_loops="delay"),
        )


def test_algebraic_loop_that_contracts_is_solved_at_initialization(tmp_path, fmus):
    comps = [Comp("l1", "linear", bindings=_binding({"k": 0.5, "b": 1.0})), Comp("l2", "linear")]
    conns = [connection_xml("l1.y", "l2.u"), connection_xml("l2.y", "l1.u")]
    ssd = ssd_text("loop", comps, conns, stop=0.1, master='baseStepSize="0.1"')
    res = cosim.simulate(make_ssp(tmp_path / "loop2", ssd, {"linear": fmus["linear"]}))
    assert res["l1.y"][0] == pytest.approx(2.0, abs=1e-12)  # y = 0.5 y + 1


def test_nested_system_connectors_are_traced(tmp_path, fmus):
    sub = (
        '<ssd:System name="inner"><ssd:Connectors><ssd:Connector name="Tin" kind="input">'
        '<ssc:Real unit="degC"/></ssd:Connector></ssd:Connectors><ssd:Elements>'
        '<ssd:Component name="dst" source="resources/thermal_sink.fmu"/></ssd:Elements><ssd:Connections>'
        + connection_xml("Tin", "dst.T_in")
        + "</ssd:Connections></ssd:System>"
    )
    ssd = ssd_text(
        "nest",
        [Comp("src", "thermal_source")],
        [connection_xml("src.T", "inner.Tin")],
        stop=0.5,
        master='baseStepSize="0.25"',
        subsystems=sub,
    )
    res = cosim.simulate(
        make_ssp(
            tmp_path / "nest",
            ssd,
            {"thermal_source": fmus["thermal_source"], "thermal_sink": fmus["thermal_sink"]},
        )
    )
    np.testing.assert_allclose(res["inner.dst.T_seen"], 20.0 + res["src.time"] + 273.15, atol=1e-9)


def test_seed_reaches_each_component_distinctly_and_reproducibly(tmp_path, fmus):
    comps = [Comp("c1", "counter"), Comp("c2", "counter")]
    ssp = make_ssp(tmp_path / "seed", ssd_text("s", comps, [], stop=0.1), {"counter": fmus["counter"]})
    a = cosim.simulate(ssp, seed=1)
    b = cosim.simulate(ssp, seed=1)
    c = cosim.simulate(ssp, seed=2)
    assert a["c1.seed_out"][-1] == b["c1.seed_out"][-1]
    assert a["c1.seed_out"][-1] != a["c2.seed_out"][-1]
    assert a["c1.seed_out"][-1] != c["c1.seed_out"][-1]


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_native_kernel_and_python_loop_give_identical_bits(tmp_path, fmus, monkeypatch, algorithm):
    import cosim.native
    from cosim.execution import Execution

    ssp = oscillator(tmp_path, fmus, 0.01, 1.0, algorithm)
    comps = [Comp("c1", "counter"), Comp("c2", "counter", step=0.3), Comp("l3", "linear3")]
    conns = [connection_xml("c1.n", "c2.count_in"), connection_xml("l3.positive", "c2.flag_in")]
    mixed = make_ssp(
        tmp_path / f"mixed_{algorithm}",
        ssd_text("m", comps, conns, stop=1.2, master=f'baseStepSize="0.1" algorithm="{algorithm}"'),
        {"counter": fmus["counter"], "linear3": fmus["linear3"]},
    )
    for system in (ssp, mixed):
        results = []
        for native in (True, False):
            monkeypatch.setattr(cosim.native, "_KERNEL", None if native else False)
            s = cosim.load(system)
            from cosim.observers import MemoryRecorder

            mem = MemoryRecorder()
            with Execution(s, observers=[mem]) as ex:
                ex.run()
                assert ex.algorithm.native is native
            results.append(mem.arrays())
        a, b = results
        assert a.keys() == b.keys()
        for k in a:
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_loop_order_puts_the_component_without_feedthrough_first(tmp_path, fmus):
    # a controller (linear: y depends on u) declared before a plant (integrator: state output)
    comps = [Comp("ctrl", "linear"), Comp("plant", "integrator")]
    conns = [connection_xml("plant.y", "ctrl.u", SUPPRESS), connection_xml("ctrl.y", "plant.u", SUPPRESS)]
    s = cosim.load(
        make_ssp(
            tmp_path / "fb",
            ssd_text("fb", comps, conns, stop=0.1),
            {"linear": fmus["linear"], "integrator": fmus["integrator"]},
        )
    )
    from cosim.execution import Execution

    with Execution(s) as ex:
        ex.initialize()
        assert ex.algorithm.order == ["plant", "ctrl"]
        assert ex.algorithm.delayed == [("ctrl", "plant")]

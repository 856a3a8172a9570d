"""Coupling beyond fixed-step hold: algebraic loops solved, extrapolation, the adaptive master.

Against known answers: rings of gains whose fixed point is known in closed form at every
time, the nonlinear loop of OMSimulator#808, and the two-mass oscillator split into two FMUs
(force/displacement, Kübler & Schiehlen 2000) against its matrix exponential.
"""

import math

import numpy as np
import pytest
from scipy.linalg import expm
from support import Comp, connection_xml, make_ssp, ssd_text

import cosim
from cosim.coupling import Coupling
from cosim.errors import SimulationError
from cosim.loops import anderson

S = ' suppressUnitConversion="true"'


def ring(tmp_path, gain, n=2, name="ring", h=0.1, stop=2.0, master=""):
    comps = [Comp(chr(65 + i), "gain") for i in range(n)]
    conns = [connection_xml(f"{chr(65 + i)}.y", f"{chr(65 + (i + 1) % n)}.u", S) for i in range(n)]
    ssd = ssd_text(name, comps, conns, stop=stop, master=f'baseStepSize="{h}" {master}')
    return make_ssp(tmp_path / name, ssd, {"gain": gain})


ISSUE = {"A.k": 0.5, "A.b": 1.0, "A.c": 0.3, "B.k": -0.3, "B.b": 2.0}  # the issue's ring


def issue_fixed_point(t):
    # A.y = 0.5 (-0.3 A.y + 2) + 1 + 0.3 sin t
    return (2.0 + 0.3 * np.sin(t)) / 1.15


@pytest.mark.parametrize("late", [0, 1])
def test_a_driven_ring_of_gains_is_at_its_fixed_point_at_every_communication_point(tmp_path, cfmu, late):
    # late = 1: the FMUs compute their outputs in a step only (not in Initialization Mode)
    p = ring(tmp_path, cfmu("gain", me=False))
    res = cosim.simulate(p, params={**ISSUE, "A.late": late, "B.late": late})
    t = res["A.time"]
    assert len(t) == 21
    np.testing.assert_allclose(res["A.y"], issue_fixed_point(t), rtol=0, atol=1e-9)
    np.testing.assert_allclose(res["B.y"], -0.3 * res["A.y"] + 2.0, rtol=0, atol=1e-9)
    loops = res.result.notes
    assert not any("delay" in n for n in loops)


def test_a_ring_broken_by_a_delay_lags_a_step_and_says_so(tmp_path, cfmu):
    p = ring(tmp_path, cfmu("gain", me=False))
    res = cosim.simulate(p, params=ISSUE, coupling=Coupling(algebraic_loops="delay"))
    y = res["A.y"]
    assert y[0] == pytest.approx(issue_fixed_point(0.0), abs=1e-12)  # solved at initialization
    assert y[1] == pytest.approx(1.76908, abs=1e-5)  # the issue's lagging value (1.76517 solves it)
    assert abs(y[1] - issue_fixed_point(0.1)) > 3e-3
    assert any("A <-> B is broken by a one-step delay" in n for n in res.result.notes)


def test_three_gains_in_a_nonlinear_ring_solve_by_anderson_and_by_newton(tmp_path, cfmu):
    p = ring(tmp_path, cfmu("gain", me=False), n=3, name="ring3")
    params = {"A.k": 0.4, "A.n": 0.1, "A.c": 0.5, "B.k": -0.7, "B.b": 0.5, "C.k": 0.9, "C.n": -0.05,
              "C.b": -1.0}  # fmt: skip
    for solver in ("anderson", "newton"):
        res = cosim.simulate(p, params=params, coupling=Coupling(loop_solver=solver))
        t, a, b, c = res["A.time"], res["A.y"], res["B.y"], res["C.y"]
        assert np.abs(a - (0.4 * c + 0.1 * c**3 + 1 + 0.5 * np.sin(t))).max() < 1e-9
        assert np.abs(b - (-0.7 * a + 0.5)).max() < 1e-9
        assert np.abs(c - (0.9 * b - 0.05 * b**3 - 1)).max() < 1e-9


def test_the_nonlinear_loop_of_omsimulator_808_converges_to_its_published_solution(tmp_path, cfmu):
    comps = [Comp("A", "a"), Comp("B", "b")]
    conns = [connection_xml("A.a", "B.a", S), connection_xml("A.b", "B.b", S),
             connection_xml("B.c", "A.c", S)]  # fmt: skip
    ssd = ssd_text("l808", comps, conns, stop=0.5, master='baseStepSize="0.1"')
    p = make_ssp(tmp_path / "l808", ssd, {"a": cfmu("loop808_a", me=False), "b": cfmu("loop808_b", me=False)})
    for solver in ("anderson", "newton"):
        res = cosim.simulate(p, coupling=Coupling(loop_solver=solver))
        np.testing.assert_allclose(res["A.b"], -1.8, atol=1e-9)
        np.testing.assert_allclose(res["A.a"], 0.635425, atol=1e-6)
        np.testing.assert_allclose(res["B.c"], 1.164575, atol=1e-6)
        np.testing.assert_allclose(res["A.a"] ** 2 + res["A.b"] ** 2 + res["B.c"] ** 2, 5.0, atol=1e-9)


def test_a_loop_with_no_solution_names_its_connections_and_residual(tmp_path, cfmu):
    # y_A = u_A + 1, y_B = u_B: x = x + 1 has no solution
    p = ring(tmp_path, cfmu("gain", me=False), name="nosol")
    with pytest.raises(SimulationError) as e:
        cosim.simulate(p, params={"A.k": 1.0, "B.k": 1.0, "B.b": 0.0}, coupling=Coupling(loop_iterations=20))
    text = str(e.value)
    assert "A.y -> B.u" in text and "B.y -> A.u" in text and "residual" in text


def test_a_loop_whose_fmus_cannot_restore_their_state_is_broken_and_said_why(tmp_path, cfmu):
    p = ring(tmp_path, cfmu("gain", me=False, state=False), name="nostate")
    res = cosim.simulate(p, params=ISSUE)
    assert res["A.y"][1] == pytest.approx(1.76908, abs=1e-5)
    assert any("cannot restore its state" in n for n in res.result.notes)


def test_loop_settings_come_from_the_ssd_and_from_param(tmp_path, cfmu):
    p = ring(tmp_path, cfmu("gain", me=False), name="annotated", master='algebraicLoops="delay"')
    assert cosim.simulate(p, params=ISSUE)["A.y"][1] == pytest.approx(1.76908, abs=1e-5)
    res = cosim.simulate(p, params={**ISSUE, "loops.mode": "solve", "loops.tolerance": "1e-13"})
    assert res["A.y"][1] == pytest.approx(issue_fixed_point(0.1), abs=1e-12)
    bad = ring(tmp_path, cfmu("gain", me=False), name="bad", master='loopIterations="0"')
    with pytest.raises(cosim.CosimError, match="loopIterations='0'"):
        cosim.load(bad)


def test_anderson_solves_a_linear_map_in_n_plus_one_tries():
    rng = np.random.default_rng(3)
    m = rng.normal(size=(4, 4)) * 0.9  # not a contraction in general
    c = rng.normal(size=4)
    x, tries, res = anderson(lambda x: m @ x + c, np.zeros(4), 1e-12, 50)
    np.testing.assert_allclose(x, np.linalg.solve(np.eye(4) - m, c), atol=1e-10)
    assert tries <= 4 + 2 and res <= 1e-12


# -- the two-mass oscillator -----------------------------------------------------------------

C1 = C2 = 4 * math.pi**2
CC = 16 * math.pi**2


def oscillator(tmp_path, cfmu, h, name="osc", **kw):
    s1 = cfmu("oscillator_s1", me=False, define={"CS_SUBSTEP": "1e-4"}, **kw)
    s2 = cfmu("oscillator_s2", me=False, define={"CS_SUBSTEP": "1e-4"}, **kw)
    comps = [Comp("s1", "s1"), Comp("s2", "s2")]
    conns = [connection_xml("s1.F", "s2.F", S), connection_xml("s2.x2", "s1.x2", S),
             connection_xml("s2.v2", "s1.v2", S)]  # fmt: skip
    ssd = ssd_text(name, comps, conns, stop=2.0, master=f'baseStepSize="{h}"')
    return make_ssp(tmp_path / name, ssd, {"s1": s1, "s2": s2})


def error(res, cc=CC):
    """The largest error of either mass's position against the matrix exponential."""
    a = np.array([[0, 1, 0, 0], [-(C1 + cc), 0, cc, 0], [0, 0, 0, 1], [cc, 0, -(C2 + cc), 0]])
    t = res["s2.time"]
    z = np.array([expm(a * ti) @ [1.0, 0.0, 0.0, 0.0] for ti in t])
    return max(np.abs(res["s1.x1"] - z[:, 0]).max(), np.abs(res["s2.x2"] - z[:, 2]).max())


def steps(res):
    return len(res["s2.time"]) - 1


def test_the_adaptive_master_beats_gauss_seidel_with_fewer_than_half_its_steps(tmp_path, cfmu):
    for h in (1e-3, 5e-3):
        p = oscillator(tmp_path, cfmu, h, name=f"osc{h}")
        gs = cosim.simulate(p)
        ad = cosim.simulate(p, algorithm="adaptive")
        assert steps(gs) == round(2.0 / h)
        assert error(ad) <= error(gs) and steps(ad) <= steps(gs) / 2, (error(ad), error(gs), steps(ad))
        report = ad.result  # the run ends on the stop time exactly
        assert report.end_time == 2.0


def test_the_adaptive_master_is_of_second_order_in_its_tolerance(tmp_path, cfmu):
    p = oscillator(tmp_path, cfmu, 1e-3)
    coarse = cosim.simulate(p, algorithm="adaptive", coupling=Coupling(step_rtol=1e-2, step_atol=1e-4))
    fine = cosim.simulate(p, algorithm="adaptive", coupling=Coupling(step_rtol=1e-4, step_atol=1e-6))
    # a hundredth of the tolerance: a hundredth of the error, ten times the steps (order 2)
    assert error(fine) < error(coarse) / 50
    assert 5 < steps(fine) / steps(coarse) < 15


def test_without_state_the_adaptive_master_never_rejects_and_is_no_worse(tmp_path, cfmu):
    p = oscillator(tmp_path, cfmu, 1e-3, name="osc_ns", state=False)
    ex_runs = []
    from cosim.execution import Execution, RunOptions

    with Execution(cosim.load(p), RunOptions(algorithm="adaptive")) as ex:
        ex.run()
        ex_runs.append(ex.stepper.report())
    rep = ex_runs[0]
    assert rep["rollback"] is False and rep["rejected"] == 0
    assert sorted(rep["after_acceptance"]) == ["s1", "s2"]
    gs = cosim.simulate(p)
    ad = cosim.simulate(p, algorithm="adaptive")
    assert error(ad) <= error(gs) and steps(ad) <= steps(gs)


def test_input_extrapolation_under_jacobi(tmp_path, cfmu):
    # hold: order 1. Extrapolated and held (an FMU that cannot interpolate): still order 1 here,
    # since s1's force feeds through from the held x2 (Busch 2016), but a third of the error.
    # Given the polynomial's derivatives (canInterpolateInputs): order q + 1.
    errs = {}
    for interp in (False, True):
        for order in (0, 1, 2):
            for h in (2e-3, 1e-3):
                p = oscillator(tmp_path, cfmu, h, name=f"j{h}{interp}", interpolate=interp)
                res = cosim.simulate(p, algorithm="jacobi", coupling=Coupling(extrapolation=order))
                errs[interp, order, h] = error(res)

    def ratio(interp, order):
        return errs[interp, order, 1e-3] / errs[interp, order, 2e-3]

    assert ratio(False, 0) == pytest.approx(0.5, abs=0.1)
    assert ratio(False, 1) == pytest.approx(0.5, abs=0.1)
    assert errs[False, 1, 1e-3] < errs[False, 0, 1e-3] / 2.5
    assert ratio(True, 1) == pytest.approx(0.25, abs=0.03)
    assert ratio(True, 2) == pytest.approx(0.125, abs=0.02)
    assert errs[True, 0, 1e-3] == errs[False, 0, 1e-3]  # hold: the same steps either way


def test_the_adaptive_steps_are_recorded(tmp_path, cfmu):
    from mcap.reader import make_reader

    p = oscillator(tmp_path, cfmu, 1e-3, name="rec")
    out = tmp_path / "rec.mcap"
    res = cosim.simulate(p, algorithm="adaptive", output=out)
    import json

    with out.open("rb") as f:
        msgs = [json.loads(m.data) for _, _, m in make_reader(f).iter_messages(topics=["/cosim/steps"])]
    assert len(msgs) == steps(res)
    assert sum(m["step"] for m in msgs) == pytest.approx(2.0, abs=1e-9)
    assert all(m["error"] <= 1.0 + 1e-9 for m in msgs)

"""Model-exchange FMUs in a co-simulation slot, against analytic solutions and references.

The test models (tests/fmus/c/models, on the cfmu skeleton) check the FMI state machine
strictly, as the Reference FMUs do: a call in the wrong mode fails the run.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from support import Comp, connection_xml, make_ssp, ssd_text

import cosim
from cosim.cli.main import main


def bouncing_ball(t, h0=1.0, g=9.81, e=0.7, v_min=0.1):
    """The analytic height of the bouncing ball at times t (and the bounce times)."""
    v1 = math.sqrt(2 * g * h0)
    bounces = [math.sqrt(2 * h0 / g)]
    speeds = [e * v1]  # upward speed after each bounce
    while speeds[-1] >= v_min and bounces[-1] < t[-1] + 1:
        bounces.append(bounces[-1] + 2 * speeds[-1] / g)
        speeds.append(e * speeds[-1])
    h = np.empty_like(t)
    for k, tk in enumerate(t):
        if tk < bounces[0]:
            h[k] = h0 - 0.5 * g * tk**2
            continue
        i = int(np.searchsorted(bounces, tk, side="right")) - 1
        v = speeds[i]
        if v < v_min:
            h[k] = 0.0
            continue
        s = tk - bounces[i]
        h[k] = max(v * s - 0.5 * g * s**2, 0.0)
    return h, bounces


@pytest.mark.parametrize("version", [2, 3])
def test_bouncing_ball_follows_the_analytic_trajectory(cfmu, version):
    fmu = cfmu("bouncing_ball", version, cs=False)  # model exchange only
    r = cosim.simulate(fmu, stop_time=3.0, step_size=0.01, params={"tolerance": 1e-9})
    t, h, v = r["bouncing_ball.time"], r["bouncing_ball.h"], r["bouncing_ball.v"]
    exact, bounces = bouncing_ball(t)
    assert t[-1] == pytest.approx(3.0)
    assert np.max(np.abs(h - exact)) < 1e-5
    # each bounce is a state event located by the integrator: the speed flips sign there
    flips = t[1:][(v[:-1] < 0) & (v[1:] > 0)]
    expected = [b for b in bounces if b < 3.0 and b < bounces[-1]]
    assert len(flips) >= 5
    for f, b in zip(flips, expected, strict=False):
        assert b <= f <= b + 0.01 + 1e-9  # the first grid point after the analytic bounce


@pytest.mark.parametrize("version", [2, 3])
def test_dahlquist_is_exp_minus_kt(cfmu, version):
    r = cosim.simulate(cfmu("dahlquist", version, cs=False), params={"dahlquist.k": 2.0, "tolerance": 1e-8})
    t, x = r["dahlquist.time"], r["dahlquist.x"]
    assert t[-1] == pytest.approx(10.0)
    assert np.max(np.abs(x - np.exp(-2.0 * t))) < 1e-7


@pytest.mark.parametrize("version", [2, 3])
def test_van_der_pol_matches_a_tight_scipy_reference(cfmu, version):
    r = cosim.simulate(cfmu("vanderpol", version, cs=False), params={"tolerance": 1e-10})
    t = r["vanderpol.time"]

    def rhs(_t, y):
        return [y[1], (1 - y[0] ** 2) * y[1] - y[0]]

    ref = solve_ivp(rhs, (0, 20), [2.0, 0.0], t_eval=t, method="DOP853", rtol=1e-12, atol=1e-12)
    assert np.max(np.abs(r["vanderpol.x0"] - ref.y[0])) < 1e-6
    assert np.max(np.abs(r["vanderpol.x1"] - ref.y[1])) < 1e-6


@pytest.mark.parametrize("version", [2, 3])
def test_stair_counts_by_time_events(cfmu, version):
    r = cosim.simulate(cfmu("stair", version, cs=False), stop_time=10.0, step_size=0.2)
    t, n = r["stair.time"], r["stair.counter"]
    # the time event at each whole second is handled at that communication point
    assert list(n) == [math.floor(x + 1e-9) + 1 for x in t]
    assert n[-1] == 11


@pytest.mark.parametrize("version", [2, 3])
def test_resource_is_read_from_the_fmus_resources_folder(cfmu, version):
    r = cosim.simulate(cfmu("resource", version, cs=False))
    assert set(r["resource.y"]) == {ord("a")}


@pytest.mark.parametrize("version", [2, 3])
def test_model_exchange_equals_its_co_simulation_export(cfmu, version):
    me = cosim.simulate(cfmu("vanderpol", version, cs=False), params={"tolerance": 1e-10})
    cs = cosim.simulate(cfmu("vanderpol", version, me=False))  # the FMU's own RK4 at 1 ms
    assert np.max(np.abs(me["vanderpol.x0"] - cs["vanderpol.x0"])) < 1e-6


@pytest.mark.parametrize("version", [2, 3])
def test_terminate_simulation_ends_the_run_cleanly(cfmu, version, tmp_path):
    r = cosim.simulate(cfmu("terminator", version, cs=False), stop_time=2.0, step_size=0.1)
    assert r.result.success
    assert r.result.stop_reason == "terminated by component 'terminator'"
    assert r.result.end_time == pytest.approx(0.5)
    assert r["terminator.x"][-1] == pytest.approx(0.5, abs=1e-9)


@pytest.mark.parametrize("version", [2, 3])
def test_discrete_inputs_are_set_in_event_mode(cfmu, fmus, tmp_path, version):
    """A co-simulation counter drives the model-exchange FMU's Integer input each step."""
    ssd = ssd_text(
        "ft",
        [Comp("cnt", "counter"), Comp("ft", "feedthrough")],
        [connection_xml("cnt.n", "ft.k")],
        stop=1.0,
        master='baseStepSize="0.1"',
    )
    ssp = make_ssp(
        tmp_path / f"ft{version}",
        ssd,
        {"counter": fmus["counter"], "feedthrough": cfmu("feedthrough", version, cs=False)},
    )
    r = cosim.simulate(ssp, params={"ft.u": 2.0})
    # Gauss-Seidel: the counter steps first, the FMU sees this step's count
    assert list(r["ft.ky"]) == list(r["cnt.n"])
    assert r["ft.x"][-1] == pytest.approx(2.0)  # integral of u = 2 over 1 s


def test_implementation_attribute_selects_model_exchange(cfmu, tmp_path):
    both = cfmu("dahlquist", 2)  # has both interfaces
    ssd = ssd_text("d", [Comp("d", "dahlquist")], [], stop=1.0)
    ssd = ssd.replace('source="resources/dahlquist.fmu"', 'source="resources/dahlquist.fmu" '
                      'implementation="ModelExchange"')  # fmt: skip
    ssp = make_ssp(tmp_path / "d", ssd, {"dahlquist": both})
    s = cosim.load(ssp)
    assert s.components["d"].interface == "ModelExchange"
    assert cosim.load(make_ssp(tmp_path / "d2", ssd_text("d", [Comp("d", "dahlquist")], [], stop=1.0),
                               {"dahlquist": both})).components["d"].interface == "CoSimulation"  # fmt: skip
    r = cosim.simulate(ssp)
    assert r["d.x"][-1] == pytest.approx(math.exp(-1.0), abs=1e-5)


def test_cli_runs_a_model_exchange_only_fmu_to_csv(cfmu, tmp_path, capsys):
    out = tmp_path / "bb.csv"
    fmu = cfmu("bouncing_ball", 3, cs=False)
    assert (
        main(
            [
                "run",
                str(fmu),
                "--stop-time",
                "3",
                "--step-size",
                "0.01",
                "-o",
                str(out),
                "--tolerance",
                "1e-8",
            ]
        )
        == 0
    )
    rows = out.read_text().splitlines()
    assert rows[0] == '"time","h","v"'
    assert float(rows[-1].split(",")[0]) == pytest.approx(3.0)

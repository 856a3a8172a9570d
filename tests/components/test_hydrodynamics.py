"""Fossen 6-DOF against analytic results: rest, terminal velocity, roll/pitch periods, energy."""

import math

import numpy as np
import pytest

from components.hydrodynamics import Hydrodynamics, HydroParams, kinetic_energy

M, G, RHO = 250.0, 9.81, 1025.0
RG = np.array([0.0, 0.0, 0.05])
ZERO3 = np.zeros(3)


def run(h, seconds, dt=0.1, tau=None, b=M * G, rg=RG, rb=ZERO3, current=ZERO3, record=None):
    tau = np.zeros(6) if tau is None else tau
    for k in range(round(seconds / dt)):
        h.step(dt, tau, current, M, b, rg, rb, RHO, G)
        if record is not None:
            record(k, h)
    return h


def test_neutral_vehicle_at_rest_stays_at_rest_for_an_hour():
    h = Hydrodynamics()
    h.reset(np.array([0, 0, 100.0, 0, 0, 0]))
    run(h, 3600.0)
    assert np.array_equal(h.x, np.array([0, 0, 100.0, 0, 0, 0] + [0.0] * 6))


def test_steady_descent_speed_matches_the_quadratic_damping_balance():
    p = HydroParams()
    f = 200.0  # net downward force, N
    h = run(Hydrodynamics(p), 300.0, b=M * G - f, rg=ZERO3)
    dl, dq = p.linear_damping[2], p.quadratic_damping[2]
    w = (-dl + math.sqrt(dl * dl + 4 * dq * f)) / (2 * dq)
    assert h.nu[2] == pytest.approx(w, rel=1e-9)
    assert abs(h.nu[0]) < 1e-12 and abs(h.eta[4]) < 1e-12


def _period(series, dt):
    s = np.asarray(series)
    crossings = np.flatnonzero((s[:-1] < 0) & (s[1:] >= 0))
    t = crossings + (-s[crossings] / (s[crossings + 1] - s[crossings]))  # interpolate
    return np.diff(t).mean() * dt


@pytest.mark.parametrize("axis", ["roll", "pitch"])
def test_free_roll_and_pitch_oscillate_with_the_period_of_metacentric_height_and_inertia(axis):
    p = HydroParams(linear_damping=(0.0,) * 6, quadratic_damping=(0.0,) * 6, integration_step=0.01)
    h = Hydrodynamics(p)
    i = 3 if axis == "roll" else 4
    eta0 = np.zeros(6)
    eta0[i] = 0.01
    h.reset(eta0)
    angles = []
    run(h, 60.0, dt=0.01, record=lambda k, hh: angles.append(hh.eta[i]))
    zg = RG[2]
    lin = 1 if axis == "roll" else 0  # the sway (roll) or surge (pitch) coupling through m zg
    inertia = p.inertia_cg[i - 3] + M * zg**2 + p.added_mass[i] - (M * zg) ** 2 / (M + p.added_mass[lin])
    expected = 2 * math.pi * math.sqrt(inertia / (M * G * zg))
    assert _period(angles, 0.01) == pytest.approx(expected, rel=2e-3)


def test_energy_is_dissipated_never_created():
    p = HydroParams()
    h = Hydrodynamics(p)
    h.reset(np.zeros(6), np.array([0.8, -0.4, 0.3, 0.2, -0.3, 0.5]))
    energies = []
    run(h, 60.0, rg=RG, rb=RG, record=lambda k, hh: energies.append(kinetic_energy(p, M, RG, RHO, hh.nu)))
    e = np.array(energies)
    assert np.all(np.diff(e) <= 1e-12) and e[-1] < 1e-3 * e[0]


def test_without_damping_energy_is_conserved():
    p = HydroParams(linear_damping=(0.0,) * 6, quadratic_damping=(0.0,) * 6, integration_step=0.01)
    h = Hydrodynamics(p)
    nu0 = np.array([0.5, -0.2, 0.1, 0.1, -0.2, 0.3])
    h.reset(np.zeros(6), nu0)
    run(h, 20.0, dt=0.1, rg=RG, rb=RG)
    e0, e1 = kinetic_energy(p, M, RG, RHO, nu0), kinetic_energy(p, M, RG, RHO, h.nu)
    assert e1 == pytest.approx(e0, rel=1e-6)


def test_vehicle_drifts_with_the_current():
    from components.hydrodynamics import rotation

    current = np.array([0.1, 0.05, 0.0])
    h = run(Hydrodynamics(), 600.0, current=current)
    # the Munk moment turns it, but over ground it moves with the water
    v_ned = rotation(*h.eta[3:6]) @ h.nu[:3]
    np.testing.assert_allclose(v_ned, current, atol=1e-4)


def test_integration_step_convergence_over_a_ten_minute_manoeuvre():
    tau = np.array([60.0, 10.0, -5.0, 2.0, 0.0, 8.0])
    ends = []
    for step in (0.05, 0.025):
        h = run(
            Hydrodynamics(HydroParams(integration_step=step)),
            600.0,
            tau=tau,
            b=M * G + 5.0,
            current=np.array([0.05, 0.02, 0.0]),
        )
        ends.append(h.x.copy())
    assert np.max(np.abs(ends[0][:3] - ends[1][:3])) < 1e-6  # m, after hundreds of metres
    assert np.max(np.abs(ends[0][3:6] - ends[1][3:6])) < 1e-8  # rad


def _kelvin_voigt_drop(m, k, c, v0):
    """The reference: a mass on compression-only Kelvin-Voigt sediment, neutrally buoyant."""
    d, v, dt, peak = 0.0, v0, 1e-6, 0.0
    while True:
        f = max(0.0, k * d + c * v)
        if d > 0 and f == 0.0:
            return peak, v  # the sediment lets go: the body leaves at this speed
        v -= f / m * dt
        d += v * dt
        peak = max(peak, d)
        if d < 0:
            return peak, v


def test_a_drop_onto_the_seabed_stops_in_the_sediment_and_rebounds_as_the_model_says():
    # neutrally buoyant, no hydrodynamic damping: only the sediment acts on a 1 m/s touchdown
    p = HydroParams(linear_damping=(0.0,) * 6, quadratic_damping=(0.0,) * 6, integration_step=0.002)
    h = Hydrodynamics(p)
    seafloor = 100.0
    h.reset(np.array([0, 0, seafloor - p.keel - 0.05, 0, 0, 0]), np.array([0, 0, 1.0, 0, 0, 0]))
    peak, speeds = 0.0, []
    for _ in range(300):
        h.step(0.01, np.zeros(6), ZERO3, M, M * G, ZERO3, ZERO3, RHO, G, seafloor)
        peak = max(peak, h.seabed()[1])
        speeds.append(h.nu[2])
    m_eff = M + p.added_mass[2]
    ref_peak, ref_exit = _kelvin_voigt_drop(m_eff, p.seabed_stiffness, p.seabed_damping, 1.0)
    assert peak == pytest.approx(ref_peak, rel=0.02)
    assert peak < 1.0 * math.sqrt(m_eff / p.seabed_stiffness)  # within the undamped bound
    assert speeds[-1] == pytest.approx(ref_exit, rel=0.02)  # the rebound: restitution as predicted
    assert -speeds[-1] < 1.0  # energy lost in the sediment
    assert h.eta[2] < seafloor - p.keel  # it left the seabed again, upwards


def test_a_vehicle_resting_on_the_seabed_has_no_net_vertical_force():
    p = HydroParams()
    h = Hydrodynamics(p)
    seafloor, net = 100.0, 120.0  # N heavier than it displaces
    h.reset(np.array([0, 0, seafloor - p.keel - 0.2, 0, 0, 0]))
    for _ in range(600):
        h.step(0.1, np.zeros(6), ZERO3, M, M * G - net, ZERO3, ZERO3, RHO, G, seafloor)
    force, depth = h.seabed()
    assert force == pytest.approx(net, rel=1e-6)
    assert depth == pytest.approx(net / p.seabed_stiffness, rel=1e-6)
    assert abs(h.nu_dot[2]) < 1e-9 and abs(h.nu[2]) < 1e-9
    assert h.eta[2] + p.keel - seafloor == pytest.approx(depth, rel=1e-6)  # never through it

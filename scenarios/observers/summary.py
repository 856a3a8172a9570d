"""What a recovery-mission recording shows in numbers: the summary keys.

``summarize`` is the mission scenarios' ``cosim:Master summary=`` hook (``cosim run`` calls
it after closing the MCAP; the figures are :mod:`scenarios.observers.figures`). It reads only
the recording: the truth (``hydrodynamics.eta``), the INS estimate, the mission's phases and
commands, the DVL lock, and the arm's cup and starfish.

Definitions of the summary keys (all SI):

- ``success``: the mission reported done, the starfish lies free in the basket, no failure.
- ``phases``: every phase entered, with its start and end time.
- ``max_depth_m``: the deepest true depth.
- ``ins_error_end_m``: |INS - truth| (3-D) at the end.
- ``ins_error_pct_distance``: the INS error accumulated while navigating on the DVL
  alone (|e(end) - e(k)|, e the 3-D error vector, k the first step with the DVL in use
  and the ship's USBL fixes off, i.e. from the survey on) over the true distance
  travelled since, in percent; ``ins_error_at_bottom_lock_m`` is |e(k)|, what the
  descent (USBL-aided) left.
- ``station_keeping_rms_m``: RMS distance of the true position from its mean over the
  grasp (phases deploy to release).
- ``ee_error_pregrasp_m``: at the end of the deploy phase, |cup face - commanded
  pre-grasp point| in the vehicle frame.
- ``object_final_position_error_m``: at the end, the horizontal distance from the
  starfish to the drop point the mission commanded in the basket (vehicle frame), and
  ``object_in_basket``.
- ``failure``: null, or {phase, code, reason, t}.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from components.mission import FAILURES, Phase

__all__ = ["summarize", "mission_summary", "phases", "series", "at"]


def series(rec: Any, comp: str, *names: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return a channel's times and the columns ``names`` of it, one row per sample."""
    ch = rec.channels[comp]
    return np.asarray(ch.time, dtype=float), np.column_stack([np.asarray(ch.values[n], float) for n in names])


def at(t: NDArray[np.float64], x: NDArray[np.float64], when: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the samples of ``x`` (rows at ``t``) at the times ``when`` (last at or before)."""
    i = np.clip(np.searchsorted(t, when + 1e-9, side="right") - 1, 0, len(t) - 1)
    return x[i]


def phases(rec: Any) -> list[dict[str, Any]]:
    """Return the phases entered, in order, with their start and end times."""
    t, ph = series(rec, "mission", "phase")
    ph = ph[:, 0].astype(int)
    out: list[dict[str, Any]] = []
    start = 0
    for k in range(1, len(ph) + 1):
        if k == len(ph) or ph[k] != ph[start]:
            end = float(t[k]) if k < len(ph) else float(t[-1])
            out.append(
                {
                    "name": Phase.NAMES.get(int(ph[start]), str(ph[start])),
                    "t_start": float(t[start]),
                    "t_end": end,
                }
            )
            start = k
    return out


def mission_summary(rec: Any) -> dict[str, Any]:
    """Return the summary keys of a mission recording (see the module docstring)."""
    t, truth = series(rec, "hydrodynamics", "eta.x", "eta.y", "eta.z")
    ti, est = series(rec, "ins", "eta_hat.x", "eta_hat.y", "eta_hat.z")
    _, lock = series(rec, "ins", "dvl_in_use")
    tm0, usbl = series(rec, "mission", "usbl")
    truth_i = at(t, truth, ti)
    alone = (lock[:, 0] > 0.5) & (at(tm0, usbl, ti)[:, 0] < 0.5)
    err = est - truth_i
    out: dict[str, Any] = {}
    ph = phases(rec)
    out["phases"] = ph
    out["max_depth_m"] = float(truth[:, 2].max())
    out["ins_error_end_m"] = float(np.linalg.norm(err[-1]))
    locked = np.nonzero(alone)[0]
    if len(locked):
        k = int(locked[0])
        dist = float(np.sum(np.linalg.norm(np.diff(truth_i[k:], axis=0), axis=1)))
        grown = float(np.linalg.norm(err[-1] - err[k]))
        out["ins_error_at_bottom_lock_m"] = float(np.linalg.norm(err[k]))
        out["distance_in_bottom_lock_m"] = dist
        out["ins_error_pct_distance"] = 100.0 * grown / dist if dist > 0 else None
    else:
        out["ins_error_at_bottom_lock_m"] = None
        out["distance_in_bottom_lock_m"] = 0.0
        out["ins_error_pct_distance"] = None

    def span(first: str, last: str) -> tuple[float, float] | None:
        a = [p for p in ph if p["name"] == first]
        b = [p for p in ph if p["name"] == last]
        return (a[0]["t_start"], b[-1]["t_end"]) if a and b else None

    grasp = span("deploy", "release")
    if grasp is not None:
        sel = (t >= grasp[0]) & (t <= grasp[1])
        p = truth[sel]
        out["station_keeping_rms_m"] = float(np.sqrt(np.mean(np.sum((p - p.mean(axis=0)) ** 2, axis=1))))
    else:
        out["station_keeping_rms_m"] = None
    deploy = [p for p in ph if p["name"] == "deploy"]
    ta, ee = series(rec, "arm", "ee_body.x", "ee_body.y", "ee_body.z")
    tm, cmd = series(rec, "mission", "arm_target.x", "arm_target.y", "arm_target.z")
    if deploy:
        te = np.array([deploy[0]["t_end"] - 1e-6])
        out["ee_error_pregrasp_m"] = float(np.linalg.norm(at(ta, ee, te)[0] - at(tm, cmd, te)[0]))
    else:
        out["ee_error_pregrasp_m"] = None
    _, obj = series(rec, "arm", "object_body.x", "object_body.y", "object_body.z")
    _, inb = series(rec, "arm", "in_basket")
    release = [p for p in ph if p["name"] == "release"]
    if release:
        drop = at(tm, cmd, np.array([release[0]["t_start"]]))[0]
        out["object_final_position_error_m"] = float(np.hypot(*(obj[-1, :2] - drop[:2])))
    else:
        out["object_final_position_error_m"] = None
    out["object_in_basket"] = bool(inb[-1, 0] > 0.5)
    out["seabed_contacts"] = _touchdowns(rec)
    out["ins_error_at_bottom_lock_sigmas"] = _lock_sigmas(rec, ti, err, alone)
    _, flags = series(rec, "mission", "done", "failure")
    done, code = bool(flags[-1, 0] > 0.5), int(flags[-1, 1])
    if code:
        t_fail = float(tm[np.nonzero(flags[:, 1])[0][0]])
        failed_in = ph[-2]["name"] if len(ph) > 1 and ph[-1]["name"] == "failed" else ph[-1]["name"]
        reason = FAILURES.get(code) or (
            f"timeout of phase {Phase.NAMES.get(code, code)}" if code < 100 else "?"
        )
        out["failure"] = {"phase": failed_in, "code": code, "reason": reason, "t": t_fail}
    elif not done:
        out["failure"] = {
            "phase": ph[-1]["name"],
            "code": 0,
            "reason": "the run ended before the mission did",
            "t": float(tm[-1]),
        }
    else:
        out["failure"] = None
    out["success"] = bool(done and out["object_in_basket"] and out["failure"] is None)
    return out


def _touchdowns(rec: Any) -> list[dict[str, float]]:
    """Every touchdown of the hull on the seabed: its time, vertical speed and peak force."""
    h = rec.channels.get("hydrodynamics")
    if h is None or "seabed_contact" not in h.values:
        return []
    t = np.asarray(h.time, dtype=float)
    c = np.asarray(h.values["seabed_contact"], dtype=bool)
    force = np.asarray(h.values["seabed_force"], dtype=float)
    w = np.asarray(h.values["nu.w"], dtype=float)
    out = []
    starts = np.flatnonzero(c & ~np.concatenate([[False], c[:-1]]))
    for k in starts:
        end = k
        while end < len(c) and c[end]:
            end += 1
        speed = float(w[k - 1]) if k > 0 else float(w[k])
        out.append({"t": float(t[k]), "speed_m_s": speed, "peak_force_n": float(force[k:end].max())})
    return out


def _lock_sigmas(
    rec: Any, ti: NDArray[np.float64], err: NDArray[np.float64], alone: NDArray[Any]
) -> float | None:
    """Return the INS horizontal error at bottom lock in its own sigmas (3 or less: consistent)."""
    locked = np.nonzero(alone)[0]
    if not len(locked) or "sigma.n" not in rec.channels["ins"].values:
        return None
    k = int(locked[0])
    _, sig = series(rec, "ins", "sigma.n", "sigma.e")
    s = float(np.hypot(*sig[k]))
    return float(np.hypot(*err[k, :2]) / s) if s > 0 else None


def _fmt(x: Any, unit: str = "", digits: int = 3) -> str:
    if x is None:
        return "n/a"
    return f"{x:.{digits}g}{unit}"


def summarize(recording: Path, summary: dict[str, Any]) -> str:
    """Add the mission keys to ``summary`` and return a short text (the ``summary=`` hook)."""
    from cosim.observers.mcap import read_mcap

    rec = read_mcap(recording)
    s = mission_summary(rec)
    engine_ok = bool(summary.get("success"))
    engine_failure = summary.get("failure")
    summary.update({k: v for k, v in s.items() if k != "success"})
    if not engine_ok and engine_failure:  # the run itself failed (an FMU error, a monitor): say that
        last = s["phases"][-1]["name"] if s["phases"] else "init"
        summary["failure"] = {
            "phase": last,
            "code": None,
            "reason": str(engine_failure),
            "t": summary.get("sim_time_s"),
        }
    summary["success"] = bool(s["success"] and engine_ok)
    f = summary["failure"] if isinstance(summary.get("failure"), dict) else None
    g = summary.get
    lines = [
        f"mission: {'SUCCESS' if summary['success'] else 'FAILED'}"
        + (f" - {f['reason']} in phase {f['phase']} at t = {f['t']:.1f} s" if f else ""),
        "  phases: " + ", ".join(f"{p['name']} {p['t_start']:.0f}-{p['t_end']:.0f} s" for p in s["phases"]),
        f"  max depth {_fmt(s['max_depth_m'], ' m', 6)}; simulated {_fmt(g('sim_time_s'), ' s', 5)} "
        f"in {_fmt(g('wall_time_s'), ' s')} wall ({_fmt(g('real_time_factor'), 'x')} real time)",
        f"  INS error at the end {_fmt(s['ins_error_end_m'], ' m')} (on the DVL alone from "
        f"{_fmt(s['ins_error_at_bottom_lock_m'], ' m')}, grown {_fmt(s['ins_error_pct_distance'], ' %')} "
        f"of {_fmt(s['distance_in_bottom_lock_m'], ' m')} travelled)",
        f"  station keeping during the grasp {_fmt(s['station_keeping_rms_m'], ' m')} RMS; cup at "
        f"pre-grasp {_fmt(s['ee_error_pregrasp_m'], ' m')} off; starfish "
        f"{_fmt(s['object_final_position_error_m'], ' m')} from the drop point, "
        f"{'in' if s['object_in_basket'] else 'NOT in'} the basket",
    ]
    return "\n".join(lines)

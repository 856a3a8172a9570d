"""What a recovery-mission recording shows: the summary keys and the study's figures.

``summarize`` is the scenarios' ``cosim:Master summary=`` hook (``cosim run`` calls it
after closing the MCAP); ``plot`` is what ``cosim plot RUN.mcap`` draws for them. Both read
only the recording: the truth (``hydrodynamics.eta``), the INS estimate, the mission's
phases and commands, the DVL lock, and the arm's cup and starfish.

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

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from components.mission import FAILURES, Phase

__all__ = ["summarize", "plot", "mission_summary"]


def _series(rec: Any, comp: str, *names: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    ch = rec.channels[comp]
    return np.asarray(ch.time, dtype=float), np.column_stack([np.asarray(ch.values[n], float) for n in names])


def _at(t: NDArray[np.float64], x: NDArray[np.float64], when: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the samples of ``x`` (rows at ``t``) at the times ``when`` (last at or before)."""
    i = np.clip(np.searchsorted(t, when + 1e-9, side="right") - 1, 0, len(t) - 1)
    return x[i]


def phases(rec: Any) -> list[dict[str, Any]]:
    """Return the phases entered, in order, with their start and end times."""
    t, ph = _series(rec, "mission", "phase")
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
    t, truth = _series(rec, "hydrodynamics", "eta.x", "eta.y", "eta.z")
    ti, est = _series(rec, "ins", "eta_hat.x", "eta_hat.y", "eta_hat.z")
    _, lock = _series(rec, "ins", "dvl_in_use")
    tm0, usbl = _series(rec, "mission", "usbl")
    truth_i = _at(t, truth, ti)
    alone = (lock[:, 0] > 0.5) & (_at(tm0, usbl, ti)[:, 0] < 0.5)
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
    ta, ee = _series(rec, "arm", "ee_body.x", "ee_body.y", "ee_body.z")
    tm, cmd = _series(rec, "mission", "arm_target.x", "arm_target.y", "arm_target.z")
    if deploy:
        te = np.array([deploy[0]["t_end"] - 1e-6])
        out["ee_error_pregrasp_m"] = float(np.linalg.norm(_at(ta, ee, te)[0] - _at(tm, cmd, te)[0]))
    else:
        out["ee_error_pregrasp_m"] = None
    _, obj = _series(rec, "arm", "object_body.x", "object_body.y", "object_body.z")
    _, inb = _series(rec, "arm", "in_basket")
    release = [p for p in ph if p["name"] == "release"]
    if release:
        drop = _at(tm, cmd, np.array([release[0]["t_start"]]))[0]
        out["object_final_position_error_m"] = float(np.hypot(*(obj[-1, :2] - drop[:2])))
    else:
        out["object_final_position_error_m"] = None
    out["object_in_basket"] = bool(inb[-1, 0] > 0.5)
    out["seabed_contacts"] = _touchdowns(rec)
    out["ins_error_at_bottom_lock_sigmas"] = _lock_sigmas(rec, ti, err, alone)
    _, flags = _series(rec, "mission", "done", "failure")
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
    _, sig = _series(rec, "ins", "sigma.n", "sigma.e")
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


# -- figures ---------------------------------------------------------------------------------
def plot(recording: Path, out_dir: Path) -> list[Path]:
    """Draw the study's figures from a mission recording; return the PNGs written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cosim.observers.mcap import read_mcap

    rec = read_mcap(recording)
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = Path(recording).stem
    written: list[Path] = []
    t, truth = _series(rec, "hydrodynamics", "eta.x", "eta.y", "eta.z")
    ti, est = _series(rec, "ins", "eta_hat.x", "eta_hat.y", "eta_hat.z")
    _, wp = _series(rec, "mission", "wp.x", "wp.y", "wp.z")
    _, phase = _series(rec, "mission", "phase")
    truth_i = _at(t, truth, ti)
    seabed = float(truth[:, 2].max())

    # (a) 3-D INS trajectory below the survey depth, with the commanded waypoints
    below = seabed - 10.0
    fig = plt.figure(figsize=(7, 5.5))
    ax = fig.add_subplot(projection="3d")
    sel = est[:, 2] >= below
    ax.plot(est[sel, 1], est[sel, 0], est[sel, 2], lw=1.2, label="INS estimate")
    survey = (phase[:, 0] >= Phase.SURVEY) & (phase[:, 0] < Phase.FAILED) & (wp[:, 2] >= below)
    if survey.any():
        w = wp[survey]
        ax.plot(w[:, 1], w[:, 0], w[:, 2], "--", lw=1.0, c="tab:red", label="commanded waypoints")
        ax.scatter(w[::50, 1], w[::50, 0], w[::50, 2], s=5, c="tab:red")
    ax.set_xlabel("East (m)")
    ax.set_ylabel("North (m)")
    ax.set_zlabel("Depth (m)")
    ax.invert_zaxis()
    ax.set_title(f"INS trajectory below {below:.0f} m")
    ax.legend(loc="upper left")
    written.append(_save(fig, out_dir / f"{stem}_a_trajectory.png"))

    # (b) INS position error magnitude over time
    err = np.linalg.norm(est - truth_i, axis=1)
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(ti / 60.0, err)
    ax.set_xlabel("Time (min)")
    ax.set_ylabel("|INS - truth| (m)")
    ax.set_title("INS position error")
    ax.grid(alpha=0.3)
    written.append(_save(fig, out_dir / f"{stem}_b_ins_error.png"))

    # (c) North, East, Down: INS against truth
    fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    for k, (ax, name) in enumerate(zip(axes, ("North", "East", "Down"), strict=True)):
        ax.plot(t / 60.0, truth[:, k], label="truth", lw=1.5)
        ax.plot(ti / 60.0, est[:, k], "--", label="INS", lw=1.2)
        ax.set_ylabel(f"{name} (m)")
        ax.grid(alpha=0.3)
    axes[0].legend()
    axes[2].invert_yaxis()
    axes[2].set_xlabel("Time (min)")
    fig.suptitle("INS against truth, per axis")
    written.append(_save(fig, out_dir / f"{stem}_c_ned.png"))

    # (d) the three grasp stages: detection, hovering over the target, the grasp
    written.append(_grasp_stages(rec, plt, out_dir / f"{stem}_d_grasp.png", recording))

    # (e) the descent: depth, vertical speed, net buoyancy (the compression at work) and the
    # INS's depth error, with the pressure gauge's validity
    if "compression" in rec.channels:
        written.append(_descent(rec, plt, out_dir / f"{stem}_e_descent.png"))
    return written


def _descent(rec: Any, plt: Any, path: Path) -> Path:
    t, z = _series(rec, "hydrodynamics", "eta.z")
    _, w = _series(rec, "hydrodynamics", "nu.w")
    tc, net = _series(rec, "compression", "net")
    ti, zi = _series(rec, "ins", "eta_hat.z")
    _, sd = _series(rec, "ins", "sigma.d")
    err = zi[:, 0] - _at(t, z, ti)[:, 0]
    fig, axes = plt.subplots(4, 1, figsize=(7, 8.5), sharex=True)
    axes[0].plot(t / 3600.0, z[:, 0])
    axes[0].invert_yaxis()
    axes[0].set_ylabel("Depth (m)")
    axes[1].plot(t / 3600.0, w[:, 0])
    axes[1].set_ylabel("Heave speed (m/s)")
    axes[2].plot(tc / 3600.0, net[:, 0])
    axes[2].axhline(0.0, c="k", lw=0.6)
    axes[2].set_ylabel("B - W (N)")
    axes[3].plot(ti / 3600.0, err, label="INS depth - truth")
    axes[3].fill_between(ti / 3600.0, -3 * sd[:, 0], 3 * sd[:, 0], alpha=0.2, label="INS 3 sigma")
    if "pressure_sensor" in rec.channels and "valid" in rec.channels["pressure_sensor"].values:
        tp, valid = _series(rec, "pressure_sensor", "valid")
        off = tp[valid[:, 0] < 0.5]
        if len(off):
            axes[3].axvspan(
                off[0] / 3600.0, off[-1] / 3600.0, color="tab:red", alpha=0.1, label="gauge saturated"
            )
    axes[3].set_ylabel("INS depth error (m)")
    axes[3].legend(loc="upper left", fontsize=8)
    axes[3].set_xlabel("Time (h)")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle("The descent: depth, speed, net buoyancy under compression, INS depth error")
    return _save(fig, path)


def _save(fig: Any, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path


def _grasp_stages(rec: Any, plt: Any, path: Path, recording: Path) -> Path:
    """Camera frame with the detection; the vehicle over the target (side view); the arm grasping."""
    from components.arm_control import ArmGeometry

    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2))
    ph = phases(rec)
    when = {p["name"]: p for p in ph}
    # 1: a camera frame with the detection marked (rendered again from the recorded pose)
    ax = axes[0]
    tc, det = _series(rec, "camera", "detected", "pixel.u", "pixel.v", "confidence")
    hit = np.nonzero(det[:, 0] > 0.5)[0]
    if "hover" in when:  # the clearest view: hovering, the starfish under the camera
        h = when["hover"]
        inside = hit[(tc[hit] >= h["t_start"]) & (tc[hit] <= h["t_end"])]
        hit = inside if len(inside) else hit
    if len(hit):
        k = int(hit[np.argmax(det[hit, 3])])
        img = _render_frame(rec, float(tc[k]), recording)
        if img is not None:
            ax.imshow(img)
            ax.plot(det[k, 1], det[k, 2], "+", c="lime", ms=18, mew=2, label="detection")
            ax.legend(fontsize=8, loc="lower right")
        ax.set_title(f"Camera, detection at t = {tc[k]:.0f} s")
    else:
        ax.set_title("No detection")
    ax.set_xlabel("u (pixel)")
    ax.set_ylabel("v (pixel)")
    # 2: hovering over the target: the starfish in the vehicle frame, from where the mission
    # holds it (its hover setpoint, grasp_offset ahead), from the hover to the seal
    ax = axes[1]
    t, _eta = _series(rec, "hydrodynamics", "eta.x")
    _, ob_body = _series(rec, "arm", "object_body.x", "object_body.y")
    if "hover" in when:
        a = when["hover"]["t_start"]
        b = when["suction"]["t_start"] if "suction" in when else when["hover"]["t_end"]
        sel = (t >= a) & (t <= b)
        prm = rec.metadata.get("parameters", {})
        gx, gy = (float(prm.get(f"mission.grasp_offset.{c}", 0.0)) for c in "xy")
        dx, dy = 100 * (ob_body[sel, 0] - gx), 100 * (ob_body[sel, 1] - gy)
        ax.plot(dy, dx, lw=1, label="starfish (truth)")
        ax.plot(dy[-1], dx[-1], "*", ms=14, c="tab:orange", label="at the seal")
        ax.plot(0, 0, "+", ms=16, mew=2, c="k", label="hover setpoint")
        ax.set_aspect("equal", adjustable="datalim")
        ax.legend(fontsize=8)
        ax.set_title(f"Hovering over the target, {b - a:.0f} s")
    else:
        ax.set_title("No hover")
    ax.set_xlabel("Starboard of the setpoint, vehicle frame (cm)")
    ax.set_ylabel("Ahead of the setpoint (cm)")
    ax.grid(alpha=0.3)
    # 3: the arm grasping: side view (body x, z) of the links at the seal
    ax = axes[2]
    ta, q = _series(rec, "arm", "q[1]", "q[2]", "q[3]")
    if "suction" in when:
        g = ArmGeometry()
        k = int(np.searchsorted(ta, when["suction"]["t_start"] + 0.5))
        _, ob = _series(rec, "arm", "object_body.x", "object_body.y", "object_body.z")
        _, ee = _series(rec, "arm", "ee_body.x", "ee_body.y", "ee_body.z")
        t1, t2, t3 = q[k]
        bx, bz = g.base[0], g.base[2]
        ex, ez = bx + g.l1 * math.cos(t2) * math.cos(t1), bz + g.l1 * math.sin(t2)
        r2 = g.l1 * math.cos(t2) + g.l2 * math.cos(t2 + t3)
        wx, wz = bx + r2 * math.cos(t1), bz + g.l1 * math.sin(t2) + g.l2 * math.sin(t2 + t3)
        ax.plot([bx, ex, wx, ee[k, 0]], [bz, ez, wz, ee[k, 2]], "-o", lw=3, c="0.3", label="arm")
        ax.plot(ob[k, 0], ob[k, 2], "s", c="tab:orange", ms=10, label="starfish")
        ax.axhline(ob[k, 2] + 0.01, c="saddlebrown", lw=2, label="seabed")
        ax.fill_between([-0.8, 0.8], [-0.3, -0.3], [0.3, 0.3], color="0.85", label="hull")
        ax.invert_yaxis()
        ax.set_aspect("equal")
        ax.legend(fontsize=8, loc="upper left")
        ax.set_title(f"Suction grasp at t = {ta[k]:.0f} s")
    ax.set_xlabel("Body x, forward (m)")
    ax.set_ylabel("Body z, down (m)")
    return _save(fig, path)


def _render_frame(rec: Any, t: float, recording: Path) -> NDArray[np.uint8] | None:
    """Render the camera's view at time ``t`` again, from the recorded pose and parameters."""
    try:
        from components.camera import Camera, CameraParams
    except ImportError:
        return None
    params = rec.metadata.get("parameters", {})
    kw: dict[str, Any] = {}
    fields = CameraParams.__dataclass_fields__
    for key, val in params.items():
        comp, _, name = key.partition(".")
        if comp == "camera" and name in fields and isinstance(getattr(CameraParams(), name), float | int):
            kw[name] = type(getattr(CameraParams(), name))(float(val))
    mount = [params.get(f"camera.mount.{a}") for a in "xyz"]
    if all(m is not None for m in mount):
        kw["mount"] = tuple(float(m) for m in mount)  # type: ignore[union-attr]
    cam = Camera(CameraParams(**kw))
    try:
        tt, eta = _series(rec, "hydrodynamics", "eta.x", "eta.y", "eta.z", "eta.phi", "eta.theta", "eta.psi")
        _, obj = _series(rec, "arm", "object.x", "object.y", "object.z")
        k = int(np.clip(np.searchsorted(tt, t), 0, len(tt) - 1))
        cam.set_target(obj[k])
        for _ in range(3):  # let the auto exposure settle, as it had in the run
            img = cam.render(eta[k])
        return img
    finally:
        cam.close()

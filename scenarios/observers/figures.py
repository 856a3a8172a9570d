"""The study's figures, drawn from a mission recording: ``cosim plot RUN.mcap``.

``plot`` is the mission scenarios' ``cosim:Master plot=`` hook: the 3-D INS track below the
survey depth with the commanded waypoints, the INS position error over time, North, East
and Down of the INS against the truth, the descent under compression, and the three grasp
stages (the camera's frame with the detection, the hover, the grasp).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from components.mission import Phase

from .summary import at, phases, series

__all__ = ["plot"]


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
    t, truth = series(rec, "hydrodynamics", "eta.x", "eta.y", "eta.z")
    ti, est = series(rec, "ins", "eta_hat.x", "eta_hat.y", "eta_hat.z")
    _, wp = series(rec, "mission", "wp.x", "wp.y", "wp.z")
    _, phase = series(rec, "mission", "phase")
    truth_i = at(t, truth, ti)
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
    t, z = series(rec, "hydrodynamics", "eta.z")
    _, w = series(rec, "hydrodynamics", "nu.w")
    tc, net = series(rec, "compression", "net")
    ti, zi = series(rec, "ins", "eta_hat.z")
    _, sd = series(rec, "ins", "sigma.d")
    err = zi[:, 0] - at(t, z, ti)[:, 0]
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
        tp, valid = series(rec, "pressure_sensor", "valid")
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
    tc, det = series(rec, "camera", "detected", "pixel.u", "pixel.v", "confidence")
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
    t, _eta = series(rec, "hydrodynamics", "eta.x")
    _, ob_body = series(rec, "arm", "object_body.x", "object_body.y")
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
    ta, q = series(rec, "arm", "q[1]", "q[2]", "q[3]")
    if "suction" in when:
        g = ArmGeometry()
        k = int(np.searchsorted(ta, when["suction"]["t_start"] + 0.5))
        _, ob = series(rec, "arm", "object_body.x", "object_body.y", "object_body.z")
        _, ee = series(rec, "arm", "ee_body.x", "ee_body.y", "ee_body.z")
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
        tt, eta = series(rec, "hydrodynamics", "eta.x", "eta.y", "eta.z", "eta.phi", "eta.theta", "eta.psi")
        _, obj = series(rec, "arm", "object.x", "object.y", "object.z")
        k = int(np.clip(np.searchsorted(tt, t), 0, len(tt) - 1))
        cam.set_target(obj[k])
        for _ in range(3):  # let the auto exposure settle, as it had in the run
            img = cam.render(eta[k])
        return img
    finally:
        cam.close()

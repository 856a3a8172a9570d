"""Master algorithms against a known answer: the two-mass oscillator split into two C FMUs.

Kübler & Schiehlen's two-mass oscillator with preCICE's values (m = 1 kg, c1 = c2 = 4 pi^2,
cc = 16 pi^2 N/m, x1(0) = 1 m), split force/displacement: s1 (mass 1 and the coupling
spring, the force with direct feed-through) and s2 (mass 2). The error is the largest
deviation of either mass's position from the matrix exponential over [0, 2] s, at every
communication point. Each master is run over a range of steps (or tolerances): fixed-step
Gauss–Seidel and Jacobi, Jacobi with linear extrapolation given to FMUs that interpolate
their inputs, the adaptive master (its default tolerance, and a range of its own), and OSP's
libcosim (fixed step) on the same SSP as the peer. The stiff variant multiplies cc by 100.

Prints a table (steps, error, wall time) and the headline ratio; writes
docs/figures/algorithms.png (error against communication steps, log-log).
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.linalg import expm

REPO = Path(__file__).resolve().parents[2]
sys.path[:0] = [str(REPO), str(REPO / "tests"), str(REPO / "tests" / "fmus")]

import cosim  # noqa: E402
from cosim.coupling import Coupling  # noqa: E402

STOP = 2.0
DEFAULT = "adaptive (default tolerance at this base step)"


def build(tmp: Path) -> dict[str, Path]:
    """The oscillator's FMUs: plain, and declaring canInterpolateInputs."""
    from cmodels import build as build_c

    out = {}
    for interp in (False, True):
        tag = "_i" if interp else ""
        for n in ("oscillator_s1", "oscillator_s2"):
            out[n + tag] = build_c(n, tmp, 2, me=False, define={"CS_SUBSTEP": "1e-4"}, tag=tag,
                                   interpolate=interp)  # fmt: skip
    return out


def system(tmp: Path, fmus: dict[str, Path], h: float, interp: bool = False) -> Path:
    """The SSP: cosim's and OSP's base-step annotations, so that libcosim runs it as written."""
    from support import Comp, connection_xml, make_ssp, ssd_text

    tag = "_i" if interp else ""
    s = ' suppressUnitConversion="true"'
    r = "Real"
    k1 = [("x2", "input"), ("v2", "input"), ("F", "output"), ("x1", "output"), ("cc", "parameter")]
    k2 = [("F", "input"), ("x2", "output"), ("v2", "output")]
    comps = [Comp("s1", "s1", [(n, k, r, None) for n, k in k1]),
             Comp("s2", "s2", [(n, k, r, None) for n, k in k2])]  # fmt: skip
    conns = [connection_xml("s1.F", "s2.F", s), connection_xml("s2.x2", "s1.x2", s),
             connection_xml("s2.v2", "s1.v2", s)]  # fmt: skip
    text = ssd_text("oscillator", comps, conns, stop=STOP, master=f'baseStepSize="{h}"')
    # (libcosim reads the first child of osp:Algorithm, attributes too: the namespace goes on the root)
    osp = (f'<ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm><osp:FixedStepAlgorithm '
           f'baseStepSize="{h}"/></osp:Algorithm></ssc:Annotation>')  # fmt: skip
    text = text.replace("<ssd:Annotations>", "<ssd:Annotations>" + osp, 1)
    ns = 'xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations" '
    text = text.replace("xmlns:cosim=", ns + "xmlns:cosim=", 1)
    name = f"osc_{h:g}{tag}".replace(".", "p").replace("-", "m")
    return make_ssp(tmp / name, text, {"s1": fmus["oscillator_s1" + tag], "s2": fmus["oscillator_s2" + tag]})


def exact(t: np.ndarray, cc: float) -> np.ndarray:
    c = 4 * math.pi**2
    a = np.array([[0, 1, 0, 0], [-(c + cc), 0, cc, 0], [0, 0, 0, 1], [cc, 0, -(c + cc), 0]])
    return np.array([expm(a * ti) @ [1.0, 0.0, 0.0, 0.0] for ti in t])


def error(t: np.ndarray, x1: np.ndarray, x2: np.ndarray, cc: float) -> float:
    z = exact(t, cc)
    e = max(np.abs(x1 - z[:, 0]).max(), np.abs(x2 - z[:, 2]).max())
    return float(e) if np.isfinite(e) else math.inf


def run(ssp: Path, cc: float, **kw: object) -> tuple[int, float, float]:
    """Return (communication steps, error, wall seconds) of one cosim run."""
    t0 = time.perf_counter()
    r = cosim.simulate(ssp, params={"s1.cc": cc}, **kw)  # type: ignore[arg-type]
    wall = time.perf_counter() - t0
    t = r["s2.time"]
    return len(t) - 1, error(t, r["s1.x1"], r["s2.x2"], cc), wall


def run_libcosim(ssp: Path, h: float, cc: float) -> tuple[int, float, float] | None:
    """The same SSP in OSP's libcosim, one step at a time (its fixed-step algorithm)."""
    try:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
    except ImportError:
        return None
    log_output_level(CosimLogLevel.ERROR)
    t0 = time.perf_counter()
    ex = CosimExecution.from_ssp_file(str(ssp))
    index = {s.name.decode(): s.index for s in ex.slave_infos()}

    def ref(comp: str, name: str) -> int:
        return next(v.reference for v in ex.slave_variables(index[comp]) if v.name.decode() == name)

    ex.real_initial_value(index["s1"], ref("s1", "cc"), cc)
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    n = round(STOP / h)
    ts, x1, x2 = [0.0], [1.0], [0.0]
    r1, r2 = ref("s1", "x1"), ref("s2", "x2")
    for k in range(1, n + 1):
        ex.simulate_until(round(k * h * 1e9))
        ts.append(k * h)
        x1.append(obs.last_real_values(index["s1"], [r1])[0])
        x2.append(obs.last_real_values(index["s2"], [r2])[0])
    wall = time.perf_counter() - t0
    return n, error(np.array(ts), np.array(x1), np.array(x2), cc), wall


def study(tmp: Path, fmus: dict[str, Path], cc: float, steps: list[float], tols: list[float]) -> dict:
    rows: dict[str, list[tuple[float, int, float, float]]] = {}

    def add(name: str, x: float, res: tuple[int, float, float] | None) -> None:
        if res is not None:
            rows.setdefault(name, []).append((x, *res))

    for h in steps:
        add("Gauss-Seidel", h, run(system(tmp, fmus, h), cc))
        add("Jacobi", h, run(system(tmp, fmus, h), cc, algorithm="jacobi"))
        linear = Coupling(extrapolation=1)
        add("Jacobi, linear (interpolating FMUs)", h,
            run(system(tmp, fmus, h, interp=True), cc, algorithm="jacobi", coupling=linear))  # fmt: skip
        add(DEFAULT, h, run(system(tmp, fmus, h), cc, algorithm="adaptive"))
        add("libcosim fixed step (peer)", h, run_libcosim(system(tmp, fmus, h), h, cc))
    for tol in tols:
        add("adaptive (rtol)", tol, run(system(tmp, fmus, steps[-1]), cc, algorithm="adaptive",
                                        coupling=Coupling(step_rtol=tol, step_atol=tol * 1e-2)))  # fmt: skip
    return rows


def report(title: str, rows: dict) -> None:
    print(f"\n{title}")
    print(f"  {'master':48s} {'step/tol':>9s} {'steps':>7s} {'error (m)':>10s} {'wall (s)':>9s}")
    for name, rs in rows.items():
        for x, n, e, w in rs:
            print(f"  {name:48s} {x:9.2g} {n:7d} {e:10.3g} {w:9.3f}")


def headline(rows: dict) -> None:
    gs = rows["Gauss-Seidel"][-1]
    ad = rows[DEFAULT][-1]
    print(f"  Gauss-Seidel at its finest step {gs[0]:g} s: error {gs[2]:.3g} m in {gs[1]} steps; "
          f"the adaptive master at that base step: {ad[2]:.3g} m in {ad[1]} steps "
          f"({ad[1] / gs[1]:.2f}x the steps, {ad[2] / gs[2]:.2f}x the error)")  # fmt: skip
    peer = rows.get("libcosim fixed step (peer)")
    if peer:
        p = peer[-1]
        print(f"  libcosim (fixed step) at {p[0]:g} s: error {p[2]:.3g} m in {p[1]} steps; cosim's adaptive "
              f"{ad[2] / p[2]:.2f}x its error in {ad[1] / p[1]:.2f}x its steps")  # fmt: skip


def plot(panels: list[tuple[str, dict]], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(panels), figsize=(6.2 * len(panels), 4.6))
    for ax, (title, rows) in zip(np.atleast_1d(axes), panels, strict=True):
        for name, rs in rows.items():
            pts = [(n, e) for _, n, e, _ in rs if math.isfinite(e) and e < 10]
            if pts:
                style = "x--" if "peer" in name else "o-"  # the peer's Jacobi lies on cosim's
                ax.loglog(*zip(*pts, strict=True), style, label=name, ms=5 if "peer" in name else 4)
        ax.set_xlabel("communication steps over 2 s")
        ax.set_ylabel("largest position error (m)")
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
    np.atleast_1d(axes)[0].legend(fontsize=8)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"\n  figure: {out.relative_to(REPO)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--figure", type=Path, default=REPO / "docs" / "figures" / "algorithms.png")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        fmus = build(tmp)
        cc = 16 * math.pi**2
        p1 = study(tmp, fmus, cc, [1e-2, 5e-3, 2e-3, 1e-3, 5e-4], [1e-2, 1e-3, 1e-4, 1e-5])
        report("Two-mass oscillator, force/displacement (P1)", p1)
        headline(p1)
        p2 = study(tmp, fmus, 100 * cc, [1e-3, 5e-4, 2e-4, 1e-4], [1e-2, 1e-3, 1e-4])
        report("Stiff coupling (P2: cc x 100)", p2)
        headline(p2)
        plot([("two-mass oscillator (P1)", p1), ("stiff coupling (P2)", p2)], args.figure)


if __name__ == "__main__":
    main()

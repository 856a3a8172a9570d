"""Engine benchmark: time per component-step on chains of trivial C FMUs (y = k*u + b).

Builds fmus_src/linear (C), packs chains of 5 and 20 into .ssp files, and runs each
with cosim (recording to MCAP, as a user would, and without recording) and with FMPy's
``simulate_ssp`` on the same file, in the same process. Prints microseconds per
component-step and the ratio against FMPy.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from cosim.coupling import Coupling  # noqa: E402
from cosim.execution import Execution, RunOptions  # noqa: E402
from cosim.observers import McapRecorder  # noqa: E402
from fmus_src.common.c_fmu import build_c_fmu  # noqa: E402

HEAD = (
    '<?xml version="1.0" encoding="UTF-8"?>\n<ssd:SystemStructureDescription '
    'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
    'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" name="chain{n}" version="1.0">\n'
)


def chain_ssp(folder: Path, fmu: Path, n: int, stop: float) -> Path:
    """An .ssp of ``n`` linear FMUs, each feeding the next, the last feeding the first.

    FMPy's runner needs every input connected, hence the ring; cosim breaks the loop
    with a one-step delay here (``--algebraic-loops delay``; Gauss–Seidel), FMPy steps all
    from the previous values.
    """
    comps = "".join(
        f'<ssd:Component name="c{i}" source="resources/linear.fmu"><ssd:Connectors>'
        '<ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>'
        '<ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors></ssd:Component>'
        for i in range(n)
    )
    conns = (
        "".join(
            f'<ssd:Connection startElement="c{i}" startConnector="y" endElement="c{i + 1}" endConnector="u"/>'
            for i in range(n - 1)
        )
        + f'<ssd:Connection startElement="c{n - 1}" startConnector="y" endElement="c0" endConnector="u"/>'
    )
    ssd = (
        HEAD.format(n=n) + f'<ssd:System name="chain{n}"><ssd:Elements>{comps}</ssd:Elements>'
        f"<ssd:Connections>{conns}</ssd:Connections></ssd:System>"
        f'<ssd:DefaultExperiment startTime="0" stopTime="{stop}"/></ssd:SystemStructureDescription>\n'
    )
    ssp = folder / f"chain{n}.ssp"
    with zipfile.ZipFile(ssp, "w") as zf:
        zf.writestr("SystemStructure.ssd", ssd)
        zf.write(fmu, "resources/linear.fmu")
    return ssp


def run_cosim(
    ssp: Path, steps: int, h: float, out: Path | None, native: bool = True, isolate: tuple[str, ...] = (),
    sandbox: tuple[str, ...] = (),
) -> float:
    import cosim.native

    cosim.native._KERNEL = None if native else False
    system = cosim.load(ssp)
    obs = [McapRecorder(out)] if out else []
    # the ring is an algebraic loop; FMPy breaks it by a delay, and so does cosim here (it would
    # solve it at every step otherwise: tools/bench/algorithms.py measures that)
    delay = Coupling(algebraic_loops="delay")
    opts = RunOptions(stop_time=steps * h, step_size=h, isolate=isolate, sandbox=sandbox, coupling=delay)
    with Execution(system, opts, obs) as ex:
        ex.initialize()
        t0 = time.perf_counter()
        ex.run()
        return time.perf_counter() - t0


def run_fmpy(ssp: Path, steps: int, h: float) -> float:
    from fmpy.ssp.simulation import simulate_ssp

    t0 = time.perf_counter()
    simulate_ssp(str(ssp), stop_time=steps * h, step_size=h)
    return time.perf_counter() - t0


def best(f, repeat: int) -> float:  # type: ignore[no-untyped-def]
    return min(f() for _ in range(repeat))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    h = 0.001
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        fmu = build_c_fmu(REPO / "fmus_src/linear", "linear", [REPO / "fmus_src/linear/linear.c"], d)
        print("µs per component-step (cs); cosim: native kernel; +MCAP: recording every step of every")
        print("component to MCAP; py loop: cosim's pure-Python fallback (COSIM_NATIVE=0), with MCAP")
        print(f"{'chain':>6} {'cosim':>8} {'+MCAP':>8} {'py loop':>8} {'FMPy':>8} {'FMPy/(cosim+MCAP)':>18}")
        for n in (5, 20):
            ssp = chain_ssp(d, fmu, n, args.steps * h)
            cs = n * args.steps
            t_ours = best(lambda ssp=ssp: run_cosim(ssp, args.steps, h, None), args.repeat)
            t_rec = best(lambda ssp=ssp: run_cosim(ssp, args.steps, h, d / "rec.mcap"), args.repeat)
            t_py = best(lambda ssp=ssp: run_cosim(ssp, args.steps, h, d / "rec.mcap", native=False), 1)
            t_fmpy = best(lambda ssp=ssp: run_fmpy(ssp, args.steps, h), max(1, args.repeat - 1))
            u = 1e6 / cs
            print(
                f"{n:>6} {t_ours * u:8.2f} {t_rec * u:8.2f} {t_py * u:8.2f} {t_fmpy * u:8.2f} "
                f"{t_fmpy / t_rec:17.1f}x"
            )
        print("Target (issue 2): at most 2.5 µs per component-step on the 20-FMU chain, recording included.")
        print()
        print("Isolation: the middle FMU of a 3-FMU chain in a worker process of its own (set inputs, step,")
        print("get outputs: one round trip over shared memory per step)")
        ssp3 = chain_ssp(d, fmu, 3, args.steps * h)
        t_in = best(lambda: run_cosim(ssp3, args.steps, h, None), args.repeat)
        t_iso = best(lambda: run_cosim(ssp3, args.steps, h, None, isolate=("c1",)), args.repeat)
        over = (t_iso - t_in) / args.steps * 1e6
        a, b = t_in / args.steps * 1e6, t_iso / args.steps * 1e6
        print(f"  in-process {a:6.2f} µs/step   isolated {b:6.2f} µs/step")
        print(f"  isolation costs {over:.2f} µs per step of the isolated FMU (target: at most 20 µs)")
        from cosim.sandbox import host

        why_not = host().usable
        if why_not is not None:
            print(f"  sandboxed: not measured, this machine cannot sandbox ({why_not})")
            return
        t_box = best(lambda: run_cosim(ssp3, args.steps, h, None, sandbox=("c1",)), args.repeat)
        c = t_box / args.steps * 1e6
        print(f"  sandboxed {c:6.2f} µs/step (Landlock, seccomp-bpf, limits): the round trip {c - a:.2f} µs "
              f"against isolated {b - a:.2f} µs, ratio {(c - a) / (b - a):.3f} (target: at most 1.10)")


if __name__ == "__main__":
    main()

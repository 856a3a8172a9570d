"""How the components are coupled: algebraic loops, extrapolation, error-controlled steps.

One :class:`Coupling` comes from the command line (:attr:`RunOptions.coupling`), one from the
SSD's ``cosim:Master`` annotation; :func:`resolve` merges them (the command line wins, then
``--param loops.*``, then the SSD, then the defaults) into the settings of
:mod:`cosim.loops`, :mod:`cosim.extrapolation` and :mod:`cosim.adaptive`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from .errors import SimulationError, UsageError

__all__ = ["Coupling", "LoopSettings", "AdaptiveSettings", "ResolvedCoupling", "resolve", "MASTER_PARAMS"]

#: ``--param`` keys that set the master's loop solving, not a variable
MASTER_PARAMS = {
    "loops.mode": "algebraic_loops",
    "loops.solver": "loop_solver",
    "loops.tolerance": "loop_tolerance",
    "loops.iterations": "loop_iterations",
}


@dataclass
class LoopSettings:
    """How loops are treated: ``mode`` solve | delay; the solver and its tolerance and limit."""

    mode: str = "solve"
    solver: str = "anderson"
    tolerance: float = 1e-12
    max_iterations: int = 50

    def check(self) -> None:
        """Refuse settings that mean nothing, naming them."""
        if self.mode not in ("solve", "delay"):
            raise SimulationError(f"--algebraic-loops {self.mode}: use solve or delay.")
        if self.solver not in ("anderson", "newton"):
            raise SimulationError(f"--loop-solver {self.solver}: use anderson or newton.")
        if not self.tolerance > 0 or self.max_iterations < 1:
            raise SimulationError("A loop's tolerance must be > 0 and its iteration limit at least 1.")


@dataclass
class AdaptiveSettings:
    """The adaptive master's tolerances and bounds (None: from the base step and the run)."""

    #: None (default): as accurate as fixed-step Gauss–Seidel at the base step, each coupling's
    #: held-value error kept below half what zero-order hold makes there (|du/dt|·h/2)
    rtol: float | None = None
    atol: float = 1e-6
    min_step: float | None = None
    max_step: float | None = None
    initial_step: float | None = None
    #: the coupling polynomials' degree (0 zero-order hold, 1 linear, 2 quadratic)
    order: int = 1
    #: roll back and retry a rejected step where the components can restore their state
    rollback: bool = True
    safety: float = 0.9
    grow: float = 4.0
    shrink: float = 0.2

    def check(self) -> None:
        """Refuse settings that mean nothing, naming them."""
        if not ((self.rtol is None or self.rtol > 0) and self.atol >= 0):
            raise SimulationError("--step-tolerance must be > 0 and --step-atol >= 0.")
        if self.order not in (0, 1, 2):
            raise SimulationError(f"--extrapolation {self.order}: use 0, 1 or 2.")
        lo, hi = self.min_step, self.max_step
        if lo is not None and hi is not None and not 0 < lo <= hi:
            raise SimulationError(f"--min-step {lo:g} and --max-step {hi:g}: need 0 < min <= max.")


@dataclass
class Coupling:
    """Coupling settings as given (None: not given here)."""

    #: "solve" (default) or "delay" (the loop broken by a one-step delay, said at run time)
    algebraic_loops: str | None = None
    #: "anderson" (default) or "newton"
    loop_solver: str | None = None
    loop_tolerance: float | None = None
    loop_iterations: int | None = None
    #: the degree of the polynomial that extrapolates delayed and Jacobi couplings (0, 1, 2)
    extrapolation: int | None = None
    #: per input port ("comp.var"): its own degree
    extrapolate: Mapping[str, int] = field(default_factory=dict)
    #: ``--algorithm adaptive``: the coupling error's tolerances and the step's bounds
    step_rtol: float | None = None
    step_atol: float | None = None
    min_step: float | None = None
    max_step: float | None = None


@dataclass
class ResolvedCoupling:
    """The settings a run uses."""

    loops: LoopSettings
    extrapolation: int
    extrapolate: dict[str, int]
    adaptive: AdaptiveSettings


def _pick(name: str, *layers: Coupling | None) -> Any:
    for layer in layers:
        if layer is not None and getattr(layer, name) is not None:
            return getattr(layer, name)
    return None


def resolve(cli: Coupling, ssd: Coupling | None, params: Mapping[str, Any]) -> ResolvedCoupling:
    """Merge the command line, ``--param loops.*`` and the SSD's annotation; check the result."""
    from_params = Coupling()
    for key, attr in MASTER_PARAMS.items():
        if key not in params:
            continue
        raw = params[key]
        try:
            value: Any = {"loop_tolerance": float, "loop_iterations": int}.get(attr, str)(raw)
        except (TypeError, ValueError):
            raise UsageError(f"--param {key}={raw}: not a number.") from None
        setattr(from_params, attr, value)
    layers = (cli, from_params, ssd)
    got = {f.name: _pick(f.name, *layers) for f in fields(Coupling) if f.name != "extrapolate"}
    loops = LoopSettings()
    for attr, target in (("algebraic_loops", "mode"), ("loop_solver", "solver"),
                         ("loop_tolerance", "tolerance"), ("loop_iterations", "max_iterations")):  # fmt: skip
        if got[attr] is not None:
            setattr(loops, target, got[attr])
    loops.check()
    order = int(got["extrapolation"] or 0)
    if order not in (0, 1, 2):
        raise UsageError(f"--extrapolation {order}: use 0 (hold), 1 (linear) or 2 (quadratic).")
    per = {**(ssd.extrapolate if ssd else {}), **cli.extrapolate}
    adaptive = AdaptiveSettings(order=order if got["extrapolation"] is not None else 1)
    for attr, target in (("step_rtol", "rtol"), ("step_atol", "atol"), ("min_step", "min_step"),
                         ("max_step", "max_step")):  # fmt: skip
        if got[attr] is not None:
            setattr(adaptive, target, got[attr])
    adaptive.check()
    return ResolvedCoupling(loops, order, dict(per), adaptive)

"""Integer-tick simulation time.

Time is a count ``n`` of base steps on a fixed grid, ``t_n = t0 + n * h0``; seconds as
floats appear only at the FMU boundary and are never accumulated (no ``t += h``), so a
ten-hour mission at 1 ms still lands exactly on its grid points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import UsageError

__all__ = ["TimeGrid", "decimation"]

_REL_TOL = 1e-9


@dataclass(frozen=True)
class TimeGrid:
    """A fixed time grid: start time ``t0`` and base step ``h0`` in seconds."""

    t0: float
    h0: float

    def __post_init__(self) -> None:
        if not (self.h0 > 0.0 and math.isfinite(self.h0)):
            raise UsageError(f"The base step size must be a positive number, got {self.h0!r}.")
        if not math.isfinite(self.t0):
            raise UsageError(f"The start time must be finite, got {self.t0!r}.")

    def time(self, tick: int) -> float:
        """Return the time in seconds of grid point ``tick``."""
        return self.t0 + tick * self.h0

    def ticks(self, duration: float) -> int:
        """Return the number of base steps in ``duration`` seconds, rounded to the grid."""
        n = duration / self.h0
        r = round(n)
        if abs(n - r) > _REL_TOL * max(1.0, abs(n)):
            return math.floor(n)
        return int(r)

    def tick_of(self, t: float) -> int:
        """Return the last grid point at or before time ``t``."""
        return self.ticks(t - self.t0)


def decimation(step: float, base: float, *, what: str = "step size") -> int:
    """Return ``step / base`` as an integer, or raise if it is not an integer multiple.

    Parameters
    ----------
    step
        A component's communication step in seconds.
    base
        The base step of the grid in seconds.
    what
        Names the quantity in the error message (e.g. the component).
    """
    n = step / base
    r = round(n)
    if r < 1 or abs(n - r) > 1e-6 * max(1.0, n):
        raise UsageError(
            f"The {what} of {step:g} s is not an integer multiple of the base step of "
            f"{base:g} s. Choose a base step that divides every component step "
            "(the default base step is the greatest common divisor of the component steps)."
        )
    return int(r)


def common_base_step(steps: list[float]) -> float:
    """Return the largest step that divides every step in ``steps`` (to 1 ns resolution)."""
    ns = [round(s * 1e9) for s in steps]
    if any(n <= 0 for n in ns):
        raise UsageError(f"Step sizes must be at least 1 ns, got {steps}.")
    g = 0
    for n in ns:
        g = math.gcd(g, n)
    return g * 1e-9

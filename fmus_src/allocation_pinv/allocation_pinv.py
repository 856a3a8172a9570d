"""Pseudo-inverse allocation FMU: the same contract as the C QP allocation FMU, in Python."""

import numpy as np

from components.allocation import pseudo_inverse
from components.thrusters import Thrusters
from fmus_src.common.runtime import ComponentFmu, Var

_TAU = (("X", "N"), ("Y", "N"), ("Z", "N"), ("K", "N.m"), ("M", "N.m"), ("N", "N.m"))
_W = (1.0, 1.0, 1.0, 0.1, 0.1, 1.0)
_IN = tuple(f"tau.{n}" for n, _ in _TAU)


class AllocationPinvFmu(ComponentFmu):
    """Weighted damped pseudo-inverse of the thruster configuration, scaled into the limits."""

    STEP_SIZE = 0.1
    VARIABLES = (
        *(Var(f"tau.{n}", "input", start=0.0, unit=u, description="wrench to allocate") for n, u in _TAU),
        *(Var(f"thrust_sp[{i}]", "output", unit="N", depends_on=_IN) for i in range(1, 9)),
        Var("residual", "output", unit="N", depends_on=_IN, description="|W (B f - tau)|"),
        *(Var(f"w.{n}", "parameter", start=w, unit="1", min=0.0) for (n, _), w in zip(_TAU, _W, strict=True)),
        Var("lambda", "parameter", start=1e-3, unit="1", min=1e-9),
        Var("f_max", "parameter", start=150.0, unit="N", min=0.0),
        Var("f_min", "parameter", start=-112.0, unit="N", max=0.0),
        Var("status", "output", type="Integer", depends_on=_IN, description="always 0"),
    )

    def initialize(self):
        self.matrix = Thrusters().matrix
        self._solve()

    def _solve(self):
        v = self.v
        tau = np.array([v[n] for n in _IN])
        w = np.array([v[f"w.{n}"] for n, _ in _TAU])
        f = pseudo_inverse(self.matrix, tau, w, v["lambda"], v["f_max"], v["f_min"])
        for i in range(8):
            v[f"thrust_sp[{i + 1}]"] = float(f[i])
        v["residual"] = float(np.linalg.norm(w * (self.matrix @ f - tau)))
        v["status"] = 0

    def step(self, t, dt):
        self._solve()

    def get_real(self, vrs):
        if not self._initializing and self._dirty:  # feed-through: follow the inputs
            self._solve()
            self._dirty = False
        return super().get_real(vrs)

"""Raises a Python exception in doStep once t >= fail_at, or emits NaN once t >= nan_at."""

from fmus_src.common.runtime import ComponentFmu, Var


class Raiser(ComponentFmu):
    VARIABLES = (
        Var("y", "output", start=0.0, depends_on=()),
        Var("fail_at", "parameter", start=1e9),
        Var("nan_at", "parameter", start=1e9),
    )

    def step(self, t, dt):
        if t + dt > self.v["fail_at"]:
            raise RuntimeError(f"raiser: deliberate failure at t = {t:g}")
        self.v["y"] = float("nan") if t + dt > self.v["nan_at"] else t + dt

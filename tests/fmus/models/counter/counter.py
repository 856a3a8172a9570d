"""Counts its steps; reports the step it was given; raises 'done' after n_done steps."""

from fmus_src.common.runtime import ComponentFmu, Var


class Counter(ComponentFmu):
    STEP_SIZE = 0.1
    VARIABLES = (
        Var("n", "output", type="Integer", start=0, description="steps taken"),
        Var("t_last", "output", unit="s", start=0.0, description="start time of the last step"),
        Var("h_last", "output", unit="s", start=0.0, description="size of the last step"),
        Var("done", "output", type="Boolean", start=False, description="n >= n_done"),
        Var("n_done", "parameter", type="Integer", start=1000000),
        Var("flag_in", "input", type="Boolean", start=False),
        Var("count_in", "input", type="Integer", start=0),
        Var(
            "echo",
            "output",
            type="Integer",
            start=0,
            depends_on=("count_in", "flag_in"),
            description="count_in + (1000 if flag_in)",
        ),
        Var("seed", "parameter", type="Integer", start=0),
        Var("seed_out", "output", type="Integer", start=0),
    )

    def initialize(self):
        self.v["seed_out"] = self.v["seed"]
        self.v["echo"] = self.v["count_in"] + (1000 if self.v["flag_in"] else 0)

    def step(self, t, dt):
        self.v["n"] += 1
        self.v["t_last"] = t
        self.v["h_last"] = dt
        self.v["done"] = self.v["n"] >= self.v["n_done"]
        self.v["echo"] = self.v["count_in"] + (1000 if self.v["flag_in"] else 0)

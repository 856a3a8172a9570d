"""Hardware-in-the-loop bridge FMU for the thrusters slot: the thrust setpoints go to a
thruster controller board over UDP each step, the board's thrust comes back.

Drop-in for ``thrusters`` (the same connector names and units):
``cosim run scenarios/grasp.ssp --realtime --replace thrusters=build/fmus/hil_thrusters.fmu``
with the board (or ``python tools/hil_board.py``, the emulator) listening on ``host:port``.
No reply within ``timeout`` keeps the last values and raises ``stale``; none for
``fail_after`` seconds of wall time fails the step with a message naming the board, so the
run stops there with its recording kept. Protocol: components/hil.py.
"""

from components.hil import BoardClient
from fmus_src.common.runtime import ComponentFmu, Var

_IDX = range(1, 9)
_NU = (("u", "m/s"), ("v", "m/s"), ("w", "m/s"), ("p", "rad/s"), ("q", "rad/s"), ("r", "rad/s"))


class HilThrustersFmu(ComponentFmu):
    """Thrust setpoints out to the board, measured thrust in."""

    #: the thrusters are on a board at the other end of a link: a state of this FMU would not
    #: be the board's, and the board cannot be rewound
    NO_STATE = (
        "it bridges to a hardware board (the thrusters' controller) over UDP, and a board cannot be "
        "rewound: its rotors keep their own state"
    )
    STATE_EXCLUDE = frozenset({"client"})

    STEP_SIZE = 0.1
    VARIABLES = (
        *(
            Var(f"thrust_sp[{i}]", "input", start=0.0, unit="N", description=f"thrust setpoint {i}")
            for i in _IDX
        ),
        Var("rho", "input", start=1025.0, unit="kg/m3", description="water density"),
        *(Var(f"nu.{n}", "input", start=0.0, unit=u, description="body velocity") for n, u in _NU),
        *(
            Var(f"thrust[{i}]", "output", start=0.0, unit="N", description=f"thrust {i}, from the board")
            for i in _IDX
        ),
        *(Var(f"n[{i}]", "output", start=0.0, unit="Hz", description=f"rotor speed {i}") for i in _IDX),
        Var("power", "output", start=0.0, unit="W", description="electrical power, from the board"),
        Var("stale", "output", type="Boolean", start=True, description="no fresh reply this step"),
        Var("misses", "output", type="Integer", start=0, description="steps without a reply so far"),
        Var("rtt", "output", start=0.0, unit="s", description="round trip of the last reply"),
        Var("host", "parameter", type="String", start="127.0.0.1", description="the board's address"),
        Var("port", "parameter", type="Integer", start=47110, min=1, max=65535),
        Var("timeout", "parameter", start=0.05, unit="s", min=1e-4, description="wait per step"),
        Var("fail_after", "parameter", start=1.0, unit="s", min=0.0, description="silence that fails"),
    )

    def initialize(self):
        v = self.v
        old = getattr(self, "client", None)
        if old is not None:
            old.close()
        self.client = BoardClient(str(v["host"]), int(v["port"]), v["timeout"], v["fail_after"])

    def step(self, t, dt):
        v, c = self.v, self.client
        sp = [v[f"thrust_sp[{i}]"] for i in _IDX]
        nu = [v["nu.u"], v["nu.v"], v["nu.w"], v["nu.p"], v["nu.q"], v["nu.r"]]
        c.exchange(t, dt, sp, v["rho"], nu)
        for i in _IDX:
            v[f"thrust[{i}]"] = c.thrust[i - 1]
            v[f"n[{i}]"] = c.speed[i - 1]
        v["power"], v["stale"], v["misses"], v["rtt"] = c.power, c.stale, c.misses, c.rtt

    def terminate(self):
        c = getattr(self, "client", None)
        if c is not None:
            c.close()

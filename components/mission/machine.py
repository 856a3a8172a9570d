"""The mission's state machine: the checks every phase shares, then the phase's own handler."""

from __future__ import annotations

from typing import Protocol

from .phases import (
    Approach,
    Centre,
    Deploy,
    Descent,
    Hover,
    Init,
    Lift,
    Reach,
    Release,
    Stow,
    Suction,
    Survey,
    Transit,
    Transport,
)
from .plan import MissionInputs, MissionOutputs, MissionParams, Phase
from .state import MissionState

__all__ = ["Mission"]


class _Handler(Protocol):
    def step(self, m: MissionState, i: MissionInputs) -> None: ...


class Mission(MissionState):
    """The state machine; call :meth:`step` every control period.

    ``phases`` maps each phase code to its handler (:mod:`components.mission.phases`); the
    handlers with state of their own are also attributes (``survey``, ``centre``, ...).
    """

    def __init__(self, params: MissionParams | None = None) -> None:
        super().__init__(params if params is not None else MissionParams())
        self.survey = Survey()
        self.centre = Centre()
        self.reach = Reach()
        self.transport = Transport()
        self.phases: dict[int, _Handler] = {
            Phase.INIT: Init(),
            Phase.DESCENT: Descent(),
            Phase.APPROACH: Approach(self.survey),
            Phase.TRANSIT: Transit(self.survey),
            Phase.SURVEY: self.survey,
            Phase.CENTRE: self.centre,
            Phase.HOVER: Hover(self.centre),
            Phase.DEPLOY: Deploy(self.reach),
            Phase.REACH: self.reach,
            Phase.SUCTION: Suction(),
            Phase.LIFT: Lift(),
            Phase.TRANSPORT: self.transport,
            Phase.RELEASE: Release(),
            Phase.STOW: Stow(),
        }

    @property
    def lane_points(self) -> list:  # type: ignore[type-arg]
        """The survey's lane points (north, east, depth, heading)."""
        return self.survey.lane_points

    def step(self, i: MissionInputs) -> MissionOutputs:
        """Advance the state machine with this step's inputs."""
        p, o = self.params, self.out
        ph = o.phase
        if ph in (Phase.DONE, Phase.FAILED):
            return o
        if i.altitude_valid:  # the seabed's depth in the INS frame, smoothed over ~1 s
            raw = float(i.pose[2] + i.altitude)
            self.seabed = raw if self.seabed is None else self.seabed + 0.1 * (raw - self.seabed)
        if i.seabed_contact:  # the plan never lands the hull: a touchdown is a failure, said so
            self.fail(104, i.t)
            return o
        if not i.depth_valid and ph not in (Phase.INIT, Phase.DESCENT):
            # past the free fall the depth loop flies on the INS's depth; unaided it is not to
            # be trusted near the seabed: stop, and say why
            self.fail(105, i.t)
            return o
        timeout = p.timeouts.get(ph)
        if timeout is not None and i.t - self.phase_start > timeout:
            self.fail(ph, i.t)
            return o
        self.phases[ph].step(self, i)
        return o

"""The mission manager: the phase state machine and planner of the recovery.

Phases, in order (code: name): 0 init, 1 descent, 2 approach, 3 survey, 4 centre,
5 hover, 6 deploy, 7 reach, 8 suction, 9 lift, 10 transport, 11 release, 12 stow,
13 done; 99 failed. Every phase has a timeout that ends the mission as failed, with
the phase and the reason on the outputs.

- descent: sink (the descent weight) until the DVL reports the seabed within
  ``release_altitude``; then drop the weight.
- approach: go to ``survey_altitude`` above the seabed (DVL altitude, not pressure).
- survey: a lawnmower of ``lanes`` lanes of ``lane_length`` m, ``lane_spacing`` apart,
  at constant altitude, heading along each lane, at ``survey_speed``.
- centre: on a detection, fix the target's position (estimate + camera offset) and
  move above it; hover: settle within ``hover_tolerance`` for ``settle_time`` s at
  ``grasp_altitude``.
- deploy / reach / suction / lift / transport / release / stow: the arm goes to a
  pre-grasp point above the target, down to it, the pump starts, the attachment is
  confirmed, the cup lifts, carries the target to the basket, lets go, stows.

The package: :mod:`.plan` (phase codes, failure codes, parameters, what the mission sees
and commands, and the geometry of its plans), :mod:`.phases` (one handler per phase, each
with its own state) and :mod:`.machine` (the :class:`Mission`: the checks every phase
shares, then the table from phase to handler).
"""

from .machine import Mission
from .plan import FAILURES, MissionInputs, MissionOutputs, MissionParams, Phase

__all__ = ["Phase", "MissionParams", "Mission", "MissionInputs", "MissionOutputs", "FAILURES"]

"""The mission's observers: what its recordings show, named in every mission SSD.

The ``cosim:Master`` annotation of each mission scenario names them: the Foxglove scene
(``scene="scenarios.observers.scene:MissionScene"``, written into the recording while it
runs), the summary (``summary="scenarios.observers.summary:summarize"``, after the run) and
the study's figures (``plot="scenarios.observers.figures:plot"``, ``cosim plot``). They
know the mission's signals; cosim itself knows nothing of the mission.
"""

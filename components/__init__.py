"""Physics and control models of the recovery mission: plain Python, no FMI.

Each model is a class or pure functions with explicit state, SI units and a seeded
``numpy.random.Generator`` for any randomness; ``fmus_src/<name>/`` wraps it as an FMU.
"""

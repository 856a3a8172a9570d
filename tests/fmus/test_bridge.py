"""The guard's bridge: a stepping Python FMU's gets and sets served from its arrays.

Loaded with FMPy in this process, so that the model object is reachable: its FMI entry points
for gets and sets are replaced by counting ones, and the counts say which calls reached
Python through PythonFMU's exporter and which the guard (fmus_src/common/pyfmu_guard.c)
answered itself. The values must be the model's either way.
"""

import gc
import shutil
import tempfile

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


class Loaded:
    """One instance of an FMU through FMPy, its variables by name, and its model object."""

    def __init__(self, path, name):
        self.md = read_model_description(str(path))
        self.dir = extract(str(path), tempfile.mkdtemp())
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        mid = self.md.coSimulation.modelIdentifier
        self.fmu = FMU2Slave(
            guid=self.md.guid, unzipDirectory=self.dir, modelIdentifier=mid, instanceName=name
        )
        self.fmu.instantiate(loggingOn=True)  # (PythonFMU logs only then)
        self.model = next(
            o
            for o in gc.get_objects()
            if type(o).__name__ == "_Guarded" and getattr(o, "instance_name", "") == name
        )
        self.calls = []
        for call in ("get_real", "get_integer", "get_boolean", "set_real", "set_integer", "set_boolean"):
            self._count(call)

    def _count(self, call):
        inner = getattr(self.model, call)

        def counted(*args):
            self.calls.append(call)
            return inner(*args)

        setattr(self.model, call, counted)
        self.model._not_state |= {call}  # (an instrument, not the model's state)

    def start(self):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def refs(self, *names):
        return [self.vr[n] for n in names]

    def close(self):
        self.fmu._functions["fmi2Terminate"](self.fmu.component)  # (a failed one answers fmi2Error)
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


@pytest.fixture
def counter(fmus, request):
    c = Loaded(fmus["counter"], f"bridge_{request.node.name}")
    yield c
    c.close()


def test_stepping_gets_and_sets_never_reach_python(counter):
    c, f = counter, counter.fmu
    c.start()
    assert c.model._bridge is not None and c.model._bridge.struct.active == 1
    c.calls.clear()
    f.setInteger(c.refs("count_in"), [7])
    f.setBoolean(c.refs("flag_in"), [True])
    assert f.getInteger(c.refs("count_in")) == [7] and f.getBoolean(c.refs("flag_in")) == [True]
    f.doStep(0.0, 0.1)
    f.doStep(0.1, 0.25)
    assert f.getInteger(c.refs("n", "echo", "seed_out")) == [2, 1007, 0]
    assert f.getReal(c.refs("t_last", "h_last")) == [0.1, 0.25]
    assert f.getBoolean(c.refs("done", "flag_in")) == [False, True]
    # the model's own values are what the master read
    assert c.model.v["echo"] == 1007 and c.model.v["count_in"] == 7 and c.model.v["flag_in"] is True
    assert c.calls == [], "a get or set of a stepping FMU went through PythonFMU's exporter"
    # an input set unchanged is not set again by cosim's kernel: the model keeps it
    f.doStep(0.35, 0.1)
    assert f.getInteger(c.refs("echo", "n")) == [1007, 3]


def test_what_the_arrays_cannot_serve_goes_to_the_model(counter):
    c, f = counter, counter.fmu
    # initialization mode: every call through the exporter (an output follows its parameters there)
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.setInteger(c.refs("seed"), [42])
    assert f.getInteger(c.refs("seed_out")) == [42]
    f.exitInitializationMode()
    assert c.calls == ["set_integer", "get_integer"]
    c.calls.clear()
    # a parameter set while stepping: the exporter's path, and then the arrays serve its value
    f.setInteger(c.refs("n_done"), [2])
    assert c.calls == ["set_integer"]
    assert f.getInteger(c.refs("n_done")) == [2] and c.calls == ["set_integer"]
    f.doStep(0.0, 0.1)
    f.doStep(0.1, 0.1)
    assert f.getBoolean(c.refs("done")) == [True]
    # an Integer's reference asked for as a Real: the exporter's error, not a value
    with pytest.raises(Exception, match="fmi2GetReal"):
        f.getReal(c.refs("n"))


def test_a_saved_state_holds_inputs_set_since_the_last_step(counter):
    c, f = counter, counter.fmu
    c.start()
    f.doStep(0.0, 0.1)
    f.setInteger(c.refs("count_in"), [5])  # set, not yet stepped with
    saved = f.getFMUstate()
    f.setInteger(c.refs("count_in"), [9])
    f.doStep(0.1, 0.1)
    assert f.getInteger(c.refs("echo", "n")) == [9, 2]
    f.setFMUstate(saved)
    assert f.getInteger(c.refs("count_in", "n", "echo")) == [5, 1, 0]
    f.doStep(0.1, 0.1)
    assert f.getInteger(c.refs("echo", "n")) == [5, 2]
    f.freeFMUstate(saved)


def test_reset_builds_the_bridge_anew(counter):
    c, f = counter, counter.fmu
    c.start()
    f.setInteger(c.refs("count_in"), [3])
    f.doStep(0.0, 0.1)
    f.reset()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()
    assert f.getInteger(c.refs("n", "count_in", "echo")) == [0, 0, 0]
    f.setInteger(c.refs("count_in"), [4])
    f.doStep(0.0, 0.1)
    assert f.getInteger(c.refs("n", "echo")) == [1, 4]


def test_a_failing_step_is_reported_and_the_instance_refuses_after(fmus, capfd):
    from fmpy.fmi2 import fmi2Error, fmi2OK

    c = Loaded(fmus["raiser"], "bridge_raiser")
    f = c.fmu
    try:
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        f.setReal(c.refs("fail_at"), [0.35])
        f.exitInitializationMode()
        assert c.model._bridge is not None and c.model._bridge.struct.active == 1
        step = f._functions["fmi2DoStep"]  # (the status itself: FMPy's wrapper raises on an error)
        statuses = [step(f.component, 0.1 * k, 0.1, fmi2OK) for k in range(5)]
        # three steps, then the model's exception as fmi2Error with its message; refused after
        assert statuses == [fmi2OK] * 3 + [fmi2Error] * 2
        # the refusal names the failure: the model's message, delivered as the step failed
        err = capfd.readouterr().err
        assert ("fmi2DoStep refused: the FMU failed earlier (fmi2DoStep at t = 0.3 s: RuntimeError: "
                "raiser: deliberate failure at t = 0.3)") in err  # fmt: skip
        # a get of the failed instance is refused too (the arrays serve only a sound one)
        with pytest.raises(Exception, match="fmi2GetReal"):
            f.getReal(c.refs("y"))
    finally:
        c.close()


# -- quiescence: the steps a model says would change nothing, answered by the guard --------


@pytest.fixture
def camera(product_fmus, request, tmp_path):
    c = Loaded(product_fmus["camera"], f"quiet_{request.node.name}")
    f = c.fmu
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.setBoolean(c.refs("save_frames"), [True])
    f.setInteger(c.refs("save_every"), [10])
    f.setString(c.refs("frame_dir"), [str(tmp_path)])
    f.exitInitializationMode()
    c.frames = tmp_path
    yield c
    c.close()


def _count_steps(c):
    """Count the steps that reach the model's Python (the rest the guard answered)."""
    inner, n = c.model.step, []

    def step(t, dt):
        n.append(t)
        return inner(t, dt)

    c.model.step = step
    c.model._not_state |= {"step"}
    return n


def _dive(c, t, steps, z):
    f = c.fmu
    for _ in range(steps):
        f.setReal(c.refs("eta.z"), [z])
        f.doStep(t, 0.1)
        t += 0.1
    return t


def test_a_camera_far_above_the_seabed_sleeps_through_its_steps_and_counts_them(camera):
    c = camera
    ran = _count_steps(c)
    seabed, far = 6000.0, 30.0  # the camera's defaults (CameraParams)
    t = _dive(c, 0.0, 25, 100.0)  # 5.9 km above the seabed: nothing in view
    assert len(ran) == 1  # the first step found nothing within the far plane; the guard took the rest
    # within the far plane (and the mount's length) of the seabed: each step runs again
    t = _dive(c, t, 10, seabed - far + 1.0)
    assert len(ran) == 11
    _dive(c, t, 10, seabed - 2.5)
    # the frames the skipped steps stood for are counted: every tenth frame is saved, and the
    # 25 steps in the water column were frames 0-24 (uncounted, the saved ones would be 10, 20)
    names = sorted(p.name for p in c.frames.iterdir())
    assert names == [f"{c.model.instance_name}_{k:06d}.png" for k in (30, 40)]


def test_a_saved_state_of_a_sleeping_camera_holds_its_skipped_steps(camera):
    c, f = camera, camera.fmu
    t = _dive(c, 0.0, 12, 100.0)
    saved = f.getFMUstate()
    assert c.model.frame == 12  # the 11 the guard answered are the model's frames now
    t = _dive(c, t, 5, 100.0)
    f.setFMUstate(saved)
    assert c.model.frame == 12 and c.model._bridge.struct.wake_slot == -1
    ran = _count_steps(c)
    _dive(c, t, 3, 100.0)
    # the restored model ran its first step (frame 13), fell asleep again; two steps pending
    assert len(ran) == 1 and c.model.frame == 13 and c.model._bridge.struct.skipped == 2
    f.freeFMUstate(saved)


def test_a_nan_wakes_a_sleeping_camera_which_refuses_it(camera):
    from fmpy.fmi2 import fmi2Error, fmi2OK

    c, f = camera, camera.fmu
    t = _dive(c, 0.0, 3, 100.0)
    assert c.model._bridge.struct.wake_slot >= 0
    f.setReal(c.refs("eta.z"), [float("nan")])
    assert f._functions["fmi2DoStep"](f.component, t, 0.1, fmi2OK) == fmi2Error

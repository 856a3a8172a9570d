"""Recordings: MCAP contents and metadata, CSV format, determinism, failed runs."""

import csv
import hashlib

import numpy as np
import pytest
from support import Comp, connection_xml, make_ssp, ssd_text

import cosim
from cosim.errors import FmiError
from cosim.observers import read_mcap


def thermal(tmp_path, fmus):
    comps = [Comp("src", "thermal_source"), Comp("dst", "thermal_sink", step=0.5)]
    conns = [connection_xml("src.T", "dst.T_in"), connection_xml("src.p", "dst.p_in")]
    ssd = ssd_text("thermal", comps, conns, stop=2.0, master='baseStepSize="0.25"')
    return make_ssp(
        tmp_path / "th", ssd, {"thermal_source": fmus["thermal_source"], "thermal_sink": fmus["thermal_sink"]}
    )


def test_mcap_has_one_channel_per_component_with_values_and_metadata(tmp_path, fmus):
    ssp = thermal(tmp_path, fmus)
    out = tmp_path / "run.mcap"
    res = cosim.simulate(ssp, output=out, seed=7)
    rec = read_mcap(out)
    assert set(rec.channels) == {"src", "dst"}
    np.testing.assert_array_equal(rec.channels["src"].time, res["src.time"])
    np.testing.assert_array_equal(rec["src.T"], res["src.T"])
    np.testing.assert_array_equal(rec["dst.T_seen"], res["dst.T_seen"])
    # each channel samples at its component's own step
    np.testing.assert_allclose(rec.channels["dst"].time, np.arange(0, 2.01, 0.5))
    assert rec.channels["src"].units["T"] == "degC"
    meta = rec.metadata["cosim"]
    assert meta["system"] == "thermal" and meta["seed"] == "7" and meta["cosim_version"] == cosim.__version__
    fmu = rec.metadata["fmu:src"]
    assert fmu["sha256"] == hashlib.sha256(fmus["thermal_source"].read_bytes()).hexdigest()
    assert fmu["guid"].startswith("{")
    assert rec.metadata["result"]["success"] == "true"


def test_mcap_messages_are_ros2_cdr_that_foxglove_reads(tmp_path, fmus):
    from mcap.reader import make_reader

    out = tmp_path / "run.mcap"
    cosim.simulate(fmus["counter"], stop_time=0.3, output=out)
    with open(out, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        (channel,) = summary.channels.values()
        schema = summary.schemas[channel.schema_id]
        assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
        text = schema.data.decode()
        assert text.startswith("float64 time\n") and "int64 n\n" in text and "bool done\n" in text
        assert reader.get_header().profile == "ros2"
        _, _, msg = next(iter(reader.iter_messages()))
        assert msg.data[:4] == b"\x00\x01\x00\x00"  # CDR little-endian encapsulation


def test_same_run_gives_bit_identical_recordings(tmp_path, fmus):
    ssp = thermal(tmp_path, fmus)
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    cosim.simulate(ssp, output=a, seed=3)
    cosim.simulate(ssp, output=b, seed=3)
    assert a.read_bytes() == b.read_bytes()


def test_csv_recorder_writes_cross_check_format(tmp_path, fmus):
    out = tmp_path / "out.csv"
    cosim.simulate(fmus["counter"], stop_time=0.3, output=out, record=["counter.n_done"])
    text = out.read_text().splitlines()
    assert text[0].startswith('"time","n",')
    assert '"n_done"' in text[0]
    rows = list(csv.DictReader(out.open()))
    assert [float(r["time"]) for r in rows] == pytest.approx([0.0, 0.1, 0.2, 0.3])
    assert [r["n"] for r in rows] == ["0", "1", "2", "3"]
    assert rows[0]["n_done"] == "1000000"


def test_recording_interval(tmp_path, fmus):
    res = cosim.simulate(fmus["counter"], stop_time=1.0, interval=0.5)
    np.testing.assert_allclose(res["counter.time"], [0.0, 0.5, 1.0])


def test_record_locals_and_parameters_by_glob(fmus):
    res = cosim.simulate(
        fmus["integrator"],
        stop_time=0.2,
        step_size=0.1,
        record=["integrator.x*", "integrator.k"],
        params={"integrator.u": 2.0},
    )
    np.testing.assert_allclose(res["integrator.x"], [0.0, 0.2, 0.4])
    assert res["integrator.x0"][0] == 0.0 and res["integrator.k"][0] == 1.0


def test_failed_run_keeps_a_valid_recording_up_to_the_failure(tmp_path, fmus):
    out = tmp_path / "fail.mcap"
    with pytest.raises(FmiError, match="deliberate failure"):
        cosim.simulate(
            fmus["raiser"], stop_time=1.0, step_size=0.1, output=out, params={"raiser.fail_at": 0.45}
        )
    rec = read_mcap(out)
    np.testing.assert_allclose(rec.channels["raiser"].time, [0.0, 0.1, 0.2, 0.3, 0.4])
    assert rec.metadata["result"]["success"] == "false"
    assert "deliberate failure" in rec.metadata["result"]["failure"]


class _TfScene:
    """A scene for the tests: ``src.T`` and ``src.p`` as a frame's translation every step,
    plus a Log line on the steps where the source's step is a whole number of seconds."""

    def __init__(self, execution, fail_after=None):
        import foxglove.messages as fm

        self.topics = {"/tf": fm.FrameTransforms, "/log": fm.Log}
        self.signals = ["src.T", "src.p"]
        self.calls = 0
        self.fail_after = fail_after

    def rows(self, times, values):
        import foxglove.messages as fm

        from cosim.observers.foxglove import Encoded, frame_transforms_batch

        self.calls += 1
        if self.fail_after is not None and self.calls > self.fail_after:
            raise RuntimeError("deliberate scene failure")
        ns = np.rint(times * 1e9).astype(np.int64)
        xyz = np.column_stack([values[:, 0], values[:, 1], times])
        quat = np.tile([0.0, 0.0, 0.0, 1.0], (len(times), 1))
        out = [("/tf", int(ns[0]), frame_transforms_batch(ns, b"ned", b"src", xyz, quat))]
        for i in np.flatnonzero(np.abs(times - np.round(times)) < 1e-9):
            msg = fm.Log(message=f"t={times[i]:g}", name="test").encode()
            # single messages, a batch of two, then single again: all on /log, in time order
            if times[i] == 1.0:
                data = msg + msg
                out.append(
                    ("/log", int(ns[i]), Encoded(np.array([ns[i], ns[i]]), data, np.array([len(msg)] * 2)))
                )
            else:
                out.append(("/log", int(ns[i]), msg))
        return out


def _scene_run(tmp_path, fmus, fail_after=None, batch=3):
    from cosim.execution import Execution, RunOptions
    from cosim.observers import McapRecorder
    from cosim.observers.foxglove import McapSink, SceneObserver

    ssp = thermal(tmp_path, fmus)
    out = tmp_path / "scene.mcap"
    rec = McapRecorder(out, flush_seconds=0.5)
    scene = SceneObserver(lambda ex: _TfScene(ex, fail_after), [McapSink(rec)], batch=batch)
    with Execution(cosim.load_system(ssp), RunOptions(), [scene, rec]) as ex:
        result = ex.run()
    return out, scene, result


def _protobuf_class(summary, channel, name):
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    pool = descriptor_pool.DescriptorPool()
    schema = summary.schemas[channel.schema_id]
    for fd in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))


def test_a_scene_rides_the_recorders_snapshot_one_transform_per_step(tmp_path, fmus):
    """A scene whose only sink is the recording reads its signals from the recorder's own
    per-step snapshot at each flush: its frames hold every step's values exactly, one
    message per step in time order with consecutive sequence numbers, and batches and
    single messages of one channel keep the order they were logged in."""
    from mcap.reader import make_reader

    out, scene, result = _scene_run(tmp_path, fmus)
    assert result.success and scene._recorder is not None  # no reader of its own: the hook
    rec = read_mcap(out)
    with open(out, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        by_topic = {}
        for _, ch, m in reader.iter_messages():  # file order
            by_topic.setdefault(ch.topic, []).append(m)
    tf_ch = next(c for c in summary.channels.values() if c.topic == "/tf")
    cls = _protobuf_class(summary, tf_ch, "foxglove.FrameTransforms")
    tf = by_topic["/tf"]
    t_src = rec.channels["src"].time
    assert [m.log_time for m in tf] == [round(t * 1e9) for t in t_src]  # every step, in order
    assert [m.sequence for m in tf] == list(range(len(tf)))
    for m, temp, p in zip(tf, rec["src.T"], rec["src.p"], strict=True):
        (f,) = cls.FromString(m.data).transforms
        assert (f.translation.x, f.translation.y) == (temp, p)  # bit for bit
        assert f.timestamp.seconds * 10**9 + f.timestamp.nanos == m.log_time
        assert (f.parent_frame_id, f.child_frame_id) == ("ned", "src")
    log_ch = next(c for c in summary.channels.values() if c.topic == "/log")
    log_cls = _protobuf_class(summary, log_ch, "foxglove.Log")
    logs = [(m.log_time, log_cls.FromString(m.data).message, m.sequence) for m in by_topic["/log"]]
    assert logs == [(0, "t=0", 0), (10**9, "t=1", 1), (10**9, "t=1", 2), (2 * 10**9, "t=2", 3)]
    assert scene.counts == {"/tf": len(tf), "/log": 4}


def test_a_failing_scene_stops_but_the_run_and_its_recording_go_on(tmp_path, fmus, caplog):
    out, scene, result = _scene_run(tmp_path, fmus, fail_after=1)
    assert result.success
    assert "the 3-D scene failed" in caplog.text and "deliberate scene failure" in caplog.text
    rec = read_mcap(out)
    np.testing.assert_allclose(rec.channels["src"].time, np.arange(0, 2.01, 0.25))  # all of it
    assert rec.metadata["result"]["success"] == "true"
    assert 0 < scene.counts["/tf"] < len(rec.channels["src"].time)  # what came before the failure

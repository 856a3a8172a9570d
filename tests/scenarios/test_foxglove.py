"""The grasp in Foxglove's schemas: the recording read back with the standard decoders
(mcap + mcap-protobuf-support), checked against the components' own channels, and the live
server reached by a WebSocket client on loopback."""

import base64
import io
import json
import math
import os
import struct
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from conftest import REPO

from components.frames import rotation
from cosim.cli.build import pack_scenario
from cosim.cli.main import main
from cosim.observers.mcap import read_mcap

pytest.importorskip("foxglove")
mcap_protobuf = pytest.importorskip("mcap_protobuf.decoder")


@pytest.fixture(scope="module")
def grasp_ssp(product_fmus, tmp_path_factory):
    fmu_dir = next(iter(product_fmus.values())).parent
    return pack_scenario(REPO / "scenarios" / "grasp", fmu_dir, tmp_path_factory.mktemp("fg") / "grasp.ssp")


@pytest.fixture(scope="module")
def grasp_fox(grasp_ssp, tmp_path_factory):
    out = tmp_path_factory.mktemp("fg_run") / "grasp.mcap"
    assert main(["--quiet", "run", str(grasp_ssp), "--seed", "1", "-o", str(out), "--images"]) == 0
    from mcap.reader import make_reader

    topics: dict[str, list] = {}
    with open(out, "rb") as f:
        reader = make_reader(f, decoder_factories=[mcap_protobuf.DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages(
            topics=["/tf", "/scene", "/camera/image", "/camera/annotations", "/log"]
        ):
            topics.setdefault(channel.topic, []).append((message.log_time, schema.name, decoded))
    return read_mcap(out), topics, out


def _frames(topics, child):
    """(time, translation, quaternion) of every transform to ``child``."""
    out = []
    for t, _, msg in topics["/tf"]:
        for tf in msg.transforms:
            if tf.child_frame_id == child:
                stamp = tf.timestamp.seconds + tf.timestamp.nanos * 1e-9
                assert stamp == pytest.approx(t * 1e-9, abs=1e-9)
                r, q = tf.translation, tf.rotation
                out.append(
                    (stamp, np.array([r.x, r.y, r.z]), np.array([q.x, q.y, q.z, q.w]), tf.parent_frame_id)
                )
    return out


def _matrix(q):
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def test_the_schemas_are_foxgloves(grasp_fox):
    _, topics, _ = grasp_fox
    names = {topic: {s for _, s, _ in msgs} for topic, msgs in topics.items()}
    assert names["/tf"] == {"foxglove.FrameTransforms"}
    assert names["/scene"] == {"foxglove.SceneUpdate"}
    assert names["/camera/image"] == {"foxglove.CompressedImage"}
    assert names["/log"] == {"foxglove.Log"}


def test_the_vehicle_frame_is_the_truth_pose_at_every_step(grasp_fox):
    rec, topics, _ = grasp_fox
    h = rec.channels["hydrodynamics"]
    frames = _frames(topics, "vehicle")
    times = np.array([f[0] for f in frames])
    # one per base step, from the start to the end
    assert len(frames) >= len(h.time)
    np.testing.assert_allclose(np.diff(times), 0.1, atol=1e-6)
    by_time = {round(t, 6): i for i, t in enumerate(h.time)}
    checked = 0
    for t, xyz, q, parent in frames:
        i = by_time.get(round(t, 6))
        if i is None:
            continue
        assert parent == "ned"
        truth = [h.values[f"eta.{k}"][i] for k in "xyz"]
        np.testing.assert_array_equal(xyz, truth)
        r = rotation(*(h.values[f"eta.{k}"][i] for k in ("phi", "theta", "psi")))
        np.testing.assert_allclose(_matrix(q), r, atol=1e-12)
        checked += 1
    assert checked >= len(h.time) - 1


def test_the_display_frame_makes_ned_upright(grasp_fox):
    _, topics, _ = grasp_fox
    (t, _, q, parent) = _frames(topics, "ned")[0]
    assert parent == "display" and t == 0.0
    m = _matrix(q)
    np.testing.assert_allclose(m @ [0, 0, 1], [0, 0, -1], atol=1e-15)  # down is down on screen
    np.testing.assert_allclose(m @ [1, 0, 0], [1, 0, 0], atol=1e-15)  # north is +x


def test_the_cup_frame_is_the_arm_fmus_cup_and_the_starfish_follows_it(grasp_fox):
    rec, topics, _ = grasp_fox
    arm, h = rec.channels["arm"], rec.channels["hydrodynamics"]
    at = {round(t, 6): i for i, t in enumerate(arm.time)}
    cups = _frames(topics, "cup")
    assert len(cups) > 50  # the arm moves through the grasp
    for t, xyz, _, parent in cups:
        i = at[round(t, 6)]
        assert parent == "vehicle"
        np.testing.assert_array_equal(xyz, [arm.values[f"ee_body.{k}"][i] for k in "xyz"])
    stars = _frames(topics, "starfish")
    held = []
    for t, xyz, _, _ in stars:
        i = at[round(t, 6)]
        np.testing.assert_array_equal(xyz, [arm.values[f"object.{k}"][i] for k in "xyz"])
        if arm.values["grasped"][i]:
            eta = [h.values[f"eta.{k}"][i] for k in ("x", "y", "z", "phi", "theta", "psi")]
            cup_world = np.array(eta[:3]) + rotation(*eta[3:]) @ [
                arm.values[f"ee_body.{k}"][i] for k in "xyz"
            ]
            held.append((xyz, cup_world))
    assert len(held) > 10
    gaps = [np.linalg.norm(a - b) for a, b in held]
    assert max(gaps) < 0.1  # held under the cup
    assert np.linalg.norm(held[-1][0] - held[0][0]) > 0.3  # and carried with it to the basket


def test_the_scene_has_the_bodies_and_the_tracks(grasp_fox):
    _, topics, _ = grasp_fox
    ids = {e.id for _, _, m in topics["/scene"] for e in m.entities}
    for name in (
        "hull",
        "arm_upper",
        "arm_forearm",
        "cup",
        "starfish",
        "basket",
        "seabed",
        "camera_view",
        "label",
    ):
        assert name in ids
    assert any(i.startswith("track_truth_") for i in ids) and any(i.startswith("track_ins_") for i in ids)
    star = next(e for _, _, m in topics["/scene"] for e in m.entities if e.id == "starfish")
    assert star.frame_id == "starfish" and len(star.triangles[0].points) == 30  # five arms


def test_the_phase_log_follows_the_mission(grasp_fox):
    _, topics, out = grasp_fox
    lines = [m.message for _, _, m in topics["/log"] if m.message.startswith("phase ")]
    phases = [line.split()[1] for line in lines]
    summary = json.loads(out.with_name("grasp.summary.json").read_text())
    expected = [p["name"] for p in summary["phases"]]
    # the summary's last phase ("done") is entered at the step the run stops, after the last sample
    assert phases == expected or phases == expected[:-1], (phases, expected)


def test_the_camera_images_decode_to_the_cameras_size(grasp_fox, tmp_path):
    from PIL import Image

    _, topics, out = grasp_fox
    images = topics["/camera/image"]
    assert len(images) > 100  # the camera renders near the seabed, a frame a step
    for _, _, m in images[:: max(1, len(images) // 10)]:
        assert m.format == "png" and m.frame_id == "camera"
        img = Image.open(__import__("io").BytesIO(m.data))
        assert img.size == (128, 96)
    detected = [m for _, _, m in topics["/camera/annotations"] if len(m.circles)]
    assert detected and all(0 <= c.position.x <= 128 for m in detected for c in m.circles)
    assert not out.with_name("grasp.frames").exists()  # the frames are in the recording only


def test_the_scene_costs_little(grasp_ssp, grasp_fox, tmp_path):
    """Without images, the 3-D channels add a bounded share to the recording (the measured
    figure is in make bench): here at most 15 % on the short grasp, the arm moving throughout."""
    base = tmp_path / "base.mcap"
    fox = tmp_path / "fox.mcap"
    assert main(["--quiet", "run", str(grasp_ssp), "--seed", "1", "-o", str(base), "--no-scene"]) == 0
    assert main(["--quiet", "run", str(grasp_ssp), "--seed", "1", "-o", str(fox)]) == 0
    assert base.stat().st_size < fox.stat().st_size < 1.15 * base.stat().st_size
    # the components' channels are the same bits with and without the scene
    a, b = read_mcap(base), read_mcap(fox)
    for name, ch in a.channels.items():
        for var, col in ch.values.items():
            np.testing.assert_array_equal(col, b.channels[name].values[var])


def _recv_json(ws, op, timeout=180.0):  # generous: see below
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        m = ws.recv(timeout=end - time.monotonic())
        if isinstance(m, str):
            d = json.loads(m)
            if d.get("op") == op:
                return d
    raise AssertionError(f"no {op} message")


def test_live_streams_the_scene_to_a_websocket_client(grasp_ssp, tmp_path):
    ws_client = pytest.importorskip("websockets.sync.client")
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    from websockets.exceptions import ConnectionClosed

    out = str(tmp_path / "live.mcap")
    cmd = [sys.executable, "-m", "cosim", "run", str(grasp_ssp), "--seed", "1", "-o", out,
           "--live", "0", "--realtime", "2"]  # fmt: skip
    # At twice real time the grasp runs for a minute or more: ample for a client on a loaded
    # machine to connect and take five frames before the run (and its server) ends.
    env = {**os.environ, "COSIM_NO_SUPERVISE": "1"}
    p = subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True, env=env)
    try:
        url = None
        deadline = time.monotonic() + 120
        while url is None and time.monotonic() < deadline:
            line = p.stderr.readline()
            if not line:
                break
            if "ws://" in line:
                url = line.split("open ")[1].split()[0]
        assert url, "the run did not announce its server"
        # the rest of the run's stderr is read as it comes (a full pipe would stall the run)
        # and kept: if the run ends before the client has its frames, it says why
        said: list[str] = []
        threading.Thread(target=lambda: said.extend(p.stderr), daemon=True).start()
        with ws_client.connect(url, subprotocols=["foxglove.sdk.v1"], open_timeout=60) as ws:
            _recv_json(ws, "serverInfo")
            channels = {}
            while "/tf" not in channels:
                for c in _recv_json(ws, "advertise")["channels"]:
                    channels[c["topic"]] = c
            tf = channels["/tf"]
            assert tf["encoding"] == "protobuf" and tf["schemaName"] == "foxglove.FrameTransforms"
            fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(tf["schema"]))
            pool = descriptor_pool.DescriptorPool()
            for fd in fds.file:
                pool.Add(fd)
            cls = message_factory.GetMessageClass(pool.FindMessageTypeByName("foxglove.FrameTransforms"))
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": tf["id"]}]}))
            got = []
            while len(got) < 5:
                # generous: the server is up before the FMUs are loaded, which on a loaded
                # machine takes tens of seconds before the first frame
                try:
                    m = ws.recv(timeout=180)
                except ConnectionClosed as e:
                    raise AssertionError(f"{e} after {len(got)} frames; the run exited {p.poll()}, "
                                         f"saying: {''.join(said)[-2000:]}") from e  # fmt: skip
                if isinstance(m, bytes) and m[0] == 1:
                    sub, stamp = struct.unpack_from("<IQ", m, 1)
                    assert sub == 7
                    msg = cls.FromString(m[13:])
                    got.append((stamp, msg))
        children = {t.child_frame_id for _, m in got for t in m.transforms}
        assert "vehicle" in children
        stamps = [s for s, _ in got]
        assert stamps == sorted(stamps) and math.isfinite(stamps[-1])
    finally:
        p.terminate()
        p.wait(timeout=30)


def test_the_layout_shows_what_the_recording_holds(grasp_fox):
    """docs/foxglove/recovery.json: every topic and plotted field it names is in a recording."""
    from mcap.reader import make_reader

    _, _, out = grasp_fox
    layout = json.loads((REPO / "docs/foxglove/recovery.json").read_text())
    with open(out, "rb") as f:
        summary = make_reader(f).get_summary()
    fields = {}
    for ch in summary.channels.values():
        schema = summary.schemas[ch.schema_id]
        text = schema.data.decode() if schema.encoding == "ros2msg" else ""
        fields[ch.topic] = {line.split()[1] for line in text.splitlines() if line.strip()}
    panels = layout["configById"]
    for name, cfg in panels.items():
        for p in cfg.get("paths", []):
            topic, _, field = p["value"].partition(".")
            assert field in fields[topic], (name, p["value"])
    assert panels["Image!camera"]["imageMode"]["imageTopic"] in fields
    assert set(panels["Image!camera"]["imageMode"]["annotations"]) <= set(fields)
    assert panels["RosOut!phases"]["topicToRender"] in fields
    assert set(panels["3D!mission"]["topics"]) <= set(fields)
    assert panels["3D!mission"]["followTf"] == "vehicle"

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(panels)


def test_the_clip_renders_the_scene(grasp_ssp, grasp_fox, tmp_path):
    """cosim plot --animate: a GIF of the scene, as many frames as asked, the vehicle followed;
    a recording without a scene is refused with a clear message."""
    from PIL import Image

    from cosim.animate import animate
    from cosim.errors import InputError

    _, _, out = grasp_fox
    gif = animate(out, tmp_path / "clip.gif", start=60.0, stop=90.0, frames=6)
    with Image.open(gif) as im:
        assert im.n_frames == 6 and im.size[0] > 300
        im.seek(3)
        colours = np.asarray(im.convert("RGB")).reshape(-1, 3)
    assert len(np.unique(colours, axis=0)) > 20  # something was drawn
    plain = tmp_path / "plain.mcap"
    assert main(["--quiet", "run", str(grasp_ssp), "--no-scene", "-o", str(plain), "--stop-time", "1"]) == 0
    with pytest.raises(InputError, match="no Foxglove scene"):
        animate(plain, tmp_path / "none.gif")


def test_the_hand_encoded_transforms_decode_as_the_sdks():
    """The hot path's FrameTransform bytes decode (standard protobuf, the SDK's schema) to the
    same message as the SDK's own encoding, zeros and large times included."""
    import foxglove.messages as fm
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    from cosim.observers.foxglove import frame_transform, frame_transforms, timestamp_field

    s = fm.FrameTransforms.get_schema()
    pool = descriptor_pool.DescriptorPool()
    for fd in descriptor_pb2.FileDescriptorSet.FromString(bytes(s.data)).file:
        pool.Add(fd)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName("foxglove.FrameTransforms"))
    rng = np.random.default_rng(3)
    for ns in (0, 1, 999_999_999, 1_000_000_000, 6_287_800_000_000, 2**40 + 12345):
        t = tuple(rng.normal(size=3) * 1e3) if ns % 2 else (0.0, -0.0, 5999.25)
        q = tuple(rng.normal(size=4)) if ns % 2 else (0.0, 0.0, 0.0, 1.0)
        mine = cls.FromString(
            frame_transforms([frame_transform(timestamp_field(ns), b"ned", b"vehicle", t, q)])
        )
        sec, nsec = divmod(ns, 1_000_000_000)
        sdk = fm.FrameTransforms(
            transforms=[
                fm.FrameTransform(
                    timestamp=fm.Timestamp(sec=sec, nsec=nsec),
                    parent_frame_id="ned",
                    child_frame_id="vehicle",
                    translation=fm.Vector3(x=t[0], y=t[1], z=t[2]),
                    rotation=fm.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]),
                )
            ]
        )
        theirs = cls.FromString(sdk.encode())

        def fields(m):
            (f,) = m.transforms
            r, q = f.translation, f.rotation
            ts = (f.timestamp.seconds, f.timestamp.nanos)
            return ts, f.parent_frame_id, f.child_frame_id, (r.x, r.y, r.z), (q.x, q.y, q.z, q.w)

        assert fields(mine) == fields(theirs)  # (-0.0 == 0.0: the SDK leaves a negative zero out)


@pytest.mark.parametrize("n", [3, 40])
def test_the_batch_encoder_gives_the_one_by_one_bytes(n):
    """frame_transforms_batch (numpy for many rows, one by one for a few) gives, row by row,
    the FrameTransforms message frame_transform makes, with each row's extra transforms
    after it; times on and off whole seconds, zero and negative values included."""
    from cosim.observers.foxglove import (
        frame_transform,
        frame_transforms,
        frame_transforms_batch,
        timestamp_field,
    )

    rng = np.random.default_rng(n)
    ns = np.sort(rng.integers(0, 2**41, size=n))
    ns[:3] = (0, 10**9, 5 * 10**8)
    tr, q = rng.normal(size=(n, 3)) * 1e3, rng.normal(size=(n, 4))
    tr[1], q[2] = 0.0, (-0.0, 0.0, 0.0, 1.0)
    arm = frame_transform(
        timestamp_field(7), b"arm_base", b"arm_upper", (0.1, 0.0, 0.0), (0.0, 0.1, 0.0, 0.99)
    )
    extra = {0: frame_transforms([arm]), n - 1: frame_transforms([arm, arm])}
    batch = frame_transforms_batch(ns, b"ned", b"vehicle", tr, q, extra)
    got = batch.messages()
    assert len(got) == len(batch) == n
    for i, (t, data) in enumerate(got):
        one = frame_transforms(
            [frame_transform(timestamp_field(int(ns[i])), b"ned", b"vehicle", tr[i], q[i])]
        )
        assert t == ns[i] and data == one + extra.get(i, b"")


def _protobuf_messages(path):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return [
            (ch.topic, m.log_time, m.data)
            for _, ch, m in make_reader(f).iter_messages(log_time_order=False)
            if ch.message_encoding == "protobuf"
        ]


def test_the_scene_is_the_same_however_the_steps_are_batched(grasp_ssp, tmp_path, monkeypatch):
    """The scene's messages do not depend on how many steps it is given at a time: a run
    that hands it 7 steps at a time (its own reader, as with a live viewer) records the
    same bytes as one riding the recorder's flushes (500 at a time), and a second sink
    receives exactly what the recording holds."""
    import cosim.cli.run_setup as run_mod

    got: list[tuple[str, int, bytes]] = []

    class ListSink:
        def channel(self, topic, schema):
            return topic

        def log(self, handle, ns, data):
            got.append((handle, ns, bytes(data)))

        def log_many(self, handle, batch):
            got.extend((handle, t, d) for t, d in batch.messages())

        def close(self):
            pass

    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    args = ["--quiet", "run", str(grasp_ssp), "--seed", "1", "--no-supervise"]
    assert main([*args, "-o", str(a)]) == 0
    made = run_mod.scene_observer

    def by_seven(scene, recorder, live):
        obs = made(scene, recorder, live)
        obs.sinks.append(ListSink())
        obs.batch = 7
        return obs

    monkeypatch.setattr(run_mod, "scene_observer", by_seven)
    assert main([*args, "-o", str(b)]) == 0

    def by_topic(msgs):  # each topic's messages in their order (chunks may hold them differently)
        out: dict[str, list] = {}
        for topic, ns, data in msgs:
            out.setdefault(topic, []).append((ns, data))
        return out

    ours, theirs = by_topic(_protobuf_messages(a)), by_topic(_protobuf_messages(b))
    assert len(ours["/tf"]) > 900 and len(ours["/scene"]) > 5 and ours == theirs
    assert by_topic(got) == theirs


def test_record_images_as_a_parameter_records_the_camera(grasp_ssp, tmp_path):
    """``--param camera.record_images=true`` (the camera FMU's switch) does what ``--images``
    does: every camera frame in the recording as a CompressedImage of the camera's size, and
    the scratch folder of frames removed after the run."""
    from mcap.reader import make_reader
    from PIL import Image

    out = tmp_path / "p.mcap"
    args = ["--quiet", "run", str(grasp_ssp), "--seed", "1", "-o", str(out), "--stop-time", "30"]
    assert main([*args, "--param", "camera.record_images=true"]) == 0
    with open(out, "rb") as f:
        reader = make_reader(f, decoder_factories=[mcap_protobuf.DecoderFactory()])
        images = [m for _, _, _, m in reader.iter_decoded_messages(topics=["/camera/image"])]
    assert len(images) > 100  # 10 Hz while it sees the seabed
    with Image.open(io.BytesIO(images[-1].data)) as im:
        assert im.size == (128, 96)
    assert not out.with_name("p.frames").exists()

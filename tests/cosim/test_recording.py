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

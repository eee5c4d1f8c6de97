"""Capture import: pcapng (TCP reassembly) and sick_scan_xd pcapng-json → v1 recordings."""

from __future__ import annotations

import gzip
import sqlite3

import numpy as np
import pytest

from lru_core.cli import main
from lru_core.drivers.sick_lms5xx.capture import (
    CaptureError,
    import_capture,
    is_scan_frame,
    read_capture,
)
from lru_core.drivers.sick_lms5xx.protocol import parse_lmdscandata, scan_telegram_to_laserscan
from lru_core.recording import RecordingReader
from tests.helpers.lms511_capture import LMS111, LMS511, TIM781

pytestmark = pytest.mark.skipif(not LMS511.exists(), reason="../shared/data/sick not present")


def raw_rows(path):
    with sqlite3.connect(path) as db:
        return db.execute("SELECT t, source, data FROM raw_telegrams ORDER BY id").fetchall()


@pytest.mark.parametrize(
    "capture, scans, points, period_s",
    [(LMS511, 136, 1141, 0.04), (LMS111, 172, 541, 0.02), (TIM781, 16, 811, 1 / 15)],
    ids=["lms511-json", "lms111-json-gz", "tim781-pcapng"],
)
def test_import_writes_every_scan_and_raw_telegram(tmp_path, capture, scans, points, period_s):
    out = tmp_path / "rec.sqlite"
    summary = import_capture(capture, out, scanner="horizontal")
    assert summary.scans == scans and summary.parse_errors == 0 and summary.garbage_bytes == 0
    reader = RecordingReader(out)
    assert list(reader.rig.scanners) == ["horizontal"]
    assert reader.rig.scanners["horizontal"].model == "LMS511"
    samples = list(reader.iter_samples())
    assert len(samples) == scans and all(s.count == points for s in samples)
    t = np.array([s.t for s in samples])
    # Times come from the device counter: spacing is the scan period, not the network's.
    assert np.all(np.abs(np.diff(t) - period_s) < 1e-3)
    # Ranges are the raw mm values / 1000, exactly as the telegram says.
    telegrams, _ = read_capture(capture)
    frames = [c.frame for c in telegrams if c.from_device and is_scan_frame(c.frame)]
    unique = [f for i, f in enumerate(frames) if i == 0 or f.raw != frames[i - 1].raw]
    for sample, frame in zip(samples, unique):
        expect = scan_telegram_to_laserscan(parse_lmdscandata(frame), sample.t, "horizontal")
        assert np.array_equal(sample.ranges, expect.ranges)
    rows = raw_rows(out)
    assert len(rows) == summary.telegrams == len(telegrams)
    device_rows = [data for _, src, data in rows if src == "horizontal"]
    assert len(device_rows) == sum(c.from_device for c in telegrams)
    assert b"".join(device_rows).count(b"sSN LMDscandata ") == len(frames)


def test_pcapng_reassembly_follows_tcp_sequence_numbers():
    telegrams, stats = read_capture(TIM781)
    assert stats.packets == 50 and stats.gaps == 0 and stats.garbage_bytes == 0
    assert [len(c.frame.raw) for c in telegrams] == [3374] * 16
    assert all(c.from_device for c in telegrams)
    assert np.all(np.diff([c.t for c in telegrams]) > 0)


def test_json_request_and_answer_directions():
    telegrams, _ = read_capture(LMS511)
    first = [(c.frame.command_type, c.from_device) for c in telegrams[:4]]
    assert first == [("sMN", False), ("sAN", True), ("sWN", False), ("sWA", True)]


def test_unreadable_files_give_clear_errors(tmp_path, capsys):
    text = tmp_path / "notes.txt"
    text.write_text("hello")
    with pytest.raises(CaptureError, match="neither a pcap"):
        read_capture(text)
    with pytest.raises(CaptureError, match="cannot read"):
        read_capture(tmp_path / "missing.pcapng")
    broken = tmp_path / "broken.json.gz"
    broken.write_bytes(gzip.compress(b'[{"_source": 1}]'))
    with pytest.raises(CaptureError, match="element 0"):
        read_capture(broken)
    truncated = tmp_path / "cut.pcapng"
    truncated.write_bytes(TIM781.read_bytes()[:20000])
    try:
        telegrams, _ = read_capture(truncated)  # what is complete is still read
        assert len(telegrams) < 16
    except CaptureError as err:
        assert "damaged" in str(err)
    only_requests = tmp_path / "req.json"
    only_requests.write_text(
        '[{"_source": {"layers": {"tcp": {"Timestamps": {"tcp.time_relative": "0.1"},'
        ' "tcp.payload": "02:02:02:02:00:00:00:07:73:4d:4e:20:52:75:6e:19"}}}}]'
    )
    with pytest.raises(CaptureError, match="no LMDscandata"):
        import_capture(only_requests, tmp_path / "x.sqlite")
    assert main(["import-capture", str(text), "--out", str(tmp_path / "y.sqlite")]) == 2
    assert "lru import-capture:" in capsys.readouterr().err


def test_cli_import_capture(tmp_path, capsys):
    out = tmp_path / "tim.sqlite"
    assert main(["import-capture", str(TIM781), "--out", str(out), "--scanner", "vertical"]) == 0
    assert "16 scans" in capsys.readouterr().out
    assert {s.scanner for s in RecordingReader(out).iter_samples()} == {"vertical"}

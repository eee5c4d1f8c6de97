"""SickClient against the SickEmulator over real 127.0.0.1 sockets."""

from __future__ import annotations

import socket
import time

import numpy as np
import pytest

from lru_core.config.sick import SickScannerConfig
from lru_core.drivers.sick_lms5xx.client import SickClient
from lru_core.drivers.sick_lms5xx.emulator import SickEmulator
from lru_core.drivers.sick_lms5xx.protocol import (
    Dialect,
    FrameSplitter,
    cmd_set_access_mode,
    encode_telegram,
    parse_lmdscandata,
    parse_telegram,
    split_frames,
)
from lru_core.types import LaserScan

STARTUP = [
    "sMN SetAccessMode",
    "sMN mLMPsetscancfg",
    "sWN LMPoutputRange",
    "sWN LMDscandatacfg",
    "sMN LMCstartmeas",
    "sRN STlms",
    "sMN Run",
    "sEN LMDscandata",
]


def make_scans(n=8, seed=1):
    rng = np.random.default_rng(seed)
    scans = []
    for _ in range(n):
        ranges = np.round(rng.uniform(0.5, 60.0, 1141), 3).astype(np.float32)
        ranges[rng.random(1141) < 0.1] = 0.0
        rssi = rng.integers(0, 256, 1141).astype(np.uint16)
        start, step = np.deg2rad(-95.0), np.deg2rad(1 / 6)
        scans.append(LaserScan(0.0, "sim", start, step, 25.0, ranges, rssi))
    return scans


def config(dialect="binary", **kw):
    base = dict(
        dialect=dialect,
        scan_rate_hz=100.0,
        resolution_deg=0.6667,
        answer_timeout_s=2.0,
        ready_poll_s=0.02,
        reconnect_backoff_min_s=0.02,
        reconnect_backoff_max_s=0.2,
        watchdog_periods=30.0,
        contamination_poll_s=0.05,
    )
    base.update(kw)
    return SickScannerConfig(**base)


def connect(emu, cfg=None):
    return SickClient("127.0.0.1", emu.port, cfg or config(), "h")


def wait_for(predicate, timeout=5.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.005)
    return False


def collapse(names):
    """Start-up requests with repeated STlms polls folded into one."""
    out = []
    for n in names:
        if not (out and out[-1] == n == "sRN STlms"):
            out.append(n)
    return out


def take(client, n, timeout=5.0):
    out = []
    deadline = time.monotonic() + timeout
    while len(out) < n and time.monotonic() < deadline:
        scan = client.get(timeout=0.1)
        if scan is not None:
            out.append(scan)
    assert len(out) == n, f"got {len(out)} of {n} scans; health {client.health()}"
    return out


@pytest.mark.parametrize("dialect", ["binary", "ascii"])
def test_startup_sequence_stream_and_clean_shutdown(dialect):
    scans = make_scans()
    raw = []
    with SickEmulator(scans, ready_delay_s=0.05) as emu:
        client = SickClient("127.0.0.1", emu.port, config(dialect), "horizontal",
                            on_raw=lambda t, data: raw.append((t, data)))
        t_before = time.monotonic()
        client.start()
        got = take(client, 12)
        t_after = time.monotonic()
        health = client.health()
        client.stop()
        names = emu.request_names()
        records = list(emu.requests)

    assert collapse(names[: names.index("sEN LMDscandata") + 1]) == STARTUP
    assert names.count("sRN STlms") >= 2  # polled until the emulated device was ready
    assert {r.dialect for r in records} == {Dialect(dialect)}
    # Shutdown: stream off, then stop measuring.
    tail = [r for r in records if r.command in ("sEN LMDscandata", "sMN LMCstopmeas")]
    assert tail[-2].command == "sEN LMDscandata" and tail[-1].command == "sMN LMCstopmeas"
    assert tail[-2].body == (b"\x00" if dialect == "binary" else b"0")

    # Scans decode to exactly what the emulator was given (mm rounding is exact here). On a
    # loaded machine the client's bounded queue may drop an old scan, so each scan is matched
    # to the emulator's cycle by content, and the cycle must only move forward.
    indices = []
    for scan in got:
        assert scan.scanner == "horizontal" and scan.count == 1141
        matches = [i for i, src in enumerate(scans)
                   if np.array_equal(scan.ranges, src.ranges)
                   and np.array_equal(scan.rssi, src.rssi)]
        assert len(matches) == 1, "a scan decoded to none of the emulator's scans"
        indices.append(matches[0])
        assert np.rad2deg(scan.start_angle_rad) == pytest.approx(-95.0)
        assert np.rad2deg(scan.step_rad) == pytest.approx(1 / 6, abs=1e-12)
        assert scan.scan_rate_hz == 100.0  # the rate set by mLMPsetscancfg
    assert all((b - a) % len(scans) != 0 for a, b in zip(indices, indices[1:]))
    times = np.array([s.t for s in got])
    assert np.all(np.diff(times) > 0)
    assert t_before < times[0] and times[-1] < t_after  # first-beam times on our clock
    assert health.connected and health.streaming and health.scans_received >= 12
    assert health.parse_errors == 0 and health.garbage_bytes == 0
    assert health.device_state == 7 and health.contamination == 0
    assert health.last_device_status == (0, 0)
    # on_raw saw every telegram complete, scans included.
    raw_scans = [d for _, d in raw if b"sSN LMDscandata " in d[:30]]
    assert len(raw_scans) >= 12
    frames, rest, garbage = split_frames(b"".join(raw_scans))
    assert garbage == 0 and rest == b""
    assert parse_lmdscandata(frames[0]).channels16[0].data.size == 1141


def test_first_scan_status_and_contamination_surface():
    with SickEmulator(make_scans(2)) as emu, connect(emu) as client:
        first = None
        assert wait_for(lambda: client.health().last_device_status is not None)
        first = client.health().last_device_status
        emu.contamination = 2
        emu.device_status = (0, 2)  # pollution warning
        assert wait_for(lambda: client.health().contamination == 2)
        assert wait_for(lambda: client.health().last_device_status == (0, 2))
        assert client.health().contamination_name == "error"
    assert first in ((1, 0), (0, 0))  # the emulated first scan carries 01 00


def test_reconnects_after_the_connection_drops():
    with SickEmulator(make_scans()) as emu, connect(emu) as client:
        take(client, 5)
        emu.drop_connections()
        assert wait_for(lambda: client.health().reconnects >= 1)
        take(client, 5)
        health = client.health()
        assert emu.connections >= 2 and health.streaming
        assert "closed" in (health.last_error or "")
        assert collapse(emu.request_names()).count("sMN SetAccessMode") >= 2


def test_watchdog_reconnects_a_stalled_stream():
    cfg = config(watchdog_periods=10.0)  # 0.1 s at 100 Hz
    with SickEmulator(make_scans()) as emu, SickClient("127.0.0.1", emu.port, cfg, "h") as client:
        take(client, 3)
        emu.stall(True)
        assert wait_for(lambda: client.health().watchdog_trips >= 1)
        emu.stall(False)
        take(client, 3)
        assert emu.connections >= 2 and client.health().reconnects >= 1


def test_garbage_on_the_socket_is_skipped_and_counted():
    junk = b"\x02\x02\x02\x02\x7f\xff\xff\xff" + b"noise\x00\x01" + b"\x02sXA broken\x03"
    with SickEmulator(make_scans()) as emu, connect(emu) as client:
        take(client, 3)
        emu.inject_garbage(junk)
        emu.inject_garbage(b"\x02\x02\x02\x02\x00\x00\x00\x05sFA\x00\x03\x00")  # bad checksum
        assert wait_for(lambda: client.health().garbage_bytes > 0)
        take(client, 5)
        health = client.health()
    assert health.garbage_bytes >= len(junk) - len(b"\x02sXA broken\x03")
    assert health.bad_frames >= 2


def test_telegrams_split_into_small_segments_decode():
    with SickEmulator(make_scans(), segment_size=97) as emu:
        with SickClient("127.0.0.1", emu.port, config("ascii"), "h") as client:
            got = take(client, 4)
    assert all(s.count == 1141 for s in got)


def test_device_counter_wrap_keeps_times_increasing():
    emu = SickEmulator(make_scans(), device_clock_start_us=(1 << 32) - 300_000)
    with emu, SickClient("127.0.0.1", emu.port, config(), "h") as client:
        got = take(client, 60)
        health = client.health()
    assert np.all(np.diff([s.t for s in got]) > 0)
    assert health.timestamp_resets == 1 + health.reconnects


def test_refused_login_is_a_startup_failure_with_backoff():
    cfg = config(access_password="DEADBEEF")
    with SickEmulator(make_scans()) as emu, SickClient("127.0.0.1", emu.port, cfg, "h") as client:
        assert wait_for(lambda: client.health().connect_failures >= 2)
        health = client.health()
        assert health.scans_received == 0 and "SetAccessMode refused" in (health.last_error or "")


def test_no_server_counts_connect_failures():
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    sock.close()  # nobody listens there now
    with SickClient("127.0.0.1", port, config(connect_timeout_s=0.2), "h") as client:
        assert wait_for(lambda: client.health().connect_failures >= 2)
        assert not client.health().connected


@pytest.mark.parametrize("dialect", list(Dialect))
def test_emulator_answers_sfa_for_unknown_and_unauthorised_commands(dialect):
    with SickEmulator(make_scans()) as emu:
        with socket.create_connection(("127.0.0.1", emu.port), timeout=2.0) as sock:
            def ask(frame: bytes):
                sock.sendall(frame)
                splitter = FrameSplitter()
                while True:
                    frames = splitter.feed(sock.recv(4096))
                    if frames:
                        assert frames[0].dialect is dialect  # answers in the request's dialect
                        return parse_telegram(frames[0])

            unknown = ask(encode_telegram("sRN", "NoSuchVariable", (), dialect))
            assert (unknown.command_type, unknown.error_name) == ("sFA", "VARIABLE_UNKNOWNINDEX")
            denied = ask(encode_telegram("sMN", "LMCstartmeas", (), dialect))
            assert denied.error_name == "METHODIN_ACCESSDENIED"
            login = ask(cmd_set_access_mode(3).encode(dialect))
            assert (login.command_type, login.values(["u8"])) == ("sAN", [1])
            cola = ask(encode_telegram("sWN", "EIHstCola", (("u8", 0),), dialect))
            assert (cola.command_type, cola.name) == ("sWA", "EIHstCola") and emu.cola_setting == 0
            state = ask(encode_telegram("sRN", "STlms", (), dialect))
            assert state.values(["u16"]) == [3]  # idle until LMCstartmeas


def test_emulator_streams_one_scanner_of_a_recording(tmp_path):
    from lru_core.recording import RecordingWriter
    from lru_core.types import ImuSample, default_rig

    scans = make_scans(4, seed=5)
    path = tmp_path / "rec.sqlite"
    with RecordingWriter(path, default_rig()) as writer:
        for i, s in enumerate(scans):
            t = 0.04 * i
            a0, da = s.start_angle_rad, s.step_rad
            writer.write_scan(LaserScan(t, "horizontal", a0, da, 25.0, s.ranges, s.rssi))
            writer.write_scan(LaserScan(t, "vertical", a0, da, 25.0, s.ranges[::-1].copy()))
            writer.write_imu(ImuSample(t, "imu", np.array([0.0, 0.0, 9.81]), np.zeros(3)))
    emu = SickEmulator.from_recording(str(path), "horizontal")
    with emu, SickClient("127.0.0.1", emu.port, config(), "h") as client:
        got = take(client, 8)
    for i, scan in enumerate(got):
        assert np.array_equal(scan.ranges, scans[i % 4].ranges)  # loops, horizontal only
    with pytest.raises(ValueError, match="no scans"):
        SickEmulator.from_recording(str(path), "port")


def test_callback_only_mode_and_receive_time():
    seen = []
    with SickEmulator(make_scans()) as emu:
        client = SickClient("127.0.0.1", emu.port, config(), "h", queue_size=0,
                            on_scan=lambda scan: seen.append((scan, client.last_receive_t)))
        with client:
            assert wait_for(lambda: len(seen) >= 10)
            assert client.get(timeout=0.05) is None  # nothing queued
            health = client.health()
    assert health.scans_dropped == 0
    for scan, receive_t in seen:
        assert receive_t is not None and scan.t < receive_t  # first beam precedes arrival


def test_a_clock_tied_source_that_skips_a_scan_keeps_its_device_times():
    # A source tied to the clock (the live simulator feed) that falls behind hands over the
    # scan that is due now, skipping one. A real scanner's counters belong to the scan it
    # sent, so the client's first-beam times must still be the scans' own.
    period, template = 0.01, make_scans(1)[0]
    sequence = [k for k in range(40) if k != 5]
    base: list[float] = []

    def clock_tied_source(index):
        if index >= len(sequence):
            return None
        k = sequence[index]
        if not base:
            base.append(time.monotonic() + 0.005)
        scan = LaserScan(k * period, "sim", template.start_angle_rad, template.step_rad, 100.0,
                         np.full(1141, 1.0 + k, dtype=np.float32))
        send_at = base[0] + scan.t + scan.duration + 0.019
        time.sleep(max(0.0, send_at - time.monotonic()))
        return scan

    emu = SickEmulator(clock_tied_source, loop=False,
                       first_beam_on_clock=lambda scan: base[0] + scan.t)
    with emu, connect(emu) as client:
        got = take(client, 30)
    k = np.round(np.array([s.ranges[0] for s in got]) - 1.0).astype(int)
    error = np.array([s.t for s in got]) - (base[0] + k * period)
    # Stamped by the send schedule instead, every scan after the skip is a period early.
    assert 5 not in k and np.abs(error[3:]).max() < 0.003

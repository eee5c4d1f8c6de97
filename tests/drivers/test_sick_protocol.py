"""SICK CoLa-A/B framing, requests and LMDscandata decoding against real LMS511/LMS111/TiM bytes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lru_core.drivers.sick_lms5xx.capture import is_scan_frame, read_capture
from lru_core.drivers.sick_lms5xx.protocol import (
    CMD_RUN,
    Channel,
    DeviceTime,
    Dialect,
    FrameSplitter,
    ScanParseError,
    TelegramError,
    cmd_scandata_stream,
    cmd_set_access_mode,
    cmd_set_output_range,
    cmd_set_scan_config,
    cmd_set_scandata_config,
    encode_error,
    encode_lmdscandata,
    exact_step_deg,
    frame_payload,
    parse_lmdscandata,
    parse_telegram,
    scan_telegram_to_laserscan,
    sopas_error_name,
    split_frames,
    split_frames_detailed,
)
from tests.helpers.lms511_capture import LMS111, LMS511, TIM781

FIXTURE = Path(__file__).parents[1] / "fixtures" / "sick" / "lms511_device_stream_head.bin"
needs_data = pytest.mark.skipif(not LMS511.exists(), reason="../shared/data/sick not present")


def fixture_frames():
    frames, rest, garbage = split_frames(FIXTURE.read_bytes())
    assert rest == b"" and garbage == 0
    return frames


def fixture_scan_frames():
    return [f for f in fixture_frames() if is_scan_frame(f)]


# -- framing -------------------------------------------------------------------------------


def test_fixture_splits_into_all_real_frames():
    frames = fixture_frames()
    assert len(frames) == 71
    assert all(f.dialect is Dialect.BINARY for f in frames)
    assert len(fixture_scan_frames()) == 3
    assert b"".join(f.raw for f in frames) == FIXTURE.read_bytes()


@settings(max_examples=60, deadline=None)
@given(cuts=st.lists(st.integers(min_value=0, max_value=12755), max_size=40))
def test_split_frames_any_segmentation_gives_same_frames(cuts):
    data = FIXTURE.read_bytes()
    bounds = sorted(set([0, len(data), *cuts]))
    splitter = FrameSplitter()
    got = []
    for a, b in zip(bounds, bounds[1:]):
        got.extend(splitter.feed(data[a:b]))
    assert [f.raw for f in got] == [f.raw for f in fixture_frames()]
    assert splitter.garbage_bytes == 0 and splitter.pending_bytes == 0


@settings(max_examples=60, deadline=None)
@given(
    garbage=st.lists(st.binary(min_size=1, max_size=40), min_size=1, max_size=5),
    positions=st.lists(st.integers(min_value=0, max_value=70), min_size=1, max_size=5),
)
def test_split_frames_resyncs_after_garbage_between_frames(garbage, positions):
    frames = fixture_frames()
    parts = [f.raw for f in frames]
    for junk, pos in zip(garbage, positions):
        parts[pos] = junk + parts[pos]
    stream = b"".join(parts)
    got, rest, skipped = split_frames(stream)
    got_raw = [f.raw for f in got]
    idx = 0
    for f in frames:  # every real frame survives, in order
        idx = got_raw.index(f.raw, idx) + 1
    assert skipped + sum(len(r) for r in got_raw) + len(rest) == len(stream)
    assert skipped >= sum(len(j) for j in garbage[: len(positions)]) - (
        sum(len(r) for r in got_raw) - sum(len(f.raw) for f in frames)
    ) - len(rest)


def test_bad_checksum_is_rejected_and_counted():
    good = fixture_scan_frames()[0].raw
    bad = bytearray(good)
    bad[-1] ^= 0xFF
    frames, rest, stats = split_frames_detailed(bytes(bad) + good)
    assert [f.raw for f in frames] == [good]
    assert stats.bad_checksums == 1 and stats.garbage_bytes == len(bad) and rest == b""


def test_absurd_length_is_rejected_without_waiting():
    good = fixture_scan_frames()[0].raw
    junk = b"\x02\x02\x02\x02\x7f\xff\xff\xff"
    frames, rest, stats = split_frames_detailed(junk + good)
    assert [f.raw for f in frames] == [good] and rest == b""
    assert stats.bad_lengths == 1 and stats.garbage_bytes == len(junk)


def test_incomplete_frames_wait_in_rest():
    good = fixture_scan_frames()[0].raw
    for cut in (1, 2, 3, 4, 7, 8, 100, len(good) - 1):
        frames, rest, garbage = split_frames(good[:cut])
        assert frames == [] and rest == good[:cut] and garbage == 0
    frames, rest, garbage = split_frames(b"\x02sRA LCMstate 0")
    assert frames == [] and rest == b"\x02sRA LCMstate 0"


def test_ascii_frames_and_mixed_dialects():
    scan = fixture_scan_frames()[0].raw
    stream = b"xx\x02sAN SetAccessMode 1\x03" + scan + b"\x02sEA LMDscandata 1\x03"
    frames, rest, garbage = split_frames(stream)
    assert [f.dialect for f in frames] == [Dialect.ASCII, Dialect.BINARY, Dialect.ASCII]
    assert frames[0].payload == b"sAN SetAccessMode 1" and garbage == 2 and rest == b""
    # An STX inside a would-be ASCII frame restarts the frame there.
    frames, _, garbage = split_frames(b"\x02sRA ab\x02sAN Run 1\x03")
    assert [f.payload for f in frames] == [b"sAN Run 1"] and garbage == 7
    # Non-printable text between STX and ETX is garbage, not a telegram.
    frames, _, garbage = split_frames(b"\x02s\x00\x01\x03\x02sAN Run 1\x03")
    assert [f.payload for f in frames] == [b"sAN Run 1"] and garbage == 5


# -- requests (known answers: real LMS511 bytes and SICK's examples) ------------------------


def test_binary_requests_match_real_lms511_bytes():
    assert cmd_set_access_mode(3).encode(Dialect.BINARY) == bytes.fromhex(
        "0202020200000017734d4e205365744163636573734d6f64652003f4724744b3"
    )
    assert cmd_set_access_mode(3, "F4724744") == cmd_set_access_mode(3)
    assert cmd_scandata_stream(True).encode(Dialect.BINARY) == bytes.fromhex(
        "020202020000001173454e204c4d447363616e646174612001" + "33"
    )
    assert CMD_RUN.encode(Dialect.BINARY) == bytes.fromhex("0202020200000007734d4e2052756e19")
    assert cmd_set_output_range(0.1667, -5.0, 185.0).encode(Dialect.BINARY) == frame_payload(
        b"sWN LMPoutputRange " + bytes.fromhex("0001 00000683 FFFF3CB0 001C3A90"), Dialect.BINARY
    )
    cfg = cmd_set_scandata_config(rssi=True, timestamp=True).encode(Dialect.BINARY)
    assert cfg == frame_payload(
        b"sWN LMDscandatacfg " + bytes.fromhex("01 00 01 00 00 00 00 00 00 00 01 00 01"),
        Dialect.BINARY,
    )
    # SICK's telegram listing, LMS1xx example at 50 Hz, 0.5°, -45°..225°, checksum 0x21.
    assert cmd_set_scan_config(50, 0.5, -45, 225).encode(Dialect.BINARY) == frame_payload(
        b"sMN mLMPsetscancfg " + bytes.fromhex("00001388 0001 00001388 FFF92230 00225510"),
        Dialect.BINARY,
    )
    assert cmd_set_scan_config(50, 0.5, -45, 225).encode(Dialect.BINARY)[-1] == 0x21


def test_real_request_bytes_in_capture_equal_our_requests():
    if not LMS511.exists():
        pytest.skip("../shared/data/sick not present")
    telegrams, _ = read_capture(LMS511)
    sent = {c.frame.raw for c in telegrams if not c.from_device}
    for ours in (
        cmd_set_access_mode(3).encode(Dialect.BINARY),
        cmd_set_output_range(0.1667, -5.0, 185.0).encode(Dialect.BINARY),
        cmd_set_scandata_config().encode(Dialect.BINARY),
        cmd_scandata_stream(True).encode(Dialect.BINARY),
    ):
        assert ours in sent


def test_ascii_requests_are_hex_without_leading_zeros_and_twos_complement():
    assert cmd_set_output_range(0.1667, -5.0, 185.0).encode(Dialect.ASCII) == (
        b"\x02sWN LMPoutputRange 1 683 FFFF3CB0 1C3A90\x03"
    )
    assert cmd_set_scan_config(25, 0.1667, -5, 185).encode(Dialect.ASCII) == (
        b"\x02sMN mLMPsetscancfg 9C4 1 683 FFFF3CB0 1C3A90\x03"
    )
    assert cmd_scandata_stream(False).encode(Dialect.ASCII) == b"\x02sEN LMDscandata 0\x03"
    assert CMD_RUN.encode(Dialect.ASCII) == b"\x02sMN Run\x03"


def test_ascii_answers_accept_signed_decimal_and_reject_junk():
    frames, _, _ = split_frames(b"\x02sWN LMPoutputRange +1 +1667 -50000 +1850000\x03")
    tel = parse_telegram(frames[0])
    assert tel.values(["u16", "u32", "i32", "i32"]) == [1, 1667, -50000, 1850000]
    frames, _, _ = split_frames(b"\x02sWN LMPoutputRange 1 0x683 FFFF3CB0 1C3A90\x03")
    with pytest.raises(TelegramError):
        parse_telegram(frames[0]).values(["u16", "u32", "i32", "i32"])
    frames, _, _ = split_frames(b"\x02sMN SetAccessMode 1FF F4724744\x03")
    with pytest.raises(TelegramError, match="does not fit"):
        parse_telegram(frames[0]).values(["i8", "u32"])


# -- answers and sFA ------------------------------------------------------------------------


def test_real_answers_parse_including_sfa_names():
    frames = fixture_frames()
    tels = [parse_telegram(f) for f in frames]
    login = tels[0]
    assert (login.command_type, login.name, login.values(["u8"])) == ("sAN", "SetAccessMode", [1])
    location = next(t for t in tels if t.name == "LocationName")
    assert location.values(["s16"]) == ["SN 18110550"]
    out_range = next(t for t in tels if t.name == "LMPoutputRange")
    assert out_range.values(["u16", "u32", "i32", "i32"]) == [1, 1667, -50000, 1850000]
    errors = [t for t in tels if t.command_type == "sFA"]
    assert len(errors) == 18  # field030..047 do not exist on this device
    assert {t.error_code for t in errors} == {3}
    assert {t.error_name for t in errors} == {"VARIABLE_UNKNOWNINDEX"}
    trailing = next(t for t in tels if t.command_type == "sWA" and t.name == "LMPoutputRange")
    assert trailing.body == b""  # real answer 'sWA LMPoutputRange ' with a trailing space


def test_sopas_error_table_and_ascii_sfa():
    assert sopas_error_name(0) == "Ok"
    assert sopas_error_name(1) == "METHODIN_ACCESSDENIED"
    assert sopas_error_name(0x0D) == "METHODIN_SERVER_BUSY"
    assert sopas_error_name(26) == "ComplexArraysNotSupported"
    assert sopas_error_name(99) == "UNKNOWN_SOPAS_ERROR_99"
    for dialect in Dialect:
        frames, _, _ = split_frames(encode_error(0x0B, dialect))
        tel = parse_telegram(frames[0])
        assert tel.command_type == "sFA" and tel.error_code == 11
        assert tel.error_name == "UNKNOWN_CMD_FOR_NAMESERVER"
    assert encode_error(3, Dialect.ASCII) == b"\x02sFA 3\x03"
    # The real LMS511 answer to 'sRN field030'.
    assert encode_error(3, Dialect.BINARY) == bytes.fromhex("02020202000000057346410003" "77")


# -- LMDscandata ----------------------------------------------------------------------------


def test_exact_step_recovers_sixth_degree():
    assert exact_step_deg(1667) == 1.0 / 6.0
    assert exact_step_deg(3333) == 1.0 / 3.0
    assert exact_step_deg(6667) == 2.0 / 3.0
    assert exact_step_deg(5000) == 0.5
    assert exact_step_deg(2500) == 0.25
    assert exact_step_deg(1234) == 0.1234  # not a rounded 2/n: kept as sent


def test_first_real_lms511_scan_every_field():
    tel = parse_lmdscandata(fixture_scan_frames()[0])
    assert (tel.command_type, tel.version, tel.device_number) == ("sSN", 0, 1)
    assert tel.serial_number == 18110550
    assert tel.device_status == (1, 0)  # first scan after start
    assert tel.time_since_startup_us == 1387959194
    assert tel.time_of_transmission_us - tel.time_since_startup_us == 40769
    assert (tel.scan_frequency, tel.measurement_frequency) == (2500, 540)
    assert tel.scan_rate_hz == 25.0 and tel.measurement_rate_hz == 54000.0
    assert tel.encoders == () and tel.position is None
    assert tel.name is None and tel.comment is None and tel.event is None
    assert tel.timestamp == DeviceTime(1970, 1, 1, 1, 34, 39, 489000)
    (dist,), (rssi,) = tel.channels16, tel.channels8
    assert (dist.name, dist.scale_factor, dist.scale_offset) == ("DIST1", 1.0, 0.0)
    assert (dist.start_angle, dist.angular_step, dist.data.size) == (-50000, 1667, 1141)
    assert (rssi.name, rssi.bits, rssi.data.size) == ("RSSI1", 8, 1141)
    raw = fixture_scan_frames()[0].payload
    # DIST1 values start 21 bytes after the channel name (name at payload offset 16+48).
    p = raw.index(b"DIST1")
    assert np.array_equal(dist.data, np.frombuffer(raw[p + 21 : p + 21 + 2282], ">u2"))


def _assert_lms511_scan(tel, scan):
    assert scan.count == 1141
    deg = np.rad2deg(scan.angles)
    assert deg[0] == pytest.approx(-95.0, abs=1e-9) and deg[-1] == pytest.approx(95.0, abs=1e-9)
    assert np.rad2deg(scan.step_rad) == pytest.approx(1.0 / 6.0, abs=1e-12)
    raw = tel.channels16[0].data
    expect = np.where(raw == 0, 0.0, raw / 1000.0).astype(np.float32)
    assert np.array_equal(scan.ranges, expect)
    assert np.array_equal(scan.rssi, tel.channels8[0].data)
    assert scan.scan_rate_hz == 25.0


def test_fixture_scans_to_laserscan():
    for frame in fixture_scan_frames():
        tel = parse_lmdscandata(frame)
        _assert_lms511_scan(tel, scan_telegram_to_laserscan(tel, 12.5, "horizontal"))


def _all_scans(path):
    telegrams, _ = read_capture(path)
    return [c.frame for c in telegrams if is_scan_frame(c.frame)]


@needs_data
def test_every_real_lms511_scan_decodes_with_increasing_counters():
    frames = _all_scans(LMS511)
    assert len(frames) == 136
    tels = [parse_lmdscandata(f) for f in frames]
    for tel in tels:
        _assert_lms511_scan(tel, scan_telegram_to_laserscan(tel, 0.0, "h"))
        assert tel.serial_number == 18110550 and tel.scan_frequency == 2500
    for name in ("telegram_counter", "scan_counter", "time_since_startup_us"):
        values = np.array([getattr(t, name) for t in tels], dtype=np.int64)
        assert np.all(np.diff(values) > 0), name
    assert np.all(np.diff([t.scan_counter for t in tels]) == 1)
    gaps_us = np.diff([t.time_since_startup_us for t in tels])
    # 25 Hz by the device's own clock; the zero-index stamp itself wobbles by ±0.3 ms.
    assert abs(np.mean(gaps_us) - 40000) < 5 and np.all(np.abs(gaps_us - 40000) < 500)
    assert [t.device_status for t in tels[:2]] == [(1, 0), (0, 0)]


@needs_data
def test_every_real_lms111_scan_decodes():
    frames = _all_scans(LMS111)
    assert len(frames) == 175
    for f in frames:
        tel = parse_lmdscandata(f)
        scan = scan_telegram_to_laserscan(tel, 0.0, "h")
        assert tel.version == 1 and tel.serial_number == 18090362 and tel.scan_rate_hz == 50.0
        assert scan.count == 541 and scan.rssi is None
        assert np.rad2deg(scan.angles[[0, -1]]) == pytest.approx([-135.0, 135.0])
        assert np.array_equal(scan.ranges, (tel.channels16[0].data / 1000.0).astype(np.float32))
    # The capture holds 3 retransmitted telegrams (byte-identical to their predecessor, ~3 ms
    # later); apart from those the counters step by one.
    counters = np.array([parse_lmdscandata(f).scan_counter for f in frames])
    steps = np.diff(counters)
    assert sorted(set(steps.tolist())) == [0, 1] and int(np.sum(steps == 0)) == 3
    for i in np.flatnonzero(steps == 0):
        assert frames[i].raw == frames[i + 1].raw


@needs_data
def test_tim781_pcapng_reassembles_split_segments():
    frames = _all_scans(TIM781)
    assert len(frames) == 16
    for f in frames:
        assert len(f.raw) == 3374  # each split 1448 + 1926 bytes on the wire
        tel = parse_lmdscandata(f)
        scan = scan_telegram_to_laserscan(tel, 0.0, "tim")
        assert scan.count == 811 and tel.serial_number == 18480390 and tel.scan_rate_hz == 15.0
        assert np.rad2deg(scan.step_rad) == pytest.approx(1.0 / 3.0, abs=1e-12)
        rssi = tel.channels16[1]
        assert rssi.name == "RSSI1" and np.array_equal(scan.rssi, rssi.data)
    assert np.all(np.diff([parse_lmdscandata(f).scan_counter for f in frames]) == 1)


@needs_data
@pytest.mark.parametrize("path", [LMS511, LMS111, TIM781], ids=["lms511", "lms111", "tim781"])
def test_encoder_reproduces_every_real_telegram_byte_for_byte(path):
    for f in _all_scans(path):
        assert encode_lmdscandata(parse_lmdscandata(f), Dialect.BINARY) == f.payload


def test_cola_a_round_trip_of_a_real_scan_with_name_and_comment_with_spaces():
    from dataclasses import replace

    tel = parse_lmdscandata(fixture_scan_frames()[1])
    tel = replace(tel, name="not defined", comment="deck 3  port side ")
    text = encode_lmdscandata(tel, Dialect.ASCII)
    assert b" 1 B not defined 1 12 deck 3  port side  1 7B2 1 1 " in text
    framed = frame_payload(text, Dialect.ASCII)
    frames, rest, garbage = split_frames(framed)
    assert len(frames) == 1 and frames[0].dialect is Dialect.ASCII and garbage == 0
    back = parse_lmdscandata(frames[0])
    assert back.name == "not defined" and back.comment == "deck 3  port side "
    assert back.timestamp == tel.timestamp and back.device_status == tel.device_status
    for a, b in zip(back.channels16 + back.channels8, tel.channels16 + tel.channels8):
        assert (a.name, a.scale_factor, a.start_angle, a.angular_step) == (
            b.name, b.scale_factor, b.start_angle, b.angular_step)
        assert np.array_equal(a.data, b.data)
    assert encode_lmdscandata(back, Dialect.BINARY) == encode_lmdscandata(tel, Dialect.BINARY)


def test_cola_a_known_answer_header_from_a_real_lms5xx():
    # Header and tail of a real LMS5xx CoLa-A scan (sensor-protocols.md §1.6), with a 5-value
    # DIST1 block, no RSSI, a device name and a comment with spaces inserted.
    text = (
        b"sSN LMDscandata 0 1 1374C54 0 0 0 3F0E 2BF460C 2BFE48F 0 0 3F 0 0 9C4 21C 0 1 "
        b"DIST1 3F800000 00000000 FFFF3CB0 683 5 0 1A 2B3 FFFF 10 0 0 "
        b"1 B not defined 1 5 a b c 1 7B2 1 1B 11 33 39 1D8A8 0"
    )
    tel = parse_lmdscandata(text)
    assert (tel.version, tel.device_number, tel.serial_number) == (0, 1, 0x1374C54)
    assert tel.device_status == (0, 0)
    assert (tel.telegram_counter, tel.scan_counter) == (0, 0x3F0E)
    assert (tel.time_since_startup_us, tel.time_of_transmission_us) == (0x2BF460C, 0x2BFE48F)
    assert tel.digital_inputs == (0, 0) and tel.digital_outputs == (0x3F, 0)
    assert (tel.scan_frequency, tel.measurement_frequency) == (2500, 540)
    (dist,) = tel.channels16
    assert tel.channels8 == ()
    assert (dist.start_angle, dist.angular_step) == (-50000, 1667)
    assert dist.data.tolist() == [0, 0x1A, 0x2B3, 0xFFFF, 0x10]
    assert tel.name == "not defined" and tel.comment == "a b c"
    assert tel.timestamp == DeviceTime(1970, 1, 27, 17, 51, 57, 0x1D8A8)
    scan = scan_telegram_to_laserscan(tel, 0.0, "h")
    assert scan.ranges.tolist() == pytest.approx([0.0, 0.026, 0.691, 65.535, 0.016])
    assert np.rad2deg(scan.start_angle_rad) == pytest.approx(-95.0)


def test_scale_and_offset_apply_and_zero_stays_no_echo():
    from dataclasses import replace

    tel = parse_lmdscandata(fixture_scan_frames()[0])
    dist = tel.channels16[0]
    data = np.array([0, 1, 1000, 30000], dtype=np.uint16)
    channel = Channel("DIST1", 2.0, 5.0, -50000, 1667, data)
    scaled = replace(tel, channels16=(channel,), channels8=())
    scan = scan_telegram_to_laserscan(scaled, 0.0, "h")
    assert scan.ranges.tolist() == pytest.approx([0.0, 0.007, 2.005, 60.005])
    assert scan.rssi is None and dist.name == "DIST1"


def test_optional_blocks_round_trip_in_both_dialects():
    from dataclasses import replace

    from lru_core.drivers.sick_lms5xx.protocol import Encoder, EventBlock, PositionBlock

    tel = parse_lmdscandata(fixture_scan_frames()[2])
    full = replace(
        tel,
        encoders=(Encoder(123456, 7), Encoder(0xFFFFFFFF, 65535)),
        position=PositionBlock(1.5, -2.0, 0.25, 0.0, 90.0, -45.5, 3, 1),
        name="LMS 511",
        comment="",
        event=EventBlock("FDIN", 42, 1387959194, -50000),
    )
    for dialect in Dialect:
        back = parse_lmdscandata(encode_lmdscandata(full, dialect), dialect)
        assert back.encoders == full.encoders and back.position == full.position
        assert back.name == "LMS 511" and back.comment == "" and back.event == full.event


@pytest.mark.parametrize(
    "payload",
    [
        b"sSN LMDscandata ",
        b"sSN LMDscandata \x00\x00\x00\x01",
        b"sSN LMDscandata 0 1 2 0 0 0 3F0E",
        b"sSN LMDscandata 0 1 2 0 0 0 3F0E 2BF460C 2BFE48F 0 0 3F 0 0 9C4 21C 0 1 DIST1 3F80",
        b"sAN SetAccessMode \x01",
    ],
)
def test_malformed_scans_raise_scan_parse_error(payload):
    with pytest.raises(ScanParseError):
        parse_lmdscandata(payload)


def test_trailing_bytes_and_bad_flags_are_errors():
    raw = fixture_scan_frames()[0].payload
    with pytest.raises(ScanParseError, match="unexpected"):
        parse_lmdscandata(raw + b"\x00")
    bad_flag = raw[:-3] + b"\x00\x07" + raw[-1:]  # event flag 7 instead of 0
    with pytest.raises(ScanParseError):
        parse_lmdscandata(bad_flag)

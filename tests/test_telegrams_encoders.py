"""Motion telegrams: TSS1 and $PSXN,23 known-answer bytes, JSON round trip, UDP sender."""

from __future__ import annotations

import json
import socket

import numpy as np
import pytest

from lru_core.config.telegrams import TelegramConfig, TelegramTarget
from lru_core.telegrams import (
    TSS1_LENGTH,
    JsonStateError,
    TelegramEncodeError,
    TelegramSender,
    decode_json_state,
    encode_json_state,
    encode_psxn23,
    encode_tss1,
    parse_tss1,
    tss1_roll,
)
from lru_core.types import Pose, PoseStatus


def _pose(
    position=(0.0, 0.0, 0.0),
    rpy_deg=(0.0, 0.0, 0.0),
    velocity=(0.0, 0.0, 0.0),
    t=1.0,
    status=PoseStatus.OK,
) -> Pose:
    return Pose(
        t=t,
        position=np.asarray(position, dtype=float),
        rpy=np.deg2rad(np.asarray(rpy_deg, dtype=float)),
        velocity=np.asarray(velocity, dtype=float),
        angular_rate=np.deg2rad([1.0, -2.0, 3.0]),
        covariance=np.diag([1e-4, 2e-4, 3e-4, 1e-6, 2e-6, 3e-6]),
        status=status,
    )


def test_tss1_known_answer_bytes():
    # ours: roll 10° (port up), pitch −20° (nose up), heave +1.234 m (up), IMU only
    pose = _pose(position=(5.0, -2.0, 1.234), rpy_deg=(10.0, -20.0, 45.0),
                 status=PoseStatus.DEGRADED)
    data = encode_tss1(pose, horizontal_accel_m_s2=1.0, vertical_accel_m_s2=-1.0)
    # 1.0 / 0.0383 = 26.1 → 0x1A; −1.0 / 0.000625 = −1600 → 0xF9C0 (two's complement);
    # TSS1 roll asin(sin 10° cos 20°) = 9.3913° → 0939; bow up 20° → " 2000"; 'U' unaided
    assert data == b":1AF9C0  0123U 0939  2000\r\n"
    assert len(data) == TSS1_LENGTH == 27


def test_tss1_negative_fields_and_status_letters():
    pose = _pose(position=(0, 0, -0.5), rpy_deg=(-3.0, 4.5, 0.0), status=PoseStatus.OK)
    data = encode_tss1(pose)
    # asin(sin −3° · cos 4.5°) = −2.9908° → −0299; our +4.5° (nose down) is bow down → −0450
    assert data == b":000000 -0050F-0299 -0450\r\n"
    letters = {s: encode_tss1(_pose(status=s))[13:14] for s in PoseStatus}
    assert letters == {
        PoseStatus.OK: b"F",
        PoseStatus.INITIALISING: b"f",
        PoseStatus.DEGRADED: b"U",
        PoseStatus.LOST: b"u",
    }


def test_tss1_fields_clamp_at_their_range():
    pose = _pose(position=(0, 0, 150.0), rpy_deg=(0.0, -120.0, 0.0))
    fields = parse_tss1(encode_tss1(pose, 20.0, 50.0))
    assert fields["heave_m"] == pytest.approx(99.99)
    assert fields["pitch_deg"] == pytest.approx(99.99)
    assert fields["horizontal_accel_m_s2"] == pytest.approx(255 * 0.0383)
    assert fields["vertical_accel_m_s2"] == pytest.approx(32767 * 0.000625)


def test_tss1_roll_definition():
    roll, pitch = np.deg2rad(30.0), np.deg2rad(60.0)
    assert tss1_roll(roll, pitch) == pytest.approx(np.arcsin(0.5 * 0.5))
    assert tss1_roll(roll, 0.0) == pytest.approx(roll)


def test_tss1_parse_round_trip():
    pose = _pose(position=(0, 0, 0.42), rpy_deg=(1.5, 2.0, 0.0), status=PoseStatus.LOST)
    f = parse_tss1(encode_tss1(pose, 0.383, 0.5))
    assert f["heave_m"] == pytest.approx(0.42)
    assert f["status"] == "u"
    assert f["pitch_deg"] == pytest.approx(-2.0)
    assert f["roll_deg"] == pytest.approx(
        np.rad2deg(tss1_roll(np.deg2rad(1.5), np.deg2rad(2.0))), abs=0.005
    )
    assert f["horizontal_accel_m_s2"] == pytest.approx(0.383)
    assert f["vertical_accel_m_s2"] == pytest.approx(0.5)


def test_psxn23_reproduces_a_real_seapath_sentence():
    # $PSXN,23,0.58,-1.09,218.83,0.78*1F from shared/data/ship_motion (Seapath 200):
    # roll 0.58° port up, bow 1.09° down, heading 218.83° clockwise, heave 0.78 m down
    pose = _pose(position=(0.0, 0.0, -0.78), rpy_deg=(0.58, 1.09, -218.83))
    assert encode_psxn23(pose) == b"$PSXN,23,0.58,-1.09,218.83,0.78*1F\r\n"


def test_psxn23_heading_wraps_into_0_360():
    pose = _pose(rpy_deg=(0.0, 0.0, 90.0))  # turned 90° counter-clockwise (to port)
    assert encode_psxn23(pose).startswith(b"$PSXN,23,0.00,0.00,270.00,0.00*")
    tiny = _pose(rpy_deg=(0.0, 0.0, -1e-9))
    assert b",0.00,0.00*" in encode_psxn23(tiny)


def test_json_round_trip():
    pose = _pose(position=(1.5, -2.25, 0.125), rpy_deg=(1.0, -2.0, 3.0), velocity=(0.1, 0.2, 0.3),
                 status=PoseStatus.DEGRADED)
    data = encode_json_state(pose, seq=41)
    obj = json.loads(data)
    assert obj["roll_deg"] == pytest.approx(1.0)
    assert obj["pitch_deg"] == pytest.approx(-2.0)
    assert obj["status"] == "DEGRADED"
    seq, back = decode_json_state(data)
    assert seq == 41
    assert back.status == PoseStatus.DEGRADED
    np.testing.assert_allclose(back.position, pose.position)
    np.testing.assert_allclose(back.rpy, pose.rpy)
    np.testing.assert_allclose(back.velocity, pose.velocity)
    np.testing.assert_allclose(back.angular_rate, pose.angular_rate)
    np.testing.assert_array_equal(back.covariance, pose.covariance)


def test_json_non_finite_becomes_null_and_bad_input_is_typed():
    pose = _pose()
    cov = pose.covariance.copy()
    cov[0, 0] = np.inf
    pose = Pose(pose.t, pose.position, pose.rpy, pose.velocity, pose.angular_rate, cov,
                pose.status)
    obj = json.loads(encode_json_state(pose, 0))
    assert obj["covariance"][0][0] is None
    for bad in [b"[]", b"{", b'{"type":"lru.state"}', b'{"type":"other"}']:
        with pytest.raises(JsonStateError):
            decode_json_state(bad)


def _udp_listener():
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(2.0)
    return sock


def test_sender_sends_each_kind_to_its_target_over_udp():
    listeners = {kind: _udp_listener() for kind in ("tss1", "psxn", "json")}
    try:
        config = TelegramConfig(
            targets=tuple(
                TelegramTarget(kind=kind, host="127.0.0.1", port=s.getsockname()[1])
                for kind, s in listeners.items()
            )
        )
        with TelegramSender(config) as sender:
            p0 = _pose(t=1.00, velocity=(0.0, 0.0, 0.0))
            p1 = _pose(t=1.01, velocity=(0.03, 0.04, -0.01), position=(0, 0, 0.2))
            assert sender.send(p0) == 3
            assert sender.send(p1) == 3
            got = {kind: [s.recv(4096), s.recv(4096)] for kind, s in listeners.items()}
        assert got["tss1"][0] == encode_tss1(p0)
        # acceleration from the velocity difference: |(3, 4)| m/s² horizontal, −1 m/s² vertical
        assert got["tss1"][1] == encode_tss1(p1, 5.0, -1.0)
        assert got["psxn"][1] == encode_psxn23(p1)
        assert [decode_json_state(d)[0] for d in got["json"]] == [0, 1]
        assert sender.stats.rounds == 2
        assert sum(sender.stats.sent.values()) == 6
    finally:
        for s in listeners.values():
            s.close()


def test_sender_rate_limit_thins_poses():
    listener = _udp_listener()
    try:
        config = TelegramConfig(
            targets=(TelegramTarget(kind="psxn", port=listener.getsockname()[1]),), rate_hz=50.0
        )
        with TelegramSender(config) as sender:
            sent = [sender.send(_pose(t=1.0 + k / 100.0)) for k in range(10)]
        assert sent == [1, 0] * 5
        assert sender.stats.poses == 10
    finally:
        listener.close()


def test_sender_counts_unreachable_target_and_keeps_going():
    listener = _udp_listener()
    try:
        config = TelegramConfig(
            targets=(
                TelegramTarget(kind="json", host="256.1.1.1", port=9),  # invalid address
                TelegramTarget(kind="json", port=listener.getsockname()[1]),
            )
        )
        with TelegramSender(config) as sender:
            assert sender.send(_pose()) == 1
        assert sender.stats.errors == 1
        assert decode_json_state(listener.recv(4096))[0] == 0
    finally:
        listener.close()


def test_non_finite_pose_is_refused_by_fixed_formats_and_counted_by_the_sender():
    bad = _pose(position=(0.0, 0.0, float("nan")))
    with pytest.raises(TelegramEncodeError):
        encode_tss1(bad)
    with pytest.raises(TelegramEncodeError):
        encode_psxn23(bad)
    listener = _udp_listener()
    try:
        port = listener.getsockname()[1]
        config = TelegramConfig(
            targets=(TelegramTarget(kind="tss1", port=port), TelegramTarget(kind="json", port=port))
        )
        with TelegramSender(config) as sender:
            assert sender.send(bad) == 1  # only the JSON, with z = null
        assert json.loads(listener.recv(4096))["z"] is None
        assert sender.stats.encode_errors == 1
    finally:
        listener.close()


def test_telegrams_marked_not_valid_while_the_output_gate_is_off():
    for status, letter in (("OK", "F"), ("INITIALISING", "f"), ("DEGRADED", "U"), ("LOST", "u")):
        pose = _pose(status=PoseStatus(status))
        assert parse_tss1(encode_tss1(pose))["status"] == letter
        assert parse_tss1(encode_tss1(pose, valid=False))["status"] == letter.lower()
    pose = _pose()
    assert json.loads(encode_json_state(pose, 1))["output_enabled"] is True
    assert json.loads(encode_json_state(pose, 1, output_enabled=False))["output_enabled"] is False
    assert decode_json_state(encode_json_state(pose, 3, output_enabled=False))[0] == 3

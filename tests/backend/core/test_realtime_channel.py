"""The real-time process on a simulated scenario with a ConsoleSession attached over the real
Unix socket: every output arrives, the status and scene frames come, commands are
acknowledged and the gate rules hold, and a recording made by command replays."""

from __future__ import annotations

import json
import os
import sqlite3
import stat
import threading
import time

import numpy as np
import pytest

from backend.core.scene_frame import POINT_DROPPED, POINT_KEPT, POINT_LANDMARK
from backend.core.session import CommandError, ConsoleSession, SourceSpec
from lru_core.cli import main as lru_main
from lru_core.recording import RecordingReader
from lru_core.telegrams import parse_tss1

from tests.helpers.realtime import UdpSink, console_config, wait_for

STATUS_KEYS = {"status", "sensors", "contamination", "reconnects", "bad_frames", "imu_dropped",
               "output_enabled", "recording", "source", "points", "link", "rt_pid", "restarts"}


@pytest.fixture(scope="module")
def console(tmp_path_factory):
    state_dir = tmp_path_factory.mktemp("console")
    sinks = {"tss1": UdpSink(), "json": UdpSink()}
    session = ConsoleSession(console_config(sinks), source=SourceSpec("simulate",
                                                                     scenario="default"),
                             state_dir=state_dir)
    frames: dict[str, list] = {"output": [], "status": [], "scene": [], "event": []}
    lock = threading.Lock()

    def listener(kind, payload) -> None:
        if kind in frames:
            with lock:
                frames[kind].append((time.monotonic(), payload))

    session.add_listener(listener)
    session.start()
    try:
        assert session.wait_attached(180.0), "the real-time process never came up"
        assert wait_for(lambda: session.status().get("status") == "OK", 60.0), "never OK"
        yield session, sinks, frames, state_dir
    finally:
        session.stop()
        for sink in sinks.values():
            sink.close()


def test_every_output_arrives_in_sequence_as_the_json_telegram_has_it(console) -> None:
    session, sinks, frames, state_dir = console
    assert stat.S_IMODE(os.stat(state_dir / "realtime.sock").st_mode) == 0o600
    t0 = time.monotonic()
    time.sleep(2.0)
    outputs = [p for t, p in list(frames["output"]) if t >= t0]
    assert len(outputs) >= 150  # 100 Hz IMU cadence plus the after-scan poses, over ~2 s
    seqs = [p["seq"] for p in outputs]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))  # none lost on the channel
    assert all(p["type"] == "lru.state" and "t_arrival_monotonic" in p for p in outputs)
    assert all(p["t_arrival_monotonic"] <= p["t_sent_monotonic"] for p in outputs)
    # Which sample each output follows: every scanner's scan-updated poses and the IMU's.
    triggers = {p["trigger"] for p in outputs}
    assert set(session.hello()["scanners"]) < triggers and len(triggers) == 3, triggers
    # The sink's thread may lag on a loaded machine: wait until it has the last one.
    last = seqs[-1]
    wait_for(lambda: any(json.loads(d)["seq"] >= last for d in sinks["json"].since(t0)), 10.0)
    udp = {json.loads(d)["seq"]: json.loads(d) for d in sinks["json"].since(t0 - 1.0)}
    matched = [p for p in outputs if p["seq"] in udp]
    assert len(matched) >= 0.95 * len(outputs)
    assert all(udp[p["seq"]]["x"] == p["x"] and udp[p["seq"]]["t"] == p["t"] for p in matched)
    assert session.latest_state()["seq"] >= seqs[-1]


def test_status_carries_the_contract_fields(console) -> None:
    session, _, frames, _ = console
    status = session.status()
    assert STATUS_KEYS <= set(status)
    realtime = status["priority"]["realtime"]
    assert realtime["requested"] == -10  # console.realtime_nice
    # Granted (root, CAP_SYS_NICE) or refused and then the web process lowered itself.
    assert realtime["applied"] == (realtime["nice"] == -10)
    assert realtime["applied"] or status["priority"]["web"]["requested"] == 5
    # SCHED_FIFO is off by default (console.realtime_fifo_priority): the normal policy.
    rt_pid = session.hello()["rt_pid"]
    policies = {os.sched_getscheduler(int(tid)) for tid in os.listdir(f"/proc/{rt_pid}/task")}
    assert realtime["fifo"] is None and policies == {os.SCHED_OTHER}, (realtime, policies)
    assert status["link"] == "ATTACHED" and status["source"] == "simulate"
    assert status["rt_pid"] == session.hello()["rt_pid"] != os.getpid()
    assert set(status["sensors"]) == {"horizontal", "vertical", "imu"}
    for s in status["sensors"].values():
        assert {"rate_hz", "latency_p50_ms", "latency_p99_ms", "down"} <= set(s)
        assert isinstance(s["down"], bool) and s["rate_hz"] > 0
    assert set(status["points"]) == {"horizontal", "vertical"}
    assert all(p["kept"] > 50 for p in status["points"].values())
    json.dumps(status, allow_nan=False)  # what a REST response will do with it
    recent = [t for t, _ in frames["status"] if t > time.monotonic() - 2.0]
    assert len(recent) >= 5  # ~5 Hz


def test_scene_frames_place_the_points_in_l_with_their_classes(console) -> None:
    session, _, frames, _ = console
    assert wait_for(lambda: session.latest_scene() is not None, 10.0)
    t0 = time.monotonic()
    time.sleep(2.0)
    assert len([1 for t, _ in frames["scene"] if t >= t0]) >= 4  # 10 Hz by default
    scene = session.latest_scene()
    assert set(scene.scanners) == {"horizontal", "vertical"} and scene.state["type"] == "lru.state"
    for s in scene.scanners.values():
        assert s.points_l.dtype == np.float32 and s.points_l.shape == (s.point_class.size, 3)
        assert set(np.unique(s.point_class)) <= {POINT_DROPPED, POINT_KEPT, POINT_LANDMARK}
        assert (s.point_class == POINT_LANDMARK).sum() > 20  # landmark inliers marked
        assert s.lines_l.shape[1:] == (2, 3) and s.arcs_l.shape[1:] == (7,)
        assert np.all(np.isfinite(s.points_l))
        assert s.kept == (s.point_class > 0).sum()
    # The target is 6.5..20 m ahead of the LRU (the default include box), in L.
    kept = np.concatenate([s.points_l[s.point_class > 0] for s in scene.scanners.values()])
    assert 5.0 < np.median(kept[:, 0]) < 21.0
    assert scene.map_lines_l.shape[0] + scene.map_arcs_l.shape[0] > 0
    assert set(scene.boxes) == {"horizontal", "vertical"}


def test_commands_are_acknowledged_and_the_gate_rules_hold(console) -> None:
    session, sinks, frames, _ = console
    with pytest.raises(CommandError, match="unknown command"):
        session.command("no_such_thing")
    with pytest.raises(CommandError, match="replay source"):
        session.command("replay", action="pause")
    with pytest.raises(CommandError, match="enabled"):
        session.command("output", enabled="yes")
    assert wait_for(lambda: session.status()["status"] == "OK", 30.0)
    # Telegrams that arrived before the command was even sent were sent with the gate off
    # (the acknowledgement itself may come late on a loaded machine).
    t_command = time.monotonic()
    assert session.command("output", enabled=True, actor="ctl")["enabled"] is True
    t_on = time.monotonic()
    assert wait_for(lambda: session.status()["output_enabled"] is True, 2.0)
    before = [parse_tss1(d)["status"] for t, d in list(sinks["tss1"].data) if t < t_command]
    assert before and set(before) <= {"f", "u"}  # the gate was off since the start
    # Valid telegrams go out now: an upper-case TSS1 status.
    assert wait_for(lambda: {parse_tss1(d)["status"] for d in sinks["tss1"].since(t_on)}
                    & {"F", "U"}, 5.0)
    # A reference reset drops the gate (an event), and enabling is refused until OK again.
    session.command("reset_reference", actor="op")
    assert session.status()["output_enabled"] is False or wait_for(
        lambda: session.status()["output_enabled"] is False, 1.0)
    with pytest.raises(CommandError, match="OK"):
        session.command("output", enabled=True)
    assert wait_for(lambda: session.status()["status"] == "OK", 60.0), "no new reference"
    gate_events = [e for _, e in frames["event"] if e["kind"] == "gate"]
    assert [e["data"]["enabled"] for e in gate_events][-2:] == [True, False]
    assert gate_events[-1]["data"]["reason"] == "reference reset"
    # Boxes: an exclude box drops points, visible in the status's counts.
    boxes = [{"kind": "include", "frame": "vessel", "x_min_m": 6.5, "x_max_m": 20.0,
              "second_min_m": -15.0, "second_max_m": 15.0},
             {"kind": "exclude", "frame": "vessel", "x_min_m": 6.5, "x_max_m": 20.0,
              "second_min_m": 0.0, "second_max_m": 15.0}]
    result = session.command("boxes", scanner="horizontal", boxes=boxes, actor="op")
    assert [b["kind"] for b in result["boxes"]] == ["include", "exclude"]
    assert wait_for(lambda: session.status()["points"]["horizontal"]["dropped"] > 20, 3.0)
    with pytest.raises(CommandError, match="invalid boxes"):
        session.command("boxes", scanner="horizontal",
                        boxes=[{**boxes[0], "x_min_m": 30.0, "x_max_m": 10.0}])
    with pytest.raises(CommandError, match="not a scanner"):
        session.command("boxes", scanner="nope", boxes=boxes)
    assert any(e["kind"] == "boxes" for _, e in frames["event"])
    session.command("boxes", scanner="horizontal", boxes=boxes[:1])


def test_a_recording_started_and_stopped_by_command_replays(console, tmp_path) -> None:
    session, _, frames, _ = console
    path = tmp_path / "console-rec.sqlite"
    assert session.command("recording_start", path=str(path), name="deck", note="test",
                           actor="op") == {"path": str(path)}
    assert wait_for(lambda: session.status()["recording"] == path.stem, 2.0)
    with pytest.raises(CommandError, match="already recording"):
        session.command("recording_start", path=str(tmp_path / "other.sqlite"))
    session.command("event", kind="note", message="gangway landed", actor="op",
                    data={"deck": "A"})
    time.sleep(2.5)
    stopped = session.command("recording_stop", actor="op", timeout_s=10.0)
    assert stopped["path"] == str(path) and stopped["errors"] == 0
    assert session.status()["recording"] is None or wait_for(
        lambda: session.status()["recording"] is None, 1.0)
    with pytest.raises(CommandError, match="no recording"):
        session.command("recording_stop")
    with RecordingReader(path) as reader:
        assert reader.meta["name"] == "deck" and reader.meta["source"] == "live-simulated"
        assert reader.counts()["imu_samples"] > 150
    assert lru_main(["replay", str(path), "--out", str(tmp_path / "poses.csv")]) == 0
    db = sqlite3.connect(path)
    kinds = [r[0] for r in db.execute("SELECT kind FROM events ORDER BY rowid")]
    db.close()
    assert kinds[0] == "recording" and kinds[-1] == "recording" and "note" in kinds

"""The channel on a real Unix socket: framing with arrays, bad frames refused, a slow reader
loses frames without delaying the sender or the other readers; and the supervisor's back-off
on a real-time process that cannot start."""

from __future__ import annotations

import asyncio
import socket
import struct
import sys
import threading
import time

import numpy as np
import pytest

from backend.core.channel import (
    CLIENT_QUEUE_FRAMES,
    ChannelClient,
    ChannelError,
    ChannelServer,
    decode_payload,
    MAX_FRAME_BYTES,
    encode_frame,
    recv_frame,
    take_frames,
)
from backend.core.supervisor import Supervisor

from tests.helpers.realtime import wait_for


def test_frames_round_trip_with_arrays_and_bad_frames_are_refused() -> None:
    points = np.arange(12, dtype=np.float32).reshape(4, 3)
    frame = encode_frame("scene", {"a": points, "n": [1, {"b": np.uint8(3)}], "s": "x"})
    kind, body = decode_payload(frame[4:])
    assert kind == "scene" and body["n"] == [1, {"b": 3}] and body["s"] == "x"
    assert body["a"].dtype == np.float32 and np.array_equal(body["a"], points)
    assert struct.unpack(">I", frame[:4])[0] == len(frame) - 4
    for bad in (b"\x00\x00\x00\x05{}", b"\x00\x00\x00\x02{}",
                struct.pack(">I", 9) + b'{"kind":1}',
                struct.pack(">I", 40) + b'{"kind":"x","body":{"__array__":0},"arrays":[]}'):
        with pytest.raises(ChannelError):
            decode_payload(bad)


def test_the_scene_the_console_builds_from_a_raw_scene_is_the_direct_one() -> None:
    """The real-time process sends the raw scene (ranges, kept points, landmarks, map) and
    the console places it in L: the same points, classes, detections and map as placing
    them directly, and the pose survives the channel bit for bit."""
    from types import SimpleNamespace as NS

    from backend.core.output_frame import output_body, pose_from_body
    from backend.core.scene_frame import map_geometry_l, raw_scanner_body, scanner_scene, \
        scene_from_raw
    from lru_core.config.preprocess import ScanBox
    from lru_core.icp import KIND_LINE
    from lru_core.telegrams import json_state
    from lru_core.types import Mount, Pose, PoseStatus

    rng = np.random.default_rng(7)
    n = 361
    scan = NS(scanner="horizontal", t=3.25, ranges=rng.uniform(0.0, 40.0, n).astype(np.float32),
              start_angle_rad=-np.pi / 2, step_rad=np.pi / (n - 1))
    kept = rng.normal(10.0, 2.0, (40, 3))
    labels = np.where(np.arange(40) % 3 == 0, -1, 1)
    landmarks = (NS(points_body=np.array([[8.0, 1.0, 0.2], [9.0, -2.0, 0.2]]), radius=0.0),
                 NS(points_body=np.array([[12.0, 3.0, 0.2]]), radius=0.4))
    result = NS(points_levelled_3d=kept, detections=NS(labels=labels), points_kept=40,
                points_dropped=300, landmarks=landmarks)
    pose = Pose(t=3.3, position=np.array([0.1, -0.2, 0.3]), rpy=np.array([0.01, -0.02, 0.3]),
                velocity=np.array([0.5, 0.0, 0.1]), angular_rate=np.array([0.0, 0.01, 0.0]),
                covariance=np.diag(rng.uniform(1e-4, 1e-2, 6)), status=PoseStatus.OK,
                unmeasured=frozenset({5}))
    mount = Mount(position=np.array([1.0, 0.0, 2.0]), rpy=np.array([0.0, 0.05, 0.1]))
    boxes = (ScanBox(), ScanBox(kind="exclude", x_min_m=8.0, x_max_m=9.0))
    kinds = np.array([KIND_LINE, 1 - KIND_LINE])
    geometry = rng.normal(0.0, 3.0, (2, 7))

    raw = output_body(pose, seq=17, valid=False, t_arrival=1.0, t_sent=1.0, trigger="h")
    raw.update(min_range_m=0.5, max_range_m=30.0, scanners={"horizontal": raw_scanner_body(
        scan, result, mount, [b.model_dump(mode="json") for b in boxes], projection="xy",
        map_kinds=kinds, map_geometry=geometry)})
    kind, body = decode_payload(encode_frame("scene", raw)[4:])
    assert kind == "scene"
    back = pose_from_body(body)
    assert back.t == pose.t and back.unmeasured == pose.unmeasured
    assert np.array_equal(back.covariance, pose.covariance) and np.array_equal(back.rpy, pose.rpy)
    body.update(pose=back, state=json_state(back, 17, output_enabled=False))
    frame = scene_from_raw(body)

    direct = scanner_scene(scan, result, pose, mount, boxes, projection="xy", min_range_m=0.5,
                           max_range_m=30.0)
    got = frame.scanners["horizontal"]
    for name in ("points_l", "point_class", "lines_l", "arcs_l"):
        assert np.array_equal(getattr(got, name), getattr(direct, name)), name
    assert (got.kept, got.dropped) == (40, 300) and got.lines_l.shape == (1, 2, 3)
    assert got.arcs_l.shape == (1, 7) and frame.state["output_enabled"] is False
    height = float(direct.points_l[direct.point_class > 0][:, 2].mean())
    lines, arcs = map_geometry_l(kinds, geometry, projection="xy", height_m=height)
    assert np.array_equal(frame.map_lines_l, lines) and np.array_equal(frame.map_arcs_l, arcs)
    assert frame.boxes == {"horizontal": [b.model_dump(mode="json") for b in boxes]}


def test_a_slow_reader_loses_frames_and_delays_no_one(tmp_path) -> None:
    path = tmp_path / "ch.sock"
    commands = []
    server = ChannelServer(path, on_command=lambda reply, body: (commands.append(body),
                                                                 reply("ack", {"id": body["id"]})),
                           hello=lambda: {"protocol": 1})
    got: list = []
    acks = threading.Event()

    def on_frame(kind, body) -> None:
        got.append(kind)
        if kind == "ack":
            acks.set()

    closed = threading.Event()
    fast = ChannelClient(path, on_frame=on_frame, on_close=closed.set)
    slow = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)  # connects, never reads
    slow.connect(str(path))
    assert wait_for(lambda: server.clients == 2, 2.0)
    payload = encode_frame("output", {"pad": "x" * 4000})
    n = 3 * CLIENT_QUEUE_FRAMES  # 6 MB: more than the slow one's socket buffer and queue
    longest = 0.0
    for _ in range(n):
        t0 = time.monotonic()
        server.broadcast(payload)
        longest = max(longest, time.monotonic() - t0)
        time.sleep(0.001)  # ~1 kHz, ten times the output rate: the fast reader keeps up
    assert wait_for(lambda: got.count("output") == n, 10.0), "the fast reader lost frames"
    assert server.dropped() > 0  # the slow one lost its oldest
    assert longest < 1.0  # never waited for the slow reader (it would block forever)
    fast.send("command", {"id": 7, "name": "x"})
    assert acks.wait(2.0) and commands == [{"id": 7, "name": "x"}]
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as hostile:
        hostile.connect(str(path))
        hostile.sendall(struct.pack(">I", 2**31) + b"junk")  # a length out of bounds
        assert wait_for(lambda: server.clients == 2, 2.0)  # dropped, the others stay
    server.close()
    assert closed.wait(2.0)  # the console sees the end at once
    slow.close()
    fast.close()


def test_supervisor_backs_off_a_process_that_cannot_start(tmp_path) -> None:
    argv = [sys.executable, "-c",
            "import sys; print('realtime: cannot start: boom', file=sys.stderr); sys.exit(2)"]
    links = []
    sup = Supervisor(argv, tmp_path, on_frame=lambda *a: None, on_link=links.append,
                     backoff_min_s=0.2, backoff_max_s=0.8)
    sup.start()
    try:
        assert wait_for(lambda: sup.spawns >= 3, 30.0)
    finally:
        sup.stop()
    assert sup.last_exit_code == 2 and sup.restarts == sup.spawns - 1
    assert "boom" in sup.last_log_lines(1)[0]
    assert links == []  # never attached


STAND_IN = """
import fcntl, os, sys, time
from pathlib import Path
from backend.core.channel import ChannelServer
state = Path(sys.argv[1])
lock = open(state / "realtime.lock", "a+")
fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
ChannelServer(state / "realtime.sock", on_command=lambda reply, body: None,
              hello=lambda: {"rt_pid": os.getpid()})
time.sleep(600)
"""


def test_supervisor_counts_a_restart_of_a_process_it_only_re_attached_to(tmp_path) -> None:
    """restarts counts replacements of a process that ended, also of one this supervisor did
    not spawn (a console restarted, re-attached, then the real-time process died)."""
    import os
    import signal
    import subprocess

    from pathlib import Path

    REPO = Path(__file__).resolve().parents[3]
    argv = [sys.executable, "-c", STAND_IN, str(tmp_path)]
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    earlier = subprocess.Popen(argv, cwd=REPO, env=env)  # started by an earlier console
    assert wait_for(lambda: (tmp_path / "realtime.sock").exists(), 30.0)
    hellos: list[int] = []
    sup = Supervisor(argv, tmp_path, on_link=lambda link: None, env=env, cwd=REPO,
                     on_frame=lambda kind, body: hellos.append(body["rt_pid"])
                     if kind == "hello" else None, backoff_min_s=0.1)
    sup.start()
    try:
        assert wait_for(lambda: hellos == [earlier.pid], 30.0), hellos
        assert (sup.spawns, sup.attaches, sup.restarts) == (0, 1, 0)
        earlier.send_signal(signal.SIGKILL)
        earlier.wait(5.0)
        assert wait_for(lambda: len(hellos) == 2, 30.0), "no replacement attached"
        assert hellos[1] == sup.pid != earlier.pid
        assert (sup.spawns, sup.restarts) == (1, 1)
        sup.process.send_signal(signal.SIGKILL)
        assert wait_for(lambda: len(hellos) == 3, 30.0)
        assert (sup.spawns, sup.restarts) == (2, 2)
    finally:
        sup.stop()
        for proc in (earlier, sup.process):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait(5.0)


def test_a_reader_that_falls_behind_gets_whole_frames_in_order(tmp_path) -> None:
    # Frames of odd sizes into a socket nobody reads for a while: only whole frames are
    # dropped, so every frame it reads once it is back decodes and the sequence only rises.
    server = ChannelServer(tmp_path / "ch.sock", on_command=lambda reply, body: None,
                           hello=lambda: {"protocol": 1})
    reader = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    reader.connect(str(tmp_path / "ch.sock"))
    assert wait_for(lambda: server.clients == 1, 2.0)
    n = 2 * CLIENT_QUEUE_FRAMES
    for seq in range(n):
        server.broadcast(encode_frame("output", {"seq": seq, "pad": "y" * (3001 + 7 * seq)}))
    assert server.dropped() > 0
    reader.settimeout(5.0)
    assert recv_frame(reader)[0] == "hello"
    seqs = []
    while not seqs or seqs[-1] != n - 1:
        kind, body = recv_frame(reader)
        assert kind == "output" and len(body["pad"]) == 3001 + 7 * body["seq"]
        seqs.append(body["seq"])
    assert seqs == sorted(set(seqs)) and len(seqs) + server.dropped() == n
    server.close()
    reader.close()


def test_frames_are_taken_whole_from_a_stream_cut_anywhere() -> None:
    frames = [encode_frame("output", {"seq": i, "pad": "z" * (i * 37)}) for i in range(20)]
    stream = b"".join(frames)
    buffer, got = bytearray(), []
    for i in range(0, len(stream), 113):  # chunks that split prefixes, headers and bodies
        buffer += stream[i:i + 113]
        got += [decode_payload(p)[1]["seq"] for p in take_frames(buffer)]
    assert got == list(range(20)) and not buffer
    with pytest.raises(ChannelError, match="out of bounds"):
        take_frames(bytearray(struct.pack(">I", MAX_FRAME_BYTES + 1)))


def test_a_client_on_an_event_loop_reads_there_and_sees_the_end(tmp_path) -> None:
    async def main() -> None:
        loop = asyncio.get_running_loop()
        loop_thread = threading.get_ident()
        server = ChannelServer(tmp_path / "ch.sock", on_command=lambda reply, body: reply(
            "ack", {"id": body["id"]}), hello=lambda: {"protocol": 1})
        frames: list = []
        closed = asyncio.Event()

        def on_frame(kind, body) -> None:
            frames.append((kind, body, threading.get_ident()))

        client = await asyncio.to_thread(
            ChannelClient, tmp_path / "ch.sock", on_frame=on_frame, on_close=closed.set,
            loop=loop)
        while server.clients < 1:
            await asyncio.sleep(0.01)
        for seq in range(200):
            server.broadcast(encode_frame("output", {"seq": seq}))
        client.send("command", {"id": 3})
        while len(frames) < 202:
            await asyncio.sleep(0.01)
        assert [k for k, _, _ in frames][:1] == ["hello"]
        assert [b["seq"] for k, b, _ in frames if k == "output"] == list(range(200))
        assert ("ack", {"id": 3}) in [(k, b) for k, b, _ in frames]
        assert {t for _, _, t in frames} == {loop_thread}
        server.close()  # the real-time process going away
        await asyncio.wait_for(closed.wait(), 2.0)
        client.close()

    asyncio.run(main())

"""WebSocket /stream, bounded load and crash survival, against ``lru console`` as a real
uvicorn subprocess on 127.0.0.1 (its real-time process on the ``default`` simulator, JSON
telegrams to a UDP receiver of the test). Counts, never timings: the figures are in
scripts/bench_console.py."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import socket
import time

import pytest
import websockets
from tests.helpers.console import ConsoleServer, wait_attached, wait_for
from websockets.sync.client import connect

N_CLIENTS = 50


def _frames(ws, seconds: float) -> list[dict]:
    out = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        try:
            out.append(json.loads(ws.recv(timeout=max(0.05, end - time.monotonic()))))
        except TimeoutError:
            break
    return out


def test_stream_sends_state_frames_by_channel_and_rate(server):
    srv, _ = server
    with connect(srv.ws_url) as ws:  # offers permessage-deflate, as browsers do
        frames = _frames(ws, 2.0)
        assert "Sec-WebSocket-Extensions" not in ws.response.headers  # declined: see config
    assert frames and {f["type"] for f in frames} == {"lru.state"}
    seqs = [f["seq"] for f in frames]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
    assert {"x", "roll_deg", "covariance", "output_enabled"} <= set(frames[-1])
    # The latency of the frames sent, and the web path's share of it (from the telegram).
    stats = srv.status()["stream"]
    assert stats["latency_p50_ms"] > 0 and stats["web_latency_p50_ms"] > 0
    assert stats["web_latency_p50_ms"] <= stats["latency_p50_ms"]
    assert stats["web_latency_p99_ms"] <= stats["latency_p99_ms"] + 1e-6

    with connect(srv.ws_url + "?rate_hz=5") as ws:
        slow = _frames(ws, 2.0)
    t = [f["t"] for f in slow]
    assert 2 <= len(slow) < len(frames)
    assert all(b - a >= 0.19 for a, b in zip(t, t[1:])), t  # 5 Hz, 5 ms of slack

    with connect(srv.ws_url + "?channels=status,detections") as ws:
        mixed = _frames(ws, 2.5)
    assert {f["type"] for f in mixed} <= {"lru.status", "lru.detections"}
    assert "lru.status" in {f["type"] for f in mixed}
    status = next(f for f in mixed if f["type"] == "lru.status")
    assert status["link"] == "ATTACHED" and "sensors" in status


@pytest.mark.parametrize("query,word", [("?channels=pose,video", "channels"),
                                        ("?rate_hz=0", "rate_hz"), ("?rate_hz=fast", "rate_hz")])
def test_bad_stream_parameters_close_with_a_reason(server, query, word):
    srv, _ = server
    with connect(srv.ws_url + query) as ws:
        with pytest.raises(websockets.ConnectionClosed) as err:
            ws.recv(timeout=5.0)
    assert err.value.rcvd.code == 1008 and word in err.value.rcvd.reason


def _stalled_socket(url: str) -> socket.socket:
    """A TCP connection whose 4 KiB receive window fills after a frame or two, so the
    server's send to it is soon stuck however large the machine's default buffers are."""
    host, port = url.split("//", 1)[1].split("/", 1)[0].rsplit(":", 1)
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)  # before connect: sets the window
    sock.connect((host, int(port)))
    return sock


def test_a_slow_client_drops_frames_and_does_not_delay_the_others(server):
    srv, _ = server
    # The slow client takes one frame, then stops reading: its window fills and the
    # server's send to it stays pending, so newer frames overwrite its slot.
    slow = connect(srv.ws_url + "?channels=pose,scans", sock=_stalled_socket(srv.ws_url),
                   max_size=None, max_queue=1, close_timeout=0.5)
    try:
        slow.recv(timeout=5.0)
        dropped_before = srv.status()["stream"]["frames_dropped"]
        with connect(srv.ws_url) as fast:
            got = []
            deadline = time.monotonic() + 20.0
            while time.monotonic() < deadline:
                got.append(json.loads(fast.recv(timeout=2.0)))
                if len(got) >= 100 and len(got) % 50 == 0 and \
                        srv.status()["stream"]["frames_dropped"] > dropped_before:
                    break
        assert len(got) >= 100  # the fast one kept receiving all along
        assert srv.status()["stream"]["frames_dropped"] > dropped_before
    finally:
        slow.close()


def test_fifty_clients_hold(server):
    srv, _ = server

    async def one(i: int) -> int:
        """Frames received in 3 s; -1 if the server closed the connection."""
        async with websockets.connect(srv.ws_url + "?rate_hz=20") as ws:
            n = 0
            end = time.monotonic() + 3.0
            while time.monotonic() < end:
                try:
                    await asyncio.wait_for(ws.recv(), timeout=2.0)
                    n += 1
                except asyncio.TimeoutError:
                    break
                except websockets.ConnectionClosed:
                    return -1
            return n

    async def main() -> list[int]:
        return await asyncio.gather(*(one(i) for i in range(N_CLIENTS)))

    counts = asyncio.run(main())
    # all stay connected and keep receiving (how many frames is the benchmark's business)
    assert len(counts) == N_CLIENTS and min(counts) >= 2, counts


def test_the_gangway_client_example_waits_for_ready_and_follows_the_gate(server):
    """scripts/gangway_client.py against the console: ready, then the stream; the gate is
    off (nobody switched it on), so it holds."""
    import subprocess
    import sys

    from tests.helpers.console import REPO

    srv, _ = server
    r = subprocess.run([sys.executable, str(REPO / "scripts" / "gangway_client.py"), "--url",
                        srv.url, "--duration", "2", "--ready-timeout", "90"],
                       capture_output=True, text=True, timeout=150)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "ready" in r.stdout and "HOLD: gate off" in r.stdout
    assert "pose frames in 2.0 s" in r.stdout


def test_a_killed_web_process_leaves_telegrams_going_and_a_new_console_reattaches(server):
    srv, telegrams = server
    before = srv.status()
    rt_pid = before["rt_pid"]
    srv.rt_pids.add(rt_pid)
    srv.kill()  # SIGKILL of the uvicorn process
    t_kill = time.monotonic()
    time.sleep(1.5)
    assert telegrams.count_json_between(t_kill + 0.2, t_kill + 1.5) > 20  # 100 Hz goes on
    os.kill(rt_pid, 0)  # still alive
    srv.start()
    after = wait_attached(srv.status, 120.0)
    assert after["rt_pid"] == rt_pid  # re-attached, no second real-time process


def test_a_killed_realtime_process_is_lost_then_restarted_with_boxes_and_recording_kept(
        server, tmp_path):
    from lru_core.recording import RecordingReader

    srv, _ = server
    import httpx

    status = wait_attached(srv.status, 120.0)
    rt_pid = status["rt_pid"]
    # boxes set on the console must come back into the new real-time process
    box = {"kind": "include", "frame": "vessel", "x_min_m": 6.5, "x_max_m": 19.0,
           "second_min_m": -14.0, "second_max_m": 14.0, "name": "kept across restarts"}
    token = _token(srv)
    h = {"Authorization": f"Bearer {token}"}
    r = httpx.put(f"{srv.url}/api/v1/boxes", json={"scanner": "vertical", "boxes": [box]},
                  headers=h, timeout=5.0)
    assert r.status_code == 200, r.text
    rec = httpx.post(f"{srv.url}/api/v1/recordings", json={"name": "crash"}, headers=h,
                     timeout=5.0).json()
    time.sleep(2.0)
    os.kill(rt_pid, signal.SIGKILL)
    lost = wait_for(lambda: (s := srv.status()).get("link") == "LOST" and s, 5.0, "link LOST",
                    period_s=0.02)
    assert lost["status"] == "LOST" and lost["output_enabled"] is False
    again = wait_for(lambda: (s := srv.status()).get("link") == "ATTACHED"
                     and s.get("rt_pid") not in (None, rt_pid) and s, 90.0, "a restarted RT")
    srv.rt_pids.add(again["rt_pid"])  # a new process: the supervisor restarted it
    wait_for(lambda: [b.get("name") for b in httpx.get(f"{srv.url}/api/v1/boxes", timeout=5.0)
                      .json()["scanners"]["vertical"]] == ["kept across restarts"], 30.0,
             "the stored boxes in the new process")
    # the recording is interrupted, and readable up to its last commit
    item = wait_for(lambda: next((x for x in httpx.get(f"{srv.url}/api/v1/recordings",
                                                       timeout=5.0).json()["recordings"]
                                  if x["id"] == rec["id"] and x["status"] != "recording"),
                                 None), 30.0, "the recording to be closed")
    assert item["status"] == "interrupted"
    data = httpx.get(f"{srv.url}/api/v1/recordings/{rec['id']}/download", timeout=10.0)
    copy = tmp_path / "crash.sqlite"
    copy.write_bytes(data.content)
    with RecordingReader(copy) as reader:
        assert reader.counts()["imu_samples"] > 50


def _token(srv: ConsoleServer) -> str:
    """An operator token made with the CLI, as an operator would."""
    import subprocess

    from tests.helpers.console import LRU

    name = f"op-{time.monotonic_ns()}"
    r = subprocess.run([LRU, "console", "token", "add", name, "--role", "operator",
                        "--config", str(srv.config_path)], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr
    return r.stdout.strip()

"""The stream's per-client slots: every frame for a client that keeps up, the latest only for
one stuck in a send, decimation on the pose clock. (The same against a running console, with
real sockets: test_stream_and_crash.py.)"""

from __future__ import annotations

import asyncio
import json

import numpy as np

from backend.api.stream import BURST, Frame, LatencyWindow, StreamClient, StreamHub


def _hub() -> StreamHub:
    return StreamHub(max_clients=10, status_rate_hz=1.0, status=dict)


def _pose(seq: int, t: float) -> Frame:
    return Frame("pose", {"type": "lru.state", "seq": seq, "t": t})


def test_an_idle_client_gets_every_frame_of_a_burst_in_order():
    async def main():
        sent: list[int] = []

        async def send(text: str) -> None:
            sent.append(json.loads(text)["seq"])

        client = StreamClient(_hub(), frozenset({"pose"}), None, send)
        for k in range(3):  # all three reach the loop before the client's task runs
            client.offer(_pose(k, k * 0.01))
        task = asyncio.create_task(client.run())
        await asyncio.sleep(0.01)
        task.cancel()
        return sent, client.dropped

    assert asyncio.run(main()) == ([0, 1, 2], 0)


def test_a_client_stuck_in_a_send_gets_only_the_latest_frame():
    async def main():
        sent: list = []
        release = asyncio.Event()

        async def send(text: str) -> None:
            frame = json.loads(text)
            sent.append(frame.get("seq", frame["type"]))
            if len(sent) == 1:
                await release.wait()  # a slow reader: its TCP window is full

        client = StreamClient(_hub(), frozenset({"pose", "status"}), None, send)
        task = asyncio.create_task(client.run())
        client.offer(_pose(0, 0.0))
        await asyncio.sleep(0.01)
        for k in range(1, BURST + 5):
            client.offer(_pose(k, k * 0.01))
        client.offer(Frame("status", {"type": "lru.status"}))
        release.set()
        await asyncio.sleep(0.01)
        task.cancel()
        return sent, client.dropped

    sent, dropped = asyncio.run(main())
    # the one in flight, then the status (it goes first), then only the latest pose
    assert sent == [0, "lru.status", BURST + 4]
    assert dropped == BURST + 3


def test_rate_hz_decimates_on_the_pose_clock():
    async def main():
        sent: list[float] = []

        async def send(text: str) -> None:
            sent.append(json.loads(text)["t"])

        client = StreamClient(_hub(), frozenset({"pose"}), 10.0, send)
        task = asyncio.create_task(client.run())
        for k in range(31):
            client.offer(_pose(k, round(k * 0.01, 6)))
            await asyncio.sleep(0)
        await asyncio.sleep(0.01)
        task.cancel()
        return sent

    assert asyncio.run(main()) == [0.0, 0.1, 0.2, 0.3]


def test_channels_a_client_did_not_ask_for_are_not_sent():
    async def main():
        sent: list[str] = []

        async def send(text: str) -> None:
            sent.append(json.loads(text)["type"])

        client = StreamClient(_hub(), frozenset({"status"}), None, send)
        task = asyncio.create_task(client.run())
        client.offer(_pose(0, 0.0))
        client.offer(Frame("status", {"type": "lru.status"}))
        await asyncio.sleep(0.01)
        task.cancel()
        return sent

    assert asyncio.run(main()) == ["lru.status"]


def test_an_output_is_encoded_once_off_the_loop_for_every_client():
    """The channel thread encodes each pose frame once; every client sends that one text."""
    import threading

    async def main():
        hub = _hub()
        hub.start(asyncio.get_running_loop())
        texts: list[list[str]] = [[], [], []]
        clients = []
        for sent in texts:
            async def send(text: str, sent=sent) -> None:
                sent.append(text)

            client = StreamClient(hub, frozenset({"pose"}), None, send)
            hub.add(client)
            clients.append(asyncio.create_task(client.run()))
        encoded_on: list[str] = []
        real_text = Frame.text

        def spying_text(frame):
            if frame._text is None:
                encoded_on.append(threading.current_thread().name)
            return real_text(frame)

        Frame.text = spying_text
        try:
            for seq in range(3):  # the session's channel reader thread
                worker = threading.Thread(target=hub.on_channel, name="channel-client",
                                          args=("output", {"type": "lru.state", "seq": seq,
                                                           "t": seq * 0.01,
                                                           "t_arrival_monotonic": 1.0}))
                worker.start()
                worker.join()
                await asyncio.sleep(0.01)
        finally:
            Frame.text = real_text
        for task in clients:
            task.cancel()
        await hub.stop()
        return texts, encoded_on

    texts, encoded_on = asyncio.run(main())
    assert [json.loads(t)["seq"] for t in texts[0]] == [0, 1, 2]
    for k in range(3):  # the same str object went to every client
        assert texts[0][k] is texts[1][k] is texts[2][k]
    assert encoded_on == ["channel-client"] * 3  # once per frame, not on the loop


def test_the_latency_window_keeps_only_the_newest_values():
    window = LatencyWindow(100)
    assert window.percentiles_ms() == (None, None)
    for _ in range(50):
        window.add(1.0)  # 1 s each: pushed out below
    for k in range(100):
        window.add(k * 1e-3)  # 0 .. 99 ms, the newest 100
    assert np.allclose(window.percentiles_ms(), np.percentile(np.arange(100.0), [50, 99]))
    partial = LatencyWindow(100)
    for ms in (2.0, 4.0):
        partial.add(ms * 1e-3)
    assert np.isclose(partial.percentiles_ms()[0], 3.0)  # the values added, not the zeros


def test_frames_are_compact_json_with_null_for_non_finite_numbers():
    points = np.arange(12, dtype=np.int32).reshape(4, 3)
    payload = {"type": "lru.scans", "x": float("nan"), "y": float("inf"), "z": np.float64(1.5),
               "n": np.int64(7), "points_l_mm": points, "every_other": points[:, ::2],
               "class": np.array([0, 1, 2], np.uint8), "nested": [{"v": float("-inf")}]}
    text = Frame("scans", payload).text()
    assert " " not in text
    assert json.loads(text) == {
        "type": "lru.scans", "x": None, "y": None, "z": 1.5, "n": 7,
        "points_l_mm": points.tolist(), "every_other": points[:, ::2].tolist(),
        "class": [0, 1, 2], "nested": [{"v": None}]}

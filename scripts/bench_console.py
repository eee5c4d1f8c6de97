#!/usr/bin/env python3
"""The console's isolation, streams and crash survival, in one run (issue 8).

Side by side on the ``default`` simulator, JSON telegrams to a UDP receiver in its own
process (kernel receive timestamps, scripts/live_measure.py, shared with
bench_live_latency.py):

1. ``lru run`` alone (run_live in this process, as ``lru run`` does): scan → telegram latency
   p99 and output jitter p99.
2. ``lru console`` (a subprocess; its real-time process beside it) under load: 1 viser client
   (protocol level: a WebSocket reading every scene message, no rendering) when the 3-D
   scene exists, 5 WebSocket ``/stream`` clients and a REST poller at 20 req/s (``/status``
   and ``/pose`` in turn). The same two figures, plus the stream latency: sensor arrival →
   frame sent (the console's own figure in ``/status``) and → frame received by a client.
   1 and 2 run in ``--rounds`` pairs in alternating order (1 2, 2 1, ...); the figure is
   each pair's difference. The console's scan → telegram comes from the scan-updated frames
   (``trigger`` a scanner) one stream client saw in the loaded window, on the real-time
   process's clocks; a load window starts once every client is connected.
3. 50 stream clients at once: frames each got, disconnects, the stream latency.
4. Crash survival: SIGKILL of the web process (the longest telegram gap around it, the time a
   new console needs to re-attach) and of the real-time process (time until ``/status`` says
   LOST, until a new one is attached, the telegram gap).
5. ``--soak-min N``: N minutes with the load of 2 connected: RSS, file descriptors and
   threads of both processes (after the first minute, at the end, peak), telegram sequence
   gaps, stream and viser disconnects.

Scan latency comes from inside each process (the runner's figures in 1, the stream frames'
``t_sent_monotonic − t_arrival_monotonic`` in 2; the real-time process's window of its last
2,000 scans in ``/status`` is printed beside); jitter is computed the same way for both, from
the received telegrams alone (``single_period_jitter``).

Usage: ``.venv/bin/python scripts/bench_console.py [--duration 20] [--rounds 2] [--soak-min 0]``
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing as mp
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from live_measure import (  # noqa: E402
    TelegramReceiver, percentiles, sequence_gaps, single_period_jitter,
)

LRU = str(Path(sys.executable).with_name("lru"))


class _Deadline(Exception):
    """A load client's read loop reached the end of the measured window."""


# --- load generator (a child process, so its work does not share this process's GIL) ----
async def _load(url: str, viser_port: int | None, n_ws: int, poll_hz: float,
                duration_s: float, scanner_names: tuple[str, ...] = ()) -> dict:
    import httpx
    import websockets

    ws_url = url.replace("http://", "ws://") + "/api/v1/stream"
    latencies: list[float] = []
    scan_latencies: list[float] = []
    """Scan arrival -> telegram sent of the scan-updated outputs one client saw (the
    real-time process's own clocks, carried in each frame)."""
    scanners = set(scanner_names)
    counts: list[int] = []
    disconnects = 0
    # The measured window starts once every stream client is connected (or after 60 s): on
    # a loaded machine the handshakes alone can take longer than a phase.
    end = float("inf")
    connected = 0
    all_connected = asyncio.Event()
    go = asyncio.Event()

    connect_failures = 0

    async def stream_client(first: bool) -> None:
        # A client that loses its connection counts a disconnect and connects again, so a
        # soak goes on measuring; a handshake that times out (an overloaded machine) is a
        # connect failure, not a disconnect.
        nonlocal disconnects, connect_failures, connected
        n = 0

        async def read(ws) -> None:
            # One deadline for the whole read loop: a wait_for per message costs the client
            # more than the message does, and a client that falls behind reads stale frames
            # from its socket buffer (counted as stream latency).
            nonlocal n
            try:
                async with asyncio.timeout(max(0.0, end - time.monotonic())):
                    async for msg in ws:
                        now = time.monotonic()
                        frame = json.loads(msg)
                        if frame.get("t_arrival_monotonic") is not None:
                            latencies.append(now - frame["t_arrival_monotonic"])
                            if first and frame.get("trigger") in scanners:
                                scan_latencies.append(frame["t_sent_monotonic"]
                                                      - frame["t_arrival_monotonic"])
                        n += 1
            except TimeoutError:
                raise _Deadline from None

        while time.monotonic() < end:
            try:
                async with websockets.connect(ws_url, max_size=None, open_timeout=30.0) as ws:
                    if not go.is_set():
                        connected += 1
                        if connected >= n_ws:
                            all_connected.set()
                        await go.wait()
                    await read(ws)
                    disconnects += 1  # the server closed the stream before the deadline
            except websockets.ConnectionClosed:

                disconnects += 1
            except _Deadline:
                break
            except (OSError, TimeoutError, websockets.InvalidHandshake):
                connect_failures += 1
                await asyncio.sleep(1.0)
        counts.append(n)

    viser_disconnects = 0

    async def viser_client() -> int:
        import viser

        nonlocal viser_disconnects
        messages = 0
        try:
            async with websockets.connect(f"ws://127.0.0.1:{viser_port}/", max_size=None,
                                          open_timeout=30.0,
                                          subprotocols=[f"viser-v{viser.__version__}"]) as ws:
                await go.wait()
                while time.monotonic() < end:
                    try:
                        await asyncio.wait_for(ws.recv(), timeout=1.0)
                        messages += 1
                    except asyncio.TimeoutError:
                        continue
        except (websockets.ConnectionClosed, websockets.InvalidHandshake, OSError,
                TimeoutError):
            viser_disconnects += 1
        return messages

    async def poller() -> tuple[int, int]:
        ok = bad = 0
        async with httpx.AsyncClient(base_url=url, timeout=2.0) as client:
            await go.wait()
            k = 0
            next_t = time.monotonic()
            while time.monotonic() < end:
                path = "/api/v1/status" if k % 2 == 0 else "/api/v1/pose"
                try:
                    r = await client.get(path)
                    ok += r.status_code == 200
                    bad += r.status_code != 200
                except httpx.HTTPError:
                    bad += 1
                k += 1
                next_t += 1.0 / poll_hz
                await asyncio.sleep(max(0.0, next_t - time.monotonic()))
        return ok, bad

    tasks = [asyncio.create_task(stream_client(i == 0)) for i in range(n_ws)]
    poll = asyncio.create_task(poller()) if poll_hz > 0 else None
    vis = asyncio.create_task(viser_client()) if viser_port else None
    try:
        await asyncio.wait_for(all_connected.wait(), 60.0)
    except TimeoutError:
        pass  # measure with those that made it (connect failures say how many did not)
    t_go = time.monotonic()
    end = t_go + duration_s
    go.set()
    await asyncio.gather(*tasks)
    polled = await poll if poll else (0, 0)
    viser_messages = await vis if vis else None
    return {"latencies": latencies, "counts": counts, "disconnects": disconnects,
            "polled_ok": polled[0], "polled_bad": polled[1], "viser_messages": viser_messages,
            "viser_disconnects": viser_disconnects if viser_port else None,
            "connect_failures": connect_failures, "scan_latencies": scan_latencies,
            "t_go": t_go, "t_end": end}


def _load_child(conn, *args) -> None:
    conn.send(asyncio.run(_load(*args)))


def run_load(url: str, viser_port: int | None, n_ws: int, poll_hz: float,
             duration_s: float, scanner_names: tuple[str, ...] = ()):
    """Start the load in a child process; ``.get()`` waits for its figures."""
    ctx = mp.get_context("spawn")
    parent, child = ctx.Pipe()
    proc = ctx.Process(target=_load_child,
                       args=(child, url, viser_port, n_ws, poll_hz, duration_s,
                             tuple(scanner_names)), daemon=True)
    proc.start()

    class Pending:
        def get(self) -> dict:
            try:
                out = parent.recv()
            except EOFError:
                raise SystemExit("the load generator died (see its traceback above)") from None
            proc.join(5.0)
            return out

    return Pending()


# --- the console subprocess -----------------------------------------------------------------
class Console:
    def __init__(self, config: Path) -> None:
        self.config = config
        self.proc: subprocess.Popen | None = None
        self.url = ""

    def start(self) -> "Console":
        log = open(self.config.with_suffix(".log"), "a")
        self.proc = subprocess.Popen(
            [LRU, "console", "--config", str(self.config), "--simulate", "default",
             "--host", "127.0.0.1", "--port", "0"],
            stdout=subprocess.PIPE, stderr=log, text=True, cwd=ROOT)
        line = self.proc.stdout.readline()
        if not line.startswith("LRU console: "):
            raise SystemExit(f"lru console did not start: {line!r} (see {log.name})")
        self.url = line.split()[2].rstrip("/")
        return self

    def get(self, path: str) -> dict:
        import httpx

        try:
            return httpx.get(self.url + "/api/v1" + path, timeout=2.0).json()
        except (httpx.HTTPError, ValueError):
            return {}

    def wait(self, predicate, timeout_s: float, period_s: float = 0.05) -> dict | None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            status = self.get("/status")
            if status and predicate(status):
                return status
            time.sleep(period_s)
        return None

    def kill(self) -> None:
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(10.0)

    def stop(self) -> None:
        if self.proc and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(30.0)
            except subprocess.TimeoutExpired:
                self.proc.kill()


def _proc_usage(pid: int) -> tuple[float, int, int] | None:
    """(RSS MB, open file descriptors, threads) of a process, from /proc; None if gone."""
    try:
        fields = dict(line.split(":", 1) for line in
                      Path(f"/proc/{pid}/status").read_text().splitlines() if ":" in line)
        fds = len(os.listdir(f"/proc/{pid}/fd"))
        return int(fields["VmRSS"].split()[0]) / 1024.0, fds, int(fields["Threads"])
    except (OSError, KeyError, ValueError):
        return None


class UsageWatch:
    """Samples RSS, file descriptors and threads of some processes every ``period_s`` in a
    thread, so a soak reports growth from its first minute (after warm-up) to its end and
    the peak, not just two end points."""

    def __init__(self, pids: dict[str, int], period_s: float = 30.0) -> None:
        import threading

        self.pids = pids
        self.period_s = period_s
        self.samples: dict[str, list[tuple[float, tuple[float, int, int]]]] = {
            name: [] for name in pids}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> UsageWatch:
        self._sample()
        self._thread.start()
        return self

    def _sample(self) -> None:
        now = time.monotonic()
        for name, pid in self.pids.items():
            usage = _proc_usage(pid)
            if usage is not None:
                self.samples[name].append((now, usage))

    def _run(self) -> None:
        while not self._stop.wait(self.period_s):
            self._sample()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5.0)
        self._sample()

    def report(self, settle_s: float = 60.0) -> list[str]:
        """Per process: RSS, fds and threads at the first sample after ``settle_s``, at the
        end, and the peak."""
        lines = []
        for name, samples in self.samples.items():
            if not samples:
                lines.append(f"{name}: no samples (process gone?)")
                continue
            t0 = samples[0][0]
            settled = next((u for t, u in samples if t - t0 >= settle_s), samples[0][1])
            end = samples[-1][1]
            peak = tuple(max(u[i] for _, u in samples) for i in range(3))
            lines.append(
                f"{name}: RSS {settled[0]:.0f} -> {end[0]:.0f} MB ({end[0] - settled[0]:+.1f}, "
                f"peak {peak[0]:.0f}); fds {settled[1]} -> {end[1]} (peak {peak[1]}); "
                f"threads {settled[2]} -> {end[2]} (peak {peak[2]}); {len(samples)} samples")
        return lines


def _max_gap_ms(received, t0: float, t1: float) -> float | None:
    t = np.array([r[0] for r in received if t0 <= r[0] <= t1])
    return float(np.diff(t).max() * 1e3) if t.size > 1 else None


def _scan_p99(status: dict) -> str:
    parts = [f"{name} {s['latency_p99_ms']:.3f} ms" for name, s in sorted(
        status.get("sensors", {}).items()) if s.get("kind") == "scanner"
        and s.get("latency_p99_ms") is not None]
    return ", ".join(parts) or "n/a"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=20.0, help="s per measured phase")
    p.add_argument("--warmup", type=float, default=5.0, help="s left out at each start")
    p.add_argument("--soak-min", type=float, default=0.0, help="soak minutes (0: none)")
    p.add_argument("--fifo", type=int, default=None, metavar="PRIORITY",
                   help="console.realtime_fifo_priority for the console (default: off)")
    p.add_argument("--rounds", type=int, default=2,
                   help="paired rounds of `lru run` alone and the console (alternating order)")
    p.add_argument("--poll-hz", type=float, default=20.0,
                   help="REST poller rate of the load, req/s (0: no poller; for A/B)")
    p.add_argument("--no-viser", action="store_true",
                   help="no viser client in the load (for A/B)")
    args = p.parse_args()

    from lru_core.config import load_config
    from lru_core.live.app import run_live

    print(f"console benchmark: scenario default, {args.duration:.0f} s per phase, "
          f"first {args.warmup:.0f} s left out; load average {os.getloadavg()[0]:.1f}")

    # 1 and 2, paired: `lru run` alone and the console under load in alternating rounds
    # (A B, then B A, ...), so that a machine whose load drifts shifts both sides alike;
    # the figure is each round's difference. ------------------------------------------------
    work = Path(tempfile.mkdtemp(prefix="lru-bench-console-"))
    receiver = TelegramReceiver()  # the console's telegrams, all rounds
    config = work / "console.toml"
    config.write_text(f"""
[console]
state_dir = "{work / 'state'}"
recordings_dir = "{work / 'recordings'}"
{"" if args.fifo is None else f"realtime_fifo_priority = {args.fifo}"}
[[drivers.telegrams.targets]]
kind = "json"
host = "127.0.0.1"
port = {receiver.port}
""")
    scanners = tuple(load_config().drivers.live.scanners) or ("horizontal", "vertical")

    def alone_phase() -> dict:
        rx = TelegramReceiver()
        t0 = time.monotonic()
        report = run_live(load_config(), simulate="default", duration_s=args.duration,
                          targets=[rx.target], status_stream=None, keep_latencies=True)
        got = rx.stop()
        lat = np.asarray(report.scan_latency_s)
        lat = lat[int(len(lat) * min(1.0, args.warmup / args.duration)):]
        return {"scan": lat, "jitter": single_period_jitter(got, t_from=t0 + args.warmup)}

    def console_phase() -> tuple[Console, dict] | None:
        con = Console(config).start()
        up = con.wait(lambda s: s.get("link") == "ATTACHED" and s.get("status") == "OK", 180.0)
        if up is None:
            print("   the console never reached status OK; stopping", file=sys.stderr)
            con.stop()
            return None
        port = con.get("/scene").get("viser_port")
        time.sleep(args.warmup)
        got = run_load(con.url, None if args.no_viser else port, 5, args.poll_hz,
                       args.duration, scanners).get()
        got.update(t_from=got["t_go"], t_to=got["t_end"], status=con.get("/status"),
                   first=up, viser_port=port,
                   scan=np.asarray(got["scan_latencies"], dtype=float))
        return con, got

    rounds: list[tuple[dict, dict]] = []
    console = None
    for k in range(args.rounds):
        order = ("alone", "console") if k % 2 == 0 else ("console", "alone")
        a = b = None
        for side in order:
            if side == "alone":
                a = alone_phase()
            else:
                out = console_phase()
                if out is None:
                    receiver.stop()
                    return 1
                console, b = out
                if side != order[-1] or k < args.rounds - 1:
                    console.stop()  # no console beside a later `lru run` alone
                    console = None
        rounds.append((a, b))
    if console is None:  # the last round ended alone: a console for what follows
        console = Console(config).start()
        if console.wait(lambda s: s.get("link") == "ATTACHED" and s.get("status") == "OK",
                        180.0) is None:
            print("   the console never reached status OK; stopping", file=sys.stderr)
            console.stop()
            receiver.stop()
            return 1
    first = console.get("/status")
    rt_pid = first["rt_pid"]
    viser_port = console.get("/scene").get("viser_port")
    load = rounds[-1][1]
    status = load["status"]
    print(f"1. lru run alone and 2. lru console with 5 stream clients, REST poller "
          f"{args.poll_hz:g} req/s, "
          + (f"1 viser client ({load['viser_messages']} scene messages)"
             if viser_port and not args.no_viser else "no viser client")
          + f"; {args.rounds} rounds, alternating order")
    for k, (a, b) in enumerate(rounds):
        print(f"   round {k + 1} alone  : scan -> telegram {percentiles(a['scan'])}")
        print(f"   round {k + 1} console: scan -> telegram {percentiles(b['scan'])} "
              f"(scan-updated frames one stream client saw)")
    print(f"   last round, real-time process's own window: {_scan_p99(status)}")
    print(f"   priority: {status.get('priority')}")
    stream = status.get("stream", {})
    print(f"   stream, arrival -> sent    : p50 {stream.get('latency_p50_ms') or float('nan'):.3f}"
          f" ms  p99 {stream.get('latency_p99_ms') or float('nan'):.3f} ms (console, recent)")
    print(f"   stream, telegram -> sent   : p50 {stream.get('web_latency_p50_ms') or float('nan'):.3f}"
          f" ms  p99 {stream.get('web_latency_p99_ms') or float('nan'):.3f} ms (the web path's"
          " share)")
    print(f"   stream, arrival -> received: {percentiles(load['latencies'])}")
    print(f"   stream frames per client   : {sorted(load['counts'])}, disconnects "
          f"{load['disconnects']} (connect failures {load['connect_failures']}), dropped by "
          f"slow slots {stream.get('frames_dropped')}")
    print(f"   REST: {load['polled_ok']} ok, {load['polled_bad']} failed")

    # 3. fifty clients -----------------------------------------------------------------------
    many = run_load(console.url, None, 50, 0.0, min(args.duration, 10.0)).get()
    stream = console.get("/status").get("stream", {})
    print(f"3. 50 stream clients for {min(args.duration, 10.0):.0f} s: frames min "
          f"{min(many['counts'])} median {int(np.median(many['counts']))}, disconnects "
          f"{many['disconnects']}; arrival -> received {percentiles(many['latencies'])}; "
          f"console p99 arrival -> sent {stream.get('latency_p99_ms')}")

    # 4. crash survival -----------------------------------------------------------------------
    t_kill = time.monotonic()
    console.kill()
    time.sleep(2.0)
    t_restart = time.monotonic()
    console.start()
    back = console.wait(lambda s: s.get("link") == "ATTACHED", 60.0, 0.01)
    t_back = time.monotonic()
    print(f"4. SIGKILL of the web process: real-time pid {rt_pid} "
          f"{'kept' if back and back.get('rt_pid') == rt_pid else 'NOT kept'}; new console "
          f"attached {t_back - t_restart:.2f} s after its start")
    os.kill(rt_pid, signal.SIGKILL)
    t_rt_kill = time.monotonic()
    lost = console.wait(lambda s: s.get("link") == "LOST", 10.0, 0.005)
    t_lost = time.monotonic()
    again = console.wait(lambda s: s.get("link") == "ATTACHED" and s.get("rt_pid") != rt_pid,
                         180.0, 0.05)
    t_again = time.monotonic()
    print(f"   SIGKILL of the real-time process: /status LOST after "
          f"{(t_lost - t_rt_kill) * 1e3:.0f} ms" + ("" if lost else " (never seen)")
          + f"; a new one attached after {t_again - t_rt_kill:.1f} s"
          + ("" if again else " (never)"))

    # 5. soak ---------------------------------------------------------------------------------
    if args.soak_min > 0 and again:
        console.wait(lambda s: s.get("status") == "OK", 120.0)
        web_pid, rt_now = console.proc.pid, again["rt_pid"]
        watch = UsageWatch({"web": web_pid, "real-time": rt_now}).start()
        t_soak = time.monotonic()
        soak = run_load(console.url, viser_port, 5, 20.0, args.soak_min * 60.0).get()
        watch.stop()
        after = console.get("/status")
        got = receiver.stop()
        soaked = [r for r in got if r[0] >= t_soak]
        print(f"5. soak {args.soak_min:g} min, 5 stream clients, REST poller 20 req/s"
              + (", 1 viser client" if viser_port else "") + ":")
        for line in watch.report():
            print(f"   {line}")
        print(f"   telegrams {len(soaked)}, sequence gaps {sequence_gaps(soaked)}, longest "
              f"gap {_max_gap_ms(got, t_soak, time.monotonic()) or float('nan'):.1f} ms")
        print(f"   stream: frames per client {sorted(soak['counts'])}, disconnects "
              f"{soak['disconnects']} (connect failures {soak['connect_failures']}), viser "
              f"disconnects {soak.get('viser_disconnects')}; "
              f"REST {soak['polled_ok']} ok, {soak['polled_bad']} failed")
        print(f"   real-time pid {after.get('rt_pid')} (soak started with {rt_now}), link "
              f"{after.get('link')}, restarts {after.get('restarts')}, outputs dropped "
              f"{after.get('outputs_dropped')}, channel dropped {after.get('channel_dropped')}")
    else:
        got = receiver.stop()

    def p99(values) -> float:
        values = np.asarray(values, dtype=float)
        return float(np.percentile(values, 99) * 1e3) if values.size else float("nan")

    for b in (r[1] for r in rounds):
        b["jitter"] = single_period_jitter(
            [r for r in got if b["t_from"] <= r[0] <= b["t_to"]], t_from=b["t_from"])
    print("paired rounds (p99, ms)     lru run alone   console+load   difference")
    diffs: dict[str, list[float]] = {"scan": [], "jitter": []}
    for k, (a, b) in enumerate(rounds):
        for key, label in (("scan", "scan -> telegram"), ("jitter", "output jitter")):
            pa, pb = p99(a[key]), p99(b[key])
            diffs[key].append(pb - pa)
            print(f"  {k + 1}: {label:22s} {pa:13.3f}  {pb:13.3f}  {pb - pa:+10.3f}")
    for key, label in (("scan", "scan -> telegram"), ("jitter", "output jitter")):
        d = np.asarray(diffs[key])
        print(f"  difference, {label}: median {np.median(d):+.3f} ms, worst {d.max():+.3f} ms "
              f"over {d.size} rounds (target +0.5 ms)")
    print(f"   telegram gap around the web kill: "
          f"{_max_gap_ms(got, t_kill - 1.0, t_kill + 2.0) or float('nan'):.1f} ms; "
          f"around the real-time kill: "
          f"{_max_gap_ms(got, t_rt_kill - 1.0, t_again) or float('nan'):.0f} ms")
    console.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Latency and output jitter of the live path (``lru run --simulate``), both scanners streaming.

Runs the emulated system for ``--duration`` seconds (emulators and simulator in a child
process, as real sensors are outside the LRU) with a JSON telegram target whose receiver runs
in another child process, then prints:

(a) latency from a scan telegram's arrival (socket receive time, monotonic) to the updated
    pose leaving as a telegram (after its ``sendto``) — p50 / p99 / max; target p99 ≤ 5 ms;
(b) output jitter at 100 Hz: deviation of the intervals between IMU-cadence telegrams, as
    received at the UDP receiver (kernel receive timestamps), from 10 ms — p50 / p99 / max;
    target p99 ≤ 2 ms. Telegrams sent right after a scan update are told apart by their JSON
    ``seq`` (the runner reports the kind of every send, in send order) and left out.

For reference it also prints the jitter of the IMU datagrams arriving at the LRU (the input
cadence) and the IMU-sample → telegram delay (the output stage's de-jitter delay included).

Usage: ``.venv/bin/python scripts/bench_live_latency.py [--duration 25] [--scenario default]``
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from live_measure import TelegramReceiver, percentiles as _percentiles, single_period_jitter  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=25.0, help="seconds of live run")
    parser.add_argument("--scenario", default="default", help="scenario to emulate")
    parser.add_argument("--warmup", type=float, default=3.0,
                        help="seconds at the start left out of the figures (start-up, "
                        "filter convergence)")
    parser.add_argument("--in-process", action="store_true",
                        help="run the emulators in the LRU's process (shows GIL contention)")
    parser.add_argument("--status", action="store_true", help="show the status line")
    parser.add_argument("--config", help="TOML overriding the defaults (e.g. drivers.live.*)")
    args = parser.parse_args()

    from lru_core.config import load_config
    from lru_core.live.app import run_live
    from lru_core.types import ImuSample

    receiver = TelegramReceiver()

    imu_events: list[tuple[float, float]] = []  # (datagram arrival, telegram sent), s
    sent_kinds: list[bool] = []  # per sent pose in send order (= JSON seq order): IMU cadence?

    stages = []

    def on_ready(runner, _emulators) -> None:
        stages.append(runner.output)
        def on_output(arrival, pose) -> None:
            cadence = isinstance(arrival.sample, ImuSample)
            sent_kinds.append(cadence)
            if cadence:
                imu_events.append((arrival.arrival_t, time.monotonic()))

        runner.on_output = on_output

    t_start = time.monotonic()
    report = run_live(
        load_config(args.config),
        simulate=args.scenario,
        duration_s=args.duration,
        targets=[receiver.target],
        in_process=args.in_process,
        status_stream=sys.stderr if args.status else None,
        keep_latencies=True,
        on_ready=on_ready,
    )
    received = receiver.stop()

    # (a) scan latency, after the warm-up
    lat = np.asarray(report.scan_latency_s)
    n_warm = int(len(lat) * min(1.0, args.warmup / max(args.duration, 1e-9)))
    lat = lat[n_warm:]

    # (b) jitter of IMU-cadence telegrams at the receiver
    arrivals, pose_t = [], []
    seq0 = None
    for t_rx, data in received:
        try:
            obj = json.loads(data)
        except ValueError:
            continue
        seq0 = obj["seq"] if seq0 is None else seq0
        k = obj["seq"] - seq0
        if not (0 <= k < len(sent_kinds)) or not sent_kinds[k]:
            continue  # a telegram sent right after a scan update, not the IMU cadence
        if t_rx - t_start < args.warmup:
            continue
        arrivals.append(t_rx)
        pose_t.append(obj["t"])
    arrivals_a = np.asarray(arrivals)
    intervals = np.diff(arrivals_a)
    jitter = np.abs(intervals - 0.010)
    if os.environ.get("LRU_BENCH_DUMP"):
        np.save(os.environ["LRU_BENCH_DUMP"], np.column_stack([arrivals_a[1:], intervals]))
    # Sample gaps the IMU itself had (two periods) are not output jitter.
    nominal = np.round(np.diff(np.asarray(pose_t)) / 0.010)
    jitter_one = np.abs(intervals[nominal == 1] - 0.010) if intervals.size else intervals
    # Every telegram, by pose time only (what bench_console.py compares with the console).
    jitter_all = single_period_jitter(received, t_from=t_start + args.warmup)

    ev = np.asarray(imu_events)
    ev = ev[ev[:, 0] - t_start >= args.warmup] if ev.size else ev.reshape(0, 2)
    input_jitter = np.abs(np.diff(ev[:, 0]) - 0.010) if len(ev) > 1 else np.zeros(0)
    imu_delay = ev[:, 1] - ev[:, 0] if len(ev) else np.zeros(0)

    print(f"live latency benchmark: scenario {args.scenario}, {report.duration_s:.1f} s, "
          f"emulators {'in-process' if args.in_process else 'in a child process'}, "
          f"first {args.warmup:.0f} s left out")
    print(f"  scans processed: {report.scans}, IMU samples {report.imu_samples}, "
          f"poses sent {report.outputs_sent}, status {report.status_counts}")
    print(f"  (a) scan arrival -> pose telegram sent : {_percentiles(lat)}   target p99 <= 5 ms")
    print(f"  (b) 100 Hz output jitter |dt-10ms|    : {_percentiles(jitter)}   target p99 <= 2 ms")
    print(f"      same, single-period intervals     : {_percentiles(jitter_one)}")
    print(f"      all telegrams, single-period      : {_percentiles(jitter_all)}")
    print(f"      input: IMU datagram arrival jitter: {_percentiles(input_jitter)}")
    print(f"      IMU arrival -> telegram sent      : {_percentiles(imu_delay)}")
    if stages:
        st = stages[0]
        print(f"      output stage: {st.sent} sent, {st.late} past their slot, "
              f"{st.superseded} superseded by a laser update, period {st.period_s * 1e3:.3f} ms")
    if report.step_errors or report.hub_discarded:
        print(f"  step errors {report.step_errors}, samples discarded {report.hub_discarded}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

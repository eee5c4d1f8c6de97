#!/usr/bin/env python3
"""What a gangway control does with the LRU console, in 100 lines: an example client.

1. Wait until ``GET /api/v1/ready`` says 200 (sensors up, status OK), printing the reasons
   while it is 503.
2. Optionally ask for the output gate (``POST /api/v1/output {"enabled": true}``; needs a
   token with the ``control`` role).
3. Read ``WS /api/v1/stream?channels=pose,status`` and react to the gate: motion is used for
   compensation only while a frame says ``output_enabled: true`` and its status is OK; when
   the gate drops, or no frame arrives for ``--stale-ms``, the client holds (a real gangway
   would freeze its compensation and alarm).

Usage::

    .venv/bin/python scripts/gangway_client.py --url http://127.0.0.1:8000 \\
        [--token lru_...] [--enable-gate] [--duration 10]

The token can also come from ``LRU_TOKEN``. Exit code 0 when the stream ran for the whole
duration, 1 when the console never became ready, 2 when the stream broke.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import urllib.error
import urllib.request


def _request(url: str, token: str | None, method: str = "GET", body: dict | None = None):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(url, data=data, method=method)
    if token:
        req.add_header("Authorization", f"Bearer {token}")
    if data is not None:
        req.add_header("Content-Type", "application/json")
    try:
        with urllib.request.urlopen(req, timeout=2.0) as resp:
            return resp.status, json.loads(resp.read() or b"null")
    except urllib.error.HTTPError as err:
        return err.code, json.loads(err.read() or b"null")


def wait_ready(base: str, token: str | None, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    last = None
    while time.monotonic() < deadline:
        try:
            code, body = _request(f"{base}/api/v1/ready", token)
        except OSError as err:
            code, body = 0, {"reasons": [f"no connection: {err}"]}
        if code == 200:
            print("ready", flush=True)
            return True
        reasons = "; ".join(body.get("reasons", [])) if isinstance(body, dict) else body
        if reasons != last:
            print(f"not ready ({code}): {reasons}", flush=True)
            last = reasons
        time.sleep(0.2)
    return False


def follow_stream(base: str, token: str | None, duration_s: float, stale_s: float) -> int:
    from websockets.sync.client import connect

    uri = base.replace("http", "ws", 1) + "/api/v1/stream?channels=pose,status"
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    usable = None
    frames = held = 0
    end = time.monotonic() + duration_s
    with connect(uri, additional_headers=headers, open_timeout=5.0) as ws:
        while time.monotonic() < end:
            try:
                msg = json.loads(ws.recv(timeout=stale_s))
            except TimeoutError:
                msg = None
            if msg is not None and msg.get("type") != "lru.state":
                continue  # status frames: shown by an HMI, not needed to compensate
            ok = bool(msg) and msg.get("output_enabled") is True and msg.get("status") == "OK"
            if ok != usable:
                why = ("no frame for %.0f ms" % (stale_s * 1e3) if msg is None else
                       f"gate {'on' if msg.get('output_enabled') else 'off'}, "
                       f"status {msg.get('status')}")
                print(f"{'COMPENSATE' if ok else 'HOLD'}: {why}", flush=True)
                usable = ok
            frames += msg is not None
            held += not ok
    print(f"{frames} pose frames in {duration_s:.1f} s, {held} of them not usable", flush=True)
    return 0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--url", default="http://127.0.0.1:8000", help="console base URL")
    p.add_argument("--token", default=os.environ.get("LRU_TOKEN"), help="API token")
    p.add_argument("--enable-gate", action="store_true", help="ask for the output gate")
    p.add_argument("--duration", type=float, default=10.0, help="seconds to follow, s")
    p.add_argument("--ready-timeout", type=float, default=60.0, help="s to wait for /ready")
    p.add_argument("--stale-ms", type=float, default=200.0, help="hold after this silence")
    args = p.parse_args()
    base = args.url.rstrip("/")
    if not wait_ready(base, args.token, args.ready_timeout):
        print("the console did not become ready", file=sys.stderr)
        return 1
    if args.enable_gate:
        code, body = _request(f"{base}/api/v1/output", args.token, "POST", {"enabled": True})
        print(f"gate request: {code} {body}", flush=True)
    try:
        return follow_stream(base, args.token, args.duration, args.stale_ms / 1e3)
    except Exception as err:  # the stream broke: a real client reconnects with back-off
        print(f"stream broke: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

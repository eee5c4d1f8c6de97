"""The output gate and the runtime commands on a running live session, over real UDP sockets.

The rules (CONTRACT §3, issue 8): off at start; switching on is refused unless the status is
OK; it goes off by itself when the status has been out of OK for ``drop_after_s`` and on a
reference reset; every change is an event. While off the telegrams still go out, marked not
valid: TSS1 lower-case status, JSON ``output_enabled: false``; ``$PSXN,23`` unchanged.
"""

from __future__ import annotations

import json
import sqlite3
import threading
import time

import pytest

from lru_core.config import config_from_dict
from lru_core.live.control import CommandRefused
from lru_core.live.gate import GateRefused, OutputGate
from lru_core.live.session import LiveSession
from lru_core.recording import RecordingReader
from lru_core.telegrams import parse_tss1
from tests.helpers.udp import UdpSink


def test_gate_rules_with_a_driven_clock() -> None:
    changes = []
    gate = OutputGate(drop_after_s=2.0, on_change=lambda *c: changes.append(c), clock=lambda: 0)
    assert not gate.enabled
    with pytest.raises(GateRefused, match="not known yet"):
        gate.request(True)
    gate.observe("INITIALISING", 0.0)
    with pytest.raises(GateRefused, match="INITIALISING"):
        gate.request(True)
    gate.observe("OK", 1.0)
    assert gate.request(True, actor="ctl") and gate.enabled
    assert not gate.request(True)  # already on: no change, no event
    gate.observe("DEGRADED", 10.0)
    gate.observe("DEGRADED", 11.9)
    assert gate.enabled  # out of OK for 1.9 s < 2 s
    gate.observe("OK", 11.95)  # back in time: the count starts again
    gate.observe("DEGRADED", 12.0)
    gate.observe("DEGRADED", 13.9)
    assert gate.enabled
    gate.observe("LOST", 14.0)
    assert not gate.enabled
    gate.observe("OK", 15.0)
    gate.request(True)
    assert gate.force_off("reference reset") and not gate.enabled
    assert not gate.force_off("again")
    assert [(c[0], c[2]) for c in changes] == [
        (True, "ctl"), (False, "system"), (True, None), (False, "system")]
    assert "LOST for 2.0 s" in changes[1][1] and changes[3][1] == "reference reset"
    assert OutputGate.from_config(config_from_dict({}).console.output).enabled is False


# -- on a running session ----------------------------------------------------------------------

SCANNERS = ("horizontal", "vertical")


def _wait(predicate, timeout: float = 60.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.02)
    return False


def _enable(control, marks: dict) -> bool:
    try:
        marks["enable_result"] = control.set_output(True, actor="ctl")
    except CommandRefused:
        return False
    return True


@pytest.fixture(scope="module")
def gated(tmp_path_factory):
    sinks = {kind: UdpSink() for kind in ("tss1", "psxn", "json")}
    fast = {"reconnect_backoff_min_s": 0.05, "reconnect_backoff_max_s": 0.2,
            "connect_timeout_s": 0.5, "contamination_poll_s": 0.0}
    cfg = config_from_dict({
        "drivers": {
            "live": {"status_period_s": 0.0},
            "sick": {"scanners": {n: fast for n in SCANNERS}},
            "telegrams": {"targets": [{"kind": k, "port": s.port} for k, s in sinks.items()]},
        },
        "console": {"output": {"drop_after_s": 0.3}},
    })
    gate = OutputGate.from_config(cfg.console.output)
    events = []
    marks: dict = {}
    errors: list = []
    path = tmp_path_factory.mktemp("gate") / "commands.sqlite"
    session = LiveSession(cfg, simulate="default", duration_s=90.0, in_process=True, seed=3,
                          gate=gate)
    with session:
        session.events.add_listener(events.append)
        control = session.control
        runner = session.runner

        def script() -> None:
            try:
                try:
                    control.set_output(True, actor="ctl")
                except CommandRefused as err:
                    marks["refused_early"] = str(err)
                marks["t_start"] = time.monotonic()
                assert _wait(lambda: runner.live_status() == "OK"), "never OK"
                time.sleep(0.5)
                marks["off_window"] = (marks["t_start"], time.monotonic())
                control.start_recording(path, name="gate test", note="n", actor="op")
                # The status may leave OK for a moment on a loaded machine (a late scan):
                # the request is refused then, as it should be, and asked again.
                assert _wait(lambda: _enable(control, marks)), "never enabled"
                t_on = time.monotonic()
                control.add_event("note", "gangway connected", actor="op", data={"id": 7})
                time.sleep(0.6)
                marks["on_window"] = (t_on + 0.05, time.monotonic())
                # A scanner goes away: DEGRADED, and 0.3 s later the gate drops by itself.
                session.emulators.unplug("vertical", 1.5)
                marks["unplug"] = time.monotonic()
                assert _wait(lambda: not gate.enabled, 5.0), "gate did not drop"
                marks["dropped"] = time.monotonic()
                try:
                    control.set_output(True, actor="ctl")
                except CommandRefused as err:
                    marks["refused_degraded"] = str(err)
                assert _wait(lambda: runner.live_status() == "OK"), "no recovery"
                assert _wait(lambda: _enable(control, {})), "never enabled after recovery"
                marks["reset"] = control.reset_reference(actor="op")
                marks["after_reset_status"] = runner.live_status()
                marks["after_reset_enabled"] = gate.enabled
                marks["stop"] = control.stop_recording(actor="op")
            except BaseException as err:  # reported by the test, never lost in a thread
                errors.append(err)
            finally:
                runner.stop()

        threading.Thread(target=script, daemon=True).start()
        report = session.run(90.0)  # the script stops it sooner
    for sink in sinks.values():
        sink.close()
    if errors:
        raise errors[0]
    return report, sinks, events, marks, path


def test_enabling_is_refused_until_the_status_is_ok(gated) -> None:
    _, _, _, marks, _ = gated
    assert "refused_early" in marks and "OK" in marks["refused_early"]
    assert marks["enable_result"] == {"enabled": True, "changed": True}
    assert "DEGRADED" in marks["refused_degraded"]


def test_telegrams_are_marked_not_valid_while_the_gate_is_off(gated) -> None:
    _, sinks, _, marks, _ = gated
    t0, t1 = marks["off_window"]
    off_tss1 = sinks["tss1"].between(t0, t1)
    off_json = [json.loads(d) for d in sinks["json"].between(t0, t1)]
    assert len(off_tss1) > 50 and len(off_json) > 50  # they still go out
    assert {parse_tss1(d)["status"] for d in off_tss1} <= {"f", "u"}
    assert not any(s["output_enabled"] for s in off_json)
    assert "OK" in {s["status"] for s in off_json}  # OK, but not valid: the gate is off
    t0, t1 = marks["on_window"]
    on_tss1 = sinks["tss1"].between(t0, t1)
    on_json = [json.loads(d) for d in sinks["json"].between(t0, t1)]
    assert on_tss1 and on_json
    # Valid: upper case (a loaded machine may make a sensor look stale: U is valid, too).
    assert {parse_tss1(d)["status"] for d in on_tss1} <= {"F", "U"}
    assert all(s["output_enabled"] for s in on_json)
    # $PSXN,23 has no validity field: the same sentences whatever the gate.
    assert all(d.startswith(b"$PSXN,23,") for _, d in sinks["psxn"].data)


def test_gate_drops_after_drop_after_s_out_of_ok_and_on_a_reference_reset(gated) -> None:
    _, sinks, events, marks, _ = gated
    assert marks["dropped"] > marks["unplug"]
    gate_events = [e for e in events if e.kind == "gate"]
    assert [e.data["enabled"] for e in gate_events] == [True, False, True, False]
    # Dropped by the rule, not by hand: out of OK for at least drop_after_s (0.3 s).
    reason = gate_events[1].data["reason"]
    assert gate_events[1].actor == "system" and "limit 0.3 s" in reason
    assert float(reason.split(" for ")[1].split(" s")[0]) >= 0.3
    assert gate_events[3].data["reason"] == "reference reset"
    assert marks["after_reset_enabled"] is False
    assert marks["after_reset_status"] == "INITIALISING"  # a fresh pipeline levels again
    json_after = [json.loads(d) for t, d in sinks["json"].data if t > marks["dropped"] + 0.05]
    assert json_after and not json_after[0]["output_enabled"]


def test_recording_started_and_stopped_by_command_holds_the_events(gated) -> None:
    report, _, events, marks, path = gated
    assert marks["stop"]["path"] == str(path) and marks["stop"]["errors"] == 0
    with RecordingReader(path) as reader:
        assert reader.meta["name"] == "gate test" and reader.meta["note"] == "n"
        counts = reader.counts()
        assert counts["laser_scans"] > 50 and counts["imu_samples"] > 200
        samples = sum(1 for _ in reader.iter_samples())
        assert samples == counts["laser_scans"] + counts["imu_samples"]
        db = sqlite3.connect(path)
        rows = db.execute("SELECT kind, actor, message, data FROM events ORDER BY rowid").fetchall()
        db.close()
    kinds = [r[0] for r in rows]
    assert kinds[0] == "recording" and kinds[-1] == "recording"
    assert ("note", "op", "gangway connected", '{"id":7}') in rows
    assert kinds.count("gate") == 4 and "reference" in kinds
    assert [e.kind for e in events].count("recording") == 2
    assert report.step_errors == 0

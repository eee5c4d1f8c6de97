"""CPU priority: a real-time process that could not raise its own priority makes the web
process lower its own threads instead, sparing the thread real-time processes are spawned
from (their niceness is inherited). Run in a child process: niceness, once raised, cannot
always be lowered again."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]

CHILD = textwrap.dedent("""
    import json, os, sys, threading, time
    from backend.core.session import ConsoleSession, SourceSpec
    from lru_core.config import load_config

    def nice(tid):
        return os.getpriority(os.PRIO_PROCESS, tid)

    session = ConsoleSession(load_config(), source=SourceSpec("simulate", scenario="default"),
                             state_dir=sys.argv[1])
    worker = threading.Thread(target=time.sleep, args=(3.0,), daemon=True)
    worker.start()
    main = threading.get_native_id()
    seen = {}

    def channel_thread(hello, key):  # hellos come on the channel thread
        session._on_frame("hello", hello)
        seen[key] = nice(threading.get_native_id())
        if key == "refused":  # scenes next: the scene thread starts from this spared one
            session._on_frame("scene", {"not": "a scene"})
            time.sleep(0.5)
            seen["scene"] = nice(session._scene_thread.native_id)

    granted = {"requested": -10, "applied": True, "nice": -10, "detail": "granted"}
    refused = {"requested": -10, "applied": False, "nice": 0, "detail": "refused"}
    for hello, key in (({"priority": granted}, "granted"), ({"priority": refused}, "refused"),
                       ({"priority": refused}, "again")):
        t = threading.Thread(target=channel_thread, args=(hello, key))
        t.start()
        t.join()
        seen[key + "_main"] = nice(main)
        seen[key + "_worker"] = nice(worker.native_id)
    seen["web"] = session.status()["priority"]["web"]
    print(json.dumps(seen))
""")


@pytest.mark.skipif(sys.platform != "linux", reason="per-thread niceness is Linux's")
def test_the_web_process_lowers_itself_only_when_the_realtime_priority_was_refused(
        tmp_path) -> None:
    out = subprocess.run([sys.executable, "-c", CHILD, str(tmp_path)], cwd=REPO,
                         capture_output=True, text=True, timeout=120, check=True)
    seen = json.loads(out.stdout.strip().splitlines()[-1])
    base = seen["granted"]
    assert seen["granted_main"] == seen["granted_worker"] == base  # granted: nothing to do
    fallback = 5  # console.web_nice_fallback
    assert seen["refused_main"] == seen["refused_worker"] == fallback
    assert seen["refused"] == base  # the channel thread is spared
    # Once only: the second refusal changes nothing (2 threads: the main one and the worker).
    assert seen["again_main"] == fallback
    assert seen["scene"] == fallback  # web work, though started from the spared thread
    assert seen["web"] == {"requested": 5, "applied": True, "nice": 5,
                           "detail": "niceness 5 on 2 threads", "fifo": None}


LOOP_CHILD = textwrap.dedent("""
    import asyncio, json, os, sys, threading
    from backend.core.session import ConsoleSession, SourceSpec
    from lru_core.config import load_config

    session = ConsoleSession(load_config(), source=SourceSpec("simulate", scenario="default"),
                             state_dir=sys.argv[1], loop=asyncio.new_event_loop())
    refused = {"requested": -10, "applied": False, "nice": 0, "detail": "refused"}
    seen = {}

    def reader():  # stands in for the event loop's thread, which reads the channel
        session._on_frame("hello", {"priority": refused})
        seen["reader"] = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())

    t = threading.Thread(target=reader)
    t.start()
    t.join()
    seen["main"] = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())
    print(json.dumps(seen))
""")


@pytest.mark.skipif(sys.platform != "linux", reason="per-thread niceness is Linux's")
def test_an_event_loop_that_reads_the_channel_is_lowered_too(tmp_path) -> None:
    out = subprocess.run([sys.executable, "-c", LOOP_CHILD, str(tmp_path)], cwd=REPO,
                         capture_output=True, text=True, timeout=120, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == {"reader": 5, "main": 5}


FIFO_CHILD = textwrap.dedent("""
    import json, os, threading, time
    from backend.core.priority import PriorityResult, fifo_threads

    early = threading.Thread(target=time.sleep, args=(2.0,), daemon=True)
    early.start()
    result = fifo_threads(10, PriorityResult(-10, True, -10, "niceness -10 on 2 threads"))
    late = threading.Thread(target=time.sleep, args=(1.0,), daemon=True)
    late.start()  # started after: it must inherit the policy
    time.sleep(0.1)
    policies = [os.sched_getscheduler(int(t)) for t in os.listdir("/proc/self/task")]
    print(json.dumps({"result": result.as_dict(), "policies": policies,
                      "fifo": os.SCHED_FIFO, "off": fifo_threads(None, result).as_dict()}))
""")


@pytest.mark.skipif(sys.platform != "linux", reason="SCHED_FIFO is Linux's")
def test_fifo_threads_puts_every_thread_under_sched_fifo_or_says_why_not(tmp_path) -> None:
    out = subprocess.run([sys.executable, "-c", FIFO_CHILD], cwd=REPO, capture_output=True,
                         text=True, timeout=60, check=True)
    seen = json.loads(out.stdout.strip().splitlines()[-1])
    result = seen["result"]
    if result["fifo"] == 10:  # root or CAP_SYS_NICE
        assert set(seen["policies"]) == {seen["fifo"]} and len(seen["policies"]) == 3
        assert result["detail"] == "niceness -10 on 2 threads; SCHED_FIFO 10 on 2 threads"
    else:
        assert "SCHED_FIFO 10 refused" in result["detail"] and seen["fifo"] not in seen["policies"]
    assert seen["off"] == result  # None leaves the policy and the result as they are

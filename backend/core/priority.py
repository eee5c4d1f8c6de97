"""CPU priority of the console's two processes (Linux niceness, which is per thread).

On two cores the web process (uvicorn, the stream fan-out, the 3-D scene) competes with the
real-time process for the CPU, and every millisecond the pipeline thread waits for a core is
a millisecond of scan → telegram latency. So:

* the real-time process asks for ``console.realtime_nice`` (negative: ahead of everything
  at the default niceness) for all its threads once its session is built; threads started
  later inherit it. The emulated sensors' child process, started before, keeps the default,
  as real sensors would. Negative niceness needs root or CAP_SYS_NICE (a systemd unit can
  grant ``CAP_SYS_NICE`` or ``Nice=``); without it nothing changes and the hello and the
  status say so (``priority``);
* the web process then lowers its own threads to ``console.web_nice_fallback`` instead,
  which is always allowed, except the supervisor's thread and its channel thread: a process
  inherits the niceness of the thread that spawns it, so the next real-time process still
  starts at the default and asks again.

Niceness alone left scan → telegram p99 about 4 ms worse with the console's load than
``lru run`` alone: the kernel's fair scheduler (EEVDF) lets a running thread of the web
process finish its slice before a woken pipeline thread gets the core. So, where the
console is the machine's real-time service, the real-time process also asks for
``SCHED_FIFO`` at ``console.realtime_fifo_priority`` (:func:`fifo_threads`; off by
default, since such a thread preempts everything else on the machine), under which a woken
sensor or pipeline thread takes a core at once. Linux keeps 5 % of every second for normal
threads (``sched_rt_runtime_us``). Not with ``SCHED_RESET_ON_FORK``: the kernel applies it
to new threads too, and the threads started later must inherit the policy; the process
starts no child after this point (the emulated sensors' child, if any, is older).
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import asdict, dataclass, replace
from typing import Any


@dataclass(frozen=True)
class PriorityResult:
    """What :func:`renice_threads` did."""

    requested: int | None
    """The niceness asked for (None: none asked, left as it was)."""
    applied: bool
    """Every thread got it."""
    nice: int | None
    """The niceness in force: ``requested`` when applied, else the calling thread's (None:
    not on Linux)."""
    detail: str
    fifo: int | None = None
    """The ``SCHED_FIFO`` priority in force (None: the normal policy)."""

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def _threads() -> list[int]:
    try:
        return [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:
        return []


def current_nice() -> int | None:
    """The calling thread's niceness (None where it cannot be read)."""
    try:
        import threading

        return os.getpriority(os.PRIO_PROCESS, threading.get_native_id())
    except (OSError, AttributeError):
        return None


def renice_threads(nice: int | None, *, exclude: Iterable[int] = (),
                   only: int | None = None) -> PriorityResult:
    """Set the niceness of every thread of this process but ``exclude`` (native ids), or of
    the thread ``only``, to ``nice``; never raises (a refusal is reported in the result)."""
    if nice is None:
        return PriorityResult(None, False, current_nice(), "not asked (null in the config)")
    tids = _threads() if only is None else [only]
    if not tids or not hasattr(os, "setpriority"):
        return PriorityResult(nice, False, current_nice(), "per-thread niceness needs Linux")
    skip = set(exclude)
    changed = 0
    for tid in tids:
        if tid in skip:
            continue
        try:
            os.setpriority(os.PRIO_PROCESS, tid, nice)
            changed += 1
        except ProcessLookupError:
            continue  # the thread ended meanwhile
        except PermissionError:
            hint = " (needs root or CAP_SYS_NICE)" if nice < 0 else ""
            return PriorityResult(nice, False, current_nice(),
                                  f"niceness {nice} refused{hint}; left as it was")
        except OSError as err:
            return PriorityResult(nice, False, current_nice(),
                                  f"niceness {nice} failed: {err.strerror}")
    return PriorityResult(nice, True, nice, f"niceness {nice} on {changed} threads")


def fifo_threads(priority: int | None, result: PriorityResult) -> PriorityResult:
    """Put every thread of this process under ``SCHED_FIFO`` at ``priority`` (threads
    started later inherit it), and say so in ``result`` (the niceness outcome); never
    raises. None: leave the policy as it is."""
    if priority is None:
        return result
    tids = _threads()
    if not tids or not hasattr(os, "sched_setscheduler"):
        return replace(result, detail=f"{result.detail}; SCHED_FIFO needs Linux")
    changed = 0
    for tid in tids:
        try:
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
            changed += 1
        except ProcessLookupError:
            continue
        except OSError as err:
            hint = " (needs root or CAP_SYS_NICE)" if isinstance(err, PermissionError) else ""
            return replace(result, detail=f"{result.detail}; SCHED_FIFO {priority} "
                           f"refused{hint}: {err.strerror}")
    return replace(result, fifo=priority,
                   detail=f"{result.detail}; SCHED_FIFO {priority} on {changed} threads")

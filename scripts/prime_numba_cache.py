"""Compile every numba kernel once, so that the first user command does not.

Usage: ``python scripts/prime_numba_cache.py`` (``make setup`` runs it after installing).

The kernels are ``cache=True``: numba writes the machine code next to the sources
(``__pycache__/*.nbi``/``*.nbc``) and later processes load it in milliseconds. Without this
step the first ``lru simulate`` after a fresh install spent ~13–16 s compiling inside the
user's command. Priming runs the real code paths (a 2 s simulation of the default scenario,
replayed with our configuration and with the thesis configuration) rather than a list of
kernel signatures, so the cached types are the ones the commands use. A kernel whose source
file changes later is recompiled on its next use, as numba always does.
"""

from __future__ import annotations

import time


def main() -> int:
    started = time.perf_counter()
    from lru_core.config import LruConfig, load_config
    from lru_core.evaluation.cases import THESIS_CONFIG
    from lru_core.runner.replay import replay
    from lru_core.sim import simulate
    from lru_core.sources import InMemorySource

    run = simulate("default", duration_s=2.0, seed=0)
    samples = list(run.iter_samples())
    for config in (LruConfig(), load_config(THESIS_CONFIG)):
        replay(InMemorySource(run.rig, samples), config.pipeline)
    print(f"numba kernels compiled and cached in {time.perf_counter() - started:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

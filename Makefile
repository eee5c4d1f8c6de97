# The two commands a newcomer needs: `make run` and `make test`.
# Both create .venv on first use and install the project into it.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test setup browser bench evaluate clean

# Setup also compiles the numba kernels into their on-disk cache, so that the user's first
# command (e.g. `lru simulate`) does not spend ~15 s compiling them.
$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,bench]'
	$(BIN)/python scripts/prime_numba_cache.py
	touch $(STAMP)

setup: $(STAMP)

# Later issues drive a real browser; Playwright cannot download one here, so use Debian's.
browser:
	@test -x /usr/bin/chromium || (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium)

run: $(STAMP)
	$(BIN)/lru console --simulate default

test: $(STAMP) browser
	$(BIN)/python -m pytest -n 2 --dist loadscope -q --durations=20

bench: $(STAMP)
	$(BIN)/python scripts/bench_simulator.py

evaluate: $(STAMP)
	$(BIN)/lru evaluate

clean:
	rm -rf $(VENV) .pytest_cache build *.egg-info

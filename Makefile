# railwear — the two commands: `make run` and `make test`.
# Each bootstraps .venv when it is missing or stale (pyproject.toml newer than the stamp).

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.railwear-installed
ARGS   ?=
PYTEST_ARGS ?=
# mypy checks every package, the numba core included (its kernels through their typed Python callers).
MYPY_PATHS ?= backend worker
BROWSER_PACKAGES := chromium fonts-dejavu-core

.PHONY: run test test-nojit bench-guard lint venv browser-deps clean-venv vendor-plotly

run: $(STAMP)
	RAILWEAR_DEMO_JOBS=$${RAILWEAR_DEMO_JOBS:-1} $(BIN)/railwear run $(ARGS)

# The compiled kernels' tests again with numba switched off (the same code, interpreted):
# catches code that only works compiled or only interpreted. The solver and wear tests are
# left out here (about 25 minutes interpreted); run them with `make test-nojit NOJIT_TESTS=tests`.
NOJIT_TESTS ?= tests/physics/contact tests/physics/track tests/physics/profiles

# The suite in two lanes side by side (tests/run_lanes.py): tests/physics and tests/e2e, then the interpreted
# subset (test-nojit's); and the rest (API, worker, service, browser). RAILWEAR_TEST_LANES=1: one after the other.
test: $(STAMP) browser-deps lint
	NOJIT_TESTS="$(NOJIT_TESTS)" $(BIN)/python tests/run_lanes.py $(PYTEST_ARGS)

test-nojit: $(STAMP)
	NUMBA_DISABLE_JIT=1 $(BIN)/python -m pytest $(NOJIT_TESTS) -q -p no:cacheprovider

# CI performance guard: fails when the 1-car dynamics step costs more than the allowed multiple of
# a reference kernel timed in the same run (benchmarks/dynamics.py --guard; override the multiple
# with RAILWEAR_PERF_GUARD_MAX_RATIO). Uses the test suite's numba cache, so after `make test` it
# loads the kernels instead of compiling them.
bench-guard: $(STAMP)
	$(BIN)/python benchmarks/dynamics.py --guard

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy $(MYPY_PATHS)

venv: $(STAMP)

$(STAMP): pyproject.toml
	@if [ ! -x $(BIN)/python ]; then echo "creating $(VENV)"; $(PYTHON) -m venv $(VENV); fi
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e ".[dev]"
	@touch $(STAMP)

# Headless Chromium for the browser tests (Debian package; never `playwright install`).
browser-deps:
	@if [ -x /usr/bin/chromium ]; then exit 0; fi; \
	if [ "$$(id -u)" = "0" ]; then \
		echo "installing $(BROWSER_PACKAGES) for the browser tests"; \
		apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q $(BROWSER_PACKAGES); \
	else \
		echo "The browser tests need Debian chromium. Run:" >&2; \
		echo "  sudo apt-get update && sudo apt-get install -y $(BROWSER_PACKAGES)" >&2; \
		exit 1; \
	fi

clean-venv:
	rm -rf $(VENV)

# The dashboard's plotly.js: the official basic partial bundle (scatter, bar, pie: 1.2 MB instead of
# the full 4.8 MB, a cold page load ~1 s faster), kept in frontend/vendor/ with its SHA-256. This
# fetches it again from the npm registry and checks the hash (frontend/vendor/README.md).
PLOTLY_BASIC ?= plotly.js-basic-dist-min@4.1.1
vendor-plotly:
	@tmp=$$(mktemp -d) && cd $$tmp && npm pack --silent $(PLOTLY_BASIC) >/dev/null && tar xzf ./*.tgz && \
	cp package/plotly-basic.min.js $(CURDIR)/frontend/vendor/plotly-basic.min.js && \
	cp package/LICENSE $(CURDIR)/frontend/vendor/plotly-LICENSE.txt && rm -rf $$tmp && \
	cd $(CURDIR)/frontend/vendor && sha256sum -c plotly-basic.min.js.sha256

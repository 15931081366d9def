"""`make test`'s runner: the whole suite in two lanes side by side, one per core.

    .venv/bin/python tests/run_lanes.py [PYTEST OPTIONS ...]

* lane ``physics``: ``pytest tests/physics tests/e2e``, then the interpreted subset
  (``NUMBA_DISABLE_JIT=1`` on ``NOJIT_TESTS``, the Makefile's ``test-nojit``);
* lane ``service``: the rest of ``tests`` (API, worker, service, browser).

Both lanes run on the embedded stack and, with the CI's URLs, on PostgreSQL + Redis. The physics
tests are compute-bound in one process; the service tests wait on their worker and server
processes much of the time; so on two cores the lanes take about the time of the longer one
instead of their sum. The end-to-end tests (each starts ``railwear run``) go with the physics,
which balances the lanes. Measured on two cores: with a warm numba cache and the end-to-end tests
in the other lane, physics 183 s and interpreted 268 s against 808 s for the rest; on a fresh
clone, which compiles the kernels, physics and end-to-end 763 s and interpreted 305 s against
834 s. The lanes share nothing but the numba cache (numba writes each entry to a temporary file
and renames it into place) and ``test-artifacts/``; each PostgreSQL database a test session uses
has a name of its own.

Each lane's output goes to ``test-artifacts/lanes/<lane>.log`` and is printed whole when the lane
ends. The options given are passed to every pytest run of both lanes (options, not paths: a
path would run in both). ``RAILWEAR_TEST_LANES=1`` runs the lanes one after the other (a
one-core machine, or to read the output as it comes). Exit status: 0 when every run passed;
otherwise the first failing run's status (5, "no tests collected", counts as a failure only
when no run of the suite collected any test).
"""

from __future__ import annotations

import contextlib
import os
import shlex
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NO_TESTS = 5


def _pytest(*args: str) -> list[str]:
    return [sys.executable, "-m", "pytest", *args]


def lanes(options: list[str]) -> dict[str, list[tuple[list[str], dict[str, str]]]]:
    nojit = shlex.split(os.environ.get("NOJIT_TESTS", "tests/physics/contact tests/physics/track tests/physics/profiles"))
    return {
        "physics": [(_pytest("tests/physics", "tests/e2e", *options), {}),
                    (_pytest(*nojit, "-q", "-p", "no:cacheprovider", *options), {"NUMBA_DISABLE_JIT": "1"})],
        "service": [(_pytest("tests", "--ignore=tests/physics", "--ignore=tests/e2e", "-p", "no:cacheprovider",
                             *options), {})],
    }


def _run_lane(name: str, runs, log: Path | None) -> list[int]:
    """Run the lane's runs one after the other, their output to ``log`` (None: to this terminal);
    the status of each run."""
    codes = []
    with open(log, "w") if log is not None else contextlib.nullcontext() as out:
        for cmd, env in runs:
            print(f"lanes: {name}: {shlex.join(cmd)}", file=out or sys.stdout, flush=True)
            codes.append(subprocess.call(cmd, cwd=ROOT, env={**os.environ, **env}, stdout=out, stderr=out))
    return codes


def verdict(codes: list[int]) -> int:
    failing = [c for c in codes if c not in (0, NO_TESTS)]
    if failing:
        return failing[0]
    if codes and all(c == NO_TESTS for c in codes):
        print("make test: pytest collected no tests — the suite is missing", file=sys.stderr)
        return NO_TESTS
    return 0


def main(argv: list[str]) -> int:
    plan = lanes(argv)
    if os.environ.get("RAILWEAR_TEST_LANES", "2") == "1":
        return verdict([c for name, runs in plan.items() for c in _run_lane(name, runs, None)])
    log_dir = ROOT / "test-artifacts" / "lanes"
    log_dir.mkdir(parents=True, exist_ok=True)
    print(f"lanes: {', '.join(plan)} running side by side; logs in {log_dir.relative_to(ROOT)}/", flush=True)
    started = time.monotonic()
    codes: list[int] = []
    printing = threading.Lock()

    def lane(name: str, runs) -> None:
        log = log_dir / f"{name}.log"
        try:
            lane_codes = _run_lane(name, runs, log)
        except OSError as exc:  # the log or a run could not be started
            print(f"lanes: {name}: {exc}", file=sys.stderr)
            lane_codes = [1]
        with printing:
            codes.extend(lane_codes)
            print(f"\n===== lane {name}: runs ended {lane_codes} after {time.monotonic() - started:.0f} s =====",
                  flush=True)
            sys.stdout.write(log.read_text(errors="replace") if log.exists() else "")
            sys.stdout.flush()

    threads = [threading.Thread(target=lane, args=item) for item in plan.items()]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return verdict(codes)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

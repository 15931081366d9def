"""End to end: a worker of ``railwear run`` killed mid-job is started again and every job kind
(simulation, sweep, wear forecast) is finished once, with the API answering throughout."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest
from e2e_helpers import processes_using, stack_env

from backend.commands.service import RestartPolicy
from tests.service.conftest import DING, YARD

#: the smallest real job of each kind that runs for a few seconds: one short simulation, a
#: 1-speed 1-seed sweep, a synthetic (simulation-free) forecast of a few mileage steps
JOBS = {
    "simulation": ("/api/v1/simulations", {"scenario": {"scenario": YARD}, "speed_kmh": 15.0}),
    "sweep": ("/api/v1/sweeps", {"scenario": {"scenario": YARD}, "speeds_kmh": [15.0],
                                 "states": ["new-new"], "seeds": [0]}),
    "wear_forecast": ("/api/v1/forecasts", {"scenario": {"scenario": DING}, "to_km": 40000.0,
                                            "step_km": 10000.0, "depth_step_mm": 0.0, "synthetic": True}),
}


def _parent_pid(pid: int) -> int | None:
    try:
        return int(Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[1])
    except (FileNotFoundError, ProcessLookupError, ValueError):
        return None


def _child_pid(run, name: str = "worker") -> int:
    """The pid of the run's ``name`` child (``… backend.cli worker …``), waiting for it to be up:
    the one the run started, not the pool processes a prefork worker forks (same command line)."""
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        named = {pid for pid, cmd in processes_using(run.data_dir) if f" {name} " in f" {cmd} "}
        found = [pid for pid in named if _parent_pid(pid) not in named]
        if len(found) == 1:
            return found[0]
        time.sleep(0.1)
    raise AssertionError(f"no single {name} process: {processes_using(run.data_dir)}\n{run.log()[-3000:]}")


def _result_rows(run, kind: str, accepted: dict) -> int:
    """The job's result rows: its run rows (simulation, sweep), or its forecast's wheels (wear
    forecast, after checking that no (wheel, measure) row is there twice)."""
    if kind == "wear_forecast":
        status, forecast = run.request("GET", accepted["result_url"])
        assert status == 200 and forecast["status"] == "done", forecast
        keys = [(w["wheel"], w["measure"]) for w in forecast["wheels"]]
        assert len(keys) == len(set(keys)), keys
        return len({w for w, _ in keys})
    status, runs = run.request("GET", f"/api/v1/runs?job_id={accepted['job_id']}")
    assert status == 200, runs
    return int(runs["total"])


#: result rows of each job: one run (simulation; the sweep's single case), one forecast of the
#: car's 8 wheels
EXPECTED_ROWS = {"simulation": 1, "sweep": 1, "wear_forecast": 8}


@pytest.mark.parametrize("stack_name", ["embedded", "postgres"])
def test_a_killed_worker_is_restarted_and_finishes_every_job_kind_once(railwear_run, request, stack_name):
    run = railwear_run(stack_env(stack_name, request, "e2e_restart_")).start()
    run.wait_healthy()
    for kind, (path, body) in JOBS.items():
        status, accepted = run.request("POST", path, body)
        assert status == 202, accepted
        running = run.wait_job(accepted["job_id"], ("running", "succeeded", "failed"), timeout_s=120)
        assert running["status"] == "running", f"{kind} finished before the worker was killed: {running}"
        os.kill(_child_pid(run), signal.SIGKILL)

        status, health = run.request("GET", "/api/v1/health")  # the API did not go down with it
        assert status == 200, health
        done = run.wait_job(accepted["job_id"], ("succeeded", "failed", "cancelled"), timeout_s=180)
        assert done["status"] == "succeeded", f"{kind}: {done}\n{run.log()[-3000:]}"
        assert done["attempts"] == 2, done  # re-queued once, by the supervisor's recovery
        assert _result_rows(run, kind, accepted) == EXPECTED_ROWS[kind], kind
    log = run.log()
    assert log.count("worker exited with code -9; starting it again") == 3, log[-3000:]
    assert "stopping the others" not in log
    assert run.stop() == 0, run.log()[-3000:]


def test_a_child_that_keeps_crashing_stops_everything_with_a_clear_message(railwear_run):
    run = railwear_run({"RAILWEAR_DEMO": "0", "RAILWEAR_RUN_MAX_RESTARTS": "1"}).start()
    run.wait_healthy()
    os.kill(_child_pid(run, "api"), signal.SIGKILL)  # the API comes back by itself
    run.wait_healthy()
    assert "api exited with code -9; starting it again in 1 s" in run.log()
    os.kill(_child_pid(run), signal.SIGKILL)  # the one restart the worker is allowed
    deadline = time.monotonic() + 60
    while "worker started again" not in run.log() and time.monotonic() < deadline:
        time.sleep(0.1)
    os.kill(_child_pid(run), signal.SIGKILL)  # a second crash within the window
    assert run.process.wait(timeout=60) == 1
    assert "worker exited with code -9: 2 crashes within 600 s, more than RAILWEAR_RUN_MAX_RESTARTS=1; " \
           "giving up and stopping everything" in run.log()
    deadline = time.monotonic() + 10
    while processes_using(run.data_dir) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert processes_using(run.data_dir) == []


def test_restart_policy_backs_off_and_gives_up_after_too_many_crashes_in_its_window():
    policy = RestartPolicy(max_restarts=3, window_s=100.0)
    assert [policy.after_crash(t) for t in (0.0, 1.0, 2.0)] == [1.0, 2.0, 4.0]
    assert policy.after_crash(3.0) is None  # a 4th crash within 100 s
    calm = RestartPolicy(max_restarts=2, window_s=10.0)
    assert [calm.after_crash(t) for t in (0.0, 5.0, 20.0, 40.0)] == [1.0, 2.0, 1.0, 1.0]  # old crashes forgotten
    busy = RestartPolicy(max_restarts=50, window_s=1e9)
    assert [busy.after_crash(float(t)) for t in range(8)][-3:] == [30.0, 30.0, 30.0]  # capped

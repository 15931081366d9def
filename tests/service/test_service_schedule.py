"""Done-when 4: beat-driven re-prediction on a short test schedule — a new measurement → the wheel's
forecast is updated by the schedule → the fleet's webhook receives a correctly signed notification."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
import uuid
from http.server import BaseHTTPRequestHandler, HTTPServer
from pathlib import Path

from tests.conftest import PROJECT_ROOT, settings_env
from tests.service.conftest import DING, stop, wait_job

MP = Path(__file__).resolve().parents[1] / "data" / "miniprof"
SECRET = "test-webhook-secret-0123456789"


class Receiver(BaseHTTPRequestHandler):
    received: list[tuple[dict, bytes]] = []

    def do_POST(self) -> None:  # noqa: N802
        body = self.rfile.read(int(self.headers["Content-Length"]))
        Receiver.received.append((dict(self.headers), body))
        self.send_response(204)
        self.end_headers()

    def log_message(self, *args) -> None:
        pass


def _upload(client, name: str, data: bytes, fleet: str, car: str) -> int:
    data = data.rstrip(b"\r\n") + f"\n# test {uuid.uuid4().hex}\n".encode()
    r = client.post("/api/v1/profiles", files=[("files", (name, data, "application/octet-stream"))],
                    data={"fleet": fleet, "car": car, "axle": "1"})
    assert r.status_code == 200, r.text
    return r.json()["files"][0]["profiles"][0]["wheel"]["id"]


def test_beat_repredicts_new_measurements_and_signs_the_webhook(service, tmp_path):
    from backend.webhooks.service import verify

    c = service.client
    server = HTTPServer(("127.0.0.1", 0), Receiver)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    fleet = f"beat-{service.name}-{uuid.uuid4().hex[:6]}"
    left = (MP / "left-wheel-v1-pre-dry.whl").read_bytes()
    wheel_a = _upload(c, "a.whl", left, fleet, "901")
    # the fleet's forecast (template of the re-predictions): synthetic load cases, fast
    r = c.post("/api/v1/forecasts", json={"scenario": {"scenario": DING}, "to_km": 20000.0, "step_km": 20000.0,
                                          "depth_step_mm": 0.0,
                                          "synthetic": True, "scale": 50.0, "fleet": fleet, "km_per_day": 2000.0,
                                          "planning_horizon_days": 3650.0})
    assert r.status_code == 202, r.text
    wait_job(c, r.json()["job_url"], timeout_s=120)
    hook = c.put("/api/v1/webhooks", json={"fleet": fleet, "url": f"http://127.0.0.1:{server.server_port}/hook",
                                          "secret": SECRET})
    assert hook.status_code == 200, hook.text
    time.sleep(1.1)
    wheel_b = _upload(c, "b.whl", left, fleet, "902")  # a new measurement of a wheel without a forecast
    env = {**os.environ, **settings_env(service.settings), "RAILWEAR_REPREDICT_EVERY_S": "1",
           }
    beat = subprocess.Popen([sys.executable, "-m", "backend.cli", "beat"], env=env, cwd=PROJECT_ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 120
        updated = []
        while time.monotonic() < deadline:
            updated = c.get("/api/v1/forecasts", params={"wheel_id": wheel_b}).json()["items"]
            hooks = [json.loads(b) for _, b in Receiver.received]
            if updated and any(h.get("wheel_id") == wheel_b for h in hooks):
                break
            time.sleep(0.5)
        assert updated, "the schedule did not re-forecast the wheel with the new measurement"
        assert {u["trigger"] for u in updated} == {"nightly"}
        mine = [(h, b) for h, b in Receiver.received if json.loads(b).get("wheel_id") == wheel_b]
        assert mine, f"no webhook for wheel {wheel_b}: {Receiver.received}"
        headers, body = mine[0]
        assert headers["X-Railwear-Event"] == "forecast.planning_horizon"
        assert verify(SECRET, body, headers["X-Railwear-Signature"])
        assert not verify("another-secret-0123456789", body, headers["X-Railwear-Signature"])
        assert json.loads(body)["limits"]
        assert wheel_a != wheel_b
    finally:
        stop(beat)
        server.shutdown()


def test_decisions_whose_inputs_changed_are_recomputed(embedded_stack, second_workers):
    """``schedule.recompute_decisions``: the latest sweep of a line is re-run when its scenario row
    changed after the decision (here: the friction edited in the database)."""
    from fastapi.testclient import TestClient
    from sqlalchemy import select

    from backend.decisions.models import Sweep
    from backend.main import create_app
    from backend.simulations.models import ScenarioRow

    with TestClient(create_app(embedded_stack.settings)) as c:
        body = {**DING, "name": f"recompute-{uuid.uuid4().hex[:6]}",
                "line": {"name": "ding2022-line", "start_chainage_m": 0.0, "end_chainage_m": 20.0}}
        r = c.post("/api/v1/sweeps", json={"scenario": {"scenario": body}, "speeds_kmh": [10.0, 15.0],
                                           "evaluator": "tests.service.fake_engine:slow_evaluator"})
        assert r.status_code == 202, r.text
        wait_job(c, r.json()["job_url"], timeout_s=180)
        first = c.get(r.json()["result_url"]).json()
        embedded_stack.celery.send_task("schedule.recompute_decisions", queue=embedded_stack.settings.queue)
        time.sleep(2.0)
        with embedded_stack.session_factory() as s:  # unchanged inputs: nothing re-run
            assert s.scalar(select(Sweep).where(Sweep.line_name == "ding2022-line", Sweep.id > first["id"])) is None
            row = s.get(ScenarioRow, first["scenario_id"])
            row.body = {**row.body, "friction": {"left": 0.3, "right": 0.3}}
            s.commit()
        embedded_stack.celery.send_task("schedule.recompute_decisions", queue=embedded_stack.settings.queue)
        deadline = time.monotonic() + 180  # generous: a loaded 2-core machine runs the re-sweep's cases slowly
        while True:
            with embedded_stack.session_factory() as s:
                again = s.scalar(select(Sweep).where(Sweep.line_name == "ding2022-line", Sweep.id > first["id"]))
                if again is not None and again.status == "decided":
                    break
            assert time.monotonic() < deadline, "the changed inputs were not recomputed"
            time.sleep(0.3)
        assert again.trigger == "inputs changed" and again.speeds_kmh == [10.0, 15.0]
        decisions = c.get("/api/v1/decisions", params={"line": "ding2022-line"}).json()["items"]
        assert {d["sweep_id"] for d in decisions} == {again.id}  # the new decision is the current one


class FlakyReceiver(BaseHTTPRequestHandler):
    """Answers 500 to the first delivery, 204 afterwards."""

    received: list[tuple[dict, bytes, int]] = []

    def do_POST(self) -> None:  # noqa: N802
        body = self.rfile.read(int(self.headers["Content-Length"]))
        code = 500 if not FlakyReceiver.received else 204
        FlakyReceiver.received.append((dict(self.headers), body, code))
        self.send_response(code)
        self.end_headers()

    def log_message(self, *args) -> None:
        pass


def test_decision_change_webhook_is_retried_until_delivered(embedded_service_schedule):
    """A new decision notifies the fleet webhooks (``decision.changed``); a 500 answer is retried with
    backoff and the delivery log records both attempts."""
    c = embedded_service_schedule.client
    server = HTTPServer(("127.0.0.1", 0), FlakyReceiver)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    fleet = f"hook-{uuid.uuid4().hex[:6]}"
    assert c.post("/api/v1/fleets", json={"name": fleet}).status_code in (200, 201)
    c.put("/api/v1/webhooks", json={"fleet": fleet, "url": f"http://127.0.0.1:{server.server_port}/", "secret": SECRET})
    body = {**DING, "name": "hook", "line": {"name": "ding2022-line", "start_chainage_m": 930.0, "end_chainage_m": 950.0}}
    r = c.post("/api/v1/sweeps", json={"scenario": {"scenario": body}, "speeds_kmh": [10.0, 15.0],
                                       "evaluator": "tests.service.fake_engine:slow_evaluator"})
    wait_job(c, r.json()["job_url"], timeout_s=60)
    try:
        deadline = time.monotonic() + 30
        while len(FlakyReceiver.received) < 2:
            assert time.monotonic() < deadline, FlakyReceiver.received
            time.sleep(0.2)
        (h1, b1, c1), (h2, b2, c2) = FlakyReceiver.received[:2]
        assert (c1, c2) == (500, 204) and b1 == b2 and h1["X-Railwear-Delivery"] == h2["X-Railwear-Delivery"]
        assert h2["X-Railwear-Event"] == "decision.changed" and verify_sig(b2, h2)
        doc = json.loads(b2)
        assert doc["line"] == "ding2022-line" and {d["section_position"] for d in doc["decisions"]} == {5}  # the 930-980 m transition
        deliveries = c.get("/api/v1/webhooks/deliveries").json()
        mine = next(d for d in deliveries if str(d["id"]) == h2["X-Railwear-Delivery"])
        assert mine["status"] == "delivered" and mine["attempts"] == 2 and mine["response_code"] == 204
    finally:
        server.shutdown()


def verify_sig(body: bytes, headers: dict) -> bool:
    from backend.webhooks.service import verify

    return verify(SECRET, body, headers["X-Railwear-Signature"])

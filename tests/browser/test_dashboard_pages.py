"""The dashboard pages in headless Chromium (issue 10, "Done when" 2 and 3) on the demo data of
``make run`` — the shipped lines and the sample fleet — plus a decided sweep and a finished
wear forecast written through the result domains' own services with synthetic numbers
(``backend.dashboard.samples``; no dynamics run, so the module takes seconds).

For each page: the Plotly figure data read from the graph div, one interaction, no console
error, a screenshot (tmp dir, copied to test-artifacts/) and the load time printed.
"""

from __future__ import annotations

import shutil
import socket
import threading
import time
from pathlib import Path

import pytest
from browser_support import CHROMIUM, CHROMIUM_ARGS, require_chromium, serve

VIEWPORT = {"width": 1366, "height": 768}

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    """The app on a fresh SQLite database with the demo seeds and the sample results (no worker)."""

    from backend.config import Settings
    from backend.dashboard.samples import seed_sample_forecast, seed_sample_sweep
    from backend.database import make_engine, make_session_factory, run_migrations
    from backend.demo import seed_demo_url
    from backend.main import create_app

    require_chromium()
    settings = Settings(env="test", data_dir=tmp_path_factory.mktemp("dashboard"))
    settings.ensure_dirs()
    run_migrations(settings.database_url)
    seeded = seed_demo_url(settings.database_url)
    assert len(seeded["backend.dashboard.demo:seed_demo_fleet"]) == 7
    assert seeded["backend.dashboard.demo:seed_demo_jobs"] == []  # not the service's own database: no jobs
    engine = make_engine(settings.database_url)
    factory = make_session_factory(engine)
    sweep_id = seed_sample_sweep(factory)
    forecast_id = seed_sample_forecast(factory, wheel_id=1, fleet_id=1, measurement_id=3)
    with serve(create_app(settings)) as url:
        yield {"url": url, "sweep_id": sweep_id, "forecast_id": forecast_id, "factory": factory}
    engine.dispose()


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        b = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield b
        b.close()


class Page:
    """A page at 1366 × 768 that records console errors, page errors and failed requests."""

    def __init__(self, browser, base: str) -> None:
        self.base = base
        self.page = browser.new_page(viewport=VIEWPORT)
        self.errors: list[str] = []
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        self.page.on("pageerror", lambda exc: self.errors.append(str(exc)))
        self.page.on("requestfailed", lambda r: self.errors.append(f"failed: {r.url}"))

    def open(self, path: str, ready: str = "body[data-ready='true']") -> float:
        """Load ``path`` and wait for ``ready``; returns the time from navigation to drawn [s]."""
        t0 = time.perf_counter()
        self.page.goto(self.base + path, wait_until="domcontentloaded")
        self.page.wait_for_selector(ready, timeout=20000)
        elapsed = time.perf_counter() - t0
        self.page.wait_for_load_state("networkidle")
        return elapsed

    def figure(self, div: str) -> dict:
        return self.page.evaluate(
            f"() => {{ const e = document.getElementById('{div}'); return {{data: e.data, layout: e.layout}}; }}")

    def shot(self, tmp_path: Path, name: str, artifacts: Path) -> None:
        path = tmp_path / name
        self.page.screenshot(path=str(path), full_page=True)
        assert path.stat().st_size > 10_000
        shutil.copy2(path, artifacts / name)

    def width_fits(self) -> None:
        """Nothing wider than the 1366 px viewport except inside a horizontally scrolling box."""
        overflow = self.page.evaluate("() => document.documentElement.scrollWidth")
        assert overflow <= VIEWPORT["width"], f"the page is {overflow} px wide at {VIEWPORT['width']} px"

    def close(self) -> None:
        self.page.close()


@pytest.fixture()
def page(browser, demo):
    p = Page(browser, demo["url"])
    yield p
    p.close()


def _title(layout: dict, axis: str) -> str:
    t = layout[axis]["title"]
    return t["text"] if isinstance(t, dict) else t


def _report(name: str, seconds: float) -> None:
    """Prints the load time (issue 10, Done when 3; cold browser cache, so plotly.js is fetched
    and compiled each time — benchmarks/pages.py also reports a warm load)."""
    print(f"\n{name}: navigation to drawn {seconds * 1000:.0f} ms (target < 1500 ms)")


def test_fleet_overview_table_chart_filter_sort_and_decisions(page, tmp_path, artifact_dir):
    load = page.open("/", "body[data-fleet-ready='true']")
    _report("fleet overview", load)
    rows = page.page.locator("#fleet-table tbody tr")
    assert rows.count() == 7
    fig = page.figure("fleet-chart")
    sd = next(t for t in fig["data"] if t["name"] == "Sd latest [mm]")
    assert len(sd["x"]) == 7 and 80000 in sd["x"] and max(sd["x"]) == 165000
    assert pytest.approx(36.25, abs=0.01) in sd["y"]  # right-wheel-v1-pre-dry: Sd 36.25 mm
    limits = {t["name"]: t["y"] for t in fig["data"] if (t.get("meta") or {}).get("limit")}
    assert limits["Sd max 33 mm"] == [33, 33] and limits["qR min 6.5 mm"] == [6.5, 6.5]  # EN 15313
    assert "[km]" in _title(fig["layout"], "xaxis") and "[mm]" in _title(fig["layout"], "yaxis")
    # the measured wheel with a forecast shows its km to the first limit and links to the wear page
    first = page.page.locator("#fleet-table tbody tr[data-label='demo-metro/7216/1/L']")
    assert first.locator("a.forecast-link").get_attribute("href") == "/static/wear.html?forecast=1"
    # air gap from the measured diameter: 10 − (730 − 720.11)/2 = 5.05 mm (the vehicle model's
    # nominal 10 mm gap, as the dynamics and the wear forecast)
    right = page.page.locator("#fleet-table tbody tr[data-label='demo-metro/7216/1/R'] td")
    assert right.nth(9).text_content() == "5.05"
    # below the fleet's 8 mm minimum: an alarm like Sd's, and the cell coloured by that alarm
    assert "level-breach" in right.nth(9).get_attribute("class")
    assert "breach air gap" in right.nth(10).text_content() and "breach Sd" in right.nth(10).text_content()
    # search by car and axle
    page.page.fill("#fleet-search", "7216/1")
    page.page.wait_for_function("() => document.body.dataset.rows === '2'")
    assert len(page.figure("fleet-chart")["data"][0]["x"]) == 2
    page.page.fill("#fleet-search", "")
    page.page.select_option("#fleet-filter", "breach")
    page.page.wait_for_function("() => document.body.dataset.rows === '3'")
    page.page.select_option("#fleet-filter", "all")
    # sort by Sd, ascending then descending
    page.page.click("#fleet-table th[data-sort='sd']")
    sds = page.page.eval_on_selector_all("#fleet-table tbody tr td:nth-child(7)", "els => els.map(e => Number(e.textContent))")
    assert sds == sorted(sds, reverse=True) or sds == sorted(sds)
    page.page.click("#fleet-table th[data-sort='sd']")
    again = page.page.eval_on_selector_all("#fleet-table tbody tr td:nth-child(7)", "els => els.map(e => Number(e.textContent))")
    assert again == list(reversed(sds))
    # decisions where the posted 25 km/h exceeds the safe speed (new-new 20, new-worn 15 km/h)
    states = page.page.eval_on_selector_all("#decisions-table tbody tr", "els => els.map(e => e.dataset.state)")
    assert sorted(states) == ["new-new", "new-worn"]
    assert page.page.locator("#results-list a").count() >= 2
    page.width_fits()
    page.shot(tmp_path, "dashboard-fleet.png", artifact_dir)
    assert page.errors == [], page.errors


def test_speed_limit_page_criteria_per_speed_and_state(page, demo, tmp_path, artifact_dir):
    """Zhou2023 Figs. 15/18 shape: max Q/P with 0.8 and Nadal, time over the limit against 15 ms,
    unloading against 0.6, H against 15 + P0/3, Sperling W with the grade bands; the safe speed."""
    load = page.open(f"/static/speed.html?sweep={demo['sweep_id']}")
    _report("speed limits", load)
    fig = page.figure("criteria-chart")
    by = {(t["meta"]["state"], t["meta"]["panel"]): t for t in fig["data"] if (t.get("meta") or {}).get("state")}
    assert by[("new-new", "max_q_over_p")]["x"] == [5, 10, 15, 20, 25]
    dur = by[("new-new", "q_over_p_over_limit_s")]["y"]
    assert dur[-1] == pytest.approx(24.0, abs=0.5) and dur[0] == pytest.approx(0.0)  # ms, sample pulse at 25 km/h
    assert max(by[("worn-worn", "max_q_over_p")]["y"]) < 0.8  # worn-worn within the limit (Zhou2023 §4.3)
    nadal = by[("new-new", "nadal_limit")]["y"]
    assert all(v == pytest.approx(1.342, abs=0.01) for v in nadal if v)  # 70°, μ 0.3 (Ding2022 eq. 23)
    hlim = next(t for t in fig["data"] if (t.get("meta") or {}).get("panel") == "axle_lateral_force_limit")
    assert hlim["y"][0] == pytest.approx(15 + 120 / 3, abs=0.5)  # 15 + P0/3 with P0 = 120 kN
    shapes = fig["layout"]["shapes"]
    assert any(s["type"] == "line" and s["y0"] == 0.8 and s["yref"] == "y" for s in shapes)
    assert any(s["type"] == "line" and s["y0"] == 15 and s["yref"] == "y2" for s in shapes)
    assert any(s["type"] == "line" and s["y0"] == 0.6 and s["yref"] == "y3" for s in shapes)
    assert {(s["y0"], s["y1"]) for s in shapes if s["type"] == "rect" and s["yref"] == "y5"} >= {(0, 2.5), (2.5, 2.75), (2.75, 3.0)}
    for ax in ("yaxis", "yaxis2", "yaxis3", "yaxis4", "yaxis5", "yaxis6"):
        assert "[" in _title(fig["layout"], ax)
    assert "[km/h]" in _title(fig["layout"], "xaxis4")
    decision = page.page.text_content("#decision p[data-state='new-new']")
    assert "20 km/h" in decision and "time Q/P over limit" in decision and "24.0 ms against 15.0 ms" in decision
    assert "15 km/h" in page.page.text_content("#decision p[data-state='new-worn']")
    # switch state and speed: the criteria table follows
    page.page.click("#state-switch button[data-state='new-worn']")
    page.page.wait_for_function("() => document.body.dataset.state === 'new-worn'")
    page.page.select_option("#speed-select", "20")
    page.page.wait_for_function("() => document.body.dataset.speed === '20'")
    assert "new-worn at 20 km/h: a decisive criterion fails" == page.page.text_content("#speed-title")
    row = page.page.locator("#speed-table tr[data-criterion='q_over_p_over_limit_s'] td")
    assert row.nth(1).text_content().strip() == "20.000 ms" and row.nth(4).text_content() == "exceeded"
    assert page.page.locator("#speed-runs a.run-link").count() == 1
    # the run beside the verdict shows the assessed (filtered) Q/P by name, the value the table judges
    link = page.page.locator("#speed-runs a.run-link")
    assert "max Q/P" in link.text_content() and "filtered" in link.text_content()
    qp_cell = page.page.locator("#speed-table tr[data-criterion='max_q_over_p'] td")
    assert qp_cell.nth(0).text_content() == "max Q/P (filtered)"
    assert float(link.get_attribute("data-max-q-over-p-filtered")) == pytest.approx(float(qp_cell.nth(1).text_content()), abs=6e-4)
    dimmed = page.figure("criteria-chart")["data"]
    assert next(t for t in dimmed if t["meta"].get("state") == "new-new")["opacity"] < 1
    # the line: plan and curvature, decided sections marked, 5 sections over posted in new-worn
    line = page.figure("line-chart")
    assert "[m]" in _title(line["layout"], "xaxis") and "[1/km]" in _title(line["layout"], "yaxis2")
    curv = next(t for t in line["data"] if t["name"] == "curvature [1/km]")
    assert 1000 / max(curv["y"]) == pytest.approx(65.0, rel=1e-6)  # the R 65 m S-curve
    assert page.page.locator("#sections-table tbody tr.flag").count() == 5
    page.width_fits()
    page.shot(tmp_path, "dashboard-speed.png", artifact_dir)
    assert page.errors == [], page.errors


def test_speed_page_warns_of_a_state_with_contact_jumps(page, demo):
    """A sweep whose state's contact tables jump from tread to flange (GET /sweeps/{id}
    ``contact_jumps``, session 4's predicted pair) gets a warning under that state's decision:
    the safe speed of a conformal pair is not a finding. The answer is the demo sweep's with one
    jump added to worn-worn (the demo's own tables have none). Runs before the API-key test,
    whose key the app's key cache remembers for a while."""
    import json as _json

    jump = {"y_mm": 6.1, "from_mm": 59.3, "to_mm": 35.2, "jump_mm": 24.1, "angle_from_rad": 0.06, "angle_to_rad": 0.86}

    def add_jump(route):
        body = _json.loads(route.fetch().text())
        body["contact_jumps"] = {"new-new": [], "new-worn": [], "worn-worn": [jump]}
        route.fulfill(status=200, content_type="application/json", body=_json.dumps(body))

    page.page.route(f"**/api/v1/sweeps/{demo['sweep_id']}", add_jump)
    page.open(f"/static/speed.html?sweep={demo['sweep_id']}")
    warn = page.page.locator("#decision p.contact-warning")
    assert warn.count() == 1 and warn.get_attribute("data-state") == "worn-worn"
    text = warn.text_content()
    assert "from 59.3 to 35.2 mm" in text and "0.06 → 0.86 rad" in text and "not a finding" in text
    assert page.errors == [], page.errors

def test_speed_page_says_a_decision_is_not_resolved(page, demo):
    """A state whose decision the model could not support (``resolved`` false: two seed sets that
    disagree, a flexible track without the rails' velocities) shows "not resolved" and the reason,
    not "safe speed none of the tested speeds". The answer is the demo sweep's with new-worn's
    decision made unresolved; the other states keep their safe speeds."""
    import json as _json

    reason = "the sequential seed rule did not settle: seeds 0-19 give 14 km/h, seeds 20-39 give 25 km/h"

    def unresolve(route):
        body = _json.loads(route.fetch().text())
        body["decision"]["new-worn"] = {**body["decision"]["new-worn"], "safe_speed_kmh": None, "resolved": False,
                                        "unresolved_reason": reason}
        for row in body["decisions"]:  # the sweep's decision rows, as the service stores them
            if row["state"] == "new-worn":
                row.update(safe_speed_kmh=None, resolved=False, unresolved_reason=reason, posted_exceeds_safe=False)
        route.fulfill(status=200, content_type="application/json", body=_json.dumps(body))

    page.page.route(f"**/api/v1/sweeps/{demo['sweep_id']}", unresolve)
    page.open(f"/static/speed.html?sweep={demo['sweep_id']}")
    text = page.page.text_content("#decision p[data-state='new-worn']")
    assert "not resolved" in text and reason in text and "none of the tested" not in text
    assert "20 km/h" in page.page.text_content("#decision p[data-state='new-new']")
    # the sections of the unresolved state: flagged, "not resolved" with the reason, not "ok"
    page.page.click("#state-switch button[data-state='new-worn']")
    page.page.wait_for_function("() => document.body.dataset.state === 'new-worn'")
    rows = page.page.locator("#sections-table tbody tr")
    assert rows.count() > 0
    for i in range(rows.count()):
        cells = rows.nth(i).locator("td")
        assert cells.nth(4).text_content() == "not resolved" and reason in cells.nth(5).text_content()
        assert rows.nth(i).get_attribute("class") == "flag"
    assert "without a decision in new-worn" in page.page.text_content("#sections-status")
    assert page.errors == [], page.errors


def test_wear_page_profiles_depth_area_and_limits(page, demo, tmp_path, artifact_dir):
    load = page.open(f"/static/wear.html?forecast={demo['forecast_id']}")
    _report("wear progression", load)
    prof = page.figure("wear-profile-chart")
    names = [t["name"] for t in prof["data"]]
    assert names[0] == "measured 2026-01-15 80 000 km" and names[1:] == ["predicted 30 000 km", "predicted 60 000 km", "predicted 90 000 km"]
    depth = page.figure("wear-depth-chart")
    peaks = [max(v for v in t["y"] if v is not None) for t in depth["data"]]
    assert peaks == pytest.approx([0.5, 1.0, 1.5], abs=0.02)  # the sample's depth grows 1.5 mm / 90 000 km
    assert "[mm]" in _title(depth["layout"], "xaxis") and "[mm]" in _title(depth["layout"], "yaxis")
    trend = page.figure("wear-trend-chart")
    area = next(t for t in trend["data"] if t["name"] == "axle1_left worn area")
    assert area["x"] == [0, 30000, 60000, 90000] and area["y"][0] == pytest.approx(0.0, abs=1e-6)
    assert area["y"] == sorted(area["y"])
    assert "[mm²]" in _title(trend["layout"], "yaxis")
    # switch the wheel and the report mileage
    page.page.click("#wheel-switch button[data-wheel='axle1_right']")
    page.page.wait_for_function("() => document.body.dataset.wheel === 'axle1_right'")
    peaks_r = [max(v for v in t["y"] if v is not None) for t in page.figure("wear-depth-chart")["data"]]
    assert peaks_r == pytest.approx([0.4, 0.8, 1.2], abs=0.02)
    page.page.click("#km-switch button[data-km='60000']")
    page.page.wait_for_function("() => document.body.dataset.km === '60000'")
    widths = {t["name"]: t["line"]["width"] for t in page.figure("wear-profile-chart")["data"]}
    assert widths["predicted 60 000 km"] > widths["predicted 30 000 km"]
    page.page.click("#zoom-button")  # to the worn zone: the flange root and the tread
    page.page.wait_for_function("() => (document.getElementById('wear-profile-chart').layout.xaxis.range || [0, 999])[1] < 120")
    xr = page.figure("wear-profile-chart")["layout"]["xaxis"]["range"]
    assert xr[0] < 25 and 75 < xr[1] < 110  # the sample's wear at 30 ± 5 mm and 70 ± 12 mm
    assert page.page.locator("#limit-table tbody tr").count() == 6
    assert page.page.get_attribute("#wear-links a", "href") == "/static/wheel.html?id=1"
    # rails (the sample's R 300 m curve: outer rail worn 1 mm at the gauge corner, 0.3 mm on the crown)
    assert page.page.get_attribute("body", "data-rail") == "R300_right_left"  # the most worn first
    rprof = page.figure("rail-profile-chart")
    assert [t["name"] for t in rprof["data"]] == ["start 0 km", "predicted 30 000 km", "predicted 60 000 km", "predicted 90 000 km"]
    assert all(t["meta"]["rail"] == "R300_right_left" and len(t["x"]) > 300 for t in rprof["data"])
    assert "[mm]" in _title(rprof["layout"], "xaxis") and "[mm]" in _title(rprof["layout"], "yaxis")
    rdepth = [max(t["y"]) for t in page.figure("rail-depth-chart")["data"]]
    assert rdepth == sorted(rdepth) and rdepth[-1] == pytest.approx(0.95, abs=0.05)
    trend = page.figure("wear-rail-chart")
    w = {t["meta"]["measure"]: t for t in trend["data"]}
    assert set(w) == {"w1_mm", "w2_mm", "w3_mm", "worn_area_mm2"}
    assert w["w3_mm"]["x"] == [10000.0 * i for i in range(10)] and w["w3_mm"]["y"] == sorted(w["w3_mm"]["y"])
    assert w["w3_mm"]["y"][-1] == pytest.approx(rdepth[-1], abs=0.01) and w["w1_mm"]["y"][-1] == pytest.approx(0.3, abs=0.01)
    assert "km" in _title(trend["layout"], "xaxis") and "[mm²]" in _title(trend["layout"], "yaxis2")
    page.page.click("#rail-zoom-button")  # to the gauge corner and the crown, where it wore
    page.page.wait_for_function("() => (document.getElementById('rail-profile-chart').layout.xaxis.range || [-99, 99])[1] < 45")
    xr = page.figure("rail-profile-chart")["layout"]["xaxis"]["range"]
    assert -25 < xr[0] < -5 and 33 < xr[1] < 45  # crown wear ±~12 mm, gauge corner at ~32 mm lateral
    # against the tonnage, then the inner rail (crown wear only)
    page.page.click("#rail-x-switch button[data-x='tonnage']")
    page.page.wait_for_function("() => document.body.dataset.railX === 'tonnage'")
    w3 = next(t for t in page.figure("wear-rail-chart")["data"] if t["meta"]["measure"] == "w3_mm")
    assert w3["x"][-1] > 1e6 and "[t]" in _title(page.figure("wear-rail-chart")["layout"], "xaxis")
    page.page.select_option("#rail-select", "R300_right_right")
    page.page.wait_for_function("() => document.body.dataset.rail === 'R300_right_right'")
    inner = {t["meta"]["measure"]: t["y"][-1] for t in page.figure("wear-rail-chart")["data"]}
    assert inner["w3_mm"] < 0.01 and inner["w1_mm"] == pytest.approx(0.3, abs=0.01)
    assert page.figure("rail-profile-chart")["data"][1]["meta"]["rail"] == "R300_right_right"
    assert "W1 0.30 mm" in page.page.text_content("#rail-status")
    page.width_fits()
    page.shot(tmp_path, "dashboard-wear.png", artifact_dir)
    assert page.errors == [], page.errors


def test_run_page_channel_chainage_and_q_over_p_intervals(page, demo, tmp_path, artifact_dir):
    from sqlalchemy import select

    from backend.simulations.models import SimulationRun

    with demo["factory"]() as session:
        run_id = session.scalar(select(SimulationRun.id).where(SimulationRun.sweep_id == demo["sweep_id"],
                                                               SimulationRun.state == "new-new",
                                                               SimulationRun.speed_kmh == 25.0))
    load = page.open(f"/static/run.html?id={run_id}")
    _report("run", load)
    ch = page.figure("channel-chart")
    assert [t["name"] for t in ch["data"]] == ["car 3 axle 1 left", "car 3 axle 1 right", "car 3 axle 2 left", "car 3 axle 2 right"]
    assert max(ch["data"][0]["y"]) == pytest.approx(60.0, rel=1e-3)  # Q peak P0/2 = 60 kN
    assert _title(ch["layout"], "yaxis") == "lateral wheel force Q [kN]" and _title(ch["layout"], "xaxis") == "time [s]"
    qp = page.figure("qp-chart")
    climbs = [s for s in qp["layout"]["shapes"] if s["type"] == "rect"]
    assert len(climbs) == 1 and climbs[0]["fillcolor"].startswith("rgba(180,35,24")  # longer than 15 ms: red
    assert climbs[0]["x0"] == pytest.approx(0.71, abs=0.01)
    assert any(s["type"] == "line" and s["y0"] == 0.8 for s in qp["layout"]["shapes"])
    # another channel, then against chainage
    page.page.select_option("#channel-select", "body_acceleration_lateral")
    page.page.wait_for_function("() => document.body.dataset.channel === 'body_acceleration_lateral'")
    body = page.figure("channel-chart")
    assert len(body["data"]) == 3 and "[m/s²]" in _title(body["layout"], "yaxis")
    page.page.click("#x-switch button[data-x='chainage']")
    page.page.wait_for_function("() => document.body.dataset.x === 'chainage'")
    page.page.wait_for_function("() => document.getElementById('qp-chart').layout.xaxis.title.text === 'chainage [m]'")
    qp2 = page.figure("qp-chart")
    rect = next(s for s in qp2["layout"]["shapes"] if s["type"] == "rect")
    assert rect["x0"] == pytest.approx(32.0 + 25 / 3.6 * 0.71, abs=0.2)  # wheelset 1 chainage at the pulse [m]
    page.width_fits()
    page.shot(tmp_path, "dashboard-run.png", artifact_dir)
    assert page.errors == [], page.errors


def test_wheel_page_adds_predicted_profiles_and_trajectory(page, tmp_path, artifact_dir):
    load = page.open("/static/wheel.html?id=1", "body[data-forecast='1']")
    _report("wheel", load)
    overlay = page.figure("profile-chart")["data"]
    names = [t["name"] for t in overlay]
    assert names[0] == "S1002 reference" and names[-3:] == [
        "predicted: +30 000 km (110 000 km)", "predicted: +60 000 km (140 000 km)", "predicted: +90 000 km (170 000 km)"]
    trend = {t["name"]: t for t in page.figure("trend-chart")["data"]}
    sd = trend["Sd predicted [mm]"]
    assert sd["x"] == [80000, 110000, 140000, 170000]
    assert sd["y"][0] == pytest.approx(34.3461, abs=1e-3)  # starts at the latest measurement
    assert trend["Sd [mm]"]["x"] == [20000, 50000, 80000]
    assert page.page.get_attribute("#forecast-links a.forecast-link", "href").startswith("/static/wear.html?forecast=1")
    page.width_fits()
    page.shot(tmp_path, "dashboard-wheel.png", artifact_dir)
    page.page.click("#forecast-links a.forecast-link")  # wheel → its forecast
    page.page.wait_for_selector("body[data-wheel='axle1_left']")
    assert "/static/wear.html?forecast=1" in page.page.url
    assert page.errors == [], page.errors


def test_jobs_page_forms_and_list(page, demo, tmp_path, artifact_dir):
    """Without a worker: the forms are filled from the stored lines and wheels; a bad entry is
    refused in words before anything is sent; a submitted forecast appears queued with its bar;
    a failed job shows its error text."""
    from backend.jobs import service as jobs
    from backend.jobs.models import JobStatus

    with demo["factory"]() as session:
        failed = jobs.create(session, kind="sweep", params={})
        session.commit()
        jobs.fail(session, job_id=failed.id, error="sweep case state 'new-new', 25 km/h: the solution diverged",
                  from_statuses=(JobStatus.queued,))
    load = page.open("/static/jobs.html")
    _report("jobs", load)
    lines = page.page.eval_on_selector_all("#sw-line option", "els => els.map(e => e.textContent)")
    assert any(t.startswith("zhou2023-yard") for t in lines)
    assert page.page.input_value("#fc-line") == page.page.eval_on_selector(
        "#fc-line option:checked", "e => e.value") and "ding2022-line" in page.page.text_content("#fc-line option:checked")
    assert page.page.locator("#fc-wheel option").count() == 8  # new profile + 7 measured wheels
    page.page.fill("#sw-speeds", "10, fast")
    page.page.click("#sweep-form button[type=submit]")
    assert "speeds: give positive numbers" in page.page.text_content("#sweep-form .form-status")
    page.page.select_option("#fc-wheel", "1")
    page.page.click("#forecast-form button[type=submit]")
    page.page.wait_for_selector("body[data-submitted]")
    job = page.page.get_attribute("body", "data-submitted")
    row = page.page.locator(f"#jobs-table tr[data-job-id='{job}']")
    assert row.get_attribute("data-kind") == "wear_forecast" and row.get_attribute("data-status") == "queued"
    assert row.locator("[role=progressbar]").get_attribute("aria-valuenow") == "0"
    bad = page.page.locator(f"#jobs-table tr[data-job-id='{failed.id}']")
    assert bad.get_attribute("data-status") == "failed"
    assert "the solution diverged" in bad.locator(".err").text_content()
    page.width_fits()
    page.shot(tmp_path, "dashboard-jobs.png", artifact_dir)
    assert page.errors == [], page.errors


def test_empty_states_say_what_to_do(browser, tmp_path_factory):
    """A fresh service without any data: each page says what to do next instead of an empty chart."""
    import uvicorn

    from backend.config import Settings
    from backend.database import run_migrations
    from backend.main import create_app

    settings = Settings(env="test", data_dir=tmp_path_factory.mktemp("empty"))
    settings.ensure_dirs()
    run_migrations(settings.database_url)
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    server = uvicorn.Server(uvicorn.Config(create_app(settings), host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    while not server.started:
        time.sleep(0.05)
    try:
        p = Page(browser, f"http://127.0.0.1:{port}")
        p.open("/", "body[data-fleet-ready='true']")
        assert "upload MiniProf wheel files" in p.page.text_content("#fleet-status")
        assert p.page.get_attribute("#fleet-status a", "href") == "/static/upload.html"
        for path, status in (("/static/speed.html", "#speed-status"), ("/static/wear.html", "#wear-status"),
                             ("/static/run.html", "#run-status")):
            p.open(path)
            assert p.page.get_attribute(status, "data-state") == "empty", path
            assert p.page.get_attribute(f"{status} a", "href") == "/static/jobs.html", path
        assert p.errors == [], p.errors
        p.close()
    finally:
        server.should_exit = True
        thread.join(timeout=10)


def test_api_key_banner_then_pages_work_with_the_key(browser, demo):
    """With a key stored, every request carries it (also the older pages' own fetch calls)."""
    from backend.auth import service as auth

    with demo["factory"]() as session:
        _, key = auth.create_key(session, name="browser-test", role="viewer", created_by="test")
        session.commit()
    try:
        p = Page(browser, demo["url"])
        p.open("/", "body[data-fleet-ready]")
        assert p.page.locator("#key-banner").count() == 1  # 401: the banner asks for a key
        p.page.fill("#key-input", key)
        p.page.click("#key-banner button")
        p.page.wait_for_selector("body[data-fleet-ready='true']")
        assert p.page.locator("#fleet-table tbody tr").count() == 7
        assert p.page.text_content("#api-key-button") == "API key ✓"
        p.open("/static/wheel.html?id=1", "body[data-forecast='1']")  # wheel.js's own fetch sends it
        assert p.page.locator("#history tbody tr").count() == 3
        p.close()
    finally:
        from sqlalchemy import delete

        from backend.auth.models import ApiKey

        with demo["factory"]() as session:
            session.execute(delete(ApiKey))
            session.commit()

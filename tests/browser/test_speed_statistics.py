"""The speed-limit page's per-seed distributions and the sensitivity tornado, read from the Plotly figures
(issue 22, Done when 4), on a decided sample sweep (``backend.dashboard.samples.seed_sample_sweep``: 5 seeds,
each adding 1 ms to the synthetic flange pulse, decided on the 95th percentile, sensitivity rows from the
sample's constructed effects; no dynamics run).

Expected from the sample: new-new's time above Q/P 0.8 is 4 / 8 / 12 / 24 ms at 10 / 15 / 20 / 25 km/h plus
0-4 ms over seeds 0-4 (the 95th percentile of 0..4 ms is 3.8 ms, Hyndman & Fan definition 7), against 15 ms.
"""

from __future__ import annotations

import shutil

import pytest
from browser_support import CHROMIUM, CHROMIUM_ARGS, require_chromium, serve

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    from backend.config import Settings
    from backend.dashboard.samples import seed_sample_sweep
    from backend.database import make_engine, make_session_factory, run_migrations
    from backend.main import create_app

    require_chromium()
    settings = Settings(env="test", data_dir=tmp_path_factory.mktemp("speed-stats"))
    settings.ensure_dirs()
    run_migrations(settings.database_url)
    engine = make_engine(settings.database_url)
    factory = make_session_factory(engine)
    sweep_id = seed_sample_sweep(factory, states=("new-new", "new-worn"), seeds=5, percentile=95.0, sensitivity=True)
    mixed_id = seed_sample_sweep(factory, states=("new-new",), seeds=5, friction=(("dry", "wet"), (0.6, 0.4)))
    with serve(create_app(settings)) as url:
        yield {"url": url, "sweep_id": sweep_id, "mixed_id": mixed_id}
    engine.dispose()


def test_seed_distribution_and_tornado_are_drawn(site, tmp_path, artifact_dir):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        page = browser.new_page(viewport={"width": 1366, "height": 768})
        errors: list[str] = []
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda exc: errors.append(str(exc)))
        page.goto(f"{site['url']}/static/speed.html?sweep={site['sweep_id']}", wait_until="domcontentloaded")
        page.wait_for_selector("body[data-ready='true']", timeout=20000)

        def figure(div):
            return page.evaluate(f"() => {{ const e = document.getElementById('{div}'); return {{data: e.data, layout: e.layout}}; }}")

        seeds = figure("seed-chart")
        by = {t["meta"]["panel"]: t for t in seeds["data"]}
        assert by["seeds"]["meta"]["criterion"] == "q_over_p_over_limit_s"  # the governing criterion
        at20 = sorted(y for x, y in zip(by["seeds"]["x"], by["seeds"]["y"], strict=True) if abs(x - 20) <= 1)
        assert at20 == pytest.approx([12.0, 13.0, 14.0, 15.0, 16.0], abs=0.6)  # ms, 1 ms per seed
        assert by["seeds"]["text"][:5] == [f"seed {k}" for k in range(5)]  # no friction states named
        stat = dict(zip(by["statistic"]["x"], by["statistic"]["y"], strict=True))
        assert stat[20] == pytest.approx(15.8, abs=0.6) and stat[15] == pytest.approx(11.8, abs=0.6)
        assert by["statistic"]["name"] == "95th percentile of 5 seeds"
        assert all(v == pytest.approx(15.0) for v in by["limit"]["y"])
        statement = page.text_content("#decision p.decision-statement[data-state='new-new']")
        assert "safe up to 15 km/h (95th percentile of 5 seeds)" in statement

        tornado = figure("tornado-chart")
        low, high = (next(t for t in tornado["data"] if t["meta"]["end"] == e) for e in ("low", "high"))
        params = low["meta"]["parameters"]
        assert set(params) == {"friction", "gauge", "irregularity_amplitude", "wheel_state", "rail_state",
                               "motor_attraction", "primary_yaw_stiffness", "car_load"}
        assert params[-1] == "friction"  # the widest bar on top: friction ±0.1 moves the pulse ±10 ms
        i = params.index("friction")
        # governing: time over the limit at 20 km/h, base 95th pct 15.8 ms -> margin -0.053; friction +0.1 -> 25.8 ms
        assert low["base"][i] == pytest.approx(-0.053, abs=0.04)
        assert low["base"][i] + high["x"][i] == pytest.approx((15 - 25.8) / 15, abs=0.05)
        assert low["base"][i] + low["x"][i] == pytest.approx((15 - 5.8) / 15, abs=0.05)
        row = page.locator("#sensitivity-table tr[data-parameter='friction'] td")
        assert row.nth(5).text_content() == "20 / 10"  # the safe speed moves up with less friction, down with more

        page.click("#state-switch button[data-state='new-worn']")
        page.wait_for_function("() => document.body.dataset.state === 'new-worn'")
        assert figure("seed-chart")["data"][0]["meta"]["state"] == "new-worn"
        path = tmp_path / "speed-statistics.png"
        page.screenshot(path=str(path), full_page=True)
        shutil.copy2(path, artifact_dir / "speed-statistics.png")
        assert errors == [], errors
        browser.close()


def test_each_seed_names_its_friction_state(site):
    """A sweep over friction states (dry / wet at 0.6 / 0.4): each seed's point names the state it ran
    (``FrictionMix.state_of`` of seeds 0-4)."""
    from playwright.sync_api import sync_playwright

    from backend.physics.assessment.sweep import FrictionMix

    mix = FrictionMix(("dry", "wet"), (0.6, 0.4))
    assert {mix.state_of(k) for k in range(5)} == {"dry", "wet"}
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        page = browser.new_page(viewport={"width": 1366, "height": 768})
        page.goto(f"{site['url']}/static/speed.html?sweep={site['mixed_id']}", wait_until="domcontentloaded")
        page.wait_for_selector("body[data-ready='true']", timeout=20000)
        seeds = page.evaluate("() => document.getElementById('seed-chart').data.find((t) => t.meta.panel === 'seeds')")
        assert seeds["text"][:5] == [f"seed {k}, {mix.state_of(k)}" for k in range(5)]
        browser.close()


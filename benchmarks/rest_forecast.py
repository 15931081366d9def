"""Benchmark: wall time of a wear forecast submitted over REST, as a maintenance system would.

    .venv/bin/python benchmarks/rest_forecast.py [--template lim-metro-line] [--to-km 90000]
                                                 [--report-km 30000,60000,90000] [--concurrency 2]
                                                 [--database-url URL --broker-url URL] [--keep]

Starts ``railwear run`` (the ``make run`` stack: API, worker, beat; without the demo jobs, so
nothing else runs) on a scratch data dir, the embedded default (SQLite and the file broker)
unless ``--database-url`` and ``--broker-url`` name a PostgreSQL database and a Redis broker (give
a scratch database: the forecast's rows stay in it), and ``--concurrency`` worker processes. POSTs the forecast of the shipped template (the jobs page's
``GET /api/v1/dashboard/scenario-templates``: its ``[wear]`` load cases simulated, not the quick
look) from the template's own new wheel, with the REST defaults (steps of ≤ 10 000 km and ≤ 0.1 mm
of depth), and polls the job until it ends.

Prints (no assertions): the wall time from the POST to the job's end, the mileage steps, the wall
time of every tenth of the horizon reached (from the job's progress), and Sd / qR of every wheel at
each report mileage; the reference kernel of benchmarks/dynamics.py timed before and after, and the
load average, so that the figure can be compared with one taken on a faster or slower day. The
same forecast by the CLI is ``benchmarks/wear.py``.

Target (issue 23): ≤ 3 min for 90 000 km on 2 cores.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]


def _reference_us() -> float:
    """benchmarks/wear.py's reading of the reference kernel, timed now."""
    if str(ROOT / "benchmarks") not in sys.path:
        sys.path.insert(0, str(ROOT / "benchmarks"))
    from wear import reference_kernel_us

    return reference_kernel_us()


def _mm(value: float | None) -> str:
    return "–" if value is None else f"{value:.3f}"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait_healthy(url: str, proc: subprocess.Popen, timeout_s: float) -> None:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if proc.poll() is not None:
            raise SystemExit(f"railwear run exited with {proc.returncode} before it was healthy")
        try:
            if httpx.get(f"{url}/api/v1/health", timeout=5).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(1.0)
    raise SystemExit(f"railwear run not healthy after {timeout_s:.0f} s")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--template", default="lim-metro-line", help="a shipped example's name (examples/NAME.toml)")
    ap.add_argument("--to-km", type=float, default=90000.0)
    ap.add_argument("--report-km", default="30000,60000,90000", help="comma-separated report mileages [km]")
    ap.add_argument("--concurrency", type=int, default=2, help="worker processes")
    ap.add_argument("--database-url", help="a PostgreSQL database (default: the embedded SQLite)")
    ap.add_argument("--broker-url", help="a Redis broker (with --database-url)")
    ap.add_argument("--timeout-s", type=float, default=7200.0, help="give up after this [s]")
    ap.add_argument("--keep", action="store_true", help="keep the scratch data dir (kept anyway when the job fails)")
    args = ap.parse_args(argv)
    if bool(args.database_url) != bool(args.broker_url):
        ap.error("--database-url and --broker-url go together")
    report_km = [float(k) for k in args.report_km.split(",") if k.strip()]

    ref_before = _reference_us()
    print(f"reference kernel {ref_before:.3f} µs, load average {os.getloadavg()[0]:.2f}", flush=True)
    data_dir = Path(tempfile.mkdtemp(prefix="railwear-rest-forecast-"))
    port = _free_port()
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAILWEAR_") or k == "RAILWEAR_NUMBA_CACHE_DIR"}
    env.update({"RAILWEAR_DATA_DIR": str(data_dir), "RAILWEAR_DEMO": "0", "RAILWEAR_AUTH": "off",
                "RAILWEAR_ENV": "test"})
    if args.database_url:
        env.update({"RAILWEAR_DATABASE_URL": args.database_url, "RAILWEAR_BROKER_URL": args.broker_url,
                    "RAILWEAR_QUEUE": f"bench-{port}"})
    script = shutil.which("railwear", path=str(Path(sys.executable).parent))
    cmd = ([script] if script else [sys.executable, "-m", "backend.cli"]) + [
        "run", "--port", str(port), "--concurrency", str(args.concurrency), "--no-demo"]
    print(f"scratch data dir {data_dir} (the stack's log: run.log there)", flush=True)
    log = (data_dir / "run.log").open("wb")
    # its own process group: the API, worker (and its pool) and beat are stopped with it
    proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT, cwd=ROOT, start_new_session=True)
    job: dict = {"status": "not submitted"}
    url = f"http://127.0.0.1:{port}"
    try:
        _wait_healthy(url, proc, 180.0)
        templates = httpx.get(f"{url}/api/v1/dashboard/scenario-templates", timeout=60).json()
        template = next((t for t in templates if t["name"] == args.template), None)
        if template is None:
            raise SystemExit(f"no template {args.template!r}; shipped: {[t['name'] for t in templates]}")
        body = {"scenario": {"scenario": template["scenario"], "wear": template["wear"]}, "to_km": args.to_km,
                "report_km": report_km, "synthetic": False}
        t0 = time.monotonic()
        r = httpx.post(f"{url}/api/v1/forecasts", json=body, timeout=60)
        if r.status_code != 202:
            raise SystemExit(f"POST /api/v1/forecasts: {r.status_code} {r.text}")
        accepted = r.json()
        print(f"{args.template}: forecast to {args.to_km:.0f} km over REST, {args.concurrency} worker processes, "
              f"{'PostgreSQL + Redis' if args.database_url else 'embedded (SQLite, file broker)'}", flush=True)
        tenth = 0
        while True:
            job = httpx.get(f"{url}{accepted['job_url']}", timeout=60).json()
            if job["status"] in ("succeeded", "failed", "cancelled"):
                break
            if time.monotonic() - t0 > args.timeout_s:
                raise SystemExit(f"not done after {args.timeout_s:.0f} s: {job.get('stage')}")
            reached = int((job.get("progress") or 0.0) * 10 + 1e-9)
            if reached > tenth:
                tenth = reached
                print(f"  {time.monotonic() - t0:7.1f} s  {job.get('stage')}", flush=True)
            time.sleep(2.0)
        wall = time.monotonic() - t0
        print(f"job {job['status']} after {wall:.1f} s" + (f": {job.get('error')}" if job["status"] != "succeeded"
                                                           else f", {job['result'].get('steps')} mileage steps"))
        if job["status"] == "succeeded":
            fc = httpx.get(f"{url}{accepted['result_url']}", timeout=60).json()
            print(f"outcome {fc['result'].get('outcome')}")
            for p in sorted(fc["predicted_profiles"], key=lambda p: (p["mileage_km"], p["wheel"])):
                if p["mileage_km"] in report_km:
                    m = p.get("measures") or {}
                    sd, qr = (m.get(k) for k in ("flange_thickness_mm", "qr_mm"))
                    print(f"  {p['mileage_km']:8.0f} km  {p['wheel']:12s}  Sd {_mm(sd)} mm  qR {_mm(qr)} mm")
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            pass
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)  # whatever of the group is left
        log.close()
    ok = job["status"] == "succeeded"
    if ok and not args.keep:
        shutil.rmtree(data_dir, ignore_errors=True)
    print(f"reference kernel after {_reference_us():.3f} µs (before {ref_before:.3f}), "
          f"load average {os.getloadavg()[0]:.2f}" + ("" if ok and not args.keep else f"; kept {data_dir}"))
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())

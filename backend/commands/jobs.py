"""``railwear submit`` and ``railwear jobs``: drive a running service over its REST API.

    railwear submit SCENARIO --kind sweep|simulation|wear_forecast [--speeds 10,15] [--states new-new]
                    [--to-km 90000] [--step-km 10000] [--fleet NAME] [--wait] [--json]
                    [--url http://127.0.0.1:8000] [--api-key KEY]
    railwear jobs [JOB_ID] [--kind K] [--status S] [--limit N] [--cancel] [--json] [--url ...] [--api-key ...]

SCENARIO is the CLI's TOML/JSON scenario (its ``[wear]`` table goes with it for wear forecasts);
it is sent inline and stored as a scenario row. ``--url`` defaults to ``RAILWEAR_URL`` (else
http://127.0.0.1:8000), ``--api-key`` to ``RAILWEAR_API_KEY``. Exit codes: 0 done, 1 the job
failed / the service refused, 2 bad input or the service cannot be reached.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import tomllib
import urllib.error
import urllib.request
from pathlib import Path
from typing import Any


class ServiceError(Exception):
    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


def _call(args: argparse.Namespace, method: str, path: str, body: Any = None) -> Any:
    url = args.url.rstrip("/") + path
    data = None if body is None else json.dumps(body).encode()
    headers = {"Accept": "application/json"}
    if data is not None:
        headers["Content-Type"] = "application/json"
    if args.api_key:
        headers["X-API-Key"] = args.api_key
    request = urllib.request.Request(url, data=data, method=method, headers=headers)
    try:
        with urllib.request.urlopen(request, timeout=30) as response:  # noqa: S310 (user-given URL)
            return json.loads(response.read() or b"null")
    except urllib.error.HTTPError as exc:
        try:
            detail = json.loads(exc.read()).get("detail")
        except Exception:
            detail = exc.reason
        raise ServiceError(exc.code, f"{method} {path}: {exc.code} {detail}") from None
    except (urllib.error.URLError, OSError) as exc:
        raise ServiceError(0, f"cannot reach the service at {args.url}: {exc}") from None


def _read_scenario(path: str) -> tuple[dict[str, Any], dict[str, Any] | None]:
    from backend.physics.scenario import scenario_from_dict

    p = Path(path)
    if not p.is_file():
        raise ValueError(f"{p}: scenario file not found")
    data = json.loads(p.read_bytes()) if p.suffix.lower() == ".json" else tomllib.loads(p.read_text("utf-8"))
    wear = data.pop("wear", None)
    scenario_from_dict(dict(data), str(p))  # validate here: the error names the file and field
    return data, wear


def _floats(text: str, flag: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ValueError(f"{flag}: expected comma-separated numbers, got {text!r}") from None


def _wait(args: argparse.Namespace, job_url: str) -> dict[str, Any]:
    while True:
        job = _call(args, "GET", job_url)
        if job["status"] in ("succeeded", "failed", "cancelled"):
            return job
        if not args.json:
            eta = "" if job.get("eta_s") is None else f", eta {job['eta_s']:.0f} s"
            print(f"  {job['status']} {job['progress']:.0%} {job.get('stage') or ''}{eta}", file=sys.stderr)
        time.sleep(args.poll_s)


def _submit(args: argparse.Namespace) -> int:
    try:
        scenario, wear = _read_scenario(args.scenario)
        ref: dict[str, Any] = {"scenario": {"scenario": scenario, **({"wear": wear} if wear else {})}}
        if args.kind == "sweep":
            body = {**ref, "speeds_kmh": _floats(args.speeds, "--speeds"),
                    "states": [s for s in args.states.split(",") if s], "seeds": list(range(args.seeds))}
            path = "/api/v1/sweeps"
        elif args.kind == "simulation":
            body = {**ref, **({"speed_kmh": args.speed_kmh} if args.speed_kmh else {})}
            path = "/api/v1/simulations"
        else:
            body = {**ref, "to_km": args.to_km, "step_km": args.step_km, "synthetic": args.synthetic,
                    **({"fleet": args.fleet} if args.fleet else {}),
                    **({"km_per_day": args.km_per_day} if args.km_per_day else {})}
            path = "/api/v1/forecasts"
    except (ValueError, tomllib.TOMLDecodeError) as exc:
        print(f"railwear submit: {exc}", file=sys.stderr)
        return 2
    try:
        accepted = _call(args, "POST", path, body)
        out: dict[str, Any] = {"accepted": accepted}
        if args.wait:
            job = _wait(args, accepted["job_url"])
            out["job"] = job
            if accepted.get("result_url") and job["status"] == "succeeded":
                out["result"] = _call(args, "GET", accepted["result_url"])
    except ServiceError as exc:
        print(f"railwear submit: {exc}", file=sys.stderr)
        return 2 if exc.status in (0, 422) else 1
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"{accepted['kind']} job {accepted['job_id']} {accepted['status']}: {args.url.rstrip('/')}{accepted['job_url']}")
        if "job" in out:
            print(f"  {out['job']['status']}" + (f": {out['job']['error']}" if out["job"].get("error") else ""))
        if out.get("result") and args.kind == "sweep":
            for state, d in (out["result"].get("decision") or {}).items():
                if d.get("resolved") is False:
                    print(f"  {state}: not resolved: {d.get('unresolved_reason')}")
                else:
                    print(f"  {state}: safe speed {d.get('safe_speed_kmh')} km/h, governing {d.get('governing_criterion')}")
    return 1 if "job" in out and out["job"]["status"] != "succeeded" else 0


def _jobs(args: argparse.Namespace) -> int:
    try:
        if args.job_id and args.cancel:
            doc: Any = _call(args, "POST", f"/api/v1/jobs/{args.job_id}/cancel")
        elif args.job_id:
            doc = _call(args, "GET", f"/api/v1/jobs/{args.job_id}")
        else:
            query = f"?limit={args.limit}" + (f"&kind={args.kind}" if args.kind else "") + (
                f"&status={args.status}" if args.status else "")
            doc = _call(args, "GET", f"/api/v1/jobs{query}")
    except ServiceError as exc:
        print(f"railwear jobs: {exc}", file=sys.stderr)
        return 2 if exc.status == 0 else 1
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    for job in doc if isinstance(doc, list) else [doc]:
        print(f"{job['id']}  {job['kind']:<13} {job['status']:<9} {job['progress']:>4.0%}  {job.get('stage') or ''}"
              + (f"  error: {job['error'].splitlines()[0]}" if job.get("error") else ""))
    return 0


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--url", default=os.environ.get("RAILWEAR_URL", "http://127.0.0.1:8000"),
                   help="service URL (default RAILWEAR_URL or http://127.0.0.1:8000)")
    p.add_argument("--api-key", default=os.environ.get("RAILWEAR_API_KEY"), help="API key (default RAILWEAR_API_KEY)")
    p.add_argument("--json", action="store_true", help="print JSON")


def register(subparsers: Any) -> None:
    p = subparsers.add_parser("submit", help="submit a scenario as a job to a running service",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenario", metavar="SCENARIO", help="scenario TOML/JSON")
    p.add_argument("--kind", choices=("sweep", "simulation", "wear_forecast"), default="sweep")
    p.add_argument("--speeds", default="5,10,15,20,25", help="sweep speeds [km/h], comma-separated")
    p.add_argument("--states", default="new-new,new-worn,worn-worn", help="sweep wear states")
    p.add_argument("--seeds", type=int, default=1, help="sweep irregularity seeds")
    p.add_argument("--speed-kmh", type=float, default=None, help="simulation speed [km/h]")
    p.add_argument("--to-km", type=float, default=90000.0, help="forecast horizon [km]")
    p.add_argument("--step-km", type=float, default=10000.0, help="forecast mileage step [km]")
    p.add_argument("--km-per-day", type=float, default=None, help="for the estimated dates [km/day]")
    p.add_argument("--fleet", default=None, help="forecast: fleet name")
    p.add_argument("--synthetic", action="store_true", help="forecast: synthetic load cases")
    p.add_argument("--wait", action="store_true", help="wait for the job and print its result")
    p.add_argument("--poll-s", type=float, default=1.0, help=argparse.SUPPRESS)
    _common(p)
    p.set_defaults(func=_submit)
    j = subparsers.add_parser("jobs", help="list jobs of a running service, show or cancel one")
    j.add_argument("job_id", nargs="?", default=None)
    j.add_argument("--kind", default=None)
    j.add_argument("--status", default=None)
    j.add_argument("--limit", type=int, default=20)
    j.add_argument("--cancel", action="store_true", help="cancel JOB_ID")
    _common(j)
    j.set_defaults(func=_jobs)

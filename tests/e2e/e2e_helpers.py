"""Drive ``railwear run`` as a subprocess (used by the e2e and browser tests)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path
from typing import Any


def stack_env(name: str, request: Any, prefix: str) -> dict[str, str]:
    """The environment of a ``railwear run`` without the demo: the embedded default, or (``name``
    "postgres") a PostgreSQL database of its own (named from ``prefix``) and Redis."""
    env = {"RAILWEAR_DEMO": "0", "RAILWEAR_ENV": "test"}
    if name == "embedded":
        return env
    _, redis_url = request.getfixturevalue("postgres_urls")
    database = request.getfixturevalue("make_postgres_database")(prefix)
    return {**env, "RAILWEAR_DATABASE_URL": database.url, "RAILWEAR_BROKER_URL": redis_url,
            "RAILWEAR_QUEUE": database.name}


def find_free_port() -> int:
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def railwear_command() -> list[str]:
    script = shutil.which("railwear", path=str(Path(sys.executable).parent))
    return [script] if script else [sys.executable, "-m", "backend.cli"]


def processes_using(data_dir: Path) -> list[tuple[int, str]]:
    """Processes whose environment names ``data_dir`` as RAILWEAR_DATA_DIR (children of a run)."""
    marker = f"RAILWEAR_DATA_DIR={data_dir}".encode()
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            if marker in (entry / "environ").read_bytes().split(b"\0"):
                cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
                state = (entry / "stat").read_text().split(")")[-1].split()[0]
                if state != "Z":
                    found.append((int(entry.name), cmdline))
        except (FileNotFoundError, ProcessLookupError, PermissionError):
            continue
    return found


class RailwearRun:
    """``railwear run --data-dir D --port P`` in its own session, with its output in D/run.log."""

    def __init__(self, data_dir: Path, env: dict[str, str], shutdown_timeout_s: float = 10.0) -> None:
        self.data_dir = data_dir
        self.port = find_free_port()
        self.env = env
        self.shutdown_timeout_s = shutdown_timeout_s
        self.log_path = data_dir.parent / f"{data_dir.name}-run-{self.port}.log"
        self.process: subprocess.Popen[bytes] | None = None
        self.url = f"http://127.0.0.1:{self.port}"

    def start(self) -> RailwearRun:
        argv = railwear_command() + ["run", "--data-dir", str(self.data_dir), "--port", str(self.port)]
        argv += ["--shutdown-timeout", str(self.shutdown_timeout_s)]
        with open(self.log_path, "ab") as log:
            self.process = subprocess.Popen(
                argv,
                env=self.env,
                stdout=log,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
                start_new_session=True,
            )
        self.started = time.monotonic()
        return self

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")

    def request(self, method: str, path: str, body: dict[str, Any] | None = None) -> tuple[int, Any]:
        data = json.dumps(body).encode() if body is not None else None
        request = urllib.request.Request(self.url + path, data=data, method=method)
        request.add_header("Content-Type", "application/json")
        try:
            with urllib.request.urlopen(request, timeout=10) as response:
                return response.status, json.load(response)
        except urllib.error.HTTPError as exc:
            return exc.code, json.load(exc)

    def wait_healthy(self, timeout_s: float = 120.0) -> float:
        assert self.process is not None
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise AssertionError(
                    f"railwear run exited with {self.process.returncode}:\n{self.log()[-4000:]}"
                )
            try:
                status, body = self.request("GET", "/api/v1/health")
                if status == 200 and body["status"] == "ok":
                    return time.monotonic() - self.started
            except (urllib.error.URLError, OSError, ValueError):
                pass
            time.sleep(0.1)
        raise AssertionError(f"not healthy after {timeout_s} s:\n{self.log()[-4000:]}")

    def wait_log(self, text: str, timeout_s: float = 30.0) -> str:
        """The run's log once it holds ``text`` (the parent prints its lines after its children
        answer, so a line may come a moment after /health does); AssertionError after ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while True:
            log = self.log()
            if text in log:
                return log
            if time.monotonic() > deadline or (self.process is not None and self.process.poll() is not None):
                raise AssertionError(f"{text!r} not in the log after {timeout_s} s:\n{log[-4000:]}")
            time.sleep(0.05)

    def wait_job(self, job_id: str, statuses: tuple[str, ...], timeout_s: float = 60.0) -> dict[str, Any]:
        deadline = time.monotonic() + timeout_s
        while True:
            status, job = self.request("GET", f"/api/v1/jobs/{job_id}")
            assert status == 200, job
            if job["status"] in statuses:
                return job  # type: ignore[no-any-return]
            if time.monotonic() > deadline:
                raise AssertionError(
                    f"job {job_id} still {job['status']} after {timeout_s} s:\n{self.log()[-4000:]}"
                )
            time.sleep(0.02)

    def stop(self, signum: int = signal.SIGTERM, timeout_s: float = 60.0) -> int:
        assert self.process is not None
        if self.process.poll() is None:
            self.process.send_signal(signum)
        return self.process.wait(timeout=timeout_s)

    def kill_leftovers(self) -> None:
        if self.process is not None and self.process.poll() is None:
            self.process.kill()
            self.process.wait()
        for pid, _ in processes_using(self.data_dir):
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass

"""Session-wide test setup: an isolated ROS 2 domain and a helper-process spawner.

The environment is fixed at import time (before any test module can import rclpy), and lives
in ``os.environ`` so every subprocess a test starts inherits the same isolated domain.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]


def _session_domain_id() -> int:
    """1..100 from the pid, so concurrent pytest sessions on one machine rarely share a domain.

    An explicit ``YIELDPRED_TEST_DOMAIN_ID`` wins (e.g. to pin a CI job).
    """
    pinned = os.environ.get("YIELDPRED_TEST_DOMAIN_ID")
    if pinned:
        return int(pinned)
    return os.getpid() % 100 + 1


os.environ["ROS_DOMAIN_ID"] = str(_session_domain_id())
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_LOCALHOST_ONLY", None)  # deprecated in Jazzy; would conflict with the above
os.environ["MPLBACKEND"] = "Agg"
os.environ["PYTHONUNBUFFERED"] = "1"
# Subprocesses import the working tree, not the installed copy.
_pp = os.environ.get("PYTHONPATH", "")
if str(REPO_ROOT) not in _pp.split(os.pathsep):
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO_ROOT), _pp) if p)


def pytest_report_header(config: pytest.Config) -> str:
    return f"ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']} (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST)"


class HelperProcess:
    """A child python process started by a test; stopped (SIGINT, then SIGKILL) at teardown."""

    def __init__(self, popen: subprocess.Popen[str], argv: Sequence[str]) -> None:
        self.popen = popen
        self.argv = list(argv)

    @property
    def pid(self) -> int:
        return self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    def wait(self, timeout: float) -> int:
        return self.popen.wait(timeout=timeout)

    def communicate(self, timeout: float) -> tuple[str, str]:
        out, err = self.popen.communicate(timeout=timeout)
        return out or "", err or ""

    def stop(self, timeout: float = 10.0) -> tuple[int, str, str]:
        """SIGINT (what Ctrl-C sends), wait, then SIGKILL; returns (returncode, stdout, stderr)."""
        if self.popen.poll() is None:
            self.popen.send_signal(signal.SIGINT)
        try:
            out, err = self.popen.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            out, err = self.popen.communicate(timeout=5.0)
        return self.popen.returncode, out or "", err or ""


SpawnFn = Callable[..., HelperProcess]


@pytest.fixture
def spawn() -> Iterator[SpawnFn]:
    """Start ``venv-python ARGS...`` with the repo root as cwd and on PYTHONPATH.

    ``spawn("-m", "yieldpred_ros.cli", "run", ...)`` or ``spawn("-c", code)``; ``env`` adds
    variables. Uses ``sys.executable`` (the venv python) so the ROS wheels' library path
    bootstrap applies. Every process still running at teardown is stopped.
    """
    started: list[HelperProcess] = []

    def _spawn(*args: str, env: Mapping[str, str] | None = None) -> HelperProcess:
        full_env = dict(os.environ)
        if env:
            full_env.update(env)
        argv = [sys.executable, *args]
        popen = subprocess.Popen(
            argv,
            cwd=REPO_ROOT,
            env=full_env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        proc = HelperProcess(popen, argv)
        started.append(proc)
        return proc

    yield _spawn
    for proc in started:
        proc.stop(timeout=5.0)


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO_ROOT

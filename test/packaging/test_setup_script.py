"""`make setup` stops with a sentence, not a cmake trace, when build tools are missing."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _bin_dir_without(tmp_path: Path, missing: set[str]) -> Path:
    """A PATH directory with the tools setup_env.sh uses before its checks, minus `missing`."""
    bindir = tmp_path / "bin"
    bindir.mkdir()
    python = Path(sys.base_prefix) / "bin" / "python3"
    (bindir / "python3").symlink_to(python)
    for tool in ("bash", "dirname", "cat", "sha256sum", "cut", "cmake", "g++", "make"):
        found = shutil.which(tool)
        if tool not in missing and found:
            (bindir / tool).symlink_to(found)
    return bindir


@pytest.mark.parametrize("missing", [{"cmake"}, {"g++"}, {"cmake", "g++"}])
def test_setup_names_missing_build_tools(tmp_path: Path, missing: set[str]) -> None:
    env = {"PATH": str(_bin_dir_without(tmp_path, missing)), "HOME": os.environ.get("HOME", "/root")}
    result = subprocess.run(
        [shutil.which("bash") or "/bin/bash", str(REPO / "tools" / "setup_env.sh")],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert result.returncode != 0
    for tool in missing:
        assert tool in result.stderr
    assert "apt-get install cmake g++" in result.stderr
    assert "CMake Error" not in result.stderr + result.stdout


def test_setup_rejects_wrong_python(tmp_path: Path) -> None:
    fake = tmp_path / "python3.9"
    fake.write_text("#!/bin/sh\necho 3.9\n")
    fake.chmod(0o755)
    result = subprocess.run(
        ["bash", str(REPO / "tools" / "setup_env.sh")],
        env={**os.environ, "PYTHON": str(fake)},
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert result.returncode != 0
    assert "Python 3.11 is required" in result.stderr

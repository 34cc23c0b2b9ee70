"""The set-up path a new user meets: Makefile messages and the CI entry point."""

from __future__ import annotations

import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_make_without_suitable_python_says_why(tmp_path):
    r = subprocess.run(["make", "-C", str(ROOT), "venv", "PYTHON=python-does-not-exist",
                        f"VENV={tmp_path / 'v'}"], capture_output=True, text=True)
    assert r.returncode != 0
    assert "not found" in r.stderr and "3.11" in r.stderr


def test_make_with_wrong_python_version_says_why(tmp_path):
    r = subprocess.run(["make", "-C", str(ROOT), "venv", "PYTHON=python3.12" if
                        subprocess.run(["which", "python3.12"], capture_output=True).returncode == 0
                        else "/bin/false", f"VENV={tmp_path / 'v'}"], capture_output=True, text=True)
    assert r.returncode != 0 and "3.11" in r.stderr


def test_ci_runs_make_test():
    text = (ROOT / ".ci" / "run").read_text()
    assert "make test" in text and "set -e" in text

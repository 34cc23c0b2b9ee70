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
    fake = tmp_path / "python3.10"  # answers like a Python 3.10 to the Makefile's two checks
    fake.write_text("#!/bin/sh\ncase \"$2\" in *platform*) echo 3.10.13 ;; *) exit 1 ;; esac\n")
    fake.chmod(0o755)
    r = subprocess.run(["make", "-C", str(ROOT), "venv", f"PYTHON={fake}", f"VENV={tmp_path / 'v'}"],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "3.10.13" in r.stderr and "3.11, 3.12 or 3.13" in r.stderr
    assert not (tmp_path / "v").exists()


def test_make_accepts_python_3_12_and_3_13(tmp_path):
    for version, ok in (("3.12.1", 0), ("3.13.0", 0), ("3.14.0", 1)):
        fake = tmp_path / f"python{version}"  # passes or fails the version check, then cannot make a venv
        fake.write_text(f"#!/bin/sh\ncase \"$2\" in *platform*) echo {version} ;; *version_info*) exit {ok} ;; "
                        "*) echo no-venv-here >&2; exit 3 ;; esac\n")
        fake.chmod(0o755)
        r = subprocess.run(["make", "-C", str(ROOT), "venv", f"PYTHON={fake}", f"VENV={tmp_path / 'v'}"],
                           capture_output=True, text=True)
        assert r.returncode != 0
        assert ("need 3.11, 3.12 or 3.13" in r.stderr) == bool(ok), (version, r.stderr)


def test_ci_runs_make_test():
    text = (ROOT / ".ci" / "run").read_text()
    assert "make test" in text and "set -e" in text
    assert 'make PYTHON="$py312" VENV=.venv312 venv' in text and ".venv312/bin/python -m pytest" in text

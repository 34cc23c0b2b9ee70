"""The library declares compatible ranges; constraints.txt pins exactly what make and CI install."""

from __future__ import annotations

import re
import subprocess
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _requirements() -> list[str]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    reqs = list(project["dependencies"])
    for extra in project.get("optional-dependencies", {}).values():
        reqs += extra
    return reqs


def test_dependencies_are_ranges_not_exact_pins():
    exact = [r for r in _requirements() if "==" in r]
    assert not exact, f"exact pins in pyproject.toml (put them in constraints.txt): {exact}"
    unbounded = [r for r in _requirements() if "<" not in r]
    assert not unbounded, f"dependencies without an upper bound: {unbounded}"


def test_constraints_pin_every_dependency_exactly():
    pins = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            name, _, version = line.partition("==")
            assert version, f"constraints.txt: {line!r} is not NAME==VERSION"
            pins[_norm(name)] = version
    from packaging.requirements import Requirement

    for text in _requirements():
        req = Requirement(text)
        name = _norm(req.name)
        assert name in pins, f"{name} is not pinned in constraints.txt"
        assert req.specifier.contains(pins[name], prereleases=True), \
            f"constraints.txt pins {name}=={pins[name]}, outside pyproject's {req.specifier}"


def test_make_installs_with_the_constraints():
    r = subprocess.run(["make", "-C", str(ROOT), "-n", "-p", "help"], capture_output=True, text=True)
    assert re.search(r"^PIP_CONSTRAINT :?= .*constraints\.txt$", r.stdout, re.M), "the Makefile does not export it"

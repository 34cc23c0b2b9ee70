"""Every `brush-sim` and `brush-cell` command (nested ones included) answers --help; an unknown
command is an argparse error (exit 2), not a traceback. Bad values per command: each part's tests."""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest

from brush_nodes.cli import build_parser as cell_parser
from brush_sim.cli import build_parser as sim_parser


def _commands(parser: argparse.ArgumentParser, prefix: tuple[str, ...] = ()):
    """(argv prefix, parser) of every command below ``parser``, depth first."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield prefix + (name,), sub
                yield from _commands(sub, prefix + (name,))


SIM = list(_commands(sim_parser()))
CELL = list(_commands(cell_parser()))


def test_the_command_lists_are_complete():
    sim = {argv[0] for argv, _ in SIM}
    cell = {argv[0] for argv, _ in CELL}
    assert {"bench", "demo", "detect", "filament", "pattern", "replay-twin", "run", "scan-synth",
            "scene", "sweep"} <= sim
    assert {"bag", "bench", "demo", "launch", "node", "nodes", "play", "record"} <= cell
    assert ("bench", "mechanics") in {argv for argv, _ in SIM}


@pytest.mark.parametrize("argv, parser", SIM + CELL, ids=[" ".join(a) for a, _ in SIM + CELL])
def test_help_of_every_command(argv, parser, capsys):
    with pytest.raises(SystemExit) as info:
        parser.parse_args(["--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage:") and argv[-1] in out.splitlines()[0]


@pytest.mark.parametrize("tool", ["brush_sim.cli", "brush_nodes.cli"])
def test_console_entry_points_answer_help_and_refuse_unknown_commands(tool):
    r = subprocess.run([sys.executable, "-m", tool, "--help"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "COMMAND" in r.stdout
    r = subprocess.run([sys.executable, "-m", tool, "no-such-command"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2 and "invalid choice: 'no-such-command'" in r.stderr
    assert "Traceback" not in r.stderr


def test_gpu_bundle_refuses_bad_arguments_before_downloading(tmp_path):
    """brush_sim/bench/gpu_bundle.sh (docs/gpu.md): an unknown flag and a folder that is not the
    project root exit 2 with a message, before anything is downloaded."""
    import pathlib
    import subprocess

    script = pathlib.Path(__file__).resolve().parents[1] / "brush_sim" / "bench" / "gpu_bundle.sh"
    bad = subprocess.run(["bash", str(script), "--bogus"], capture_output=True, text=True, cwd=tmp_path)
    assert bad.returncode == 2 and "unknown argument --bogus" in bad.stderr
    root = subprocess.run(["bash", str(script)], capture_output=True, text=True, cwd=tmp_path)
    assert root.returncode == 2 and "constraints.txt not found" in root.stderr
    assert not (tmp_path / ".gpu").exists()

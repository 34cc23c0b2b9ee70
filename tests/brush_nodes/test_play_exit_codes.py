"""`brush-cell play` exits non-zero with one line when the bag is unreadable, selects nothing, or
loses messages to damage."""

import subprocess
import sys

import pytest

from tests.brush_msgs_py import _damaged

pytestmark = pytest.mark.ros


def _play(*args):
    return subprocess.run([sys.executable, "-m", "brush_nodes.cli", "play", *map(str, args), "--delay", "0"],
                          capture_output=True, text=True, timeout=120)


def test_play_failures_exit_1_with_one_line(tmp_path):
    r = _play(_damaged.random_bytes(tmp_path / "random.mcap"))
    assert r.returncode == 1 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "not an MCAP file" in r.stderr
    good = _damaged.sound_bag(tmp_path / "good")
    r = _play(good, "--topics", "/nothing")
    assert r.returncode == 1 and r.stderr.strip().endswith("nothing to play (no topic selected)"), r.stderr
    corrupt, lost = _damaged.corrupt_chunk(good, tmp_path / "corrupt")
    r = _play(corrupt, "-r", "50")
    assert r.returncode == 1, r.stderr
    assert f"published {_damaged.MESSAGES - lost} messages" in r.stderr
    assert r.stderr.strip().splitlines()[-1].startswith("failed: ") and f"{lost} messages lost" in r.stderr

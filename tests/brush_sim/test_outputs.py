"""brush_sim.outputs: output folders made on demand, unusable paths as one-line UserErrors."""

from __future__ import annotations

import pytest

from brush_sim.cli import main
from brush_sim.errors import UserError
from brush_sim.outputs import output_dir, output_file


def test_output_dir_and_file_make_missing_folders(tmp_path):
    d = output_dir(tmp_path / "a" / "b")
    assert d.is_dir()
    f = output_file(tmp_path / "c" / "d" / "x.csv")
    assert f.parent.is_dir() and not f.exists()  # the folder is made, the file is not


def test_unusable_paths_say_which_and_why(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("a file where a folder should be")
    with pytest.raises(UserError, match=f"--out {blocker / 'sub'}: cannot create the folder"):
        output_dir(blocker / "sub", what="--out")
    with pytest.raises(UserError, match=f"plot {blocker / 'x.png'}: cannot create its folder {blocker}"):
        output_file(blocker / "x.png", what="plot")
    with pytest.raises(UserError, match="is a folder; expected a file name"):
        output_file(tmp_path, what="plot")


def test_commands_refuse_an_unwritable_output_before_working(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    small = ["--set", "tool.filament_count=100", "--set", "tool.width=0.004"]
    assert main(["pattern", "square", *small, "--out", str(blocker / "p.csv")]) == 2
    assert f"pattern CSV {blocker / 'p.csv'}: cannot create its folder" in capsys.readouterr().err
    # checked before the benchmark runs
    assert main(["bench", "mechanics", "--quick", "--skip-accuracy", "--results", str(blocker / "b.md")]) == 2
    assert f"--results {blocker / 'b.md'}: cannot create its folder" in capsys.readouterr().err

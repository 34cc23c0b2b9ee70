"""`brush-sim run`, `sweep` and `bench fidelity`: bad input is one line on stderr, exit 2, found before
any output folder is made or any simulation starts (no traceback, no half-written sweep)."""

from __future__ import annotations

import pytest

from brush_sim.cli import main


def _err(capsys, args: list[str]) -> str:
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


def test_grid_values_parse_as_scene_values():
    from brush_sim.commands.sweep import parse_grid

    # 1e-3 is a float as in the scene files (plain YAML 1.1 would keep the string '1e-3')
    grid = parse_grid(["process.infeed=1e-3,2.5E-3", "model.contact_geometry=capsule,x", "tool.filament_count=800"])
    assert grid == [("process.infeed", [0.001, 0.0025]), ("model.contact_geometry", ["capsule", "x"]),
                    ("tool.filament_count", [800])]


@pytest.mark.parametrize("grid, says", [
    ("process.no_such_key=1,2", "process.no_such_key"),  # unknown key
    ("process.infeed=0.001,-0.002", "process.infeed"),  # the second grid point is invalid
])
def test_sweep_validates_every_grid_point_before_making_the_folder(tmp_path, capsys, grid, says):
    out = tmp_path / "sweep"
    err = _err(capsys, ["sweep", "seed1_round_brush", "--grid", grid, "--out", str(out)])
    assert says in err and "brush-sim sweep: error:" in err
    assert not out.exists()


@pytest.mark.parametrize("command", [["run"], ["sweep", "--grid", "process.infeed=0.001"]])
def test_unknown_device_is_a_user_error(tmp_path, capsys, command):
    out = tmp_path / "o"
    err = _err(capsys, command[:1] + ["seed1_round_brush"] + command[1:] + ["--device", "tpu", "--out", str(out)])
    assert "--device tpu" in err and "cpu" in err  # names the devices this machine has
    assert not out.exists()


def test_bench_fidelity_unknown_device_is_a_user_error(tmp_path, capsys):
    err = _err(capsys, ["bench", "fidelity", "--device", "tpu", "--plot", str(tmp_path / "f.png")])
    assert "--device tpu" in err


@pytest.mark.parametrize("command", ["run", "sweep"])
@pytest.mark.parametrize("max_time", ["0", "-0.01"])
def test_non_positive_max_time_is_refused(tmp_path, capsys, command, max_time):
    out = tmp_path / "o"
    extra = ["--grid", "process.infeed=0.001"] if command == "sweep" else []
    err = _err(capsys, [command, "seed1_round_brush", *extra, "--max-time", max_time, "--out", str(out)])
    assert "--max-time" in err and "positive" in err
    assert not out.exists()


def test_unusable_out_fails_before_the_run(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    # a file where the output folder's parent should be: mkdir fails
    # (a tiny scene and sim time, so that a regression costs seconds, not a full run)
    err = _err(capsys, ["run", "seed1_round_brush", "--set", "tool.filament_count=50", "--set",
                        "model.elements_per_filament=2", "--max-time", "1e-6", "--out", str(blocker / "out")])
    assert str(blocker / "out") in err and "cannot create the folder" in err

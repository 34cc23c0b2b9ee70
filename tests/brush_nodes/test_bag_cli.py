"""`brush-cell bag info|check|recover` on good and damaged bags (exit codes and messages)."""

from __future__ import annotations

from brush_nodes.cli import main
from tests.brush_nodes._bagdata import write_sample_bag


def test_info_check_recover(tmp_path, capsys):
    bag = tmp_path / "cli"
    msgs = write_sample_bag(bag, chunk_size=4096)
    assert main(["bag", "info", str(bag)]) == 0
    out = capsys.readouterr().out
    assert f"Messages:    {len(msgs)}" in out and "indexed" in out
    assert "/c/dynamometer/wrench" in out and "geometry_msgs/msg/WrenchStamped" in out
    assert "1000.00 Hz" in out  # 200 wrenches 1 ms apart
    assert main(["bag", "check", str(bag)]) == 0
    assert f"OK: rosbags read and deserialized {len(msgs)} messages" in capsys.readouterr().out

    f = bag / "cli_0.mcap"
    cut = tmp_path / "cut" / "cut_0.mcap"
    cut.parent.mkdir()
    cut.write_bytes(f.read_bytes()[: f.stat().st_size // 2])
    assert main(["bag", "info", str(cut.parent)]) == 1  # a damaged bag: info lists its problems, exits 1
    out = capsys.readouterr().out
    assert "NOT indexed" in out and "Problems:" in out and "truncated" in out
    assert main(["bag", "check", str(cut.parent)]) == 1
    out = capsys.readouterr().out
    assert "PROBLEMS" in out and "no metadata.yaml" in out
    assert main(["bag", "recover", str(cut.parent), "-o", str(tmp_path / "fixed")]) == 0
    assert "recovered" in capsys.readouterr().out
    assert main(["bag", "check", str(tmp_path / "fixed")]) == 0


def test_bad_paths_are_user_errors(tmp_path, capsys):
    assert main(["bag", "info", str(tmp_path / "nope")]) == 2
    assert "no such file or directory" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main(["bag", "check", str(tmp_path / "empty")]) == 2
    assert "holds no .mcap file" in capsys.readouterr().err
    (tmp_path / "x.txt").write_text("hi")
    assert main(["bag", "info", str(tmp_path / "x.txt")]) == 2


def test_play_and_record_bad_options_are_user_errors(tmp_path, capsys):
    bag = tmp_path / "cli"
    write_sample_bag(bag)
    assert main(["play", str(bag), "-e", "["]) == 2
    assert "--regex '[' is not a valid regex" in capsys.readouterr().err
    assert main(["play", str(bag), "-x", "("]) == 2
    assert "--exclude-regex '(' is not a valid regex" in capsys.readouterr().err
    (tmp_path / "a_file").write_text("not a directory")
    out = tmp_path / "a_file" / "bag"
    assert main(["record", "-o", str(out), "--duration", "0.1", "/x"]) == 2
    assert f"bag path {out}: cannot create the directory" in capsys.readouterr().err
    # --stats-json is checked before recording, not after
    stats = tmp_path / "a_file" / "stats.json"
    assert main(["record", "-o", str(tmp_path / "r"), "--duration", "0.1", "--stats-json", str(stats), "/x"]) == 2
    assert f"--stats-json {stats}: cannot create its folder" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()

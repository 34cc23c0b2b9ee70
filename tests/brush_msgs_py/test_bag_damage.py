"""Damaged bags: what the own reader recovers beyond the mcap library's reader, and the honest
exit codes of `brush-cell bag info|check|recover` (ROS-free; the commands run in-process)."""

import pytest

from tests.brush_msgs_py import _damaged


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp("damage")
    good = _damaged.sound_bag(root / "good")
    corrupt, in_chunk = _damaged.corrupt_chunk(good, root / "corrupt")
    return {"good": good, "corrupt": corrupt, "in_chunk": in_chunk,
            "badmeta": _damaged.broken_metadata(good, root / "badmeta"),
            "random": _damaged.random_bytes(root / "random.mcap"), "root": root}


def test_own_reader_skips_a_corrupt_chunk_where_mcaps_reader_stops(bags):
    from mcap.reader import make_reader

    from brush_msgs_py.bag.reader import BagReader

    f = bags["corrupt"] / "corrupt_0.mcap"
    n_mcap = 0
    with open(f, "rb") as fh, pytest.raises(Exception):  # noqa: B017 - any decode error
        for _ in make_reader(fh).iter_messages():
            n_mcap += 1
    ours = sum(1 for _ in BagReader(bags["corrupt"]).messages())
    assert n_mcap < _damaged.MESSAGES // 2 + bags["in_chunk"]  # mcap stops at the damage
    assert ours == _damaged.MESSAGES - bags["in_chunk"]  # every other chunk is read


def test_info_counts_lost_messages_and_exits_1(bags, capsys):
    from brush_nodes.cli import main

    assert main(["bag", "info", str(bags["good"])]) == 0
    assert main(["bag", "info", str(bags["corrupt"])]) == 1
    out = capsys.readouterr()
    lost = bags["in_chunk"]
    assert f"{_damaged.MESSAGES - lost} readable, {lost} lost in corrupted chunks" in out.out
    assert f"{lost} messages lost" in out.err


def test_info_reports_a_broken_metadata_yaml(bags, capsys):
    from brush_nodes.cli import main

    assert main(["bag", "info", str(bags["badmeta"])]) == 1
    assert "metadata.yaml: unreadable (line 2)" in capsys.readouterr().out


@pytest.mark.parametrize("action", ["info", "check", "recover"])
def test_random_bytes_fail_in_one_line_and_recover_writes_nothing(bags, capsys, action):
    from brush_nodes.cli import main

    out = bags["root"] / f"rec_{action}"
    argv = ["bag", action, str(bags["random"])] + (["-o", str(out)] if action == "recover" else [])
    assert main(argv) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not an MCAP file" in err[0], err
    assert not out.exists()


def test_recover_keeps_what_is_readable(bags, capsys):
    from brush_msgs_py.bag.reader import BagReader
    from brush_nodes.cli import main

    out = bags["root"] / "recovered"
    assert main(["bag", "recover", str(bags["corrupt"]), "-o", str(out)]) == 0
    s = BagReader(out).summary()
    assert s.message_count == _damaged.MESSAGES - bags["in_chunk"] and not s.problems

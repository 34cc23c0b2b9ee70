"""Bags record their provenance in the rosbag2 metadata's custom data; copies keep the source's."""

import json

import yaml

from tests.brush_msgs_py import _damaged


def _custom(bag):
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return info["custom_data"]


def test_metadata_custom_data_holds_the_provenance(tmp_path):
    from brush_msgs_py.bag.inspect import recover_bag
    from brush_msgs_py.bag.reader import BagReader

    bag = _damaged.sound_bag(tmp_path / "good")
    prov = json.loads(_custom(bag)["brush_cell.provenance"])
    assert prov["package"] == "brush-cell" and prov["version"] and prov["numpy"]
    assert "git_commit" in prov and "warp" in prov
    assert BagReader(bag).summary().metadata["custom_data"] == _custom(bag)  # the MCAP record too
    recover_bag(bag, tmp_path / "copy")
    copy = _custom(tmp_path / "copy")
    assert json.loads(copy["brush_cell.source_provenance"]) == prov
    assert copy["brush_cell.copied_from"] == str(bag) and "brush_cell.provenance" in copy

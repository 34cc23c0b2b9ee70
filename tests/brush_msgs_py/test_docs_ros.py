"""docs/ros.md lists every topic of the contract with its type and QoS class."""

from __future__ import annotations

from pathlib import Path

from brush_msgs_py.contract import TOPICS, topic_name

DOC = Path(__file__).resolve().parents[2] / "docs" / "ros.md"


def test_every_contract_topic_is_documented():
    rows = {line.split("|")[1].strip().strip("`"): line for line in DOC.read_text().splitlines()
            if line.startswith("| `/")}
    missing = [k for k in TOPICS if topic_name(k) not in rows]
    assert not missing, f"docs/ros.md lacks rows for {missing}"
    for key, t in TOPICS.items():
        row = rows[topic_name(key)]
        assert f"`{key}`" in row and t.type_name in row and f"| {t.qos} |" in row, row

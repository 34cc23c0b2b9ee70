"""brush_sim.provenance: scene identity and the provenance block of result files."""

from __future__ import annotations

from brush_sim.provenance import provenance, scene_hash
from brush_sim.scene import load_scene, scene_to_dict


def test_scene_hash_is_stable_and_sensitive():
    a = load_scene("seed1_round_brush")
    b = load_scene("seed1_round_brush", overrides=["process.infeed=0.002"])
    assert scene_hash(a) == scene_hash(scene_to_dict(a)) == scene_hash(load_scene("seed1_round_brush"))
    assert scene_hash(a) != scene_hash(b)


def test_provenance_block_names_scene_overrides_and_versions():
    s = load_scene("seed1_round_brush", overrides=["process.infeed=0.002"])
    p = provenance(scene=s, overrides=["process.infeed=0.002"], device="cpu")
    assert p["scene"]["process"]["infeed"] == 0.002
    assert p["overrides"] == ["process.infeed=0.002"]
    assert p["scene_hash"] == scene_hash(s)
    for key in ("version", "numpy", "warp", "python", "device", "created_utc", "git_commit"):
        assert key in p
    assert "scene" not in provenance(scene=s, include_scene=False)


def test_recorded_overrides_of_a_written_summary():
    from brush_sim.provenance import recorded_overrides

    assert recorded_overrides({"provenance": {"overrides": ["process.infeed=0.001", "tool.pattern.file=a=b.csv"]}}) == {
        "process.infeed": "0.001", "tool.pattern.file": "a=b.csv"}
    assert recorded_overrides({}) == {} and recorded_overrides({"provenance": None}) == {}

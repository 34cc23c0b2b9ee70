"""Scene loading, validation errors, overrides and derived quantities.

Derived values are checked against numbers computed by hand from the seed papers and
docs/physics.md (written out below), not against the code under test.
"""

from __future__ import annotations

import math

import pytest
import yaml

from brush_sim.derived import derive
from brush_sim.scene import (CupBrush, RoundBrush, SceneError, leaf_paths, load_scene,
                             reference_scene_names, scene_to_dict)


def test_reference_scenes_load():
    assert {"seed1_round_brush", "seed2_cup_brush"} <= set(reference_scene_names())
    s1 = load_scene("seed1_round_brush")
    assert isinstance(s1.tool, RoundBrush)
    assert (s1.tool.outer_diameter, s1.tool.width, s1.tool.filament_length) == (0.150, 0.020, 0.025)
    assert (s1.tool.filament_diameter, s1.tool.filament_count) == (0.0011, 4094)
    assert (s1.process.feed_rate, s1.process.dwell, s1.model.elements_per_filament) == (0.5, 0.114, 20)
    assert s1.model.node_pitch == 0.00025
    s2 = load_scene("seed2_cup_brush")
    assert isinstance(s2.tool, CupBrush)
    assert [c.count for c in s2.tool.circles] == [12, 24]
    assert [c.diameter for c in s2.tool.circles] == [0.00534, 0.00623]
    assert s2.tool.filament_count == 36
    assert math.isclose(math.degrees(s2.tool.mount_angle), 10.0)
    assert s2.model.elements_per_filament == 10 and s2.tool.fixed_root_elements == 2
    assert math.isclose(s2.process.spindle_speed * 60 / (2 * math.pi), 300.0)


def test_scene_is_frozen():
    s = load_scene("seed1_round_brush")
    with pytest.raises(Exception):
        s.tool.filament_count = 3  # type: ignore[misc]


def _problems(overrides, source="seed1_round_brush"):
    with pytest.raises(SceneError) as info:
        load_scene(source, overrides)
    return info.value.problems


def test_unknown_key_names_path():
    (p,) = _problems(["tool.filament_cout=1000"])
    assert p.startswith("tool.filament_cout = 1000") and "unknown key" in p


def test_wrong_type_names_path_value_and_allowed():
    (p,) = _problems(["tool.outer_diameter=abc"])
    assert "tool.outer_diameter = 'abc'" in p and "number" in p


def test_out_of_range_and_negative_sizes():
    ps = _problems(["tool.width=-0.01", "model.safety_factor=2", "tool.filament_count=0"])
    assert len(ps) == 3
    joined = "\n".join(ps)
    assert "tool.width = -0.01" in joined and "greater than 0" in joined
    assert "model.safety_factor = 2" in joined and "less than or equal to 1" in joined
    assert "tool.filament_count = 0" in joined


def test_enum_lists_allowed_values():
    (p,) = _problems(["model.contact_law=magic"])
    assert "'hysteretic'" in p and "'spring_dashpot'" in p


def test_every_problem_reported_at_once():
    assert len(_problems(["tool.bogus=1", "tool.width=-1", "process.dwell=-2"])) == 3
    with pytest.raises(SceneError) as info:
        load_scene("seed1_round_brush", ["tool.bogus=1", "tool.width=-1"])
    assert str(info.value).startswith("scene seed1_round_brush: 2 problems:\n  ")
    with pytest.raises(SceneError) as info:
        load_scene("seed1_round_brush", ["tool.bogus=1"])
    assert str(info.value) == "scene seed1_round_brush: tool.bogus = 1: unknown key"  # one line


def test_filament_longer_than_brush_radius():
    (p,) = _problems(["tool.filament_length=0.08"])
    assert p.startswith("tool.filament_length = 0.08") and "0.075" in p


def test_infeed_beyond_filament_length():
    (p,) = _problems(["process.infeed=0.03"])
    assert p.startswith("process.infeed = 0.03") and "filament_length" in p


def test_unknown_material():
    (p,) = _problems(["tool.material=unobtainium"])
    assert "tool.material" in p and "pa612_sic" in p


def test_missing_file_and_bad_yaml(tmp_path):
    with pytest.raises(SceneError, match="no scene file"):
        load_scene(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("tool: [unclosed\n")
    with pytest.raises(SceneError, match="not valid YAML") as info:
        load_scene(bad)
    # one problem, one line (as the CLIs print it), with the place in the file
    assert str(info.value).startswith(f"{bad}: not valid YAML: ")
    assert "\n" not in str(info.value) and str(info.value).endswith("at line 2, column 1")
    with pytest.raises(SceneError, match="cannot read the scene file"):
        load_scene(tmp_path)  # a directory, not a file
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(b"\xf4\x90\x80\x80")
    with pytest.raises(SceneError, match="cannot read the scene file"):
        load_scene(binary)


def test_override_every_key_round_trips():
    """Every leaf of both reference scenes can be overridden (here: with its own value)."""
    for name in ("seed1_round_brush", "seed2_cup_brush"):
        base = scene_to_dict(load_scene(name))
        leaves = [(k, v) for k, v in leaf_paths(base) if k not in ("tool.kind",)]
        assert len(leaves) > 40
        overrides = [f"{k}={yaml.safe_dump(v, default_flow_style=True).strip().removesuffix('...').strip()}"
                     for k, v in leaves]
        assert scene_to_dict(load_scene(name, overrides)) == base


def test_overrides_change_values():
    s = load_scene("seed1_round_brush", ["tool.filament_count=1000", "process.brushing_velocity=30",
                                         "effects.gravity=on", "tool.pattern.params.min_distance=0.001"])
    assert s.tool.filament_count == 1000 and s.process.brushing_velocity == 30.0
    assert s.effects.gravity.value == "on" and s.tool.pattern.params["min_distance"] == 0.001
    c = load_scene("seed2_cup_brush", ["tool.circles.1.count=20"])
    assert c.tool.filament_count == 32
    with pytest.raises(SceneError, match="not an index"):
        load_scene("seed2_cup_brush", ["tool.circles.5.count=20"])
    with pytest.raises(SceneError, match="KEY.PATH=VALUE"):
        load_scene("seed1_round_brush", ["tool.filament_count"])


def test_scene_from_file_and_dict(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({"name": "mine", "tool": {"filament_count": 500}}))
    assert load_scene(path).tool.filament_count == 500
    assert load_scene({"tool": {"kind": "cup"}}).tool.filament_count == 36


def test_derived_quantities_seed1_by_hand():
    d = derive(load_scene("seed1_round_brush"))
    # R_h = 150/2 - 25 mm; omega = v_b / (d_b/2) = 10 / 0.075
    assert math.isclose(d.hub_radius, 0.050)
    assert math.isclose(d.spindle_speed, 133.3333333, rel_tol=1e-9)
    assert math.isclose(d.spindle_rpm, 1273.2395, rel_tol=1e-6)
    # L = 25 mm / 20; m = rho pi r^2 L = 1250 * pi * 0.00055^2 * 0.00125
    assert math.isclose(d.element_length, 0.00125)
    assert math.isclose(d.element_mass, 1250 * math.pi * 0.00055**2 * 0.00125, rel_tol=1e-12)
    assert math.isclose(d.element_mass, 1.48489e-6, rel_tol=1e-5)
    # EI = 3.3e9 * pi * 0.00055^4 / 4 = 2.37167e-4 N m^2
    assert math.isclose(d.bending_stiffness, 2.37167e-4, rel_tol=1e-5)
    # f1 = 1.8751^2/(2 pi) sqrt(EI/(rho A l^4)) = 400.06 Hz (hand: A = 9.5033e-7 m^2)
    assert math.isclose(d.first_bending_frequency, 400.06, rel_tol=1e-4)
    # K_L = E_eq d_f, 1/E_eq = (1-0.38^2)/3.3e9 + (1-0.3^2)/210e9 -> E_eq = 3.79354e9, K_L = 4.17289e6
    assert math.isclose(d.contact_stiffness, 4.17289e6, rel_tol=1e-5)
    assert math.isclose(d.contact_unloading_stiffness, 4.17289e6 / 0.25, rel_tol=1e-5)
    # dt_crit = sqrt(m / K_U) = sqrt(1.48489e-6 / 1.669156e7) = 2.98263e-7 s (contact binds);
    # the axial limit L sqrt(rho/E) = 0.769 us is larger.
    assert d.binding_mode == "contact (K_U)"
    assert math.isclose(d.critical_time_step, 2.98263e-7, rel_tol=1e-5)
    assert math.isclose(d.time_step, 0.2 * 2.98263e-7, rel_tol=1e-5)
    # damped limit, zeta = 0.05, c = 1.9: sqrt(1 + 0.095^2) - 0.095 = 0.909502 -> 2.71271e-7 s
    assert math.isclose(d.stable_time_step, 2.71271e-7, rel_tol=1e-5)
    assert d.element_count == 81880


def test_derived_axial_limit_without_contact_stiffness_dominance():
    # with a soft contact (K_L = 1e4 N/m) the axial joint binds: L sqrt(rho/E) = 0.76948 us
    d = derive(load_scene("seed1_round_brush", ["model.contact_stiffness=1.0e4"]))
    assert d.binding_mode == "axial"
    assert math.isclose(d.critical_time_step, 0.00125 * math.sqrt(1250 / 3.3e9), rel_tol=1e-9)


def test_exponent_without_dot_is_a_float(tmp_path):
    # PyYAML (YAML 1.1) reads "1e-3" as a string; scene files and --set read it as a number.
    path = tmp_path / "s.yaml"
    path.write_text("tool:\n  pattern:\n    params: {min_distance: 1e-3}\nmodel:\n  time_step: 5e-8\n")
    s = load_scene(path, ["tool.pattern.params.spacing=2E-3"])
    assert s.tool.pattern.params == {"min_distance": 0.001, "spacing": 0.002}
    assert s.model.time_step == 5e-8


def test_unimplemented_fidelity_level_is_refused_not_ignored():
    (p,) = _problems(["model.active_set=true"])
    assert p.startswith("model.active_set = True") and "not implemented" in p

"""`brush-sim replay-twin`: a bag's commands drive the DEM twin; the comparison numbers are
checked against the written series, recomputed here by hand."""

from __future__ import annotations

import json

import numpy as np
import pytest

T0 = 5_000_000_000  # [ns] stamp of the first command: the replay's time 0
SCENE_SET = ["tool.filament_count=50", "model.elements_per_filament=4",
             "model.contact_stiffness_factor=0.1", "process.brushing_velocity=30",
             "effects.inter_filament_contact=off", "model.node_pitch=0.0005",
             "outputs.wrench_sample_rate=20000"]
FN_REC, FT_REC = 2.0, 0.5  # [N] the "recorded" wrench: constant


def _bag(path, r_outer):
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64

    from brush_msgs_py.contract import qos_profile, topic_name
    from brush_msgs_py.geometry import wrench_to_msg
    from brush_msgs_py.stamps import to_stamp
    from brush_msgs_py.bag.writer import BagWriter

    with BagWriter(path) as w:
        hp = w.add_topic(topic_name("workpiece_pose"), "geometry_msgs/msg/PoseStamped",
                         offered_qos=[qos_profile("workpiece_pose")])
        hs = w.add_topic(topic_name("spindle_speed_cmd"), "std_msgs/msg/Float64",
                         offered_qos=[qos_profile("spindle_speed_cmd")])
        hw = w.add_topic(topic_name("wrench"), "geometry_msgs/msg/WrenchStamped",
                         offered_qos=[qos_profile("wrench")])
        w.write(hs, T0, serialize_message(Float64(data=400.0)))
        for i in range(5):  # 1 kHz pose commands: into 1 mm of infeed, then hold
            t = T0 + i * 1_000_000
            msg = PoseStamped()
            msg.header.stamp = to_stamp(t)
            msg.pose.position.y = -(r_outer - 0.001 * min(1.0, i / 2))
            w.write(hp, t, serialize_message(msg))
        for k in range(1, 100):  # 20 kHz recorded wrenches over 5 ms (log times differ)
            t = T0 + k * 50_000
            w.write(hw, t + 777, serialize_message(wrench_to_msg([FT_REC, -FN_REC, 0.0], stamp=t)))


def test_replay_twin_compares_with_recorded_wrenches(tmp_path, capsys):
    from brush_sim.cli import main
    from brush_sim.scene import load_scene

    scene = load_scene("seed1_round_brush", overrides=SCENE_SET)
    r_outer = scene.tool.outer_diameter / 2
    _bag(tmp_path / "bag", r_outer)
    out = tmp_path / "out"
    argv = ["replay-twin", str(tmp_path / "bag"), "--scene", "seed1_round_brush", "--out", str(out)]
    for s in SCENE_SET:
        argv += ["--set", s]
    assert main(argv) == 0
    s = json.loads((out / "replay_summary.json").read_text())
    assert s["commands"] == {"pose": 5, "twist": 0, "spindle": 1} and s["recorded_wrenches"] == 99
    assert s["refused_commands"] == 0
    assert s["sim_time"] == pytest.approx(99 * 50e-6, abs=2e-5)  # to the last recorded wrench
    data = np.loadtxt(out / "forces.csv", delimiter=",", skiprows=1)
    t, fn_rec, ft_rec, fn_sim, ft_sim = data.T
    assert np.all(fn_rec == FN_REC) and np.all(ft_rec == FT_REC)
    assert len(t) == s["samples"] > 80
    # the comparison, recomputed from the series (tolerance: float formatting of the CSV)
    assert s["normal_mean_difference"] == pytest.approx(np.mean(fn_sim - FN_REC), abs=1e-9)
    assert s["normal_rms_difference"] == pytest.approx(np.sqrt(np.mean((fn_sim - FN_REC) ** 2)),
                                                       abs=1e-9)
    assert s["tangential_mean_difference"] == pytest.approx(np.mean(ft_sim - FT_REC), abs=1e-9)
    assert s["relative_difference_mean_normal_force"] == pytest.approx(
        (np.mean(fn_sim) - FN_REC) / FN_REC, abs=1e-9)  # constant record: every sample in window
    # the commands took effect: the plate went into the brush and the filaments push it away
    assert fn_sim[-20:].mean() > 0.05 and fn_sim[:10].mean() < fn_sim[-20:].mean()
    assert (out / "forces.png").is_file()
    assert "Delta F_n,mu" in capsys.readouterr().out


def test_replay_twin_bag_without_commands(tmp_path, capsys):
    from rclpy.serialization import serialize_message

    from brush_msgs_py.contract import topic_name
    from brush_msgs_py.geometry import wrench_to_msg
    from brush_msgs_py.bag.writer import BagWriter
    from brush_sim.cli import main

    with BagWriter(tmp_path / "b") as w:
        h = w.add_topic(topic_name("wrench"), "geometry_msgs/msg/WrenchStamped")
        w.write(h, 1, serialize_message(wrench_to_msg([0, 0, 0])))
    assert main(["replay-twin", str(tmp_path / "b"), "--scene", "seed1_round_brush",
                 "--out", str(tmp_path / "o")]) == 2
    # an --out that cannot be made is refused before the bag is read
    (tmp_path / "a_file").write_text("x")
    assert main(["replay-twin", str(tmp_path / "b"), "--scene", "seed1_round_brush",
                 "--out", str(tmp_path / "a_file" / "o")]) == 2
    assert f"--out {tmp_path / 'a_file' / 'o'}: cannot create the folder" in capsys.readouterr().err
    assert main(["replay-twin", str(tmp_path / "b"), "--scene", "seed1_round_brush",
                 "--out", str(tmp_path / "o"), "--device", "tpu"]) == 2
    assert "--device tpu: " in capsys.readouterr().err

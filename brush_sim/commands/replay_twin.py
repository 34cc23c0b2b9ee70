"""`brush-sim replay-twin BAG --scene SCENE --out DIR`: a bag's robot commands drive the twin
offline; simulated and recorded wrenches are compared.

The bag (a rosbag2 MCAP directory or file, e.g. from `brush-cell record`) is read without ROS:
messages are decoded with the bag's own schemas (mcap_ros2). Commands on the contract topics
``robot/workpiece_pose`` (position [m] in brush_tool; orientation ignored: the twin moves the
plate by translation), ``robot/workpiece_twist`` (linear velocity [m/s]) and
``spindle/speed_cmd`` [rad/s] are applied to :class:`brush_sim.twin.Twin` (the scene's tool, or
with ``--clamps-from-bag`` the bag's ``vision/clamps`` pattern) at their times
(header stamps, or log times with ``--time-source log``), relative to the first command, and the
twin is advanced between them; its follower's limits are permissive by default, so the plate
follows the recorded poses (give ``--max-velocity``/``--max-acceleration`` to mimic a live twin's
follower). The recorded ``dynamometer/wrench`` on the same time base is the
reference: F_n = -F_y, F_t = F_x in the dynamometer frame (the twin's convention).

Writes ``replay_summary.json`` (mean and RMS difference sim - recorded of F_n and F_t [N] over
the overlap; means over the brushing window, where the recorded F_n exceeds
``--window-fraction`` of its maximum, and the seed's relative difference
Delta F_n,mu = (F_n,mu,sim - F_n,mu,rec) / F_n,mu,rec), ``forces.csv`` and ``forces.png``.
A damaged bag is read up to its damage (its problems go into the summary's notes). The library
behind the command is :mod:`brush_sim.replay`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from brush_msgs_py.contract import NAMESPACE
from brush_sim.replay import compare_wrenches, read_recording, replay

__all__ = ["register"]


def register(sub) -> None:
    p = sub.add_parser("replay-twin", help="drive the twin with a bag's robot commands; compare "
                                           "simulated and recorded wrenches")
    p.add_argument("bag", help="bag directory or .mcap file")
    p.add_argument("--scene", required=True, help="scene YAML file or packaged scene name")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene key (repeatable)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--namespace", default=NAMESPACE, help="namespace of the bag's topics")
    p.add_argument("--device", default="cpu", help="cpu or cuda (default cpu)")
    p.add_argument("--time-source", choices=["header", "log"], default="header",
                   help="command and wrench times from header stamps (default) or log times")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="replay at most S seconds of command time")
    p.add_argument("--window-fraction", type=float, default=0.1,
                   help="brushing window: recorded F_n above this fraction of its max (0.1)")
    p.add_argument("--max-velocity", type=float, default=100.0, metavar="M_S",
                   help="follower velocity limit [m/s] (default 100: follow the recorded poses; "
                        "give the live twin's limit to mimic it)")
    p.add_argument("--max-acceleration", type=float, default=1.0e7, metavar="M_S2",
                   help="follower acceleration limit [m/s^2] (default 1e7)")
    p.add_argument("--max-jump", type=float, default=0.01, metavar="M",
                   help="pose commands further than this from the last are refused [m] (0.01)")
    p.add_argument("--clamps-from-bag", action="store_true",
                   help="use the bag's vision/clamps (last PoseArray) as the tool pattern")
    p.add_argument("--no-plots", action="store_true", help="skip forces.png")
    p.set_defaults(func=_run)


def _plot(cmp: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    t = cmp["times"]
    for ax, key, label in ((axes[0], "fn", "F_n [N]"), (axes[1], "ft", "F_t [N]")):
        ax.plot(t, cmp[f"{key}_rec"], label="recorded", lw=0.8)
        ax.plot(t, cmp[f"{key}_sim"], label="twin", lw=0.8)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right")
    axes[1].set_xlabel("time since the first command [s]")
    rel = cmp.get("relative_difference_mean_normal_force")
    title = "replay-twin: recorded vs simulated wrench"
    if rel is not None:
        title += f" (Delta F_n,mu = {100 * rel:+.1f} %)"
    axes[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _run(args) -> int:
    from brush_sim.dem.model import warp_device
    from brush_sim.errors import UserError
    from brush_sim.outputs import output_dir
    from brush_sim.scene import load_scene
    from brush_sim.twin import Twin

    if not 0 < args.window_fraction < 1:
        raise UserError(f"--window-fraction {args.window_fraction}: expected in (0, 1)")
    scene = load_scene(args.scene, overrides=args.overrides)
    output_dir(args.out, what="--out")  # before the replay, not after it
    warp_device(args.device)
    rec = read_recording(Path(args.bag), namespace=args.namespace, time_source=args.time_source)
    clamps = None
    if args.clamps_from_bag:
        if rec.clamps is None:
            raise UserError(f"--clamps-from-bag, but {args.bag} has no vision/clamps")
        clamps = rec.clamps
    from brush_sim.process import MotionLimits

    limits = MotionLimits(max_velocity=args.max_velocity, max_acceleration=args.max_acceleration,
                          max_jump=args.max_jump, max_spindle_speed=1e5,
                          max_spindle_acceleration=1e9)
    twin = Twin(scene, device=args.device, clamps=clamps, limits=limits)
    t_sim, f_sim, refused = replay(twin, rec, duration=args.duration)
    cmp = compare_wrenches(t_sim, f_sim, *rec.wrench, window_fraction=args.window_fraction)
    out = Path(args.out)
    summary = {k: v for k, v in cmp.items() if not isinstance(v, np.ndarray)}
    summary.update({"bag": str(args.bag), "scene": scene.name if hasattr(scene, "name") else str(args.scene),
                    "commands": {"pose": len(rec.pose[0]), "twist": len(rec.twist[0]),
                                 "spindle": len(rec.spindle[0])},
                    "recorded_wrenches": len(rec.wrench[0]), "simulated_samples": len(t_sim),
                    "tool": (f"{len(clamps[0])} clamps from the bag" if clamps is not None
                             else "the scene's tool"),
                    "sim_time": float(twin.sim_time), "refused_commands": len(refused),
                    "refused_examples": refused[:5], "notes": rec.notes,
                    "time_source": args.time_source, "t_ref_ns": rec.t_ref_ns})
    from brush_sim.provenance import provenance

    summary["provenance"] = provenance(scene=scene, overrides=args.overrides, device=args.device,
                                       extra={"command": "brush-sim replay-twin", "bag": str(args.bag)})
    (out / "replay_summary.json").write_text(json.dumps(summary, indent=2))
    if cmp.get("samples"):
        import csv

        cols = np.column_stack([cmp["times"], cmp["fn_rec"], cmp["ft_rec"], cmp["fn_sim"], cmp["ft_sim"]])
        with open(out / "forces.csv", "w", newline="") as fh:
            w = csv.writer(fh, quoting=csv.QUOTE_NONNUMERIC)  # quoted header, plain numbers
            w.writerow(["t_s", "fn_rec_N", "ft_rec_N", "fn_sim_N", "ft_sim_N"])
            w.writerows(cols.tolist())
        if not args.no_plots:
            _plot(cmp, out / "forces.png")
    _print(summary)
    return 0


def _print(s: dict) -> None:
    print(f"replay-twin: {s['commands']} commands, {s['recorded_wrenches']} recorded wrenches, "
          f"{s['simulated_samples']} simulated samples over {s['sim_time']:.4f} s sim time, "
          f"{s['refused_commands']} commands refused")
    if not s.get("samples"):
        print("no overlap of simulated and recorded wrenches: nothing compared")
        return
    print(f"F_n sim - rec: mean {s['normal_mean_difference']:+.4g} N, RMS {s['normal_rms_difference']:.4g} N")
    print(f"F_t sim - rec: mean {s['tangential_mean_difference']:+.4g} N, RMS "
          f"{s['tangential_rms_difference']:.4g} N")
    if "relative_difference_mean_normal_force" in s:
        print(f"brushing window ({s['window_samples']} samples): F_n,mu sim {s['mean_normal_force_sim']:.4g} N, "
              f"rec {s['mean_normal_force_rec']:.4g} N, Delta F_n,mu = "
              f"{100 * s['relative_difference_mean_normal_force']:+.2f} %")

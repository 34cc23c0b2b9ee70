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
A damaged bag: run `brush-cell bag recover` first (this command reads indexed files only).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from brush_msgs_py.contract import NAMESPACE

__all__ = ["register", "Recording", "read_recording", "compare_wrenches", "replay"]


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


@dataclass
class Recording:
    """Commands and wrenches of a bag on one time base [s] (0 = first command).

    pose: (t (n,), position (n, 3) [m]); twist: (t, velocity (n, 3) [m/s]);
    spindle: (t, omega (n,) [rad/s]); wrench: (t, force (n, 3) [N]).
    """

    pose: tuple[np.ndarray, np.ndarray]
    twist: tuple[np.ndarray, np.ndarray]
    spindle: tuple[np.ndarray, np.ndarray]
    wrench: tuple[np.ndarray, np.ndarray]
    t_ref_ns: int
    clamps: tuple[np.ndarray, np.ndarray] | None = None  # positions (N, 3) [m], directions (N, 3)
    notes: list[str] = field(default_factory=list)


def read_recording(path: str | Path, *, namespace: str = NAMESPACE,
                   time_source: str = "header") -> Recording:
    """Decode the command and wrench topics of a bag (mcap_ros2, the bag's own schemas)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from brush_msgs_py.bag.reader import bag_files
    from brush_msgs_py.contract import topic_name
    from brush_sim.errors import UserError

    keys = {"workpiece_pose": "pose", "workpiece_twist": "twist",
            "spindle_speed_cmd": "spindle", "wrench": "wrench", "clamps": "clamps"}
    names = {topic_name(k, namespace): v for k, v in keys.items()}
    rows: dict[str, list] = {v: [] for v in keys.values()}
    stamped: list[tuple[int, int]] = []  # (log time, header stamp) [ns]
    path = Path(path)
    for f in bag_files(path):
        with open(f, "rb") as fh:
            try:
                reader = make_reader(fh, decoder_factories=[DecoderFactory()])
                for _s, ch, msg, dec in reader.iter_decoded_messages(topics=list(names)):
                    kind = names[ch.topic]
                    if time_source == "header" and hasattr(dec, "header"):
                        t = int(dec.header.stamp.sec) * 10**9 + int(dec.header.stamp.nanosec)
                        stamped.append((int(msg.log_time), t))
                    elif time_source == "header":  # no header (Float64): mapped below
                        t = -int(msg.log_time) - 1
                    else:
                        t = int(msg.log_time)
                    if kind == "pose":
                        p = dec.pose.position
                        rows[kind].append((t, (p.x, p.y, p.z)))
                    elif kind == "twist":
                        v = dec.twist.linear
                        rows[kind].append((t, (v.x, v.y, v.z)))
                    elif kind == "spindle":
                        rows[kind].append((t, float(dec.data)))
                    elif kind == "clamps":
                        rows[kind].append((t, [((q.position.x, q.position.y, q.position.z),
                                                (q.orientation.x, q.orientation.y,
                                                 q.orientation.z, q.orientation.w))
                                               for q in dec.poses]))
                    else:
                        fo = dec.wrench.force
                        rows[kind].append((t, (fo.x, fo.y, fo.z)))
            except Exception as exc:  # noqa: BLE001 - say which file and why
                raise UserError(f"cannot read {f}: {type(exc).__name__}: {exc}; "
                                "if the bag is damaged, run `brush-cell bag recover` first") from None
    _map_unstamped(rows, stamped)
    commands = rows["pose"] + rows["twist"] + rows["spindle"]
    if not commands:
        raise UserError(f"{path} has no commands on {sorted(n for n, k in names.items() if k != 'wrench')}")
    t_ref = min(t for t, _ in commands)

    def arrays(kind: str, width: int):
        r = sorted(rows[kind], key=lambda x: x[0])
        t = (np.array([x[0] for x in r], dtype=np.int64) - t_ref) * 1e-9
        v = np.array([x[1] for x in r], dtype=float).reshape(len(r), width) if width > 1 else \
            np.array([x[1] for x in r], dtype=float)
        return t, v

    clamps = None
    if rows["clamps"]:
        from brush_msgs_py.geometry import quaternions_to_directions

        last = max(rows["clamps"], key=lambda x: x[0])[1]
        if last:
            pos = np.array([c[0] for c in last], dtype=float)
            clamps = (pos, quaternions_to_directions(np.array([c[1] for c in last], dtype=float)))
    rec = Recording(pose=arrays("pose", 3), twist=arrays("twist", 3), spindle=arrays("spindle", 1),
                    wrench=arrays("wrench", 3), t_ref_ns=t_ref, clamps=clamps)
    if not len(rec.wrench[0]):
        rec.notes.append("no recorded wrenches: the comparison is empty")
    return rec


def _map_unstamped(rows: dict[str, list], stamped: list[tuple[int, int]]) -> None:
    """Header-less messages (spindle speed, Float64) carry their log time as -(log + 1); put
    them on the header time base by interpolating log time -> stamp over the stamped messages
    (clamped at the ends: a command logged before the session applies at its start). In a
    sim-time session the two clocks run at different rates, so no constant offset would do."""
    if not stamped:
        for kind, r in rows.items():
            rows[kind] = [(-t - 1 if t < 0 else t, v) for t, v in r]
        return
    pairs = np.array(sorted(stamped), dtype=np.float64)
    for kind, r in rows.items():
        rows[kind] = [(int(round(np.interp(-t - 1, pairs[:, 0], pairs[:, 1]))) if t < 0 else t, v)
                      for t, v in r]


def replay(twin, rec: Recording, *, duration: float | None = None, progress: bool = True):
    """Apply the recording's commands to ``twin`` at their times and advance it between them.

    Returns (times (n,) [s], force (n, 3) [N], refused: list of messages). The twin runs to the
    end of the recorded wrenches (or the last command), at most ``duration`` [s].
    """
    from tqdm import tqdm

    from brush_sim.errors import UserError

    events = [(t, 0, p) for t, p in zip(*rec.pose)] + [(t, 1, v) for t, v in zip(*rec.twist)]
    events += [(t, 2, w) for t, w in zip(*rec.spindle)]
    events.sort(key=lambda e: (e[0], e[1]))
    t_stop = max([e[0] for e in events] + list(rec.wrench[0][-1:]))
    if duration is not None:
        t_stop = min(t_stop, duration)
    times, forces, refused = [], [], []

    def advance_to(t: float, bar) -> None:
        dt = t - twin.sim_time
        if dt > 0.5 * twin.time_step:
            chunk = twin.advance(dt)
            times.append(chunk.times)
            forces.append(chunk.force)
            bar.n = min(twin.sim_time, t_stop)
            bar.refresh()

    with tqdm(total=t_stop, unit="s sim", disable=not progress, desc="replay-twin") as bar:
        for t, kind, value in events:
            if t > t_stop:
                break
            advance_to(t, bar)
            try:
                if kind == 0:
                    twin.set_workpiece_target(np.asarray(value, float))
                elif kind == 1:
                    twin.set_workpiece_target(None, np.asarray(value, float))
                else:
                    twin.set_spindle_speed(float(value))
            except UserError as exc:
                refused.append(f"t = {t:.6f} s: {exc}")
        advance_to(t_stop, bar)
    if not times:
        return np.zeros(0), np.zeros((0, 3)), refused
    return np.concatenate(times), np.concatenate(forces), refused


def compare_wrenches(t_sim, f_sim, t_rec, f_rec, *, window_fraction: float = 0.1) -> dict:
    """Differences sim - recorded [N] of F_n = -F_y and F_t = F_x, on the recorded times within
    the simulated span (sim linearly interpolated), and the brushing-window means."""
    t_sim, t_rec = np.asarray(t_sim, float), np.asarray(t_rec, float)
    f_sim, f_rec = np.asarray(f_sim, float).reshape(-1, 3), np.asarray(f_rec, float).reshape(-1, 3)
    out: dict = {"samples": 0}
    if len(t_sim) < 2 or not len(t_rec):
        return out
    inside = (t_rec >= t_sim[0]) & (t_rec <= t_sim[-1])
    tr = t_rec[inside]
    if not len(tr):
        return out
    fn_rec, ft_rec = -f_rec[inside, 1], f_rec[inside, 0]
    fn_sim, ft_sim = -np.interp(tr, t_sim, f_sim[:, 1]), np.interp(tr, t_sim, f_sim[:, 0])
    out = {"samples": int(len(tr)), "t_start": float(tr[0]), "t_end": float(tr[-1]),
           "times": tr, "fn_rec": fn_rec, "ft_rec": ft_rec, "fn_sim": fn_sim, "ft_sim": ft_sim}
    for name, a, b in (("normal", fn_sim, fn_rec), ("tangential", ft_sim, ft_rec)):
        d = a - b
        out[f"{name}_mean_difference"] = float(d.mean())
        out[f"{name}_rms_difference"] = float(np.sqrt(np.mean(d * d)))
    peak = float(fn_rec.max())
    win = fn_rec > window_fraction * peak if peak > 0 else np.zeros(len(tr), bool)
    out["window_samples"] = int(win.sum())
    if win.any():
        mu_sim, mu_rec = float(fn_sim[win].mean()), float(fn_rec[win].mean())
        out.update({"mean_normal_force_sim": mu_sim, "mean_normal_force_rec": mu_rec,
                    "mean_tangential_force_sim": float(ft_sim[win].mean()),
                    "mean_tangential_force_rec": float(ft_rec[win].mean()),
                    "relative_difference_mean_normal_force": (mu_sim - mu_rec) / mu_rec})
    return out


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
        cols = np.column_stack([cmp["times"], cmp["fn_rec"], cmp["ft_rec"], cmp["fn_sim"], cmp["ft_sim"]])
        np.savetxt(out / "forces.csv", cols, delimiter=",", header="t_s,fn_rec_N,ft_rec_N,fn_sim_N,ft_sim_N",
                   comments="")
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

"""Bag-driven twin runs: a recording's robot commands drive :class:`brush_sim.twin.Twin`, and the
simulated wrenches are compared with the recorded ones (the library behind `brush-sim replay-twin`).

Times are on one base [s] (0 = the first command); forces in the dynamometer frame [N], with
F_n = -F_y and F_t = F_x (the twin's convention).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from brush_msgs_py.contract import NAMESPACE

__all__ = ["Recording", "read_recording", "compare_wrenches", "replay"]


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
    """Decode the command and wrench topics of a bag with the bag's own schemas (mcap_ros2), read
    through :class:`brush_msgs_py.bag.reader.BagReader`: a damaged bag is read up to its damage,
    which is noted in ``Recording.notes``."""
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory

    from brush_msgs_py.bag.reader import BagReader
    from brush_msgs_py.contract import topic_name
    from brush_sim.errors import UserError

    keys = {"workpiece_pose": "pose", "workpiece_twist": "twist",
            "spindle_speed_cmd": "spindle", "wrench": "wrench", "clamps": "clamps"}
    names = {topic_name(k, namespace): v for k, v in keys.items()}
    rows: dict[str, list] = {v: [] for v in keys.values()}
    stamped: list[tuple[int, int]] = []  # (log time, header stamp) [ns]
    path = Path(path)
    reader = BagReader(path)
    factory, decoders, problems = DecoderFactory(), {}, []
    for m in reader.messages(topics=list(names), problems=problems):
        info = m.topic
        decode = decoders.get(info.name)
        if decode is None:
            # one schema id per topic: mcap_ros2's factory caches its decoders by schema id
            schema = Schema(id=len(decoders) + 1, name=info.type_name, encoding=info.schema_encoding,
                            data=info.schema_text.encode("utf-8"))
            decode = factory.decoder_for(info.message_encoding, schema)
            if decode is None:
                raise UserError(f"{path}: topic {info.name}: cannot decode {info.message_encoding!r} "
                                f"messages of {info.type_name} with schema encoding {info.schema_encoding!r}")
            decoders[info.name] = decode
        try:
            dec = decode(m.data)
        except Exception as exc:  # noqa: BLE001 - say which topic and why
            raise UserError(f"{path}: a {info.type_name} message on {info.name} does not decode: "
                            f"{type(exc).__name__}: {exc}") from None
        kind = names[info.name]
        if time_source == "header" and hasattr(dec, "header"):
            t = int(dec.header.stamp.sec) * 10**9 + int(dec.header.stamp.nanosec)
            stamped.append((int(m.log_time), t))
        elif time_source == "header":  # no header (Float64): mapped below
            t = -int(m.log_time) - 1
        else:
            t = int(m.log_time)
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
                                    (q.orientation.x, q.orientation.y, q.orientation.z, q.orientation.w))
                                   for q in dec.poses]))
        else:
            fo = dec.wrench.force
            rows[kind].append((t, (fo.x, fo.y, fo.z)))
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
    rec.notes += [f"bag damage, read up to it: {p}" for p in problems]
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

"""`brush-cell demo`: the whole cell in one process on an embedded default.

LLTS emulator (a synthetic scan of a patch of the seed-1 brush body) -> vision
node (clamp detection, P/R against the synthetic truth) -> ``vision/clamps`` ->
twin node (the detected patch as a reduced tool on CPU; the scene's full tool
with ``--device cuda``) driven by the robot emulator (seed-1 approach-dwell-retract
in sim time, the twin waits for its commands) -> recorder (every topic to an
MCAP bag in ``out/``) -> a summary (clamps, P/R, F_n,mu, F_t,mu, A_c, real-time
factor) and plots.

Embedded default (CPU): seed-1 round brush at v_b = 30 m/s (the seed's top speed:
the shortest pass), a_e = 1 mm, 8 elements per filament, approach from a 0.2 mm
gap at 2 m/s (the seed's 0.5 m/s would spend most of the budget before contact),
the scanned patch placed so that it enters the contact zone when the dwell starts;
the dwell lasts until the patch has left the zone. Everything is a parameter of
:class:`DemoConfig`.
"""

from __future__ import annotations

import json
import math
import threading
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from brush_msgs_py.contract import NAMESPACE
from brush_sim.errors import UserError
from brush_sim.outputs import output_dir

__all__ = ["DemoConfig", "run_demo", "demo_scene_overrides", "patch_angle_offset"]


@dataclass(frozen=True, kw_only=True)
class DemoConfig:
    """Options of the demo (SI units)."""

    out: Path = Path("out/demo")
    device: str = "cpu"
    record: bool = True
    patch_arc: float = 0.012  #: scanned arc of the body patch [m] (the reduced tool on CPU)
    scan_preset: str = "easy"
    scan_seed: int = 0
    scan_dx: float = 1e-5  #: point spacing along the laser line [m]
    brushing_velocity: float = 30.0  #: v_b [m/s]
    infeed: float = 0.001  #: a_e [m]
    feed_rate: float = 2.0  #: approach/retract speed [m/s]
    start_gap: float = 0.0002  #: [m]
    elements_per_filament: int | None = None  #: None: 8 on CPU (reduced), 20 on CUDA (seed 1)
    chunk: float = 0.0002  #: twin chunk [s sim]
    wrench_sample_rate: float = 50_000.0  #: [Hz]: the pass lasts ~1.5 ms (seed default 10 kHz)
    timeout: float = 900.0  #: wall-clock limit of the whole demo [s]
    extra_overrides: tuple[str, ...] = ()
    twin_factory: Any = None  #: tests: a stand-in for brush_sim.twin.Twin


R_BODY = 0.050  # the seed-1 body radius; the synthetic scanner scans this body
BODY_WIDTH = 0.020
LINE = 0.021  # laser line covering the whole 20 mm body (one scan instead of two halves)
LEFT = -0.0005  # axial position of column 0 on the body [m]


def _contact_half_angle(infeed: float, r_tip: float = 0.075) -> float:
    return math.acos((r_tip - infeed) / r_tip)


def _cuda(cfg: DemoConfig) -> bool:
    return cfg.device.startswith("cuda")


def elements(cfg: DemoConfig) -> int:
    """Elements per filament of the demo twin."""
    if cfg.elements_per_filament is not None:
        return cfg.elements_per_filament
    return 20 if _cuda(cfg) else 8


def demo_timing(cfg: DemoConfig) -> dict[str, float]:
    """Times of the demo program [s] and the spindle speed [rad/s]. CPU (the scanned patch as the
    tool): the dwell lasts while the patch passes the contact zone; CUDA (the full tool): one
    revolution."""
    omega = cfg.brushing_velocity / 0.075
    t_dwell = (cfg.start_gap + cfg.infeed) / cfg.feed_rate
    phi = _contact_half_angle(cfg.infeed)
    span = cfg.patch_arc / R_BODY
    margin_in, margin_out = math.radians(3.0), math.radians(5.0)  # deflected tips trail a little
    dwell = (span + 2 * phi + margin_in + margin_out) / omega
    if _cuda(cfg):
        dwell = 2 * math.pi / omega
    return {"omega": omega, "dwell_start": t_dwell, "dwell": dwell,
            "retract": t_dwell + dwell, "end": 2 * t_dwell + dwell}


def patch_angle_offset(cfg: DemoConfig) -> float:
    """Hub angle [rad] of the patch's u = 0 so its leading edge enters the contact zone
    (3 deg early) when the dwell starts; the hub turns at +omega about z, the plate is at -y."""
    tm = demo_timing(cfg)
    entry = -0.5 * math.pi - _contact_half_angle(cfg.infeed) - math.radians(3.0)
    return entry - cfg.patch_arc / R_BODY - tm["omega"] * tm["dwell_start"]


def demo_scene_overrides(cfg: DemoConfig) -> list[str]:
    """Overrides of seed1_round_brush that make the demo scene."""
    tm = demo_timing(cfg)
    return [f"process.brushing_velocity={cfg.brushing_velocity}", f"process.infeed={cfg.infeed}",
            f"process.feed_rate={cfg.feed_rate}", f"process.start_gap={cfg.start_gap}",
            f"process.dwell={tm['dwell']:.9g}",
            f"model.elements_per_filament={elements(cfg)}",
            f"outputs.wrench_sample_rate={cfg.wrench_sample_rate}",
            "outputs.plots=true", *cfg.extra_overrides]


def _spin(ex: Any, cond: Any, timeout: float, what: str) -> None:
    t_end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > t_end:
            raise UserError(f"demo: timed out after {timeout:.0f} s waiting for {what}")
        time.sleep(0.05)


def run_demo(cfg: DemoConfig) -> dict[str, Any]:
    """Run the demo; returns the summary dict (also written to ``out/summary.json``)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from brush_nodes.llts_emulator import LltsEmulator
    from brush_nodes.robot_emulator import RobotEmulator
    from brush_nodes.twin_node import TwinNode
    from brush_nodes.vision_node import VisionNode
    from brush_sim.dem.model import warp_device

    warp_device(cfg.device)  # an unknown or absent device is refused now, not after the scan
    out = output_dir(cfg.out, what="--out")
    truth_csv = out / "truth_clamps.csv"
    t_start = time.monotonic()
    ctx = Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    ex = MultiThreadedExecutor(num_threads=4, context=ctx)
    spinner = threading.Thread(target=_spin_forever, args=(ex,), name="demo-executor", daemon=True)
    nodes: list[Any] = []
    recorder = None
    P = Parameter  # noqa: N806
    try:
        recorder = _start_recorder(cfg, out, ctx)
        probe = rclpy.create_node("demo_probe", context=ctx, namespace=NAMESPACE)
        nodes.append(probe)
        wrenches, metrics, maps = _probe(probe)
        # 1. scan -> clamps
        cuda = cfg.device.startswith("cuda")
        llts = LltsEmulator(context=ctx, parameter_overrides=[
            P("synthetic_preset", value=cfg.scan_preset), P("synthetic_seed", value=cfg.scan_seed),
            P("synthetic_arc_length", value=cfg.patch_arc), P("synthetic_line_length", value=LINE),
            P("synthetic_dx", value=cfg.scan_dx), P("truth_out", value=str(truth_csv)),
            P("line_rate", value=2000.0), P("rows_per_tick", value=20), P("start_delay", value=0.5)])
        nodes.append(llts)
        speed = llts.scan.pitch[0] * 2000.0 / R_BODY
        vision = VisionNode(context=ctx, parameter_overrides=[
            P("truth_csv", value=str(truth_csv)), P("rotation_speed", value=speed),
            P("idle_timeout", value=2.0), P("body_radius", value=R_BODY),
            P("body_width", value=BODY_WIDTH), P("axial_offset", value=LEFT),
            P("angle_offset", value=patch_angle_offset(cfg))])
        nodes.append(vision)
        for n in nodes:
            ex.add_node(n)
        spinner.start()
        print(f"demo: scanning a {cfg.patch_arc * 1e3:.0f} mm x {LINE * 1e3:.0f} mm patch of the "
              f"brush body ({llts.scan.shape[0]} profiles at 2 kHz) ...", flush=True)
        _spin(ex, lambda: vision.scans_done >= 1, 120.0, "the vision node's clamps")
        rep = vision.last_report
        print(f"demo: vision found {len(rep['clamps'])} clamps, P {rep['precision']:.1%} "
              f"R {rep['recall']:.1%} (truth {rep['truth_count']:.0f})", flush=True)
        # 2. twin driven by the robot emulator
        overrides = demo_scene_overrides(cfg)
        tm = demo_timing(cfg)
        twin = TwinNode(context=ctx, twin_factory=cfg.twin_factory, parameter_overrides=[
            P("use_sim_time", value=False), P("overrides", value=overrides),
            P("device", value=cfg.device), P("wait_for_clamps", value=not cuda),
            P("chunk", value=cfg.chunk), P("duration", value=tm["retract"]),
            P("sync_commands", value=True), P("sync_timeout", value=30.0),
            # the program's velocity steps pass the follower unchanged (a robot would ramp)
            P("max_velocity", value=max(1.0, 2 * cfg.feed_rate)), P("max_acceleration", value=1e5),
            P("metrics_period", value=cfg.chunk), P("map_period", value=5 * cfg.chunk),
            P("paused", value=True)])
        robot = RobotEmulator(context=ctx, parameter_overrides=[
            P("use_sim_time", value=True), P("overrides", value=overrides),
            P("rate", value=10000.0), P("lookahead", value=2 * cfg.chunk)])
        for n in (twin, robot):
            nodes.append(n)
            ex.add_node(n)
        print("demo: building the twin (Warp kernels compile on the first run) ...", flush=True)
        _spin(ex, lambda: twin.ready.is_set(), 600.0, "the twin")
        if twin.error:
            raise UserError(f"demo: the twin failed: {twin.error}")
        if recorder is not None:  # every topic of the cell is subscribed before sim time starts
            from brush_msgs_py.contract import topic_name

            keys = ("wrench", "clock", "metrics", "workpiece_pose", "spindle_speed_cmd", "contact_map")
            recorder.wait_for_topics([topic_name(k) for k in keys], 10.0)
        twin.set_parameters([P("paused", value=False)])
        end = tm["retract"]
        print(f"demo: twin ready ({_filaments(twin)} filaments, dt {twin.twin.time_step:.3g} s); "
              f"simulating {end * 1e3:.2f} ms of sim time", flush=True)
        _progress(ex, twin, end, cfg.timeout - (time.monotonic() - t_start))
        spin_until = time.monotonic() + 1.0
        while time.monotonic() < spin_until:  # let the last messages arrive
            time.sleep(0.05)
        summary = _summary(cfg, rep, twin, wrenches, metrics, tm, time.monotonic() - t_start)
        got = twin.twin.contact_map()  # pitch [m] and origin (x, z) [m] of the map's node grid
        _plots(out, cfg, wrenches, maps, rep, truth_csv, tm, grid=None if got is None else got[1:])
    finally:
        for n in reversed(nodes):
            getattr(n, "close", lambda: None)()
        ex.shutdown(timeout_sec=5.0)
        if spinner.is_alive():
            spinner.join(timeout=5.0)
        if recorder is not None:
            stats = recorder.stop()
            written = sum(st.written for st in stats.values())
            dropped = sum(st.dropped for st in stats.values())
            print(f"demo: bag {out / 'bag'}: {written} messages on {len(stats)} topics "
                  f"({dropped} dropped)", flush=True)
        for n in reversed(nodes):
            n.destroy_node()
        if ctx.ok():
            rclpy.shutdown(context=ctx)
    summary["bag"] = str(out / "bag") if recorder is not None else None
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    return summary


def _spin_forever(ex: Any) -> None:
    from rclpy.executors import ExternalShutdownException

    try:
        ex.spin()
    except ExternalShutdownException:
        pass


def _filaments(twin: Any) -> str:
    m = twin.twin.metrics() if twin.twin is not None else {}
    return str(m.get("filament_count", "?"))


def _start_recorder(cfg: DemoConfig, out: Path, ctx: Any) -> Any:
    if not cfg.record:
        return None
    try:
        from brush_nodes.recorder import Recorder, RecorderConfig
    except ImportError as exc:
        print(f"demo: no recorder ({exc}); running without a bag", flush=True)
        return None
    bag = out / "bag"
    rec = Recorder(RecorderConfig(output=bag, all_topics=True, overwrite=True), context=ctx)
    rec.start()
    print(f"demo: recording every topic to {bag}", flush=True)
    return rec


def _probe(node: Any) -> tuple[list, list, list]:
    from brush_msgs_py.contract import TOPICS, message_class, qos_profile_for_class

    lists: tuple[list, list, list] = ([], [], [])
    for key, store, depth in (("wrench", lists[0], 100000), ("metrics", lists[1], 1000),
                              ("contact_map", lists[2], 100)):
        node.create_subscription(message_class(key), TOPICS[key].name, store.append,
                                 qos_profile_for_class(TOPICS[key].qos, depth=depth))
    return lists


def _progress(ex: Any, twin: Any, end: float, budget: float) -> None:
    from tqdm import tqdm

    t_end = time.monotonic() + max(budget, 10.0)
    shown = -1.0
    with tqdm(total=end * 1e3, unit="ms(sim)", mininterval=1.0,
              bar_format="{l_bar}{bar}| {n:.3f}/{total:.3f} ms sim [{elapsed}<{remaining}{postfix}]") as bar:
        while twin.error is None and twin.twin.sim_time < end - 0.5 * twin.twin.time_step:
            if time.monotonic() > t_end:
                raise UserError(f"demo: the twin did not reach {end * 1e3:.2f} ms sim time in the "
                                f"budget (at {twin.twin.sim_time * 1e3:.3f} ms); try --patch-arc smaller")
            time.sleep(0.1)
            now = min(twin.twin.sim_time, end) * 1e3  # the last chunk may end past `end`
            if now > shown:
                bar.update(now - max(shown, 0.0))
                bar.set_postfix_str(f"RTF {twin.rtf:.2e}", refresh=False)
                shown = now
    if twin.error:
        raise UserError(f"demo: the twin failed: {twin.error}")


def _metric(metrics: list, *keys: str) -> float:
    if not metrics:
        return float("nan")
    vals = {kv.key: kv.value for kv in metrics[-1].status[0].values}
    for k in keys:
        if k in vals:
            try:
                return float(vals[k])
            except ValueError:
                pass
    return float("nan")


def _summary(cfg: DemoConfig, rep: dict, twin: Any, wrenches: list, metrics: list,
             tm: dict, wall: float) -> dict[str, Any]:
    t = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in wrenches])
    f = np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z] for m in wrenches])
    w0, w1 = tm["dwell_start"], tm["retract"]
    win = (t > w0) & (t <= w1) if len(t) else np.zeros(0, bool)
    fn = float(-f[win, 1].mean()) if win.any() else float("nan")
    ft = float(f[win, 0].mean()) if win.any() else float("nan")
    m = twin.twin.metrics()
    s = {
        "device": cfg.device,
        "clamps_found": len(rep["clamps"]), "clamps_true": int(rep["truth_count"]),
        "precision": rep["precision"], "recall": rep["recall"],
        "center_rms_m": rep["center_rms_m"],
        "filaments": m.get("filament_count"), "elements": m.get("element_count"),
        "time_step_s": twin.twin.time_step,
        "dwell_window_s": [w0, w1],
        "wrench_samples": int(len(t)), "wrench_samples_in_dwell": int(win.sum()),
        "F_n_mu_N": fn, "F_t_mu_N": ft,
        "contact_area_m2": _metric(metrics, "contact_area", "contact_area_m2", "A_c"),
        "real_time_factor": _metric(metrics, "real_time_factor", "real_time_factor_node"),
        "sim_time_s": twin.twin.sim_time, "wall_time_s": wall,
        "rejected_inputs": twin.rejects.total,
    }
    print("\n## brush-cell demo summary")
    print(f"- vision: {s['clamps_found']} clamps found, {s['clamps_true']} true; "
          f"P {s['precision']:.1%}, R {s['recall']:.1%}, center RMS {s['center_rms_m'] * 1e6:.1f} um")
    tool = ("the scanned patch as a reduced tool" if not _cuda(cfg)
            else "the scene's full tool (its own pattern)")
    print(f"- twin ({cfg.device}, {tool}): {s['filaments']} filaments x {elements(cfg)} elements, "
          f"dt {s['time_step_s']:.3g} s, {s['sim_time_s'] * 1e3:.3f} ms simulated")
    print(f"- dwell {w0 * 1e3:.3f}-{w1 * 1e3:.3f} ms: F_n,mu {fn:.4g} N, F_t,mu {ft:.4g} N "
          f"({s['wrench_samples_in_dwell']} samples); A_c {s['contact_area_m2'] * 1e6:.4g} mm^2")
    print(f"- real-time factor {s['real_time_factor']:.3g}; wall {wall:.0f} s; "
          f"rejected inputs {s['rejected_inputs']}")
    return s


def _plots(out: Path, cfg: DemoConfig, wrenches: list, maps: list, rep: dict, truth_csv: Path,
           tm: dict, grid: tuple | None = None) -> None:
    """demo.png: clamps, wrench, contact map; ``grid`` = (pitch [m], origin (x, z) [m]) of the map."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from brush_msgs_py.image import image_to_array
    from brush_sim.vision.io import load_clamps

    fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
    truth = load_clamps(truth_csv)
    det = rep["clamps"]
    ax[0].scatter(truth.v * 1e3, truth.u * 1e3, s=30, facecolors="none", edgecolors="k", label="truth")
    ax[0].scatter(det.v * 1e3, det.u * 1e3, s=8, c="r", label="detected")
    ax[0].set(xlabel="v (axial) [mm]", ylabel="u (arc) [mm]", aspect="equal",
              title=f"clamps: P {rep['precision']:.0%} R {rep['recall']:.0%}")
    ax[0].legend(loc="upper center", bbox_to_anchor=(0.5, -0.8), ncol=2, fontsize=8)  # not over the clamps
    if wrenches:
        t = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in wrenches])
        f = np.array([[m.wrench.force.x, m.wrench.force.y] for m in wrenches])
        ax[1].plot(t * 1e3, -f[:, 1], label="F_n (normal) [N]")
        ax[1].plot(t * 1e3, f[:, 0], label="F_t (brushing direction) [N]")
        ax[1].axvspan(tm["dwell_start"] * 1e3, tm["retract"] * 1e3, color="0.9", label="dwell")
        ax[1].set(xlabel="sim time [ms]", ylabel="force on the workpiece [N]", title="dynamometer/wrench")
        ax[1].legend(fontsize=8)
    if maps:
        arr = image_to_array(maps[-1])
        rows, cols = np.nonzero(arr > 0)
        r0, c0 = (rows.min(), cols.min()) if len(rows) else (0, 0)
        r1, c1 = (rows.max() + 1, cols.max() + 1) if len(rows) else arr.shape
        pad = 8  # nodes around the touched region
        r0, c0 = max(r0 - pad, 0), max(c0 - pad, 0)
        r1, c1 = min(r1 + pad, arr.shape[0]), min(c1 + pad, arr.shape[1])
        pitch, origin = grid if grid is not None else (1e-3, (0.0, 0.0))
        x0, z0 = float(np.ravel(origin)[0]), float(np.ravel(origin)[1])
        ext = tuple(1e3 * v for v in (x0 + (c0 - 0.5) * pitch, x0 + (c1 - 0.5) * pitch,
                                      z0 + (r0 - 0.5) * pitch, z0 + (r1 - 0.5) * pitch))
        im = ax[2].imshow(arr[r0:r1, c0:c1] * 1e3, origin="lower", cmap="viridis", extent=ext,
                          aspect="equal")
        fig.colorbar(im, ax=ax[2], label="mean normal force per node [mN]")
        ax[2].set_title(f"twin/contact_map, touched region\n(node pitch {pitch * 1e3:.2f} mm)", fontsize=10)
        ax[2].set(xlabel="x_b, brushing direction on the plate [mm]", ylabel="x_a, tool axis [mm]")
        ax[2].text(0.01, 0.01, "origin: plate centre, below the spindle axis", transform=ax[2].transAxes,
                   fontsize=7, color="w")
    fig.tight_layout()
    fig.savefig(out / "demo.png", dpi=110)
    plt.close(fig)
    print(f"demo: plots in {out / 'demo.png'}")


def config_dict(cfg: DemoConfig) -> dict[str, Any]:
    d = asdict(cfg)
    d["out"] = str(cfg.out)
    d.pop("twin_factory", None)
    return d


def with_overrides(cfg: DemoConfig, **kw: Any) -> DemoConfig:
    return replace(cfg, **{k: v for k, v in kw.items() if v is not None})


"""`brush-cell demo`: the whole cell in one process on an embedded default.

LLTS emulator (a synthetic scan of a patch of the seed-1 brush body) -> vision
node (clamp detection, P/R against the synthetic truth) -> ``vision/clamps`` ->
twin node (the detected patch as a reduced tool on CPU; the scene's full tool
with ``--device cuda``) driven by the robot emulator (seed-1 approach-dwell-retract
in sim time, the twin waits for its commands) -> recorder (every topic to an
MCAP bag in ``out/``) -> a summary (clamps, P/R, F_n,mu, F_t,mu, A_c, real-time
factor, command-to-wrench latency) and plots. Then a wall-time phase: a second twin node on
the wall clock (``use_sim_time`` false) at the realtime level, the scene's full seed-1 tool,
driven by the robot emulator on the wall clock (a slow plunge: approach, dwell, retract in
about 3 s); its summary line gives the real-time factor, missed deadlines and latency.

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
    wall_phase: bool = True  #: run the wall-time phase after the sim-time chain
    wall_fidelity: str = "realtime"  #: level of the wall-time twin
    wall_feed_rate: float = 0.05  #: [m/s] approach/retract of the wall-time plunge (30 ms each)
    wall_dwell: float = 3.0  #: [s] at full infeed in the wall-time phase (the first contact costs the level a moment)
    wall_wrench_rate: float = 1000.0  #: [Hz] wrench of the wall-time twin
    backend_factory: Any = None  #: tests: a stand-in twin backend (brush_sim.twin.Backend)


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
        arrivals = _Arrivals(probe)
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
        twin = TwinNode(context=ctx, backend_factory=cfg.backend_factory, parameter_overrides=[
            P("use_sim_time", value=True), P("fidelity", value="scene"), P("overrides", value=overrides),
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
        summary = _summary(cfg, rep, twin, wrenches, metrics, tm, time.monotonic() - t_start, arrivals)
        got = twin.twin.contact_map()  # pitch [m] and origin (x, z) [m] of the map's node grid
        _plots(out, cfg, wrenches, maps, rep, truth_csv, tm, grid=None if got is None else got[1:])
        recorder = _stop_recorder(recorder, out)  # the bag holds the sim-time chain
        if cfg.wall_phase and (why := _wall_phase_unavailable(cfg)):
            print(f"- wall-time phase skipped: {why}", flush=True)
            summary["wall_phase"] = {"skipped": why}
        elif cfg.wall_phase:
            summary["wall_phase"] = _wall_phase(cfg, ctx, ex, nodes, out)
    finally:
        for n in reversed(nodes):
            getattr(n, "close", lambda: None)()
        ex.shutdown(timeout_sec=5.0)
        if spinner.is_alive():
            spinner.join(timeout=5.0)
        recorder = _stop_recorder(recorder, out)
        for n in reversed(nodes):
            n.destroy_node()
        if ctx.ok():
            rclpy.shutdown(context=ctx)
    summary["bag"] = str(out / "bag") if cfg.record else None
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    return summary


def _stop_recorder(recorder: Any, out: Path) -> None:
    """Stop the recorder (if running) and say what the bag holds; returns None."""
    if recorder is not None:
        stats = recorder.stop()
        written = sum(st.written for st in stats.values())
        dropped = sum(st.dropped for st in stats.values())
        print(f"demo: bag {out / 'bag'}: {written} messages on {len(stats)} topics "
              f"({dropped} dropped)", flush=True)
    return None


WALL_NAMESPACE = NAMESPACE + "_wall"


def wall_scene_overrides(cfg: DemoConfig) -> list[str]:
    """Overrides of seed1_round_brush for the wall-time phase: the full tool, a slow plunge."""
    return [f"process.feed_rate={cfg.wall_feed_rate}", f"process.dwell={cfg.wall_dwell}",
            f"outputs.wrench_sample_rate={cfg.wall_wrench_rate}", "process.settle_revolutions=0"]


def _wall_phase_unavailable(cfg: DemoConfig) -> str | None:
    """Why the wall-time phase cannot run here (the realtime level not installed), or None."""
    if cfg.backend_factory is not None or cfg.wall_fidelity != "realtime":
        return None
    import importlib.util

    if importlib.util.find_spec("brush_sim.realtime") is None:
        return "the realtime level (brush_sim.realtime) is not available in this install"
    return None


def _wall_phase(cfg: DemoConfig, ctx: Any, ex: Any, nodes: list, out: Path) -> dict[str, Any]:
    """The robot emulator on the wall clock against a wall-clock twin at ``cfg.wall_fidelity``."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter as P

    from brush_nodes.robot_emulator import RobotEmulator
    from brush_nodes.twin_node import TwinNode
    from brush_sim.motion import program_from_scene
    from brush_sim.scene import load_scene
    from brush_sim.twin import fidelity_overrides

    ov = wall_scene_overrides(cfg)
    prog = program_from_scene(load_scene("seed1_round_brush", overrides=fidelity_overrides(cfg.wall_fidelity) + ov))
    print(f"demo: wall-time phase: the {cfg.wall_fidelity} twin on the wall clock, the robot emulator "
          f"plunging {prog.duration:.2f} s in real time ...", flush=True)
    for n in nodes:  # the sim-time chain is done: its nodes leave the executor's wait set
        ex.remove_node(n)
    wex = SingleThreadedExecutor(context=ctx)  # a third of the per-callback cost of the multi-threaded one
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            wex.spin_once(timeout_sec=0.05)

    spinner = threading.Thread(target=spin, name="demo-wall-executor", daemon=True)
    try:
        return _wall_run(cfg, ctx, wex, spinner, nodes, ov, prog)
    finally:
        stop.set()
        if spinner.is_alive():
            spinner.join(timeout=5.0)
        wex.shutdown(timeout_sec=2.0)


def _wall_run(cfg: DemoConfig, ctx: Any, ex: Any, spinner: Any, nodes: list, ov: list[str],
              prog: Any) -> dict[str, Any]:
    import rclpy
    from rclpy.parameter import Parameter as P

    from brush_nodes.robot_emulator import RobotEmulator
    from brush_nodes.twin_node import TwinNode

    t0 = time.monotonic()
    twin = TwinNode(context=ctx, namespace=WALL_NAMESPACE, backend_factory=cfg.backend_factory,
                    parameter_overrides=[
                        P("use_sim_time", value=False), P("fidelity", value=cfg.wall_fidelity),
                        P("overrides", value=ov), P("device", value=cfg.device), P("chunk", value=0.001),
                        P("max_velocity", value=1.0), P("max_acceleration", value=1e3),
                        P("metrics_period", value=0.1), P("map_period", value=0.5)])
    nodes.append(twin)
    ex.add_node(twin)
    spinner.start()
    _spin(ex, lambda: twin.ready.is_set(), 600.0, "the wall-time twin")
    if twin.error:
        raise UserError(f"demo: the wall-time twin failed: {twin.error}")
    ready_s = time.monotonic() - t0
    probe = rclpy.create_node("demo_wall_probe", context=ctx, namespace=WALL_NAMESPACE)
    nodes.append(probe)
    arrivals = _Arrivals(probe, poses=False)  # a wall-clock command is sent at its stamp
    robot = RobotEmulator(context=ctx, namespace=WALL_NAMESPACE, parameter_overrides=[
        P("use_sim_time", value=False), P("overrides", value=ov), P("rate", value=1000.0),
        P("wall_rate", value=100.0), P("lookahead", value=0.0)])
    nodes.append(robot)
    for n in (probe, robot):
        ex.add_node(n)
    _spin(ex, lambda: robot.origin_ns != 0, 30.0, "the robot emulator on the wall clock")
    s0, c0, m0, w0 = twin.twin.sim_time, twin.chunks, twin.missed_deadlines, time.monotonic()
    _spin(ex, lambda: robot.finished or twin.error is not None, prog.duration + 60.0, "the wall-time program")
    # a twin behind the wall clock still has the end of the program to compute
    t_prog_end = twin.timebase.to_twin(robot.origin_ns) + prog.duration  # [s] twin time
    _spin(ex, lambda: twin.twin.sim_time >= t_prog_end - 1e-3 or twin.error is not None, 120.0,
          "the wall-time twin to reach the program's end")
    if twin.error:
        raise UserError(f"demo: the wall-time twin failed: {twin.error}")
    wall = time.monotonic() - w0
    s1, c1, m1 = twin.twin.sim_time, twin.chunks, twin.missed_deadlines
    time.sleep(0.3)  # the last wrenches
    stamps = [robot.origin_ns + int(round(k * 1e9 / 1000.0)) for k in range(robot.sent)]
    lat = arrivals.latency_ms([(st, st) for st in stamps])
    win0, win1 = (robot.origin_ns + t * 1e9 for t in prog.dwell_window)
    half = 0.5 * (win0 + win1)  # F_n,mu over the second half of the dwell: settled however late commands came
    t = np.array([a[0] for a in arrivals.wrench], dtype=np.int64)
    m = twin.twin.metrics()
    res = {"fidelity": cfg.wall_fidelity, "filaments": m.get("filament_count", twin.scene.tool.filament_count),
           "ready_s": ready_s, "program_s": prog.duration, "wall_s": wall, "real_time_factor": (s1 - s0) / wall,
           "chunks": c1 - c0, "missed_deadlines": m1 - m0, "latency_ms": lat,
           "command_delay_ms_p50": twin.command_delay_ms(50), "wrench_samples": int(len(t)),
           "wrench_samples_in_dwell": int(((t > win0) & (t <= win1)).sum()),
           "F_n_mu_dwell_N": arrivals.mean_normal_force(half, win1), "rejected_inputs": twin.rejects.total,
           "rejected_last": dict(twin.rejects.last), "wrench_received": len(arrivals.wrench),
           "commands_sent": robot.sent}
    print(f"- wall-time phase ({cfg.wall_fidelity}, {res['filaments']} filaments, ready in {ready_s:.1f} s): "
          f"RTF {res['real_time_factor']:.3f} over {wall:.2f} s wall, missed deadlines {res['missed_deadlines']} "
          f"of {res['chunks']} chunks of 1 ms; latency p50 {lat['p50']:.2f} ms, p99 {lat['p99']:.2f} ms, "
          f"max {lat['max']:.2f} ms; F_n,mu (second half of the dwell) {res['F_n_mu_dwell_N']:.4g} N; rejected inputs "
          f"{res['rejected_inputs']}", flush=True)
    return res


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


class _Arrivals:
    """(stamp, arrival) [ns] of the wrenches and pose commands a probe node receives."""

    def __init__(self, node: Any, *, poses: bool = True):
        from brush_msgs_py.contract import TOPICS, message_class, qos_profile_for_class

        self.wrench: list[tuple[int, int]] = []
        self.normal_force: list[float] = []  #: [N] F_n = -F_y of each wrench in ``wrench``
        self.pose: list[tuple[int, int]] = []

        def on_wrench(m: Any) -> None:
            self.wrench.append((m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec, time.time_ns()))
            self.normal_force.append(-m.wrench.force.y)

        def on_pose(m: Any) -> None:
            self.pose.append((m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec, time.time_ns()))

        for key, cb in (("wrench", on_wrench), ("workpiece_pose", on_pose))[:2 if poses else 1]:
            node.create_subscription(message_class(key), TOPICS[key].name, cb,
                                     qos_profile_for_class(TOPICS[key].qos, depth=100000))

    def mean_normal_force(self, t0_ns: float, t1_ns: float) -> float:
        """[N] mean F_n of the wrenches stamped in (t0, t1] [ns]; NaN if none."""
        t = np.array([w[0] for w in self.wrench], dtype=np.int64)
        f = np.array(self.normal_force)
        sel = (t > t0_ns) & (t <= t1_ns)
        return float(f[sel].mean()) if sel.any() else float("nan")

    def latency_ms(self, commands: list[tuple[int, int]] | None = None) -> dict[str, float]:
        """Command-to-wrench latency [ms]: for each pose command (stamp, sent) [ns] (default: the poses
        received, sent = their arrival here), from its sending to the arrival of the first wrench
        stamped at or after its stamp (p50, p99, max; NaN without data)."""
        lat = command_to_wrench_latency(self.pose if commands is None else commands, self.wrench)
        if not len(lat):
            return {"p50": float("nan"), "p99": float("nan"), "max": float("nan"), "commands": 0}
        return {"p50": float(np.percentile(lat, 50)), "p99": float(np.percentile(lat, 99)),
                "max": float(lat.max()), "commands": int(len(lat))}


def command_to_wrench_latency(commands: list[tuple[int, int]], wrenches: list[tuple[int, int]]) -> np.ndarray:
    """[ms] for each command (stamp, arrival) [ns]: the arrival of the first wrench (stamp, arrival) stamped
    at or after the command's stamp, minus the command's arrival (commands without one are left out)."""
    if not commands or not wrenches:
        return np.zeros(0)
    c = np.array(sorted(commands), dtype=np.int64)
    w = np.array(sorted(wrenches), dtype=np.int64)
    first_arrival = np.minimum.accumulate(w[::-1, 1])[::-1]  # earliest arrival among wrenches from i on
    i = np.searchsorted(w[:, 0], c[:, 0], side="left")
    ok = i < len(w)
    return (first_arrival[i[ok]] - c[ok, 1]) * 1e-6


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
             tm: dict, wall: float, arrivals: "_Arrivals") -> dict[str, Any]:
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
        "latency_ms": arrivals.latency_ms(),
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
    lat = s["latency_ms"]
    print(f"- sim-time chain: real-time factor {s['real_time_factor']:.3g}; command-to-wrench latency "
          f"p50 {lat['p50']:.3g} ms, p99 {lat['p99']:.3g} ms, max {lat['max']:.3g} ms; wall {wall:.0f} s; "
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
    d.pop("backend_factory", None)
    return d


def with_overrides(cfg: DemoConfig, **kw: Any) -> DemoConfig:
    return replace(cfg, **{k: v for k, v in kw.items() if v is not None})


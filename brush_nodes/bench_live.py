"""`brush-cell bench live`: an outside controller on the wall clock against the live twin.

The twin node runs in this process on the wall clock (``use_sim_time`` false) at the chosen
fidelity (default ``realtime``). A controller in its own process (rclpy, wall time) streams
``robot/workpiece_pose`` at ``rate`` (1 kHz) stamped with the wall clock at the moment it sends:
the seed-1 plunge into the brush and back (approach at ``feed_rate`` to the scene's infeed, dwell,
retract, rest), over and over, for ``duration`` seconds. It subscribes to ``dynamometer/wrench``
and takes, for each command, the wall time at which the first wrench stamped at or after the
command's stamp arrived: the command-to-wrench latency (it holds the chunk the command falls in,
the chunk's computation and the transport). Reported: the twin's real-time factor over the run
and by the phase it computes, its capacity without ROS (the same plunge through the Twin facade,
unpaced: RTF by phase)
(twin time advanced / wall time), chunks that missed their deadline (published more than one chunk
after their end), the wrench rate published and received, latency p50/p99/max, CPU of both
processes, refused commands, and the error of the twin's wrench against a DEM replay
(:func:`brush_sim.replay.replay`, as `brush-sim replay-twin` does) of the same
commands over a window that starts in the first dwell (the DEM cannot run 60 s on 2 cores).
"""

from __future__ import annotations

import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from brush_sim.errors import UserError

__all__ = ["LiveConfig", "run_live", "controller_main", "controller_program"]


@dataclass(frozen=True, kw_only=True)
class LiveConfig:
    """Options of `bench live` (SI units)."""

    scene: str = "seed1_round_brush"
    overrides: tuple[str, ...] = ()
    fidelity: str = "realtime"
    device: str = "cpu"
    duration: float = 60.0  #: [s] wall time the controller streams
    rate: float = 1000.0  #: [Hz] pose commands
    chunk: float = 0.001  #: [s] the twin's chunk
    wrench_rate: float = 1000.0  #: [Hz] the scene's wrench sample rate
    feed_rate: float = 0.01  #: [m/s] approach and retract of the controller's plunge
    dwell: float = 0.5  #: [s] at full infeed per cycle
    rest: float = 0.2  #: [s] at the start gap per cycle
    stamp_tolerance: float = 1.0  #: [s]
    replay: bool = True
    replay_fidelity: str = "coarse"
    replay_device: str = "cpu"
    replay_overrides: tuple[str, ...] = ()
    replay_duration: float = 0.01  #: [s] of commands replayed in the DEM
    replay_offset: float = 0.1  #: [s] from the start of the first dwell to the replay window (live twin settled)
    replay_settle: float = 0.3  #: fraction of the replay window left out of the means (DEM start)
    results: Path | None = None  #: markdown file the table is appended to (None: not written)
    command: str = "brush-cell bench live"
    backend_factory: Any = None  #: tests: a stand-in backend instead of the fidelity level
    extra: dict = field(default_factory=dict)


def _scene_overrides(cfg: LiveConfig) -> list[str]:
    return [f"outputs.wrench_sample_rate={cfg.wrench_rate}", *cfg.overrides]


def controller_program(scene: Any, cfg: dict) -> Any:
    """One cycle of the controller's plunge (brush_sim.motion.approach_dwell_retract), round brush."""
    from brush_sim.motion import approach_dwell_retract

    tool, proc = scene.tool, scene.process
    if tool.kind != "round":
        raise UserError(f"bench live plunges a round brush; scene {scene.name!r} has tool.kind {tool.kind!r}")
    return approach_dwell_retract(outer_diameter=tool.outer_diameter, infeed=proc.infeed,
                                  feed_rate=cfg["feed_rate"], dwell=cfg["dwell"],
                                  spindle_speed=proc.omega(tool.tip_radius), start_gap=proc.start_gap,
                                  settle_time=cfg["rest"])


# ---- controller process ----------------------------------------------------------------------
def controller_main(argv: list[str] | None = None) -> int:
    """The outside controller: poses at ``rate`` on the wall clock, latencies from the wrench."""
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rclpy.executors import SingleThreadedExecutor

    from brush_msgs_py.contract import TOOL_FRAME, TOPICS, message_class, qos_profile_for_class
    from brush_nodes.commands._common import init_rclpy
    from brush_sim.scene import load_scene

    a = json.loads((argv or sys.argv[1:])[0])
    scene = load_scene(a["scene"], overrides=a["overrides"])
    prog = controller_program(scene, a)
    ctx = init_rclpy()
    node = rclpy.create_node("bench_live_controller", context=ctx, namespace=a["namespace"])
    pub = node.create_publisher(PoseStamped, TOPICS["workpiece_pose"].name,
                                qos_profile_for_class(TOPICS["workpiece_pose"].qos, depth=1000))
    sent_ns: list[int] = []
    positions: list[tuple[float, float, float]] = []
    lat_ns: list[int] = []
    wrench_t: list[int] = []
    wrench_f: list[tuple[float, float, float]] = []
    lock = threading.Lock()
    ptr = [0]

    def on_wrench(msg: Any) -> None:
        now = time.time_ns()
        s = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        f = msg.wrench.force
        with lock:
            wrench_t.append(s)
            wrench_f.append((f.x, f.y, f.z))
            while ptr[0] < len(sent_ns) and sent_ns[ptr[0]] <= s:
                lat_ns.append(now - sent_ns[ptr[0]])
                ptr[0] += 1

    node.create_subscription(message_class("wrench"), TOPICS["wrench"].name, on_wrench,
                             qos_profile_for_class(TOPICS["wrench"].qos, depth=10000))
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.05)

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    t_end = time.monotonic() + 60.0
    while (pub.get_subscription_count() == 0 or node.count_publishers(TOPICS["wrench"].name) == 0) \
            and time.monotonic() < t_end:
        time.sleep(0.01)
    time.sleep(0.2)
    period = 1.0 / a["rate"]
    n_total = int(a["duration"] * a["rate"])
    msg = PoseStamped()
    msg.header.frame_id = TOOL_FRAME
    msg.pose.orientation.w = 1.0
    late = 0
    worst = 0.0
    cpu0 = time.process_time()
    t0 = time.monotonic()
    for k in range(n_total):
        due = t0 + k * period
        while True:
            left = due - time.monotonic()
            if left <= 0:
                break
            time.sleep(min(left, 0.0005) if left > 0.0002 else 0)
        behind = time.monotonic() - due
        worst = max(worst, behind)
        if behind > period:
            late += 1
        p = prog.position(math.fmod(k * period, prog.duration))
        stamp = time.time_ns()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(c) for c in p)
        with lock:
            sent_ns.append(stamp)
            positions.append((float(p[0]), float(p[1]), float(p[2])))
        pub.publish(msg)
    elapsed = time.monotonic() - t0
    time.sleep(0.5)  # the last wrenches
    cpu = time.process_time() - cpu0
    with lock:
        lat = np.array(lat_ns, dtype=np.int64)
        np.savez(a["out"], sent_ns=np.array(sent_ns, np.int64), positions=np.array(positions),
                 wrench_ns=np.array(wrench_t, np.int64), wrench_force=np.array(wrench_f).reshape(-1, 3),
                 latency_ns=lat)
        report = {"sent": len(sent_ns), "elapsed": elapsed, "late_sends": late, "worst_send_delay": worst,
                  "wrench_received": len(wrench_t), "answered": int(ptr[0]), "cpu_s": cpu}
    stop.set()
    spinner.join(timeout=5.0)
    ex.shutdown(timeout_sec=2.0)
    node.destroy_node()
    rclpy.shutdown(context=ctx)
    print(json.dumps(report), flush=True)
    return 0


# ---- orchestration -----------------------------------------------------------------------------
def _check(cfg: LiveConfig) -> None:
    for name in ("duration", "rate", "chunk", "wrench_rate", "feed_rate", "dwell", "replay_duration",
                 "stamp_tolerance"):
        v = getattr(cfg, name)
        if not (math.isfinite(v) and v > 0):
            raise UserError(f"--{name.replace('_', '-')} {v:g}: expected a finite value > 0")
    if not 0 <= cfg.replay_settle < 1:
        raise UserError(f"--replay-settle {cfg.replay_settle:g}: expected in [0, 1)")
    if cfg.wrench_rate < 1000.0:
        raise UserError(f"--wrench-rate {cfg.wrench_rate:g} Hz: the live twin publishes the wrench at "
                        f">= 1 kHz; give at least 1000")


def _cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def run_live(cfg: LiveConfig) -> dict[str, Any]:
    """Run the bench; returns the results (also printed as a table and, with ``results``, written)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter as P
    from rclpy.signals import SignalHandlerOptions

    from brush_nodes.twin_node import TwinNode
    from brush_sim.scene import load_scene
    from brush_sim.twin import fidelity_overrides

    _check(cfg)
    scene_ov = _scene_overrides(cfg)
    scene = load_scene(cfg.scene, overrides=fidelity_overrides(cfg.fidelity) + scene_ov)
    controller_program(scene, {"feed_rate": cfg.feed_rate, "dwell": cfg.dwell, "rest": cfg.rest})
    ns = f"/bench_live_{os.getpid()}"
    work = Path(tempfile.mkdtemp(prefix="brush_bench_live_"))
    ctx = Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    ex = SingleThreadedExecutor(context=ctx)  # a third of the per-callback cost of the multi-threaded one
    twin = TwinNode(context=ctx, namespace=ns, backend_factory=cfg.backend_factory, parameter_overrides=[
        P("use_sim_time", value=False), P("scene", value=cfg.scene), P("overrides", value=scene_ov),
        P("fidelity", value=cfg.fidelity), P("device", value=cfg.device), P("chunk", value=cfg.chunk),
        P("stamp_tolerance", value=cfg.stamp_tolerance), P("metrics_period", value=0.1),
        P("map_period", value=0.5),  # a contact map costs the realtime level tens of ms
        P("max_velocity", value=1.0), P("max_acceleration", value=1e3)])
    ex.add_node(twin)
    spinner = threading.Thread(target=ex.spin, name="bench-live-executor", daemon=True)
    spinner.start()
    res: dict[str, Any] = {}
    try:
        t_build = time.monotonic()
        print(f"bench live: building the twin ({cfg.fidelity}) ...", file=sys.stderr, flush=True)
        while not twin.ready.wait(0.1):
            if time.monotonic() - t_build > 1800:
                raise UserError("bench live: the twin was not ready within 30 min")
        if twin.error:
            raise UserError(f"bench live: the twin failed: {twin.error}")
        ready_s = time.monotonic() - t_build
        spec = {"scene": cfg.scene, "overrides": scene_ov, "rate": cfg.rate, "duration": cfg.duration,
                "feed_rate": cfg.feed_rate, "dwell": cfg.dwell, "rest": cfg.rest, "namespace": ns,
                "out": str(work / "controller.npz")}
        print(f"bench live: twin ready in {ready_s:.1f} s; controller streams poses at {cfg.rate:g} Hz "
              f"for {cfg.duration:g} s ...", file=sys.stderr, flush=True)
        proc = subprocess.Popen([sys.executable, "-c", "import sys; from brush_nodes.bench_live import "
                                 "controller_main; sys.exit(controller_main())", json.dumps(spec)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        # samples of the twin's counters; the run window is the controller's first to last command
        samples: list[tuple] = []
        from tqdm import tqdm

        t_start = time.monotonic()
        with tqdm(total=round(cfg.duration), unit="s", desc="bench live", disable=None) as bar:
            while proc.poll() is None:
                samples.append((time.time_ns(), twin.twin.sim_time, twin.chunks, twin.missed_deadlines,
                                twin.samples_published, _cpu_s()))
                time.sleep(0.05)
                bar.n = min(round(time.monotonic() - t_start), bar.total)
                bar.refresh()
        out, err = proc.communicate(timeout=60)
        if proc.returncode != 0:
            raise UserError(f"bench live: the controller failed (exit {proc.returncode}):\n{err[-2000:]}")
        rep = json.loads(out.strip().splitlines()[-1])
        data = dict(np.load(work / "controller.npz"))
        sent = data["sent_ns"]
        if len(sent) < 2:
            raise UserError("bench live: the controller sent fewer than 2 commands")
        inside = [x for x in samples if sent[0] <= x[0] <= sent[-1]]
        if len(inside) < 2:
            raise UserError("bench live: the run is too short to measure (give a longer --duration)")
        (n0, s0, chunks0, missed0, samples0, c0), (n1, s1, chunks1, missed1, samples1, c1) = inside[0], inside[-1]
        wall = (n1 - n0) * 1e-9
        phase_rtf = _rtf_by_phase(inside, sent[0], twin.timebase, controller_program(
            scene, {"feed_rate": cfg.feed_rate, "dwell": cfg.dwell, "rest": cfg.rest}))
        lat = data["latency_ns"] * 1e-6
        wt = data["wrench_ns"]
        received = int(((wt >= sent[0]) & (wt <= sent[-1])).sum())
        m = twin.twin.metrics()
        res = {
            "fidelity": cfg.fidelity, "scene": cfg.scene, "overrides": scene_ov,
            "filaments": m.get("filament_count", scene.tool.filament_count), "ready_s": ready_s,
            "duration_s": wall, "commands_sent": rep["sent"], "command_rate_hz": rep["sent"] / rep["elapsed"],
            "controller_late_sends": rep["late_sends"], "controller_worst_send_delay_s": rep["worst_send_delay"],
            "real_time_factor": (s1 - s0) / wall, "real_time_factor_by_phase": phase_rtf,
            "chunks": chunks1 - chunks0,
            "missed_deadlines": missed1 - missed0,
            "wrench_published_hz": (samples1 - samples0) / wall,
            "wrench_received_hz": received / ((sent[-1] - sent[0]) * 1e-9),
            "latency_ms_p50": float(np.percentile(lat, 50)) if len(lat) else float("nan"),
            "latency_ms_p99": float(np.percentile(lat, 99)) if len(lat) else float("nan"),
            "latency_ms_max": float(lat.max()) if len(lat) else float("nan"),
            "commands_answered": rep["answered"], "cpu_twin_pct": 100.0 * (c1 - c0) / wall,
            "cpu_controller_pct": 100.0 * rep["cpu_s"] / rep["elapsed"],
            "command_delay_ms_p50": twin.command_delay_ms(50), "command_delay_ms_max": twin.command_delay_ms(100),
            "refused_commands": twin.rejects.total, "refused_last": dict(twin.rejects.last),
            "load_average": os.getloadavg()[0],
        }
    finally:
        twin.close()
        ex.shutdown(timeout_sec=5.0)
        twin.destroy_node()
        if ctx.ok():
            rclpy.shutdown(context=ctx)
    if res:
        print("bench live: the level's capacity without ROS (one plunge cycle) ...", file=sys.stderr, flush=True)
        res["capacity"] = capacity(cfg, scene)
    if cfg.replay and res:
        res["replay"] = _replay(cfg, data)
    _report(cfg, res)
    return res


PHASES = {"settle": "plate off the tips", "approach": "plate moving in contact", "retract": "plate moving in contact",
          "dwell": "plate still in contact"}


def _rtf_by_phase(samples: list[tuple], start_ns: int, timebase: Any, prog: Any) -> dict[str, float]:
    """The twin's RTF while it computes each kind of the controller's phases: twin time advanced over
    wall time between consecutive samples, by the program phase at the twin's time (the twin may lag
    the controller, so this is the phase it is computing, not the one being sent)."""
    adv: dict[str, list[float]] = {}
    for (n0, s0, *_), (n1, s1, *_) in zip(samples[:-1], samples[1:]):
        mid = timebase.to_stamp_ns(0.5 * (s0 + s1))
        if mid < start_ns:
            continue
        kind = PHASES.get(prog.phase(math.fmod((mid - start_ns) * 1e-9, prog.duration)), "other")
        a = adv.setdefault(kind, [0.0, 0.0])
        a[0] += s1 - s0
        a[1] += (n1 - n0) * 1e-9
    return {k: v[0] / v[1] for k, v in adv.items() if v[1] > 0}


def capacity(cfg: LiveConfig, scene: Any, *, cycles: int = 1) -> dict[str, Any]:
    """What the level computes per wall second without ROS or pacing: the controller's plunge at
    ``cfg.rate`` through :class:`brush_sim.twin.Twin` (one ``advance_to`` per ``cfg.chunk``), wall
    time per phase kind -> RTF by phase (``PHASES``) and over the cycle."""
    from brush_sim.follower import MotionLimits
    from brush_sim.twin import Twin

    prog = controller_program(scene, {"feed_rate": cfg.feed_rate, "dwell": cfg.dwell, "rest": cfg.rest})
    twin = Twin(scene, fidelity=cfg.fidelity, device=cfg.device, chunk_s=cfg.chunk, backend=cfg.backend_factory,
                limits=MotionLimits(max_velocity=1.0, max_acceleration=1e3))
    wall: dict[str, list[float]] = {}
    n = int(round(cycles * prog.duration / cfg.chunk))
    j = 0  # next command
    for k in range(n):
        t0 = k * cfg.chunk
        while j / cfg.rate < t0 + cfg.chunk - 1e-12:  # the commands stamped in this chunk
            ts = j / cfg.rate
            twin.command_pose(ts, prog.position(math.fmod(ts, prog.duration)))
            j += 1
        a = time.perf_counter()
        twin.advance_to(t0 + cfg.chunk)
        kind = PHASES.get(prog.phase(math.fmod(t0, prog.duration)), "other")
        w = wall.setdefault(kind, [0.0, 0.0])
        w[0] += cfg.chunk
        w[1] += time.perf_counter() - a
    out = {k: v[0] / v[1] for k, v in wall.items() if v[1] > 0}
    out["cycle"] = sum(v[0] for v in wall.values()) / max(sum(v[1] for v in wall.values()), 1e-12)
    return out


def _replay(cfg: LiveConfig, data: dict) -> dict[str, Any]:
    """The same commands through a DEM twin over ``replay_duration`` from the first dwell."""
    from brush_sim.replay import Recording, compare_wrenches, replay
    from brush_sim.follower import MotionLimits
    from brush_sim.scene import load_scene
    from brush_sim.twin import Twin, fidelity_overrides

    scene = load_scene(cfg.scene, overrides=fidelity_overrides(cfg.replay_fidelity) + _scene_overrides(cfg)
                       + list(cfg.replay_overrides))
    prog = controller_program(scene, {"feed_rate": cfg.feed_rate, "dwell": cfg.dwell, "rest": cfg.rest})
    sent, pos = data["sent_ns"], data["positions"]
    d0, d1 = prog.dwell_window
    if cfg.replay_offset + cfg.replay_duration > d1 - d0:
        return {"note": f"the replay window ({cfg.replay_offset:g} s + {cfg.replay_duration:g} s) does not fit "
                        f"the dwell ({d1 - d0:g} s)"}
    w0 = int(sent[0] + (d0 + cfg.replay_offset) * 1e9)  # in the controller's first dwell (its clock)
    w1 = int(w0 + cfg.replay_duration * 1e9)
    sel = (sent >= w0) & (sent <= w1)
    before = int(np.searchsorted(sent, w0)) - 1  # the pose in force when the window opens, at its start
    if before >= 0:
        sel[before] = True
    wsel = (data["wrench_ns"] >= w0) & (data["wrench_ns"] <= w1)
    if sel.sum() < 1 or wsel.sum() < 2:
        return {"note": f"too few commands or wrenches in the replay window ({int(sel.sum())} commands, "
                        f"{int(wsel.sum())} wrenches): is the run shorter than its first dwell?"}
    t_cmd = np.maximum(sent[sel] - w0, 0) * 1e-9
    rec = Recording(pose=(t_cmd, pos[sel]), twist=(np.zeros(0), np.zeros((0, 3))),
                    spindle=(np.zeros(0), np.zeros(0)),
                    wrench=((data["wrench_ns"][wsel] - w0) * 1e-9, data["wrench_force"][wsel]), t_ref_ns=w0)
    limits = MotionLimits(max_velocity=100.0, max_acceleration=1.0e7, max_jump=0.01, max_spindle_speed=1e5,
                          max_spindle_acceleration=1e9)  # brush-sim replay-twin's defaults
    start = pos[sel][0]  # both replays start at the pose in force when the window opens
    # the DEM starts with the plate already at that pose, in the tips' way: its start transient can
    # cross the health guard's energy bound, so the guard records (reported as dem_health) rather than
    # stops, and the means leave out the first replay_settle of the window
    dem = Twin(scene, fidelity=cfg.replay_fidelity, device=cfg.replay_device, limits=limits, position=start,
               keep_going=True,
               log=lambda line: print(f"bench live: replay: {line}", file=sys.stderr, flush=True))
    wall0 = time.perf_counter()
    t_sim, f_sim, refused = replay(dem, rec, duration=cfg.replay_duration)
    wall = time.perf_counter() - wall0
    # the same commands through the twin's own level offline: the level's error without the live
    # run's delays and refusals
    live_scene = load_scene(cfg.scene, overrides=fidelity_overrides(cfg.fidelity) + _scene_overrides(cfg))
    offline = Twin(live_scene, fidelity=cfg.fidelity, device=cfg.device, limits=limits, backend=cfg.backend_factory,
                   position=start)
    t_off, f_off, _ = replay(offline, rec, duration=cfg.replay_duration, progress=False)
    t_live, f_live = rec.wrench
    settle = cfg.replay_settle * cfg.replay_duration
    out: dict[str, Any] = {"fidelity": cfg.replay_fidelity, "device": cfg.replay_device,
                           "window_s": [settle, cfg.replay_duration], "dem_wall_s": wall,
                           "dem_real_time_factor": cfg.replay_duration / wall, "refused": len(refused),
                           "filaments": dem.metrics().get("filament_count"),
                           "dem_health": (dem.health or {}).get("status")}
    for name, comp, sign in (("F_n", 1, -1.0), ("F_t", 0, 1.0)):
        ref = sign * f_sim[t_sim >= settle, comp]
        for who, t_w, f_w in (("live", t_live, f_live), ("offline", t_off, f_off)):
            got = sign * f_w[t_w >= settle, comp]
            if len(got) and len(ref):
                out[f"{name}_mu_{who}_N"] = float(got.mean())
                out[f"{name}_mu_{who}_error"] = (float(got.mean()) - float(ref.mean())) / float(ref.mean()) \
                    if ref.mean() != 0 else float("nan")
        if len(ref):
            out[f"{name}_mu_dem_N"] = float(ref.mean())
    cmp = compare_wrenches(t_sim, f_sim, t_live, f_live)
    if cmp.get("samples"):
        out["F_n_rms_difference_N"] = cmp["normal_rms_difference"]
    return out


def _report(cfg: LiveConfig, r: dict[str, Any]) -> str:
    from brush_sim.bench._results import append_section, markdown_table

    if not r:
        return ""
    rows = [
        ["twin", f"{r['fidelity']}, {r['filaments']} filaments, ready in {r['ready_s']:.1f} s"],
        ["controller", f"{r['commands_sent']} poses at {r['command_rate_hz']:.0f} Hz "
                       f"(late sends {r['controller_late_sends']}, worst {r['controller_worst_send_delay_s'] * 1e3:.2f} ms)"],
        ["real-time factor", f"{r['real_time_factor']:.4f} over the run; "
                             + ", ".join(f"{v:.3g} {k}" for k, v in sorted(r["real_time_factor_by_phase"].items()))],
        ["capacity without ROS (RTF)", ", ".join(f"{v:.3g} {k}" for k, v in sorted(r["capacity"].items())
                                                 if k != "cycle") + f"; {r['capacity']['cycle']:.3g} over a cycle"],
        ["missed deadlines", f"{r['missed_deadlines']} of {r['chunks']} chunks of {cfg.chunk * 1e3:g} ms"],
        ["wrench", f"published {r['wrench_published_hz']:.0f} Hz, received {r['wrench_received_hz']:.0f} Hz"],
        ["command delivery to the twin", f"p50 {r['command_delay_ms_p50']:.2f} ms, max "
                                         f"{r['command_delay_ms_max']:.2f} ms (arrival - stamp)"],
        ["command-to-wrench latency", f"p50 {r['latency_ms_p50']:.2f} ms, p99 {r['latency_ms_p99']:.2f} ms, "
                                      f"max {r['latency_ms_max']:.2f} ms ({r['commands_answered']} commands)"],
        ["CPU", f"twin {r['cpu_twin_pct']:.0f} %, controller {r['cpu_controller_pct']:.0f} % of one core"],
        ["refused commands", str(r["refused_commands"])],
    ]
    rp = r.get("replay")
    if rp and "note" not in rp:
        nan = float("nan")
        for who, what in (("live", "the live twin"), ("offline", f"{r['fidelity']} replayed offline")):
            rows.append([f"{what} vs DEM replay ({rp['fidelity']}, {rp['filaments']} filaments, {rp['device']})",
                         f"F_n,mu {rp.get(f'F_n_mu_{who}_N', nan):.4g} vs {rp.get('F_n_mu_dem_N', nan):.4g} N "
                         f"({100 * rp.get(f'F_n_mu_{who}_error', nan):+.1f} %), F_t,mu "
                         f"{rp.get(f'F_t_mu_{who}_N', nan):.4g} vs {rp.get('F_t_mu_dem_N', nan):.4g} N "
                         f"({100 * rp.get(f'F_t_mu_{who}_error', nan):+.1f} %) over "
                         f"{rp['window_s'][0] * 1e3:.1f}-{rp['window_s'][1] * 1e3:.1f} ms of a window "
                         f"{cfg.replay_offset:g} s into the first dwell; DEM RTF {rp['dem_real_time_factor']:.2g}"])
    elif rp:
        rows.append(["vs DEM replay", rp["note"]])
    table = markdown_table(["quantity", "value"], rows)
    body = (f"{table}\n\nScene {r['scene']} ({', '.join(r['overrides'])}); chunk {cfg.chunk * 1e3:g} ms; controller "
            f"plunge: feed {cfg.feed_rate:g} m/s, dwell {cfg.dwell:g} s, rest {cfg.rest:g} s. Capacity: the same "
            f"plunge (one cycle) through brush_sim.twin.Twin in this process, unpaced, no ROS. Latency: wall time "
            f"from a command's stamp (its send time) to the arrival at the controller of the first wrench "
            f"stamped at or after it. RTF: twin time advanced / wall time over the controller's run. CPU: "
            f"process time / wall time (twin process: twin node and its executor). Load average at the end "
            f"{r['load_average']:.1f} (shared machine).")
    print(body)
    if cfg.results is not None:
        title = f"brush-cell bench live: {r['fidelity']}, {r['filaments']} filaments"  # one section per tool
        path = append_section(title, body, command=cfg.command, device=cfg.device, path=cfg.results)
        print(f"appended to {path}", file=sys.stderr)
    return body

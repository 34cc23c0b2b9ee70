"""`brush-cell bench view`: the twin's real-time factor alone and with the live Foxglove view.

Each run starts a fresh twin process (the seed-1 program on a reduced CPU tool, so every run
simulates the same sim interval from t = 0) and reads its ``real_time_factor`` from
``twin/metrics`` after ``--phase`` wall seconds of advancing. Runs alternate: twin alone, then
twin + ``brush-cell view`` (its own process) with a WebSocket client subscribed to every
channel, so the view converts and sends everything (the twin then also converts maps and
markers, which it skips without subscribers). Reported: RTF per run, the mean per condition,
and the change with the view (the issue's limit: no more than 5 % lower).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from typing import Any

__all__ = ["run_view_bench", "OVERRIDES"]

OVERRIDES = ["tool.filament_count=200", "model.elements_per_filament=4",
             "effects.inter_filament_contact=off", "process.brushing_velocity=30"]


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _Client(threading.Thread):
    """A WebSocket client subscribed to every advertised channel; counts messages and bytes."""

    def __init__(self, port: int):
        super().__init__(daemon=True, name="bench-ws-client")
        self.port, self.messages, self.bytes, self.error = port, 0, 0, None
        self.stop = threading.Event()
        self.subscribed: set[int] = set()
        self.channels: dict[int, dict] = {}  # advertised, by id
        self.last: dict[str, bytes] = {}  # topic -> last payload
        self.wrenches: list[bytes] = []

    def run(self) -> None:
        from websockets.exceptions import ConnectionClosed
        from websockets.sync.client import connect

        t_end = time.monotonic() + 60
        while not self.stop.is_set():
            try:
                with connect(f"ws://127.0.0.1:{self.port}", subprotocols=["foxglove.sdk.v1"],
                             open_timeout=5) as ws:
                    subscribed = self.subscribed
                    while not self.stop.is_set():
                        try:
                            msg = ws.recv(timeout=0.5)
                        except TimeoutError:
                            continue
                        except ConnectionClosed:  # the view stopped
                            return
                        if isinstance(msg, str):
                            doc = json.loads(msg)
                            if doc.get("op") == "advertise":
                                self.channels.update({c["id"]: c for c in doc["channels"]})
                                new = [c["id"] for c in doc["channels"] if c["id"] not in subscribed]
                                ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                                    {"id": cid, "channelId": cid} for cid in new]}))
                                subscribed.update(new)
                        elif msg[0] == 1:  # message data: op, subscription id (= channel id), time, payload
                            self.messages += 1
                            self.bytes += len(msg)
                            topic = self.channels[int.from_bytes(msg[1:5], "little")]["topic"]
                            self.last[topic] = msg[13:]
                            if topic.endswith("/dynamometer/wrench"):
                                self.wrenches.append(msg[13:])
                return
            except OSError as exc:  # the server is not up yet
                if time.monotonic() > t_end:
                    self.error = str(exc)
                    return
                time.sleep(0.5)


def _cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of a process so far (Linux /proc)."""
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _one_run(with_view: bool, *, phase: float, ns: str, ctx: Any, map_period: float) -> dict[str, Any]:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from brush_nodes.node_common import make_subscription

    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    procs: list[subprocess.Popen] = []
    client = None
    latest: dict[str, float] = {}
    node = rclpy.create_node("bench_view_probe", namespace=ns, context=ctx)

    def on_metrics(msg: Any) -> None:
        vals = {kv.key: kv.value for kv in msg.status[0].values} if msg.status else {}
        if "real_time_factor" in vals:
            try:
                latest.update(rtf=float(vals["real_time_factor"]), sim=float(vals["sim_time"]),
                              wall=time.monotonic())
            except ValueError:
                pass

    make_subscription(node, "metrics", on_metrics)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        if with_view:
            port = _free_port()
            procs.append(subprocess.Popen([sys.executable, "-m", "brush_nodes.cli", "view", "--port", str(port),
                                           "--namespace", ns], env=env, stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL))
            client = _Client(port)
            client.start()
            t_ready = time.monotonic() + 120  # the view is up and subscribed before the twin starts
            while len(client.subscribed) < 4 and time.monotonic() < t_ready and client.is_alive():
                time.sleep(0.1)
            if len(client.subscribed) < 4:
                raise RuntimeError(f"the view did not come up ({client.error or 'no channels advertised'})")
        twin = subprocess.Popen(
            [sys.executable, "-m", "brush_nodes.twin_node", "--ros-args", "-r", f"__ns:={ns}",
             "-p", "input:=program", "-p", f"overrides:={json.dumps(OVERRIDES)}",
             "-p", "metrics_period:=0.0002", "-p", f"map_period:={map_period!r}",
             "-p", f"markers_period:={map_period!r}", "-p", "marker_stride:=4", "--log-level", "warn"],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        procs.append(twin)
        t_first = None
        first: dict[str, float] = {}
        t_end = time.monotonic() + phase + 300
        while time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.1)
            if latest and t_first is None:
                t_first = latest["wall"]
                first = {"sim": latest["sim"], "twin_cpu": _cpu_seconds(twin.pid),
                         "view_cpu": _cpu_seconds(procs[0].pid) if with_view else 0.0}
            if t_first is not None and latest["wall"] - t_first >= phase:
                break
            if twin.poll() is not None:
                raise RuntimeError(f"the twin exited ({twin.returncode}): {twin.stderr.read()[-2000:]}")
        if not latest:
            raise RuntimeError("no twin/metrics with a real-time factor")
        d_sim = max(latest["sim"] - first["sim"], 1e-12)
        out = {"rtf": latest["rtf"], "sim_s": latest["sim"], "view_messages": 0, "view_mb": 0.0,
               "twin_cpu_per_ms": (_cpu_seconds(twin.pid) - first["twin_cpu"]) / (d_sim * 1e3),
               "view_cpu_per_ms": ((_cpu_seconds(procs[0].pid) - first["view_cpu"]) / (d_sim * 1e3)
                                   if with_view else 0.0)}
        if client is not None:
            out.update(view_messages=client.messages, view_mb=client.bytes / 1e6, client=client)
        return out
    finally:
        if client is not None:
            client.stop.set()
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
        ex.shutdown()
        node.destroy_node()


def run_view_bench(*, phase: float = 30.0, repeats: int = 2, results: bool = True,
                   figure: Any = None, map_period: float = 0.02) -> int:
    """Alternate twin-alone and twin-with-view runs; print (and append) the table; ``figure``: where
    the frame rendered from the client's data of the last run with the view goes (None: none);
    ``map_period`` [s sim]: the twin's map and marker period (0.02 s = its default)."""
    import rclpy
    from tqdm import tqdm

    from brush_nodes.commands._common import init_rclpy
    from brush_sim.bench._results import append_section, markdown_table

    load = os.getloadavg()
    ctx = init_rclpy()
    rows, by, cpu = [], {False: [], True: []}, {False: [], True: []}
    try:
        order = [False, True] * repeats
        for i, with_view in enumerate(tqdm(order, desc="bench view runs", disable=None)):
            r = _one_run(with_view, phase=phase, ns=f"/bench_view_{os.getpid()}_{i}", ctx=ctx,
                         map_period=map_period)
            if r.get("client") is not None and figure is not None:
                render_frame(r["client"], figure)
            by[with_view].append(r["rtf"])
            cpu[with_view].append(r["twin_cpu_per_ms"])
            rows.append([i + 1, "twin + view + client" if with_view else "twin alone", f"{r['sim_s'] * 1e3:.3f}",
                         f"{r['rtf']:.4g}", f"{r['twin_cpu_per_ms']:.3f}",
                         f"{r['view_cpu_per_ms']:.3f}" if with_view else "", r["view_messages"] or "",
                         f"{r['view_mb']:.2f}" if with_view else ""])
    finally:
        if ctx.ok():
            rclpy.shutdown(context=ctx)
    alone, view = (sum(v) / len(v) for v in (by[False], by[True]))
    change = 100.0 * (view / alone - 1.0)
    c_alone, c_view = (sum(v) / len(v) for v in (cpu[False], cpu[True]))
    table = markdown_table(["run", "condition", "sim time [ms]", "real-time factor",
                            "twin CPU [s per sim ms]", "view CPU [s per sim ms]", "view messages sent",
                            "view MB sent"], rows)
    body = (f"{table}\n\nMean real-time factor: alone {alone:.4g}, with the view {view:.4g}: "
            f"{change:+.1f} % (limit: -5 %). Twin CPU per sim ms (its own work, less sensitive to the "
            f"machine's load than wall time): alone {c_alone:.3f} s, with the view {c_view:.3f} s "
            f"({100.0 * (c_view / c_alone - 1.0):+.1f} %). Twin: seed-1 program, {', '.join(OVERRIDES)}, "
            f"maps and markers every {map_period:g} s of sim time, CPU, its own process; view: `brush-cell view` in its own process with a WebSocket client subscribed to "
            f"every channel; RTF read from twin/metrics after {phase:g} s of advancing. Load average "
            f"before: {load[0]:.1f} (vm (2-core, shared, loaded)).")
    print(body)
    if figure is not None:
        print(f"frame of the view's data: {figure}", file=sys.stderr)
    if results:
        cmd = "brush-cell bench view" + ("" if phase == 30 else f" --phase {phase:g}") + (
            "" if repeats == 2 else f" --repeats {repeats}") + (
            "" if map_period == 0.02 else f" --map-period {map_period:g}") + (
            "" if figure is None else f" --figure {figure}")
        print(f"appended to {append_section('brush-cell bench view', body, command=cmd)}", file=sys.stderr)
    return 0


def _quat_rotate(q, v):
    import numpy as np

    x, y, z, w = q
    u = np.array([x, y, z])
    v = np.asarray(v, float)
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def render_frame(client: _Client, path: Any) -> None:
    """One frame of what the WebSocket client received: wrench plot, both map images as sent (with
    their colour bars), filament lines and the plate in 3D (brush_tool), the last metrics."""
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from brush_nodes.view import CHANNELS, decode_message

    by_topic = {c["topic"]: c for c in client.channels.values()}
    dec = lambda key: (decode_message(by_topic[CHANNELS[key]], client.last[CHANNELS[key]])  # noqa: E731
                       if CHANNELS[key] in client.last else None)
    fig = plt.figure(figsize=(15, 8.5))
    ax = fig.add_subplot(2, 3, 1)
    ws = [decode_message(by_topic[CHANNELS["wrench"]], p) for p in client.wrenches]
    if ws:
        t = np.array([w["header"]["stamp"]["sec"] + 1e-9 * w["header"]["stamp"]["nanosec"] for w in ws]) * 1e3
        for a in "xyz":
            ax.plot(t, [w["wrench"]["force"][a] for w in ws], label=f"F_{a}")
        ax.legend()
    ax.set(xlabel="sim time [ms]", ylabel="force [N]", title=f"{CHANNELS['wrench']} (plot)")
    for k, key in enumerate(("contact_map", "pressure_map")):
        ax = fig.add_subplot(2, 3, 2 + k)
        img = dec(key)
        if img is not None:
            arr = np.frombuffer(img.data, np.uint8).reshape(img.height, img.step // 3, 3)[:, :img.width]
            ax.imshow(arr)
        ax.set(title=f"{CHANNELS[key]} (image as sent)", xticks=[], yticks=[])
    ax = fig.add_subplot(2, 3, (4, 5), projection="3d")
    scene = dec("scene")
    tfs = dec("tf")
    wp = None
    if tfs is not None:
        for tf in tfs.transforms:
            if tf.child_frame_id == "workpiece":
                wp = tf
    if scene is not None:
        for e in scene.entities:
            for line in e.lines:
                pts = np.array([[p.x, p.y, p.z] for p in line.points]) * 1e3
                seg = pts.reshape(-1, 2, 3)
                for a, b in seg:
                    ax.plot(*zip(a, b), color="tab:orange", lw=0.6)
            for cube in e.cubes:
                sx, sy, sz = cube.size.x, cube.size.y, cube.size.z
                c = np.array([cube.pose.position.x, cube.pose.position.y + sy / 2, cube.pose.position.z])
                top = np.array([[-sx / 2, 0, -sz / 2], [sx / 2, 0, -sz / 2], [sx / 2, 0, sz / 2],
                                [-sx / 2, 0, sz / 2], [-sx / 2, 0, -sz / 2]]) + c
                if wp is not None:
                    q = (wp.rotation.x, wp.rotation.y, wp.rotation.z, wp.rotation.w)
                    off = np.array([wp.translation.x, wp.translation.y, wp.translation.z])
                    top = np.array([_quat_rotate(q, p) + off for p in top])
                top = top * 1e3
                ax.plot(top[:, 0], top[:, 1], top[:, 2], color="tab:blue")
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=25, azim=-70)
    ax.set(xlabel="x [mm]", ylabel="y [mm]", zlabel="z [mm] (spindle axis)",
           title="filaments (brush_tool) and plate surface (workpiece via /tf)")
    ax = fig.add_subplot(2, 3, 6)
    ax.axis("off")
    m = dec("metrics")
    if m is not None:
        keys = ("sim_time", "real_time_factor", "mean_normal_force", "contact_area", "lifecycle_state")
        ax.text(0.0, 1.0, "\n".join([f"{CHANNELS['metrics']}"] + [f"{k}: {m['values'].get(k)}" for k in keys]),
                va="top", family="monospace", fontsize=9)
    fig.suptitle("brush-cell view: the data a Foxglove client received (WebSocket), one frame")
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)

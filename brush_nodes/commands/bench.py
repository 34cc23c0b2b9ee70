"""`brush-cell bench record`: the recorder under the cell's full load.

Three publisher processes (one per stream, so no publisher is the bottleneck of
another) offer, with the contract's QoS (sensor data: best effort):
wrenches at 10 kHz, 640 x 400 32FC1 contact maps at 20 Hz and 3,200-point LLTS
profiles at 1 kHz, for 60 s. The recorder runs as its own process
(`brush-cell record`). Reported: messages offered (publishers' count), received,
written, dropped as the recorder counted them (queue / lost / gaps), the rest as
"unaccounted"; recorder CPU [% of one core]; bag MB/s and offered MB/s.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["register", "publisher_main"]

STREAMS = ("wrench", "contact_map", "llts_profile")


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("bench", help="benchmarks of the ROS side (bench record, bench view)")
    sub = p.add_subparsers(dest="bench_name", metavar="NAME")
    r = sub.add_parser("record", help="recorder under load: offered/written/dropped, CPU, MB/s")
    r.add_argument("--duration", type=float, default=60.0, help="publishing time [s] (60)")
    r.add_argument("--wrench-rate", type=float, default=10_000.0, help="[Hz] (10000)")
    r.add_argument("--map-rate", type=float, default=20.0, help="[Hz] (20)")
    r.add_argument("--map-size", default="640x400", help="map width x height [px] (640x400)")
    r.add_argument("--profile-rate", type=float, default=1000.0, help="[Hz] (1000)")
    r.add_argument("--profile-points", type=int, default=3200, help="points per profile (3200)")
    r.add_argument("--compression", choices=["zstd", "lz4", "none"], default="zstd")
    r.add_argument("--keep", type=Path, help="keep the bag at this path (default: deleted)")
    r.add_argument("--no-results", action="store_true",
                   help="do not append to docs/benchmarks.md")
    r.set_defaults(func=run_record)
    v = sub.add_parser("view", help="the twin's real-time factor alone and with the live Foxglove view")
    v.add_argument("--phase", type=float, default=30.0, help="wall seconds of advancing per run (30)")
    v.add_argument("--repeats", type=int, default=2, help="pairs of runs (alone, with view) (2)")
    v.add_argument("--map-period", type=float, default=0.02,
                   help="the twin's map and marker period [s sim] (0.02 = its default)")
    v.add_argument("--figure", type=Path, help="render a frame of the data the client received to this PNG")
    v.add_argument("--no-results", action="store_true", help="do not append to docs/benchmarks.md")
    v.set_defaults(func=_run_view)
    p.set_defaults(func=lambda _a: (p.print_help(), 2)[1])


def _run_view(args: argparse.Namespace) -> int:
    from brush_nodes.view_bench import run_view_bench

    from brush_sim.errors import UserError

    if not (args.phase > 0 and args.repeats >= 1 and args.map_period > 0):
        raise UserError("bench view: --phase and --map-period must be > 0, --repeats >= 1")
    return run_view_bench(phase=args.phase, repeats=args.repeats, results=not args.no_results,
                          figure=args.figure, map_period=args.map_period)


# ---- publisher process ---------------------------------------------------------------------
def _make_messages(kind: str, args: dict) -> list:
    import numpy as np

    from brush_msgs_py.contract import DYNAMOMETER_FRAME, WORKPIECE_FRAME
    from brush_msgs_py.geometry import wrench_to_msg
    from brush_msgs_py.image import array_to_image
    from brush_msgs_py.pointcloud import arrays_to_pointcloud

    rng = np.random.default_rng(1)
    if kind == "wrench":
        return [wrench_to_msg(rng.normal(size=3) * 10, rng.normal(size=3), frame_id=DYNAMOMETER_FRAME)
                for _ in range(4096)]
    if kind == "contact_map":
        w, h = args["map_w"], args["map_h"]
        y, x = np.mgrid[0:h, 0:w]
        out = []
        for k in range(8):  # a moving contact patch with noise: mostly zeros, like the twin's
            patch = np.exp(-(((x - w * (0.3 + 0.05 * k)) / (0.1 * w)) ** 2 + ((y - h / 2) / (0.2 * h)) ** 2))
            m = np.where(patch > 0.05, patch * 0.02 + rng.normal(0, 1e-4, size=patch.shape), 0.0)
            out.append(array_to_image(m.astype(np.float32), "32FC1", frame_id=WORKPIECE_FRAME))
        return out
    n = args["points"]
    u = np.linspace(-0.04, 0.04, n)
    out = []
    # 128 different profiles (5 MB): no repeats within a 1 MiB chunk, so compression
    # sees what a real scan offers (zstd would otherwise find the repeats)
    for k in range(128):  # a line profile of a brush body with sensor noise
        z = 0.002 * np.cos(u * 400 + k) + rng.normal(0, 5e-6, n)
        out.append(arrays_to_pointcloud({"x": u, "y": np.full(n, k * 1e-4), "z": z},
                                        frame_id="llts"))
    return out


def publisher_main(argv: list[str] | None = None) -> int:
    """Publish one stream at a fixed rate for a duration; print a JSON report."""
    import rclpy

    from brush_msgs_py.contract import message_class, qos_profile, topic_name
    from brush_nodes.commands._common import init_rclpy

    a = json.loads((argv or sys.argv[1:])[0])
    kind, rate, duration, ns = a["kind"], a["rate"], a["duration"], a["namespace"]
    msgs = _make_messages(kind, a)
    ctx = init_rclpy()
    node = rclpy.create_node(f"bench_pub_{kind}", context=ctx)
    pub = node.create_publisher(message_class(kind), topic_name(kind, ns), qos_profile(kind))
    t_end = time.monotonic() + 120
    while pub.get_subscription_count() == 0 and time.monotonic() < t_end:
        time.sleep(0.01)
    time.sleep(0.2)
    count, nbytes = 0, 0
    from rclpy.serialization import serialize_message

    sizes = [len(serialize_message(m)) for m in msgs]
    t0 = time.perf_counter()
    while True:
        now = time.perf_counter() - t0
        if now >= duration:
            break
        due = min(int(now * rate) + 1, int(duration * rate))
        while count < due:
            i = count % len(msgs)
            stamp = time.time_ns()
            msgs[i].header.stamp.sec, msgs[i].header.stamp.nanosec = divmod(stamp, 10**9)
            pub.publish(msgs[i])
            nbytes += sizes[i]
            count += 1
        time.sleep(max(0.0, min(0.0005, (count / rate) - (time.perf_counter() - t0))))
    elapsed = time.perf_counter() - t0
    time.sleep(0.5)  # let the last samples leave before the process exits
    print(json.dumps({"kind": kind, "offered": count, "bytes": nbytes, "elapsed": elapsed,
                      "matched": pub.get_subscription_count()}), flush=True)
    node.destroy_node()
    rclpy.shutdown(context=ctx)
    return 0


# ---- orchestration ---------------------------------------------------------------------------
def run_record(args: argparse.Namespace) -> int:
    from brush_sim.bench._results import append_section, markdown_table
    from brush_sim.errors import UserError

    try:
        map_w, map_h = (int(v) for v in args.map_size.lower().split("x"))
    except ValueError:
        raise UserError(f"--map-size {args.map_size!r}: expected WIDTHxHEIGHT, e.g. 640x400")
    for option, value in (("--duration", args.duration), ("--wrench-rate", args.wrench_rate),
                          ("--map-rate", args.map_rate), ("--profile-rate", args.profile_rate)):
        if not value > 0:
            raise UserError(f"{option} {value}: expected > 0")
    if args.profile_points < 1 or map_w < 1 or map_h < 1:
        raise UserError(f"--profile-points {args.profile_points}, --map-size {args.map_size}: "
                        f"expected at least 1 point and 1x1 px")
    ns = f"/bench_{os.getpid()}"
    work = Path(tempfile.mkdtemp(prefix="brush_bench_record_"))
    bag = args.keep or work / "bench"
    stats_json = work / "stats.json"
    load_before = os.getloadavg()
    rec_cmd = [sys.executable, "-m", "brush_nodes.cli", "record", *STREAMS, "--namespace", ns,
               "-o", str(bag), "--compression", args.compression,
               "--stats-json", str(stats_json),
               "--overwrite"]
    rec = subprocess.Popen(rec_cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    rates = {"wrench": args.wrench_rate, "contact_map": args.map_rate,
             "llts_profile": args.profile_rate}
    pubs = []
    for kind in STREAMS:
        spec = json.dumps({"kind": kind, "rate": rates[kind], "duration": args.duration,
                           "namespace": ns, "map_w": map_w, "map_h": map_h,
                           "points": args.profile_points})
        pubs.append(subprocess.Popen(
            [sys.executable, "-c",
             "import sys; from brush_nodes.commands.bench import publisher_main; "
             "sys.exit(publisher_main())", spec], stdout=subprocess.PIPE, text=True))
    print(f"bench record: {args.duration:.0f} s of wrenches {args.wrench_rate:.0f} Hz, "
          f"maps {map_w}x{map_h} {args.map_rate:.0f} Hz, profiles {args.profile_points} pts "
          f"{args.profile_rate:.0f} Hz ...", file=sys.stderr, flush=True)
    try:
        from tqdm import tqdm

        reports = []
        with tqdm(total=len(pubs), desc="publishers done", disable=None) as bar:
            for p in pubs:
                out, _ = p.communicate(timeout=args.duration + 300)
                reports.append(json.loads(out.strip().splitlines()[-1]))
                bar.update(1)
        time.sleep(1.0)  # let the recorder take what is still in flight
        rec.send_signal(signal.SIGINT)
        _, err = rec.communicate(timeout=600)
        if rec.returncode != 0:
            raise UserError(f"bench record: the recorder failed (exit {rec.returncode}):\n{err}")
    finally:
        for p in pubs + [rec]:
            if p.poll() is None:
                p.kill()
    stats = json.loads(stats_json.read_text())
    from brush_msgs_py.contract import topic_name

    rows = []
    tot = {"offered": 0, "written": 0, "dropped": 0}
    elapsed = max(r["elapsed"] for r in reports)
    for r in reports:
        st = stats["topics"].get(topic_name(r["kind"], ns), {})
        written, dropped = st.get("written", 0), st.get("dropped", 0)
        rows.append([topic_name(r["kind"]), r["offered"], st.get("received", 0), written,
                     f"{st.get('queue', 0)}/{st.get('lost', 0)}/{st.get('gaps', 0)}",
                     r["offered"] - written - dropped, r["bytes"] / r["elapsed"] / 1e6])
        tot["offered"] += r["offered"]
        tot["written"] += written
        tot["dropped"] += dropped
    from brush_msgs_py.contract import TOPICS

    qos_note = ", ".join(f"{k} {TOPICS[k].qos}" for k in STREAMS)
    offered_mb = sum(r["bytes"] for r in reports) / 1e6
    bag_mb = stats["bytes"] / 1e6
    cpu_pct = 100.0 * stats["cpu_s"] / max(elapsed, 1e-9)
    rows.append(["total", tot["offered"], "", tot["written"], tot["dropped"],
                 tot["offered"] - tot["written"] - tot["dropped"], offered_mb / elapsed])
    table = markdown_table(["topic", "offered", "received", "written",
                            "dropped (queue/lost/gaps)", "unaccounted", "offered MB/s"], rows)
    comp = args.compression + (" (mcap level 3)" if args.compression == "zstd" else "")
    body = (f"{table}\n\nRecorder CPU: {cpu_pct:.0f} % of one core (process time over the "
            f"publishing time, includes start-up). Bag: {bag_mb:.1f} MB ({comp} "
            f"chunks) = {bag_mb / elapsed:.1f} MB/s written for {offered_mb / elapsed:.1f} MB/s "
            f"offered. Load average before the run: {load_before[0]:.1f} (shared machine). "
            f"QoS: {qos_note}. "
            f"'unaccounted' = offered - written - counted drops (lost in the publisher's or the "
            f"transport's queues of best-effort topics without a sequence gap the recorder could "
            f"see, or still in flight at the end).")
    print(body)
    if not args.no_results:
        cmd = ("brush-cell bench record" + ("" if args.duration == 60 else
                                            f" --duration {args.duration:g}"))
        if os.environ.get("FASTDDS_BUILTIN_TRANSPORTS"):
            cmd = f"FASTDDS_BUILTIN_TRANSPORTS={os.environ['FASTDDS_BUILTIN_TRANSPORTS']} {cmd}"
        path = append_section("brush-cell bench record", body, command=cmd)
        print(f"appended to {path}", file=sys.stderr)
    if not args.keep:
        shutil.rmtree(work, ignore_errors=True)
    return 0

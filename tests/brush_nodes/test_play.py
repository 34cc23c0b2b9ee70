"""Player with real rclpy subscribers: timing at rate 1 and 2, /clock driving a use_sim_time
node, pause/resume services, remap, unknown types and damaged bags."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

pytestmark = pytest.mark.ros

T0 = 1_000_000_000_000  # [ns] first log time of the test bags (1000 s)
# irregular gaps [ms]: bursts and pauses, ~1 s in all
GAPS_MS = [0, 30, 15, 5, 40, 50, 1, 59, 20, 20, 80, 3, 7, 10, 100, 25, 25, 50, 2, 48, 60, 40,
           30, 30, 70, 10, 10, 10, 90, 15]


def _bag(path, *, extra=False, n_repeat=1):
    from rclpy.serialization import serialize_message

    from brush_msgs_py.contract import qos_profile_for_class
    from brush_msgs_py.geometry import wrench_to_msg
    from brush_msgs_py.bag.writer import BagWriter, WriterOptions

    times = T0 + np.cumsum(np.tile(GAPS_MS, n_repeat)) * 1_000_000
    with BagWriter(path, WriterOptions(chunk_size=2048)) as w:
        h = w.add_topic("/p/w", "geometry_msgs/msg/WrenchStamped",
                        offered_qos=[qos_profile_for_class("reliable")])
        u = None
        if extra:
            u = w.add_topic("/p/unknown", "nonexistent_msgs/msg/Foo",
                            schema=("ros2msg", "float64 x\n"))
        for i, t in enumerate(times):
            w.write(h, int(t), serialize_message(wrench_to_msg([float(i), 0, 0], stamp=int(t))))
            if u is not None:
                w.write(u, int(t), b"\x00\x01\x00\x00" + b"\x00" * 8)
    return times


class _Listener:
    """A subscriber node spun in a background thread; records DDS source and receive times."""

    def __init__(self, ctx, topic, *, use_sim_time=False):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter

        from brush_msgs_py.contract import qos_profile_for_class
        from geometry_msgs.msg import WrenchStamped

        self.node = rclpy.create_node(f"listener_{abs(hash(topic)) % 10**6}", context=ctx,
                                      parameter_overrides=[Parameter("use_sim_time",
                                                                     value=use_sim_time)])
        self.got = []
        self.node.create_subscription(WrenchStamped, topic, self._cb,
                                      qos_profile_for_class("reliable", depth=1000))
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.node)
        self._stop = threading.Event()
        self.t = threading.Thread(target=self._spin, daemon=True)
        self.t.start()

    def _cb(self, msg, info):
        # the DDS source timestamp: when the player handed the message over, so transport and
        # listener scheduling delays do not count, only the player's timing
        self.got.append((int(msg.wrench.force.x), info["source_timestamp"],
                         info["received_timestamp"]))

    def _spin(self):
        while not self._stop.is_set():
            self.ex.spin_once(timeout_sec=0.02)

    def close(self):
        self._stop.set()
        self.t.join(5)
        self.node.destroy_node()


def _wait_matched(player, timeout=60.0):
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if all(p.get_subscription_count() > 0 for p in player._pubs.values()):
            return True
        time.sleep(0.02)
    return False


@pytest.mark.parametrize("rate", [1.0, 2.0])
def test_timing_follows_log_times(rclpy_context, tmp_path, rate):
    """`brush-cell play` in its own process, as it is used (in this test process the listener
    thread would compete with the player for the GIL)."""
    import subprocess
    import sys

    times = _bag(tmp_path / "t")
    target = "/p/remapped"
    listener = _Listener(rclpy_context, target)
    cmd = [sys.executable, "-m", "brush_nodes.cli", "play", str(tmp_path / "t"), "--rate",
           str(rate), "--remap", f"/p/w:={target}", "--delay", "0", "--wait-for-subscribers", "60"]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        t_end = time.monotonic() + 10
        while len(listener.got) < len(times) and time.monotonic() < t_end:
            time.sleep(0.01)
    finally:
        listener.close()
    assert proc.returncode == 0, proc.stderr
    assert f"published {len(times)} messages" in proc.stderr
    ids = [i for i, *_ in listener.got]
    assert ids == list(range(len(times)))
    recv = np.array([t for _, t, _ in listener.got], dtype=np.int64)
    err_ms = ((recv - recv[0]) - (times - times[0]) / rate) / 1e6
    # tolerance: "within a few ms" of the recording, judged on the DDS source stamps (the
    # player's timing; its sleep jitter on a loaded machine counts, the transport does not)
    # no message early, the median within 3 ms: one scheduling stall of the player process on a
    # loaded 2-core machine (250 ms once in a fresh-clone CI run, 34 ms on a quarter of the messages
    # in another) delays the messages due during it, which then go out on time again (the total
    # below); another run showed the source stamps drifting 4.7 ms over the 0.3 s against the
    # player's monotonic schedule
    assert np.median(np.abs(err_ms)) < 3.0, err_ms
    assert err_ms.min() > -5.0, err_ms  # never ahead of the schedule (beyond the stamp drift)
    total_ms = (recv[-1] - recv[0]) / 1e6
    assert total_ms == pytest.approx((times[-1] - times[0]) / 1e6 / rate, abs=10.0)


def test_clock_drives_use_sim_time_node(rclpy_context, tmp_path):
    from brush_nodes.player import Player, PlayerConfig

    times = _bag(tmp_path / "c")
    listener = _Listener(rclpy_context, "/p/w", use_sim_time=True)
    player = Player(PlayerConfig(bag=tmp_path / "c", clock_hz=200.0), context=rclpy_context,
                    node_name="player_clock")
    samples = []
    done = threading.Event()

    def sample():
        while not done.is_set():
            samples.append((time.monotonic(), listener.node.get_clock().now().nanoseconds))
            time.sleep(0.01)

    try:
        assert _wait_matched(player)
        t_end = time.monotonic() + 30
        while player._clock_pub.get_subscription_count() == 0 and time.monotonic() < t_end:
            time.sleep(0.02)
        assert player._clock_pub.get_subscription_count() > 0, "no /clock subscriber"
        th = threading.Thread(target=sample, daemon=True)
        th.start()
        player.play()
        t_end = time.monotonic() + 5  # the final /clock may still be in flight
        while (listener.node.get_clock().now().nanoseconds != int(times[-1])
               and time.monotonic() < t_end):
            time.sleep(0.01)
        final_ns = listener.node.get_clock().now().nanoseconds
        done.set()
        th.join(5)
    finally:
        player.close()
        listener.close()
    assert final_ns == int(times[-1])  # the clock ends at the last message's log time
    wall = np.array([s[0] for s in samples])
    sim = np.array([s[1] for s in samples], dtype=np.int64)
    running = sim > 0  # before the first /clock arrives, sim time is 0
    assert running.sum() > 50
    sim_s, wall_s = sim[running] * 1e-9, wall[running]
    assert sim_s.min() >= T0 * 1e-9 and sim_s.max() <= times[-1] * 1e-9 + 1e-6
    assert np.all(np.diff(sim_s) >= 0)
    slope = np.polyfit(wall_s[:-10], sim_s[:-10], 1)[0]
    assert slope == pytest.approx(1.0, abs=0.05)  # sim time runs at the playback rate


def test_pause_and_resume_services(rclpy_context, tmp_path):
    from std_srvs.srv import Trigger

    from brush_nodes.player import Player, PlayerConfig

    times = _bag(tmp_path / "s")
    listener = _Listener(rclpy_context, "/p/w")
    player = Player(PlayerConfig(bag=tmp_path / "s"), context=rclpy_context,
                    node_name="player_pause")
    client_node = listener.node
    pause = client_node.create_client(Trigger, "/player_pause/pause")
    resume = client_node.create_client(Trigger, "/player_pause/resume")
    pause_s = 0.6
    stamps = {}

    def control():
        time.sleep(0.3)
        stamps["pause"] = time.time_ns()
        fut = pause.call_async(Trigger.Request())
        while not fut.done():
            time.sleep(0.005)
        assert fut.result().message == "paused"
        time.sleep(pause_s)
        stamps["resume"] = time.time_ns()
        fut = resume.call_async(Trigger.Request())
        while not fut.done():
            time.sleep(0.005)

    try:
        assert _wait_matched(player)
        assert pause.wait_for_service(timeout_sec=30) and resume.wait_for_service(timeout_sec=30)
        th = threading.Thread(target=control, daemon=True)
        t0 = time.monotonic()
        th.start()
        player.play()
        elapsed = time.monotonic() - t0
        th.join(5)
        time.sleep(0.1)
    finally:
        player.close()
        listener.close()
    span = (times[-1] - times[0]) * 1e-9
    assert elapsed == pytest.approx(span + pause_s, abs=0.25)
    recv = np.array([t for _, _, t in listener.got])
    assert len(recv) == len(times)
    quiet = recv[(recv > stamps["pause"] + 50_000_000) & (recv < stamps["resume"])]
    assert quiet.size == 0  # nothing published while paused
    assert np.diff(recv).max() >= (pause_s - 0.1) * 1e9


def test_unknown_type_skipped_and_damaged_bag_plays_readable_part(rclpy_context, tmp_path):
    from brush_msgs_py.bag.reader import BagReader
    from brush_nodes.player import Player, PlayerConfig

    _bag(tmp_path / "u", extra=True, n_repeat=4)
    f = tmp_path / "u" / "u_0.mcap"
    cut = tmp_path / "cut.mcap"
    from mcap.reader import make_reader

    with open(f, "rb") as fh:
        starts = sorted(c.chunk_start_offset for c in make_reader(fh).get_summary().chunk_indexes)
    cut.write_bytes(f.read_bytes()[: starts[len(starts) // 2] + 10])  # inside a middle chunk
    readable = BagReader(cut).summary().topics["/p/w"].message_count
    assert 0 < readable < 4 * len(GAPS_MS)
    player = Player(PlayerConfig(bag=cut, rate=20.0), context=rclpy_context, node_name="player_u")
    try:
        stats = player.play()
    finally:
        player.close()
    assert "/p/unknown" in stats.skipped and "not installed" in stats.skipped["/p/unknown"]
    assert stats.published == {"/p/w": readable}
    assert any("truncated" in p.message for p in stats.problems), stats.problems


def test_window_loop_and_filters(rclpy_context, tmp_path):
    from brush_nodes.player import Player, PlayerConfig

    times = _bag(tmp_path / "wl", extra=True)
    offset, duration = 0.2, 0.3  # [s] of bag time
    t0 = times[0] + int(offset * 1e9)
    expect = int(np.sum((times >= t0) & (times < t0 + int(duration * 1e9))))
    player = Player(PlayerConfig(bag=tmp_path / "wl", rate=10.0, start_offset=offset,
                                 duration=duration, exclude=("/p/unknown",)),
                    context=rclpy_context, node_name="player_wl")
    try:
        stats = player.play()
    finally:
        player.close()
    assert stats.published == {"/p/w": expect} and stats.skipped == {}

    player = Player(PlayerConfig(bag=tmp_path / "wl", rate=20.0, loop=True, topics=("/p/w",)),
                    context=rclpy_context, node_name="player_loop")
    result = {}
    th = threading.Thread(target=lambda: result.setdefault("s", player.play()), daemon=True)
    try:
        th.start()
        t_end = time.monotonic() + 30
        while player.stats.loops < 2 and time.monotonic() < t_end:
            time.sleep(0.01)
        player.stop()
        th.join(10)
    finally:
        player.close()
    s = result["s"]
    assert s.loops >= 2 and s.published["/p/w"] >= 2 * len(times)

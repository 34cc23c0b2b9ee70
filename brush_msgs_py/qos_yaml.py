"""QoS profiles <-> rosbag2's ``offered_qos_profiles`` (Jazzy, bag metadata version 9).

Jazzy writes a YAML list of profiles with the keys, in this order, ``history``,
``depth``, ``reliability``, ``durability``, ``deadline``, ``lifespan``,
``liveliness``, ``liveliness_lease_duration``, ``avoid_ros_namespace_conventions``;
enum values as rmw's strings (``keep_last``, ``best_effort``, ``transient_local``,
``automatic``, ``unknown``, ...), durations as ``{sec, nsec}`` (infinite =
``{sec: 9223372036, nsec: 854775807}``). Older bags (version <= 8) used integers;
both are read. Profiles are plain dicts here; :func:`to_rclpy` makes an rclpy
``QoSProfile``. Also the two adaptation rules rosbag2 uses: the recorder's request
from the publishers' offers, and the player's offer from the recorded offers.
"""

from __future__ import annotations

from typing import Any, Iterable

import yaml

__all__ = ["KEYS", "INFINITE_NS", "profile_dict", "dump_offered_qos_profiles",
           "parse_offered_qos_profiles", "to_rclpy", "adapt_request_to_offers",
           "adapt_offer_to_recorded"]

KEYS = ("history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
        "liveliness_lease_duration", "avoid_ros_namespace_conventions")
INFINITE_NS = 2**63 - 1
_NS = 1_000_000_000

# rmw enum value -> string (rmw/qos_string_conversions), as the rclpy enums number them
_HISTORY = {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"}
_RELIABILITY = {0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown",
                4: "best_available"}
_DURABILITY = {0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown",
               4: "best_available"}
_LIVELINESS = {0: "system_default", 1: "automatic", 3: "manual_by_topic", 4: "unknown",
               5: "best_available"}
_ENUMS = {"history": _HISTORY, "reliability": _RELIABILITY, "durability": _DURABILITY,
          "liveliness": _LIVELINESS}
_DURATIONS = ("deadline", "lifespan", "liveliness_lease_duration")


def _duration(ns: int) -> dict[str, int]:
    sec, nsec = divmod(int(ns), _NS)
    return {"sec": sec, "nsec": nsec}


def _enum_name(value: Any) -> int:
    return int(getattr(value, "value", value))


def profile_dict(profile: Any) -> dict[str, Any]:
    """The Jazzy dict of an rclpy ``QoSProfile`` (or of a dict already in that form)."""
    if isinstance(profile, dict):
        return {k: profile[k] for k in KEYS}
    out: dict[str, Any] = {}
    for key in KEYS:
        value = getattr(profile, key)
        if key in _ENUMS:
            out[key] = _ENUMS[key].get(_enum_name(value), "unknown")
        elif key in _DURATIONS:
            out[key] = _duration(value.nanoseconds)
        elif key == "depth":
            out[key] = int(value)
        else:
            out[key] = bool(value)
    return out


def dump_offered_qos_profiles(profiles: Iterable[Any]) -> str:
    """The YAML text rosbag2 stores in the channel metadata (no trailing newline, as yaml-cpp)."""
    items = [profile_dict(p) for p in profiles]
    if not items:
        return ""
    return yaml.safe_dump(items, sort_keys=False, default_flow_style=False).rstrip("\n")


def _parse_enum(key: str, value: Any) -> str:
    table = _ENUMS[key]
    if isinstance(value, int):  # metadata version <= 8
        if value not in table:
            raise ValueError(f"offered_qos_profiles: {key} {value} is not one of {sorted(table)}")
        return table[value]
    if value not in table.values():
        raise ValueError(f"offered_qos_profiles: {key} {value!r} is not one of "
                         f"{sorted(table.values())}")
    return str(value)


def parse_offered_qos_profiles(text: str | list | None) -> list[dict[str, Any]]:
    """Profiles (Jazzy dicts) from rosbag2's YAML text or an already-loaded list."""
    if not text:
        return []
    items = yaml.safe_load(text) if isinstance(text, str) else text
    if not isinstance(items, list):
        raise ValueError(f"offered_qos_profiles: expected a YAML list, got {type(items).__name__}")
    out = []
    for i, item in enumerate(items):
        if not isinstance(item, dict):
            raise ValueError(f"offered_qos_profiles[{i}]: expected a mapping, got {item!r}")
        missing = [k for k in KEYS if k not in item]
        if missing:
            raise ValueError(f"offered_qos_profiles[{i}]: missing keys {missing}")
        d: dict[str, Any] = {}
        for key in KEYS:
            v = item[key]
            if key in _ENUMS:
                d[key] = _parse_enum(key, v)
            elif key in _DURATIONS:
                d[key] = {"sec": int(v["sec"]), "nsec": int(v["nsec"])}
            elif key == "depth":
                d[key] = int(v)
            else:
                d[key] = bool(v)
        out.append(d)
    return out


def _ns(d: dict[str, int]) -> int:
    ns = d["sec"] * _NS + d["nsec"]
    # pre-RMW_DURATION_INFINITE "infinite" spellings from Foxy bags (as rosbag2 does)
    if ns >= INFINITE_NS or (d["sec"], d["nsec"]) in ((0x7FFFFFFF, 0xFFFFFFFF),
                                                      (0x7FFFFFFF, 0x7FFFFFFF)):
        return INFINITE_NS
    return ns


def to_rclpy(profile: dict[str, Any], *, depth: int | None = None) -> Any:
    """An rclpy ``QoSProfile`` from a Jazzy dict; ``unknown`` history becomes keep_last.

    ``depth`` overrides the history depth (the recorded one is 0 when it came from
    discovery, which does not carry it).
    """
    from rclpy.duration import Duration
    from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                           ReliabilityPolicy)

    def enum(cls, table, key):
        inv = {v: k for k, v in table.items()}
        value = inv[profile[key]]
        return cls(value)

    history = profile["history"]
    hist = HistoryPolicy.KEEP_ALL if history == "keep_all" else HistoryPolicy.KEEP_LAST
    d = depth if depth is not None else max(int(profile["depth"]), 1)
    rel = profile["reliability"]
    dur = profile["durability"]
    live = profile["liveliness"]
    return QoSProfile(
        history=hist, depth=d,
        reliability=(ReliabilityPolicy.SYSTEM_DEFAULT if rel == "unknown"
                     else enum(ReliabilityPolicy, _RELIABILITY, "reliability")),
        durability=(DurabilityPolicy.SYSTEM_DEFAULT if dur == "unknown"
                    else enum(DurabilityPolicy, _DURABILITY, "durability")),
        deadline=Duration(nanoseconds=_ns(profile["deadline"])),
        lifespan=Duration(nanoseconds=_ns(profile["lifespan"])),
        liveliness=(LivelinessPolicy.SYSTEM_DEFAULT if live == "unknown"
                    else enum(LivelinessPolicy, _LIVELINESS, "liveliness")),
        liveliness_lease_duration=Duration(nanoseconds=_ns(profile["liveliness_lease_duration"])),
        avoid_ros_namespace_conventions=bool(profile["avoid_ros_namespace_conventions"]))


def adapt_request_to_offers(offers: list[dict[str, Any]], *, depth: int) -> Any:
    """The subscription QoS a recorder asks for, given the publishers' offered profiles.

    rosbag2's rule: reliable only if every publisher offers reliable, transient local
    only if every one offers it; deadline and liveliness left unspecified so that
    every publisher matches. ``depth`` is the (large) history of the recorder.
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    reliable = bool(offers) and all(p["reliability"] == "reliable" for p in offers)
    latched = bool(offers) and all(p["durability"] == "transient_local" for p in offers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def adapt_offer_to_recorded(recorded: list[dict[str, Any]], *, depth: int = 10) -> tuple[Any, str]:
    """(QoSProfile, note) a player offers for a topic, from the recorded offers.

    rosbag2's rule: if all recorded profiles agree on the compatibility-relevant
    policies (reliability, durability, deadline, liveliness, lease duration), offer
    that profile with a keep-last ``depth`` history; otherwise (or with none
    recorded) the default: reliable, volatile. ``note`` says which case applied.
    """
    from rclpy.qos import QoSProfile

    if not recorded:
        return QoSProfile(depth=depth), "no recorded QoS: default reliable/volatile"
    keys = ("reliability", "durability", "deadline", "liveliness", "liveliness_lease_duration")
    first = recorded[0]
    if all(all(p[k] == first[k] for k in keys) for p in recorded[1:]):
        return to_rclpy(first, depth=depth), "recorded QoS"
    return QoSProfile(depth=depth), "mixed recorded QoS: default reliable/volatile"

"""The ``ros2msg`` schema text of an installed message type, as rosbag2 (Jazzy) writes it.

The rule (rosbag2_cpp ``LocalMessageDefinitionSource``): the root ``.msg`` file's
text unchanged, then for each dependency not yet written, depth first, a newline,
a line of 80 ``=``, a line ``MSG: pkg/Name`` (the type as spelled in the field,
same-package types prefixed with the package), and that dependency's text with
its own dependencies after it. A message's dependencies are taken in sorted
(byte-wise) order; they are the field types found at the start of a line that
are not primitive. When a type has no ``.msg`` but an ``.idl``, the ``ros2idl``
form is used (every definition after an ``IDL: pkg/msg/Name`` delimiter).

``.msg`` files are looked up under ``<prefix>/share/<pkg>/msg/`` for each prefix
of ``AMENT_PREFIX_PATH`` and then ``sys.prefix`` (the venv, where the wheels put them).
"""

from __future__ import annotations

import functools
import json
import os
import re
import sys
from pathlib import Path

__all__ = ["DELIMITER", "SchemaNotFoundError", "find_interface_file", "message_definition",
           "ros2msg_schema", "type_hash"]

DELIMITER = "=" * 80
PRIMITIVE_TYPES = frozenset({"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16",
                             "uint16", "int32", "uint32", "int64", "uint64", "string"})
_MSG_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_IDL_INCLUDE = re.compile(r"(?:^|\n)#include\s+(?:\"|<)([a-zA-Z0-9_/]+)\.idl(?:\"|>)")
_TYPE_NAME = re.compile(r"^([a-zA-Z][a-zA-Z0-9_]*)/(?:(msg|srv|action)/)?([a-zA-Z][a-zA-Z0-9_]*)$")
_MAX_DEPTH = 50


class SchemaNotFoundError(LookupError):
    """No .msg or .idl definition of a type (or of one of its dependencies) is installed."""


def _prefixes() -> list[Path]:
    out = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    out.append(Path(sys.prefix))
    return out


def _split(type_name: str) -> tuple[str, str, str]:
    m = _TYPE_NAME.match(type_name)
    if not m:
        raise ValueError(f"message type {type_name!r}: expected 'pkg/msg/Name' or 'pkg/Name'")
    return m.group(1), m.group(2) or "msg", m.group(3)


def find_interface_file(type_name: str, extension: str = ".msg") -> Path | None:
    """Path of the installed ``.msg`` (or ``.idl``) file of ``type_name``, or None."""
    pkg, sub, name = _split(type_name)
    for prefix in _prefixes():
        path = prefix / "share" / pkg / sub / f"{name}{extension}"
        if path.is_file():
            return path
    return None


@functools.lru_cache(maxsize=None)
def _load(type_name: str, fmt: str) -> tuple[str, tuple[str, ...]]:
    """(file text, sorted dependency names) of one definition."""
    path = find_interface_file(type_name, ".msg" if fmt == "msg" else ".idl")
    if path is None:
        raise SchemaNotFoundError(f"no .{fmt} definition of {type_name!r} under "
                                  f"{[str(p / 'share') for p in _prefixes()]}")
    text = path.read_bytes().decode("utf-8")
    pkg = _split(type_name)[0]
    deps: set[str] = set()
    if fmt == "msg":
        for m in _MSG_FIELD_TYPE.finditer(text):
            t = m.group(1)
            if t in PRIMITIVE_TYPES:
                continue
            deps.add(t if "/" in t else f"{pkg}/{t}")
    else:
        deps.update(m.group(1) for m in _IDL_INCLUDE.finditer(text))
    # std::set<std::string> order is byte-wise; sort the UTF-8 bytes to match
    return text, tuple(sorted(deps, key=lambda s: s.encode("utf-8")))


def _delimiter(type_name: str, fmt: str) -> str:
    return f"{DELIMITER}\n{'MSG' if fmt == 'msg' else 'IDL'}: {type_name}\n"


def _full_text(root: str, fmt: str) -> str:
    seen: set[str] = set()

    def append(type_name: str, depth: int) -> str:
        if depth <= 0:
            raise RecursionError(f"definition of {root!r} nests deeper than {_MAX_DEPTH} levels")
        text, deps = _load(type_name, fmt)
        parts = [text]
        for dep in deps:
            if dep not in seen:
                seen.add(dep)
                parts += ["\n", _delimiter(dep, fmt), append(dep, depth - 1)]
        return "".join(parts)

    if fmt == "msg":
        return append(root, _MAX_DEPTH)
    return _delimiter(root, fmt) + append(root, _MAX_DEPTH)


@functools.lru_cache(maxsize=None)
def message_definition(type_name: str) -> tuple[str, str]:
    """(encoding, text): (``ros2msg``, full .msg text) or (``ros2idl``, full .idl text).

    ``type_name`` is ``pkg/msg/Name`` (``pkg/Name`` accepted). Raises
    :class:`SchemaNotFoundError` if the type or a dependency is not installed.
    """
    _split(type_name)
    try:
        return "ros2msg", _full_text(type_name, "msg")
    except SchemaNotFoundError as msg_error:
        pkg, sub, name = _split(type_name)
        try:
            return "ros2idl", _full_text(f"{pkg}/{sub}/{name}", "idl")
        except SchemaNotFoundError:
            raise msg_error from None


def ros2msg_schema(type_name: str) -> str:
    """The ``ros2msg`` schema text of ``type_name`` (raises if only an .idl is installed)."""
    encoding, text = message_definition(type_name)
    if encoding != "ros2msg":
        raise SchemaNotFoundError(f"{type_name!r} has no .msg definition (only {encoding})")
    return text


@functools.lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """The ``RIHS01_...`` type hash of an installed type ('' if unknown).

    Read from the type description ``<share>/<pkg>/msg/<Name>.json`` that rosidl
    installs; it is the hash ``get_publishers_info_by_topic()`` reports.
    """
    pkg, sub, name = _split(type_name)
    path = find_interface_file(type_name, ".json")
    if path is None:
        return ""
    try:
        hashes = json.loads(path.read_text())["type_hashes"]
    except (OSError, ValueError, KeyError):
        return ""
    full = f"{pkg}/{sub}/{name}"
    return next((h["hash_string"] for h in hashes if h.get("type_name") == full), "")

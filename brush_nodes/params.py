"""Declared, validated ROS parameters for the brush nodes.

Each node lists its parameters once as :class:`ParamSpec` entries (type from the
default, range, choices, unit, description). :func:`declare` declares them all
with a full ``ParameterDescriptor`` and installs an on-set callback that refuses
a bad value with a reason (the old value stays). A node reads the current
values from the returned :class:`ParamStore` and may register ``on_change``
hooks that run after a successful set.

:func:`coerce` converts plain values (YAML launch files, ``--param``) to the
declared types before they reach rclpy, so an integer given for a float
parameter is not a type error.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from brush_sim.errors import UserError

__all__ = ["ParamSpec", "ParamStore", "declare", "coerce", "check_value", "describe_specs"]

_TYPES = (bool, int, float, str, list)


@dataclass(frozen=True, kw_only=True)
class ParamSpec:
    """One ROS parameter.

    ``default`` fixes the type (bool, int, float, str, list of float or list of str;
    ``element`` names the list element type). ``low``/``high`` bound numbers (and each
    element of a float list), ``choices`` a closed set of strings, ``check`` an extra
    validator returning None or a reason. ``unit`` is shown in the description.
    ``read_only`` parameters can only be given at start-up.
    """

    name: str
    default: Any
    description: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] | None = None
    element: type | None = None
    length: int | None = None
    read_only: bool = False
    check: Callable[[Any], str | None] | None = None

    def __post_init__(self) -> None:
        kind = type(self.default)
        if kind not in _TYPES:
            raise TypeError(f"parameter {self.name!r}: default {self.default!r} has unsupported type")
        if kind is list and self.element not in (float, str, int):
            raise TypeError(f"parameter {self.name!r}: list parameters need element=float|int|str")
        if (why := check_value(self, self.default)) is not None:
            raise ValueError(f"parameter {self.name!r}: default refused: {why}")

    @property
    def kind(self) -> type:
        return type(self.default)

    def text(self) -> str:
        """Description with unit and bounds, as shown by ``ros2 param describe``."""
        parts = [self.description]
        if self.unit:
            parts.append(f"[{self.unit}]")
        if self.low is not None or self.high is not None:
            parts.append(f"range [{self.low if self.low is not None else '-inf'}, "
                         f"{self.high if self.high is not None else 'inf'}]")
        if self.choices:
            parts.append("one of " + "|".join(self.choices))
        return " ".join(parts)


def _type_name(kind: type, element: type | None) -> str:
    return f"list[{element.__name__}]" if kind is list else kind.__name__


def check_value(spec: ParamSpec, value: Any) -> str | None:
    """None if ``value`` suits ``spec``, else a reason naming the parameter and what is allowed."""
    kind = spec.kind
    name = spec.name
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if kind is list:
        if not isinstance(value, (list, tuple)):
            return f"{name}: expected {_type_name(kind, spec.element)}, got {type(value).__name__}"
        if spec.length is not None and len(value) != spec.length:
            return f"{name}: expected {spec.length} elements, got {len(value)}"
        for i, v in enumerate(value):
            if spec.element is float and isinstance(v, (int, float)) and not isinstance(v, bool):
                if not math.isfinite(v):
                    return f"{name}[{i}] = {v!r}: must be finite"
                if (why := _bounds(spec, float(v), f"{name}[{i}]")) is not None:
                    return why
            elif not isinstance(v, spec.element):
                return f"{name}[{i}] = {v!r}: expected {spec.element.__name__}"
    elif not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        return f"{name}: expected {kind.__name__}, got {type(value).__name__} {value!r}"
    elif kind in (int, float):
        if kind is float and not math.isfinite(value):
            return f"{name} = {value!r}: must be finite"
        if (why := _bounds(spec, value, name)) is not None:
            return why
    elif kind is str and spec.choices is not None and value not in spec.choices:
        return f"{name} = {value!r}: expected one of {', '.join(spec.choices)}"
    if spec.check is not None:
        return spec.check(value)
    return None


def _bounds(spec: ParamSpec, value: float, label: str) -> str | None:
    unit = f" {spec.unit}" if spec.unit else ""
    if spec.low is not None and value < spec.low:
        return f"{label} = {value!r}{unit}: must be >= {spec.low}{unit}"
    if spec.high is not None and value > spec.high:
        return f"{label} = {value!r}{unit}: must be <= {spec.high}{unit}"
    return None


def coerce(specs: Iterable[ParamSpec], values: Mapping[str, Any], *, where: str = "parameters"
           ) -> dict[str, Any]:
    """Plain values -> declared types (int -> float, tuple -> list); unknown names refused."""
    by_name = {s.name: s for s in specs}
    out: dict[str, Any] = {}
    for key, value in values.items():
        spec = by_name.get(key)
        if spec is None:
            raise UserError(f"{where}: unknown parameter {key!r}; known: {', '.join(sorted(by_name))}")
        if spec.kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        elif spec.kind is list:
            if not isinstance(value, (list, tuple)):
                raise UserError(f"{where}: {key} must be a list, got {value!r}")
            value = [float(v) if spec.element is float and isinstance(v, int) else v for v in value]
        if (why := check_value(spec, value)) is not None:
            raise UserError(f"{where}: {why}")
        out[key] = value
    return out


def _descriptor(spec: ParamSpec) -> Any:
    from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                    ParameterType)

    types = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
             float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}
    if spec.kind is list:
        ptype = {float: ParameterType.PARAMETER_DOUBLE_ARRAY, int: ParameterType.PARAMETER_INTEGER_ARRAY,
                 str: ParameterType.PARAMETER_STRING_ARRAY}[spec.element]
    else:
        ptype = types[spec.kind]
    d = ParameterDescriptor(name=spec.name, type=ptype, description=spec.text(),
                            read_only=spec.read_only)
    if spec.choices:
        d.additional_constraints = "one of: " + ", ".join(spec.choices)
    if spec.kind is float and spec.low is not None and spec.high is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                     to_value=float(spec.high), step=0.0)]
    if spec.kind is int and spec.low is not None and spec.high is not None:
        d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=1)]
    return d


class ParamStore:
    """Current parameter values of one node (read with ``store['name']`` or ``store.name``)."""

    def __init__(self, specs: Iterable[ParamSpec]):
        self.specs = {s.name: s for s in specs}
        self.values: dict[str, Any] = {s.name: s.default for s in self.specs.values()}
        self._hooks: dict[str, list[Callable[[Any], None]]] = {}

    def __getitem__(self, name: str) -> Any:
        return self.values[name]

    def __getattr__(self, name: str) -> Any:
        try:
            return self.__dict__["values"][name]
        except KeyError:
            raise AttributeError(name) from None

    def on_change(self, name: str, hook: Callable[[Any], None]) -> None:
        """Call ``hook(new_value)`` after ``name`` was set successfully."""
        if name not in self.specs:
            raise KeyError(f"no parameter {name!r}")
        self._hooks.setdefault(name, []).append(hook)


def _plain(value: Any) -> Any:
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, tuple):
        return list(value)
    return value


def declare(node: Any, specs: Iterable[ParamSpec]) -> ParamStore:
    """Declare ``specs`` on ``node`` with validation; start-up values are checked too.

    Raises UserError naming the parameter if a start-up value (params file,
    ``--ros-args -p``, ``parameter_overrides``) is refused.
    """
    from rcl_interfaces.msg import SetParametersResult
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

    store = ParamStore(specs)
    declared = False

    def on_set(params: list) -> SetParametersResult:
        for p in params:
            spec = store.specs.get(p.name)
            if spec is None:
                continue  # use_sim_time and other rclpy parameters
            if spec.read_only and declared:
                return SetParametersResult(successful=False,
                                           reason=f"{p.name} is read-only (set it at start-up)")
            if p.value is None and not declared:
                continue  # an empty-list parameter declared by type, without a start-up value
            why = check_value(spec, _plain(p.value))
            if why is not None:
                return SetParametersResult(successful=False, reason=why)
        return SetParametersResult(successful=True)

    def post_set(params: list) -> None:
        for p in params:
            if p.name in store.specs:
                store.values[p.name] = _coerced(store.specs[p.name], _plain(p.value))
                if declared:
                    for hook in store._hooks.get(p.name, []):
                        hook(store.values[p.name])

    node.add_on_set_parameters_callback(on_set)
    node.add_post_set_parameters_callback(post_set)
    for spec in store.specs.values():
        try:
            value = node.declare_parameter(spec.name, _initial(spec), _descriptor(spec)).value
        except InvalidParameterValueException as exc:
            raise UserError(f"node {node.get_name()}: parameter refused at start-up: {exc}") from None
        except InvalidParameterTypeException as exc:
            raise UserError(f"node {node.get_name()}: parameter {spec.name} has the wrong type "
                            f"(expected {_type_name(spec.kind, spec.element)}): {exc}") from None
        store.values[spec.name] = spec.default if value is None else _coerced(spec, _plain(value))
    declared = True
    return store


def _initial(spec: ParamSpec) -> Any:
    """Default for declare_parameter; an empty list must be declared by type (rclpy would guess bytes)."""
    if spec.kind is list and not spec.default:
        from rclpy.parameter import Parameter

        return {float: Parameter.Type.DOUBLE_ARRAY, int: Parameter.Type.INTEGER_ARRAY,
                str: Parameter.Type.STRING_ARRAY}[spec.element]
    return _plain(spec.default)


def _coerced(spec: ParamSpec, value: Any) -> Any:
    if value is None:
        return spec.default
    if spec.kind is list:
        return list(value)
    return value


def describe_specs(specs: Iterable[ParamSpec]) -> list[tuple[str, str, str, str]]:
    """(name, type, default, description) rows for docs and ``brush-cell nodes``."""
    return [(s.name, _type_name(s.kind, s.element), repr(s.default), s.text()) for s in specs]

"""Scene files (YAML) -> validated, typed, frozen configuration.

A scene says what is brushed (``workpiece``), with what (``tool``), how
(``process``), at which fidelity (``model``), which physical effects matter
(``effects``) and what to report (``outputs``). SI units everywhere.

``load_scene(source, overrides=[...])`` accepts a path, a packaged scene name
(``"seed1_round_brush"``) or a dict; ``overrides`` are ``"a.b.c=value"``
strings (value parsed as YAML) applied before validation, so every key can be
overridden. Every problem is reported at once in one :class:`SceneError`, one
line per problem naming the key path, the value and what is allowed.
"""

from __future__ import annotations

import copy
import math
import re
from enum import Enum
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import yaml
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError

from brush_sim.errors import UserError
from brush_sim.materials import MATERIALS

__all__ = [
    "Scene", "RoundBrush", "CupBrush", "Circle", "Pattern", "Workpiece", "Process", "ModelConfig",
    "Effects", "Outputs", "Switch", "SceneError", "load_scene", "apply_overrides", "parse_override",
    "reference_scene_names", "scene_to_dict", "leaf_paths", "yaml_problem",
]

Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]


class _SceneLoader(yaml.SafeLoader):
    """Safe YAML loader that also reads ``1e-3`` (no dot) as a float, as YAML 1.2 does."""


_SceneLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"""),
    list("-+0123456789"),
)


def _yaml_load(text: str) -> Any:
    return yaml.load(text, Loader=_SceneLoader)  # noqa: S506 - a SafeLoader subclass


class SceneError(UserError):
    """One or more problems in a scene; ``problems`` holds one line each."""

    def __init__(self, problems: list[str], source: str = "scene"):
        self.problems = problems
        self.source = source
        #: the core parameter at fault (``overrides``), which front ends rename (``--set``); None for a file
        self.parameter = source if source == "overrides" else None
        super().__init__(self.renamed(source))

    def renamed(self, name: str) -> str:
        """The message with the source shown as ``name``."""
        if len(self.problems) == 1:  # one line, as the CLIs print errors
            return f"{name}: {self.problems[0]}"
        return f"{name}: {len(self.problems)} problems:\n  " + "\n  ".join(self.problems)


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)


class Switch(str, Enum):
    """An effect switch: ``auto`` lets the scene analyzer decide from the geometry."""

    auto = "auto"
    on = "on"
    off = "off"


# ----------------------------------------------------------------------------- tool
class Pattern(_Frozen):
    """Filament clamp pattern on the unrolled body mantle (see brush_sim.tool.patterns)."""

    model: Literal["square", "hexagonal", "random", "poisson", "measured"] = "random"
    seed: Annotated[int, Field(ge=0)] = 0
    file: str | None = None  #: CSV of clamps (u_m,v_m,radius_m,metric) for model "measured"
    params: dict[str, float | int | str | bool] = Field(default_factory=dict)  #: model-specific (e.g. min_distance [m])


class RoundBrush(_Frozen):
    """Round brush (seed 000): filaments radial on the body mantle, axis parallel to the plate."""

    kind: Literal["round"] = "round"
    outer_diameter: Positive = 0.150  #: d_b, tip diameter [m]
    width: Positive = 0.020  #: b_b [m]
    filament_length: Positive = 0.025  #: l_f [m]
    filament_diameter: Positive = 0.0011  #: d_f [m]
    filament_count: Annotated[int, Field(gt=0, le=2_000_000)] = 4094  #: N_f
    material: str = "pa612_sic"
    pattern: Pattern = Pattern()

    @property
    def hub_radius(self) -> float:
        """Body radius R_h = d_b/2 - l_f [m]."""
        return 0.5 * self.outer_diameter - self.filament_length

    @property
    def tip_radius(self) -> float:
        return 0.5 * self.outer_diameter


class Circle(_Frozen):
    """A circle of rods on the cup holder."""

    diameter: Positive  #: [m]
    count: Annotated[int, Field(gt=0, le=100_000)]
    phase: float = 0.0  #: angle of the first rod [rad]


class CupBrush(_Frozen):
    """Cup brush (seed 001): rods on concentric circles, axis normal to the plate, tilted outward."""

    kind: Literal["cup"] = "cup"
    circles: tuple[Circle, ...] = (Circle(diameter=0.00534, count=12),
                                   Circle(diameter=0.00623, count=24, phase=math.pi / 24))
    mount_angle: Annotated[float, Field(ge=0, lt=math.pi / 2)] = math.radians(10.0)  #: outward tilt [rad]
    filament_length: Positive = 0.0089  #: trim length [m]
    filament_diameter: Positive = 0.00089  #: [m]
    fixed_root_elements: Annotated[int, Field(ge=0)] = 2
    material: str = "brass_c2600"

    @property
    def filament_count(self) -> int:
        return sum(c.count for c in self.circles)

    @property
    def tip_radius(self) -> float:
        """Largest radial reach of a rod tip from the axis [m]."""
        return max(c.diameter for c in self.circles) / 2 + self.filament_length * math.sin(self.mount_angle)


Tool = Annotated[Union[RoundBrush, CupBrush], Field(discriminator="kind")]


# ----------------------------------------------------------------------------- workpiece
class Feature(_Frozen):
    """A height-field feature: a groove (along x), a round hole or a bump."""

    kind: Literal["groove", "hole", "bump"]
    center: tuple[float, float] = (0.0, 0.0)  #: (x, z) in the plate surface [m]
    width: Positive = 0.002  #: groove width or hole/bump diameter [m]
    depth: float = 0.001  #: depth (positive down) or bump height if negative [m]


class HeightField(_Frozen):
    file: str | None = None  #: .npz with ``height`` [m] and ``pitch`` [m]
    pitch: Positive = 0.00025  #: grid pitch for generated features [m]
    features: tuple[Feature, ...] = ()


class MeshSpec(_Frozen):
    file: str | None = None  #: STL; None = a flat plate meshed from ``size``


class Workpiece(_Frozen):
    """The part; plate surface at y = surface offset, normal pointing towards the tool (see process)."""

    kind: Literal["plate", "heightfield", "mesh"] = "plate"
    material: str = "steel_16mncr5"
    size: tuple[Positive, Positive] = (0.160, 0.100)  #: (length along brushing x, width along tool axis z) [m]
    thickness: Positive = 0.020  #: [m]
    heightfield: HeightField = HeightField()
    mesh: MeshSpec = MeshSpec()


# ----------------------------------------------------------------------------- process
class Process(_Frozen):
    """Kinematics: spindle speed and the workpiece motion program."""

    program: Literal["approach_dwell_retract", "cup_path", "live"] = "approach_dwell_retract"
    brushing_velocity: Positive | None = 10.0  #: v_b, tip speed [m/s] (round brush); or give spindle_speed
    spindle_speed: Positive | None = None  #: omega [rad/s]; overrides brushing_velocity when given
    infeed: NonNegative = 0.001  #: a_e [m] (round) or penetration (cup)
    feed_rate: Positive = 0.5  #: v_fr, approach and retract speed [m/s]
    dwell: Positive = 0.114  #: t_b, time at full infeed [s]
    start_gap: NonNegative = 0.0005  #: gap between tips and plate at t = 0 [m]
    lateral_speed: Positive = 0.15  #: cup path: speed across the surface [m/s]
    path_length: Positive = 0.0515  #: cup path: length across the surface [m]
    settle_revolutions: NonNegative = 0.0  #: free revolutions before the approach starts

    def omega(self, tip_radius: float) -> float:
        """Spindle angular speed [rad/s]: spindle_speed, else v_b / tip radius."""
        if self.spindle_speed is not None:
            return self.spindle_speed
        return (self.brushing_velocity or 0.0) / tip_radius


# ----------------------------------------------------------------------------- model / fidelity
class ModelConfig(_Frozen):
    """Fidelity and contact parameters."""

    fidelity: Literal["dem", "realtime"] = "dem"  #: dem (brush_sim.dem) or the reduced-order realtime level (brush_sim.realtime)
    elements_per_filament: Annotated[int, Field(ge=1, le=200)] = 20  #: n_f
    safety_factor: Annotated[float, Field(gt=0, le=1.0)] = 0.2  #: s in dt = s * dt_crit
    time_step: Positive | None = None  #: explicit dt [s]; refused above dt_crit
    damping_ratio: Annotated[float, Field(ge=0, le=2.0)] = 0.05  #: zeta of the joints (assumed)
    contact_geometry: Literal["capsule", "sphere"] = "capsule"
    contact_law: Literal["hysteretic", "spring_dashpot"] = "hysteretic"
    restitution: Annotated[float, Field(gt=0, le=1.0)] = 0.5  #: e (assumed for PA 6.12)
    contact_stiffness: Positive | None = None  #: K_L [N/m]; None = f_K * E_eq * d_f
    contact_stiffness_factor: Positive = 1.0  #: f_K (documented factor)
    tangential_stiffness_ratio: Positive = 0.5  #: r_t = K_t / K_L
    contact_damping_ratio: Annotated[float, Field(ge=0, le=2.0)] = 0.1  #: spring-dashpot law only
    friction_workpiece: NonNegative | None = None  #: mu filament-workpiece; None = material library
    friction_filament: NonNegative | None = None  #: mu filament-filament; None = material library
    node_pitch: Positive = 0.00025  #: s_t, workpiece node grid pitch [m]
    contact_slots: Annotated[int, Field(ge=1, le=64)] = 8  #: history slots per element
    verlet_skin: NonNegative = 0.0002  #: neighbour-list skin [m]
    #: filaments that overlap at t = 0 (dense or published patterns): "pin" keeps each overlapping element
    #: pair's initial overlap as a force-free offset (they push only beyond it); "exclude" makes such
    #: two filaments never contact each other (a tuft as one bundle, seed 2); docs/stability.md
    initial_overlaps: Literal["pin", "exclude"] = "pin"
    active_set: bool = False  #: far, resting filaments advance as rigid rotation (not implemented: refused)


def _switch_from_bool(value: Any) -> Any:
    # YAML 1.1 reads unquoted on/off/yes/no as booleans; accept them as the switch they spell.
    if isinstance(value, bool):
        return "on" if value else "off"
    return value


SwitchField = Annotated[Switch, BeforeValidator(_switch_from_bool)]


class Effects(_Frozen):
    """Physical effects; ``auto`` lets the scene analyzer decide (and say why in the run summary)."""

    inter_filament_contact: SwitchField = Switch.auto  #: element-element contacts between filaments
    self_contact: SwitchField = Switch.auto  #: within one filament, elements more than one joint apart; auto = as inter_filament_contact
    friction: SwitchField = Switch.auto
    gravity: SwitchField = Switch.off
    #: [m/s^2] in the tool (brush_tool) frame; None = standard gravity towards the workpiece (-surface normal of the program)
    gravity_vector: tuple[float, float, float] | None = None
    air_drag: SwitchField = Switch.off


class Outputs(_Frozen):
    wrench_sample_rate: Positive = 10_000.0  #: [Hz] in sim time
    force_map: bool = True
    contact_frequency: bool = True
    slipped_length: bool = False
    total_contact_area: bool = False
    tip_forces: bool = False
    plots: bool = True


class Scene(_Frozen):
    name: str = "scene"
    description: str = ""
    tool: Tool = RoundBrush()
    workpiece: Workpiece = Workpiece()
    process: Process = Process()
    model: ModelConfig = ModelConfig()
    effects: Effects = Effects()
    outputs: Outputs = Outputs()


# ----------------------------------------------------------------------------- loading
def reference_scene_names() -> list[str]:
    """Scenes that ship in the package (``brush_sim/scenes/*.yaml``)."""
    return sorted(p.name[:-5] for p in resources.files("brush_sim.scenes").iterdir()
                  if p.name.endswith(".yaml"))


def _read_source(source: str | Path | dict) -> tuple[dict, str]:
    if isinstance(source, dict):
        return copy.deepcopy(source), "scene"
    path = Path(source)
    if not path.exists() and str(source) in reference_scene_names():
        text = resources.files("brush_sim.scenes").joinpath(f"{source}.yaml").read_text()
        label = f"scene {source}"
    elif path.exists():
        label = str(path)
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError) as exc:
            raise SceneError([f"cannot read the scene file ({exc}); expected a YAML file"],
                             label) from None
    else:
        raise SceneError([f"no scene file {str(source)!r}; packaged scenes: "
                          f"{', '.join(reference_scene_names())}"], "scene")
    try:
        data = _yaml_load(text) or {}
    except yaml.YAMLError as exc:
        raise SceneError([f"not valid YAML: {yaml_problem(exc)}"], label) from None
    if not isinstance(data, dict):
        raise SceneError([f"top level must be a mapping, got {type(data).__name__}"], label)
    return data, label


def yaml_problem(exc: yaml.YAMLError) -> str:
    """A YAML error as one line: what, with line and column (1-based) where PyYAML knows them."""
    mark = getattr(exc, "problem_mark", None)
    what = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    return f"{what} at line {mark.line + 1}, column {mark.column + 1}" if mark else what


def parse_override(text: str) -> tuple[list[str], Any]:
    """``"tool.filament_count=1000"`` -> (["tool", "filament_count"], 1000)."""
    if "=" not in text:
        raise SceneError([f"override {text!r}: expected KEY.PATH=VALUE"], "overrides")
    key, raw = text.split("=", 1)
    path = [p for p in key.strip().split(".") if p]
    if not path:
        raise SceneError([f"override {text!r}: empty key"], "overrides")
    try:
        value = _yaml_load(raw) if raw.strip() else None
    except yaml.YAMLError:
        value = raw
    return path, value


def apply_overrides(data: dict, overrides: list[str] | tuple[str, ...]) -> dict:
    """Apply ``a.b=v`` overrides to raw scene data (before validation). Lists take integer indices."""
    data = copy.deepcopy(data)
    for text in overrides:
        path, value = parse_override(text)
        node: Any = data
        for i, part in enumerate(path[:-1]):
            nxt = path[i + 1]
            if isinstance(node, list):
                idx = _index(part, node, path, text)
                node = node[idx]
                continue
            child = node.get(part)
            if child is None:
                child = [] if nxt.isdigit() else {}
                node[part] = child
            elif isinstance(child, tuple):
                child = list(child)
                node[part] = child
            elif not isinstance(child, (dict, list)):
                raise SceneError([f"override {text!r}: {'.'.join(path[:i + 1])} is a value "
                                  f"({child!r}), not a section"], "overrides")
            node = child
        last = path[-1]
        if isinstance(node, list):
            node[_index(last, node, path, text)] = value
        else:
            node[last] = value
    return data


def _index(part: str, node: list, path: list[str], text: str) -> int:
    if not part.isdigit() or int(part) >= len(node):
        raise SceneError([f"override {text!r}: {part!r} is not an index of a list of {len(node)}"], "overrides")
    return int(part)


def _with_defaults_for_lists(data: dict) -> dict:
    """Default tool kind (round) and materialized default lists (cup circles, for tool.circles.0.count)."""
    tool = data.get("tool")
    if isinstance(tool, dict):
        tool.setdefault("kind", "round")
    if isinstance(tool, dict) and tool.get("kind") == "cup" and "circles" not in tool:
        tool["circles"] = [c.model_dump() for c in CupBrush().circles]
    return data


def _format_loc(loc: tuple) -> str:
    parts = [str(p) for p in loc if p not in ("round", "cup")]
    return ".".join(parts) or "(top level)"


def _allowed(err: dict) -> str:
    ctx = err.get("ctx") or {}
    msg = err["msg"]
    if err["type"] == "extra_forbidden":
        return "unknown key"
    if "expected" in ctx:
        return f"allowed: {ctx['expected']}"
    return msg[0].lower() + msg[1:]


def load_scene(source: str | Path | dict = "seed1_round_brush",
               overrides: list[str] | tuple[str, ...] = ()) -> Scene:
    """Load, override and validate a scene; raises SceneError listing every problem."""
    data, label = _read_source(source)
    data = _with_defaults_for_lists(data)
    if overrides:
        data = apply_overrides(_with_defaults_for_lists(data), overrides)
    try:
        scene = Scene.model_validate(data)
    except ValidationError as exc:
        problems = []
        for err in exc.errors():
            loc = _format_loc(err["loc"])
            value = err.get("input")
            shown = "" if err["type"] == "missing" else f" = {value!r}"
            if err["type"] == "extra_forbidden":
                problems.append(f"{loc}{shown}: unknown key")
            else:
                problems.append(f"{loc}{shown}: {_allowed(err)}")
        raise SceneError(problems, label) from None
    problems = consistency_problems(scene)
    if problems:
        raise SceneError(problems, label)
    return scene


def consistency_problems(scene: Scene) -> list[str]:
    """Cross-field checks that single-field validation cannot make, one line per problem."""
    p: list[str] = []
    tool, proc, model = scene.tool, scene.process, scene.model
    for key, name in (("tool.material", tool.material), ("workpiece.material", scene.workpiece.material)):
        if name not in MATERIALS:
            p.append(f"{key} = {name!r}: unknown material; allowed: {', '.join(sorted(MATERIALS))}")
    if isinstance(tool, RoundBrush):
        if tool.filament_length >= tool.tip_radius:
            p.append(f"tool.filament_length = {tool.filament_length!r}: must be shorter than the brush "
                     f"radius outer_diameter/2 = {tool.tip_radius!r} (no room for the body)")
        if tool.filament_diameter > tool.width:
            p.append(f"tool.filament_diameter = {tool.filament_diameter!r}: must not exceed the brush "
                     f"width {tool.width!r}")
        if tool.pattern.model == "measured" and not tool.pattern.file:
            p.append("tool.pattern.file = None: pattern model 'measured' needs a clamp CSV file")
    else:
        if tool.fixed_root_elements >= model.elements_per_filament:
            p.append(f"tool.fixed_root_elements = {tool.fixed_root_elements}: must be below "
                     f"model.elements_per_filament = {model.elements_per_filament}")
    if proc.infeed >= tool.filament_length:
        p.append(f"process.infeed = {proc.infeed!r}: must be less than the filament length "
                 f"tool.filament_length = {tool.filament_length!r} (the plate would cut into the body)")
    if proc.brushing_velocity is None and proc.spindle_speed is None:
        p.append("process.brushing_velocity = None: give brushing_velocity [m/s] or spindle_speed [rad/s]")
    if tool.filament_diameter >= tool.filament_length:
        p.append(f"tool.filament_diameter = {tool.filament_diameter!r}: must be smaller than "
                 f"tool.filament_length = {tool.filament_length!r}")
    if scene.workpiece.kind == "heightfield" and not (scene.workpiece.heightfield.file
                                                      or scene.workpiece.heightfield.features):
        p.append("workpiece.heightfield: kind 'heightfield' needs a file or at least one feature")
    if model.active_set:
        p.append("model.active_set = True: the active-set fidelity level (resting far filaments advanced as "
                 "a rigid rotation) is not implemented yet; allowed: false")
    el_len = tool.filament_length / model.elements_per_filament
    if el_len < 0.25 * tool.filament_diameter:
        p.append(f"model.elements_per_filament = {model.elements_per_filament}: elements of "
                 f"{el_len:.3g} m are shorter than a quarter of the filament diameter "
                 f"({tool.filament_diameter:.3g} m); allowed: at most "
                 f"{int(tool.filament_length / (0.25 * tool.filament_diameter))}")
    return p


def scene_to_dict(scene: Scene) -> dict:
    """Plain-data (YAML-ready) form of a scene, enums as strings, tuples as lists."""
    return scene.model_dump(mode="json")


def leaf_paths(data: Any, prefix: str = "") -> list[tuple[str, Any]]:
    """All (dotted path, value) leaves of plain scene data (dict keys, list indices)."""
    out: list[tuple[str, Any]] = []
    if isinstance(data, dict) and data:
        for k, v in data.items():
            out += leaf_paths(v, f"{prefix}.{k}" if prefix else str(k))
    elif isinstance(data, list) and data:
        for i, v in enumerate(data):
            out += leaf_paths(v, f"{prefix}.{i}")
    else:
        out.append((prefix, data))
    return out

"""`brush-sim scene show|list`: the validated scene and its derived quantities."""

from __future__ import annotations

import json
import sys

import yaml

from brush_sim.errors import UserError

_UNITS = {
    "hub_radius": "m", "tip_radius": "m", "spindle_speed": "rad/s", "spindle_rpm": "1/min",
    "tip_speed": "m/s", "revolution_time": "s", "element_length": "m", "element_mass": "kg",
    "bending_stiffness": "N m^2", "first_bending_frequency": "Hz", "contact_stiffness": "N/m",
    "contact_unloading_stiffness": "N/m", "contact_stiffness_filament": "N/m",
    "contact_unloading_stiffness_workpiece": "N/m", "contact_unloading_stiffness_filament": "N/m", "critical_time_step": "s", "stable_time_step": "s", "time_step": "s",
    "steps_per_second": "1/s",
}


def register(sub) -> None:
    p = sub.add_parser("scene", help="show a validated scene and its derived quantities, or list packaged scenes")
    ssub = p.add_subparsers(dest="scene_cmd", metavar="ACTION")
    show = ssub.add_parser("show", help="print the validated scene (YAML) and derived quantities")
    show.add_argument("scene", nargs="?", default="seed1_round_brush",
                      help="scene file or packaged scene name (default seed1_round_brush)")
    show.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                      help="override any scene key, e.g. --set tool.filament_count=1000 (repeatable)")
    show.add_argument("--json", action="store_true", help="print one JSON object instead")
    show.set_defaults(func=run_show)
    lst = ssub.add_parser("list", help="list the packaged reference scenes")
    lst.set_defaults(func=run_list)
    p.set_defaults(func=lambda args: p.print_help() or 2)


def format_derived(d) -> str:
    lines = ["derived:"]
    for key, value in d.as_dict().items():
        unit = _UNITS.get(key, "")
        if isinstance(value, float):
            lines.append(f"  {key:<30} {value:.6g} {unit}".rstrip())
        else:
            lines.append(f"  {key:<30} {value}")
    return "\n".join(lines)


def run_show(args) -> int:
    from brush_sim.derived import derive
    from brush_sim.scene import load_scene, scene_to_dict

    scene = load_scene(args.scene, args.overrides)
    d = derive(scene)
    if scene.model.time_step is not None and scene.model.time_step > d.stable_time_step:
        raise UserError(f"model.time_step = {scene.model.time_step:.4g} s is above the stability limit "
                        f"{d.stable_time_step:.4g} s (dt_crit = {d.critical_time_step:.4g} s, binding mode: "
                        f"{d.binding_mode}, lowered for joint damping zeta = {scene.model.damping_ratio:g}); "
                        f"use at most {d.stable_time_step:.4g} s or set model.safety_factor")
    if args.json:
        json.dump({"scene": scene_to_dict(scene), "derived": d.as_dict()}, sys.stdout, indent=2)
        print()
        return 0
    print(yaml.safe_dump(scene_to_dict(scene), sort_keys=False).rstrip())
    print(format_derived(d))
    if scene.model.safety_factor > 0.5 and scene.model.time_step is None:
        print(f"warning: model.safety_factor = {scene.model.safety_factor} > 0.5 leaves little "
              "margin below dt_crit", file=sys.stderr)
    return 0


def run_list(args) -> int:
    from brush_sim.scene import load_scene, reference_scene_names

    for name in reference_scene_names():
        print(f"{name:<24} {load_scene(name).description}")
    return 0

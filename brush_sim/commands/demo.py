"""`brush-sim demo`: the offline part of the demo: the seed-1 scene and its derived quantities.

The full chain (LLTS emulator -> vision -> twin -> recorder) is `brush-cell demo`; this command
only shows the reference scene and what follows from it. It does not simulate.
"""

from __future__ import annotations


def register(sub) -> None:
    p = sub.add_parser("demo", help="show the seed-1 reference scene and its derived quantities (no simulation)")
    p.set_defaults(func=run)


def run(args) -> int:
    from brush_sim.commands.scene import format_derived
    from brush_sim.derived import derive
    from brush_sim.scene import load_scene

    scene = load_scene("seed1_round_brush")
    print(f"{scene.name}: {scene.description}")
    print(format_derived(derive(scene)))
    return 0

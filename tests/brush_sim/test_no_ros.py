"""brush_sim stays ROS-free, and its DEM and scene packages need only numpy/warp/pyyaml/pydantic.

Each check runs in a fresh interpreter, so modules other tests imported cannot
hide (or cause) a violation.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

# Third-party top-level packages brush_sim.dem and brush_sim.scene may pull in
# (pydantic's own runtime dependencies included).
DEM_SCENE_ALLOWED = {
    "numpy", "warp", "yaml", "pydantic", "pydantic_core", "annotated_types",
    "typing_extensions", "typing_inspection",
    "cython_runtime",  # not a package: the module Cython-built extensions (numpy, yaml) register
}

_PROBE = textwrap.dedent(
    """
    import importlib, json, pkgutil, sys
    before = {name.split(".")[0] for name in sys.modules}   # site start-up (.pth hooks)
    targets = json.loads(sys.argv[1])
    walk = json.loads(sys.argv[2])
    imported = []
    for target in targets:
        module = importlib.import_module(target)
        imported.append(target)
        if walk and hasattr(module, "__path__"):
            for info in pkgutil.walk_packages(module.__path__, target + "."):
                importlib.import_module(info.name)
                imported.append(info.name)
    std = set(sys.stdlib_module_names)
    new = sorted({name.split(".")[0] for name in sys.modules} - before - std - {"brush_sim"})
    print(json.dumps({"imported": imported, "rclpy": "rclpy" in sys.modules,
                      "third_party": [n for n in new if not n.startswith("_")]}))
    """
)


def _probe(targets: list[str], *, walk: bool) -> dict:
    r = subprocess.run([sys.executable, "-c", _PROBE, json.dumps(targets), json.dumps(walk)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_no_brush_sim_module_imports_rclpy():
    out = _probe(["brush_sim"], walk=True)
    # every module of the package was imported, not just its __init__
    for expected in ("brush_sim.cli", "brush_sim.twin", "brush_sim.dem.solver",
                     "brush_sim.vision.pipeline", "brush_sim.commands.replay_twin"):
        assert expected in out["imported"]
    assert not out["rclpy"], "some brush_sim module imports rclpy"
    assert "rclpy" not in out["third_party"]


def test_dem_and_scene_need_only_numpy_warp_yaml_pydantic():
    out = _probe(["brush_sim.scene", "brush_sim.dem"], walk=True)
    assert "brush_sim.dem.solver" in out["imported"]
    extra = sorted(set(out["third_party"]) - DEM_SCENE_ALLOWED)
    assert extra == [], f"brush_sim.dem/scene import packages beyond numpy/warp/pyyaml/pydantic: {extra}"

"""Core errors name parameters; each front end shows its own name for them."""

import subprocess
import sys

from brush_sim.cli_base import flag_for
from brush_sim.errors import ParameterError
from brush_sim.scene import SceneError, load_scene


def test_parameter_error_is_renamed_per_front_end():
    exc = ParameterError("max_time", "0: expected a positive sim time in seconds")
    assert str(exc) == "max_time 0: expected a positive sim time in seconds"  # the ROS parameter
    assert exc.renamed(flag_for(exc.parameter)).startswith("--max-time 0:")
    assert flag_for("sector_deg") == "--sector" and flag_for("overrides") == "--set"


def test_bad_override_names_the_parameter_in_the_core_and_the_flag_in_the_cli():
    try:
        load_scene("seed1_round_brush", overrides=["nokey"])
    except SceneError as exc:
        assert str(exc).startswith("overrides: ") and exc.parameter == "overrides"
    else:
        raise AssertionError("a bad override was accepted")
    r = subprocess.run([sys.executable, "-m", "brush_sim.cli", "scene", "show", "seed1_round_brush",
                        "--set", "nokey"], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        "brush-sim scene: error: --set: override 'nokey': expected KEY.PATH=VALUE"]

"""The realtime fidelity level (``model.fidelity: realtime``): a reduced-order brush model.

:class:`RealtimeBrush` (brush_sim.realtime.model) evaluates every filament near the workpiece with
a tabulated quasi-static large-deflection beam (brush_sim.realtime.elastica) while the tool turns
rigidly; :func:`run_realtime` runs a scene's program with it as :func:`brush_sim.dem.run.run_process`
runs the DEM. Its constants (brush_sim.realtime.calibration) come from DEM runs via
``brush-sim calibrate SCENE``. docs/fidelity.md has the formulation and its accuracy.
"""

from brush_sim.realtime.calibration import Calibration, calibration_path, load_calibration, save_calibration
from brush_sim.realtime.model import RealtimeBrush
from brush_sim.realtime.runner import run_realtime

__all__ = ["RealtimeBrush", "run_realtime", "Calibration", "calibration_path", "load_calibration",
           "save_calibration"]

"""The realtime fidelity level (``model.fidelity: realtime``): a reduced-order brush model.

:class:`RealtimeBrush` (brush_sim.realtime.model) evaluates every filament near the workpiece with
a tabulated quasi-static large-deflection beam (brush_sim.realtime.elastica) while the tool turns
rigidly, and the tips' first-mode flight between strikes (brush_sim.realtime.strike) where the tool
is fast; :func:`run_realtime` runs a scene's program with it as :func:`brush_sim.dem.run.run_process`
runs the DEM (run_process and ``brush-sim run`` call it for a scene at ``model.fidelity: realtime``). Its constants (brush_sim.realtime.calibration) come from DEM runs via
``brush-sim calibrate SCENE``. docs/fidelity.md has the formulation and its accuracy.
"""

from brush_sim.realtime.calibration import Calibration, calibration_path, load_calibration, save_calibration
from brush_sim.realtime.model import RealtimeBrush
from brush_sim.realtime.runner import run_realtime

__all__ = ["RealtimeBrush", "run_realtime", "Calibration", "calibration_path", "load_calibration",
           "save_calibration"]

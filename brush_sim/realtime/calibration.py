"""Constants of the realtime level (brush_sim.realtime.model) and where they are stored.

A calibration is a small YAML file beside the scene (``brush_sim/scenes/<scene>.calibration.yaml``
for packaged scenes, ``<scene file stem>.calibration.yaml`` beside a scene file) written by
``brush-sim calibrate SCENE`` (brush_sim.commands.calibrate) from DEM runs. Without one the model
runs on :data:`DEFAULTS` and says so in its health warnings.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

from brush_sim.errors import UserError

__all__ = ["Calibration", "DEFAULTS", "calibration_path", "load_calibration", "save_calibration", "resolve"]


@dataclass(frozen=True, kw_only=True)
class Calibration:
    """Model constants (all dimensionless unless a unit is given).

    - ``force_scale`` c_F: multiplies every filament's quasi-static elastica force (it absorbs what
      the quasi-static beam leaves out: the filament's inertia during the pass, the DEM's discretization);
    - ``speed_exponent`` p: the force goes as ``(v_tip / reference_speed)^p`` (dynamic stiffening or
      softening with the tip speed v_tip = |omega| R_tip);
    - ``speed_exponent_packed`` p_r: the exponent of filament i is ``p + p_r rho_i`` (rho_i its packing,
      below): free filaments strike, packed ones sweep, and their forces follow the tip speed differently;
    - ``reference_speed`` [m/s];
    - ``stiffening`` k: the pattern's inter-filament effect, force factor ``1 + k rho_i`` (at least 0.05)
      with rho_i the filament's clamp neighbours closer than ``neighbour_radius`` x d_f over 6 (a close
      packing); k < 0: packed filaments carry less each (measured: see docs/fidelity.md);
    - ``splay``: axial spread of the contact points by the neighbours' push, contact point moved
      along the tool axis by ``splay x (bending deflection) x a_i`` (a_i: the net unit push of the
      neighbours, brush_sim.realtime.model);
    - ``evaluation_step`` [s]: internal step of the model;
    - striking (brush_sim.realtime.strike, fast path): ``tip_mass`` the modal mass of the tip's
      first-mode flight over the filament's free mass (0: quasi-static, the tips stay on the surface;
      0.2427: a clamped beam's first mode), ``strike_restitution`` r_s of the tip's strikes on the
      surface, ``strike_damping`` kappa: a filament of packing rho_i rebounds with
      ``r_s exp(-kappa rho max(e_max / d_f - c_0, 0))`` (the neighbours damp the rebound once the
      zone bends the filaments by more than ``strike_damping_onset`` c_0 filament diameters of infeed;
      e_max the pass's largest infeed, rho the tool's mean packing), ``strike_scatter`` sigma: the
      tips' strike speeds scatter evenly by +-sigma about the surface's approach speed (their
      residual vibration as they come to the zone).
    """

    force_scale: float = 1.0
    speed_exponent: float = 0.0
    speed_exponent_packed: float = 0.0
    reference_speed: float = 10.0
    stiffening: float = 0.0
    neighbour_radius: float = 1.5
    splay: float = 0.0
    evaluation_step: float = 25e-6
    tip_mass: float = 0.0
    strike_restitution: float = 0.5
    strike_damping: float = 0.0
    strike_scatter: float = 0.0
    strike_damping_onset: float = 1.0
    source: dict = field(default_factory=dict, compare=False)  #: how it was made (command, DEM points, fit)

    def __post_init__(self):
        for f in fields(self):
            if f.name == "source":
                continue
            v = getattr(self, f.name)
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise UserError(f"calibration.{f.name} = {v!r}: expected a finite number")
        if self.force_scale <= 0 or self.reference_speed <= 0 or self.evaluation_step <= 0:
            raise UserError("calibration: force_scale, reference_speed and evaluation_step must be > 0 "
                            f"(got {self.force_scale}, {self.reference_speed}, {self.evaluation_step})")
        if (self.tip_mass < 0 or self.strike_damping < 0 or self.strike_damping_onset < 0
                or not 0 <= self.strike_restitution <= 1 or not 0 <= self.strike_scatter <= 1):
            raise UserError("calibration: tip_mass, strike_damping and its onset must be >= 0, strike_restitution and "
                            f"strike_scatter in [0, 1] (got {self.tip_mass}, {self.strike_damping}, "
                            f"{self.strike_restitution}, {self.strike_scatter})")

    def with_values(self, **kw) -> "Calibration":
        return replace(self, **kw)

    def as_dict(self) -> dict:
        return asdict(self)


DEFAULTS = Calibration(source={"note": "documented defaults, not fitted to a DEM run"})


def calibration_path(scene_source) -> Path:
    """Where the calibration of ``scene_source`` (a packaged scene name or a scene file) lives."""
    from importlib import resources

    from brush_sim.scene import reference_scene_names

    p = Path(str(scene_source))
    if not p.exists() and str(scene_source) in reference_scene_names():
        return Path(str(resources.files("brush_sim.scenes").joinpath(f"{scene_source}.calibration.yaml")))
    if p.suffix in (".yaml", ".yml"):
        return p.with_name(p.stem + ".calibration.yaml")
    return p.with_name(p.name + ".calibration.yaml")


def load_calibration(path) -> Calibration:
    """A calibration YAML (:func:`save_calibration`); UserError naming the file and key on bad input."""
    import yaml

    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except OSError as exc:
        raise UserError(f"calibration {path}: cannot read it ({exc})") from None
    except yaml.YAMLError as exc:
        raise UserError(f"calibration {path}: not valid YAML ({exc})") from None
    if not isinstance(data, dict):
        raise UserError(f"calibration {path}: expected a mapping of constants")
    consts = data.get("constants", {})
    known = {f.name for f in fields(Calibration)} - {"source"}
    bad = sorted(set(consts) - known)
    if bad:
        raise UserError(f"calibration {path}: unknown constant(s) {', '.join(bad)}; "
                        f"allowed: {', '.join(sorted(known))}")
    try:
        return Calibration(**consts, source=data.get("source", {}) or {})
    except UserError as exc:
        raise UserError(f"calibration {path}: {exc}") from None


def save_calibration(cal: Calibration, path) -> Path:
    import yaml

    path = Path(path)
    d = cal.as_dict()
    src = d.pop("source")
    text = ("# realtime-level constants (brush_sim.realtime), written by `brush-sim calibrate`; see docs/fidelity.md\n"
            + yaml.safe_dump({"constants": d, "source": src}, sort_keys=False))
    path.write_text(text)
    return path


def resolve(calibration, scene_source=None) -> tuple[Calibration, str | None]:
    """(calibration, warning or None): an object passes, a path is loaded, None looks beside the scene."""
    if isinstance(calibration, Calibration):
        return calibration, None
    if calibration is not None:
        return load_calibration(calibration), None
    if scene_source is not None:
        p = calibration_path(scene_source)
        if p.exists():
            return load_calibration(p), None
    return DEFAULTS, (f"no calibration beside scene {scene_source!r}: documented defaults "
                      "(run `brush-sim calibrate SCENE`)")

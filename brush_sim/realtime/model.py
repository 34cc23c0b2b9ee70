"""The realtime fidelity level: a reduced-order brush that keeps up with the wall clock on a CPU.

Formulation (docs/fidelity.md):

- the tool turns rigidly at the spindle speed; every filament whose straight tip comes within reach
  of the workpiece surface is evaluated at every internal step ``dt`` (vectorized over steps x
  filaments near contact);
- its force comes from a quasi-static large-deflection beam on the surface (Reissner elastica with
  the tip sliding under Coulomb friction and the centrifugal load of the spin,
  :mod:`brush_sim.realtime.elastica`), tabulated once over the signed lean angle ``beta`` and the
  infeed ``e`` of the straight filament (cached on disk), looked up per filament and step;
- the pattern enters through each filament's clamp neighbours: a force factor ``1 + k rho_i`` from
  their count (``rho_i`` = neighbours within 1.5 d_f over the 6 of a close packing; the fitted ``k`` is
  negative: packed filaments share the load) and an axial splay of the contact point from their net
  push (constants in
  :class:`brush_sim.realtime.calibration.Calibration`, fitted by ``brush-sim calibrate``);
- striking (fast path, ``Calibration.tip_mass > 0``): the tips' first-mode flight between strikes
  (:mod:`brush_sim.realtime.strike`) decides where each class of filaments touches the surface;
  each pass keeps the calibrated quasi-static impulse, dealt over the touches, and the node map
  gets the trace only where the tip touches;
- outputs follow the DEM's sensor conventions (brush_sim.dem.run.Simulation, docs/contacts.md):
  wrench samples as means over each sample interval in the dynamometer frame (workpiece axes,
  origin at the plate's bottom centre), normal forces shared bilinearly on the node grid.

Only flat plates are modelled (``workpiece.kind = plate``); other workpieces are refused.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from brush_sim.errors import UserError

__all__ = ["RealtimeBrush"]


def _rot_xyzw(q) -> np.ndarray:
    x, y, z, w = (float(v) for v in q)
    n = math.sqrt(x * x + y * y + z * z + w * w) or 1.0
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _neighbours(positions: np.ndarray, radius: float):
    """Per clamp: neighbour count within ``radius`` [m] and the net unit push (sum of unit vectors
    from the neighbours to the clamp, (n, 3))."""
    from scipy.spatial import cKDTree

    tree = cKDTree(positions)
    pairs = tree.query_pairs(radius, output_type="ndarray")
    n = len(positions)
    count = np.zeros(n)
    push = np.zeros((n, 3))
    if len(pairs):
        i, j = pairs[:, 0], pairs[:, 1]
        d = positions[i] - positions[j]
        u = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
        np.add.at(count, i, 1), np.add.at(count, j, 1)
        np.add.at(push, i, u), np.add.at(push, j, -u)
    return count, push


class RealtimeBrush:
    """Reduced-order brush of a scene (module doc); the interface mirrors the DEM's Simulation:
    ``set_segment``/``set_spindle_speed`` command it, ``advance`` returns wrench samples,
    ``force_map``/``contact_area`` give the contact map and A_c."""

    OMEGA_TIP_SPEED = 50.0  #: [m/s] tip speed of the fastest tabulated spin

    def __init__(self, scene, *, clamps=None, calibration=None, hub_angle: float = 0.0, base_dir=None,
                 progress: bool = False, prebuild: bool = True):
        from brush_sim.dem.analyzer import analyze
        from brush_sim.dem.brush import tool_layout
        from brush_sim.dem.sensors import MapGrid
        from brush_sim.derived import contact_loading_stiffness
        from brush_sim.materials import get_material
        from brush_sim.process import program_from_scene
        from brush_sim.realtime.calibration import resolve
        from brush_sim.realtime.elastica import RodSpec, cached_plate_table

        if scene.workpiece.kind != "plate":
            raise UserError(f"workpiece.kind = {scene.workpiece.kind!r}: the realtime level models flat plates "
                            "only; allowed: plate (use a DEM fidelity for height fields and meshes)")
        self.scene = scene
        tool = scene.tool
        self.warnings: list[str] = []
        src = scene.name
        if base_dir is not None:
            from pathlib import Path

            cand = Path(base_dir) / f"{scene.name}.yaml"
            src = cand if cand.exists() else src
        self.calibration, warn = resolve(calibration, src)
        if warn:
            self.warnings.append(warn)
            warnings.warn(warn, stacklevel=2)
        cal = self.calibration
        layout = tool_layout(scene, clamps=clamps, base_dir=base_dir)
        self.layout = layout
        self.analysis = analyze(scene, layout)
        mat = get_material(tool.material)
        n_el = scene.model.elements_per_filament
        fixed = int(getattr(tool, "fixed_root_elements", 0) or 0)
        fixed_len = tool.filament_length * fixed / n_el
        self.free_length = tool.filament_length - fixed_len
        self.radius = 0.5 * tool.filament_diameter
        self.s_load = self.free_length - self.radius
        d0 = layout.directions / np.linalg.norm(layout.directions, axis=1, keepdims=True)
        self._c0 = layout.positions + fixed_len * d0  # effective clamp (after fixed root elements)
        self._d0 = d0
        self.count = len(d0)
        friction = self.analysis.effects["friction"].on
        self.mu = float(self.analysis.mu_workpiece) if friction else 0.0
        program = program_from_scene(scene, program="live")
        self.orientation = _rot_xyzw(program.orientation_xyzw)
        self.omega = float(scene.process.omega(tool.tip_radius))
        # spin axis offset behind the clamp, in the bending plane (round: the hub radius)
        round_tool = tool.kind == "round"
        axis_off = float(np.median(np.linalg.norm(self._c0[:, :2], axis=1))) if round_tool else 0.0
        rod = RodSpec(length=self.free_length, diameter=tool.filament_diameter, E=mat.E, nu=mat.nu, rho=mat.rho,
                      contact_stiffness=float(contact_loading_stiffness(scene)), mu=self.mu, axis_offset=axis_off)
        self.rod = rod
        # spin speeds of the tables: one set per tool (0 to a 50 m/s tip speed, evenly in omega^2) so that
        # every spindle speed of a tool shares the cached tables
        w_hi = self.OMEGA_TIP_SPEED / float(tool.tip_radius)
        omegas = tuple(w_hi * math.sqrt(f) for f in (0.0, 0.5, 1.0)) if round_tool else (0.0,)
        # table range: infeeds up to 0.2 l; lean angles of every filament that such an infeed can reach
        # (round: acos(1 - e_max / (R_c + s)); cup: the mount angle), plus a margin
        e_max = 0.2 * self.free_length
        if round_tool:
            reach = axis_off + self.s_load
            beta_max = math.acos(max(-1.0, 1.0 - e_max / reach)) + math.radians(3.0)
            n_beta = 25
        else:
            beta_max = float(np.max(np.arccos(np.clip(np.abs(d0[:, 2]), 0.0, 1.0)))) + math.radians(6.0)
            n_beta = 9
        kw = dict(beta_max=beta_max, e_max=e_max, n_beta=n_beta, n_e=21, progress=progress)
        self.table = cached_plate_table(rod, omegas=omegas, **kw)
        self.table0 = None
        if not round_tool and self.mu > 0:
            from dataclasses import replace

            self.table0 = cached_plate_table(replace(rod, mu=0.0), omegas=(0.0,), **kw)
        # pattern: neighbour counts and the net push, projected on the tool axis (z)
        cnt, push = _neighbours(layout.positions, cal.neighbour_radius * tool.filament_diameter)
        if not self.analysis.effects["inter_filament_contact"].on:
            # filaments that never touch each other: no neighbour shares the load, pushes or damps (as in
            # the DEM, where the switch drops the element-element contacts)
            cnt, push = np.zeros_like(cnt), np.zeros_like(push)
        # packing of each filament: clamp neighbours within neighbour_radius d_f over the 6 of a close packing
        self.packing = cnt / 6.0
        self._w_cache = (None, None)
        self._push_z = np.clip(push[:, 2], -3.0, 3.0)
        # tips sorted by angle about the spin axis, for the window of filaments near the surface
        tips = self._c0 + self.s_load * d0
        self._tip_angle = np.arctan2(tips[:, 1], tips[:, 0])
        self._order = np.argsort(self._tip_angle)
        self._sorted_angle = self._tip_angle[self._order]
        self._rho_max = float(np.max(np.linalg.norm(tips[:, :2], axis=1)))
        # workpiece, sensors
        wpc = scene.workpiece
        self.plate_half = (0.5 * wpc.size[0], 0.5 * wpc.size[1])
        self.thickness = float(wpc.thickness)
        self.grid = MapGrid.covering(x_range=(-wpc.size[0] / 2, wpc.size[0] / 2),
                                     z_range=(-wpc.size[1] / 2, wpc.size[1] / 2), pitch=scene.model.node_pitch)
        rate = float(scene.outputs.wrench_sample_rate)
        self.sample_interval = 1.0 / rate
        self.substeps = max(1, int(math.ceil(self.sample_interval / cal.evaluation_step - 1e-9)))
        self.dt = self.sample_interval / self.substeps
        self.sim_time = 0.0
        self._k = 0  # internal steps done
        self.hub_angle0 = float(hub_angle)
        self._psi = float(hub_angle)  # hub angle at sim time self._psi_t
        self._psi_t = 0.0
        p0 = np.asarray(program.position(0.0), float)
        self._seg = (0.0, 0.0, p0, p0)
        self._map_sum = np.zeros(self.grid.shape)
        self._map_time = 0.0  #: [s] accumulated window time of the map (map sum in N s)
        self.map_on = bool(scene.outputs.force_map)
        self.maxima = {"filaments_in_contact": 0, "filament_force": 0.0, "infeed": 0.0}
        self.eval_count = 0
        from collections import OrderedDict

        self._levels: OrderedDict = OrderedDict()  # planar path: cached profiles and histograms
        rc = np.linalg.norm(self._c0[:, :2], axis=1)
        cu = self._c0[:, :2] / np.maximum(rc, 1e-12)[:, None]
        radial = np.abs(cu[:, 0] * d0[:, 1] - cu[:, 1] * d0[:, 0]) < 1e-6
        self._planar = bool(round_tool and np.all(np.abs(d0[:, 2]) < 1e-9) and np.all(radial)
                            and np.ptp(rc) < 1e-7 and np.allclose(self.orientation, np.eye(3), atol=1e-12))
        self._Rc = float(rc.mean())
        self._theta = np.arctan2(self._c0[:, 1], self._c0[:, 0])
        self._zc = self._c0[:, 2].copy()
        self.path = "planar" if self._planar else "general"
        # striking (brush_sim.realtime.strike): the first-mode flight of the tips on the fast path, per
        # class: PACKING_CLASSES packing bins (1: the tool's mean) x SCATTER_CLASSES entry speeds
        self.striking = bool(self._planar and cal.tip_mass > 0)
        self.tip_mass = cal.tip_mass * rod.mass_per_length * self.free_length  #: [kg] modal mass
        if self.striking:
            edges = np.unique(np.quantile(self.packing, np.linspace(0, 1, self.PACKING_CLASSES + 1)[1:-1]))
            pc = np.searchsorted(edges, self.packing, side="right")
            used = np.unique(pc)
            pc = np.searchsorted(used, pc)  # packing classes 0 .. P-1, none empty
            rho = np.array([self.packing[pc == k].mean() for k in range(len(used))])
            # scatter classes: the tips come to the zone with a residual vibration (the ring-down of the
            # last pass, knocks from the neighbours): strike speed (1 + strike_scatter xi), xi evenly
            # spread over [-1, 1], dealt to the filaments by a fixed shuffle
            S = self.SCATTER_CLASSES if cal.strike_scatter > 0 else 1
            xi = (np.arange(S) + 0.5) / S * 2.0 - 1.0 if S > 1 else np.zeros(1)
            sc = np.random.default_rng(12345).permutation(self.count) % S
            self._cls = pc * S + sc
            self._cls_rho = np.repeat(rho, S)
            self._cls_entry = np.tile(1.0 + cal.strike_scatter * xi, len(rho))
        else:
            self._cls = np.zeros(self.count, np.int64)
            self._cls_rho = np.array([float(self.packing.mean()) if self.count else 0.0])
            self._cls_entry = np.ones(1)
        self._masks: dict = {}  # (j, omega on the mask grid) -> touch masks (K, N_PHI) of the level's profile
        if self._planar and abs(self.omega) > 0 and prebuild:
            # the profiles of every plate distance the tables cover, at the scene's spindle speed
            h_hi = self._Rc + self.s_load + self.radius
            j_lo = int(math.floor((h_hi - self.table.e[-1]) / self.H_STEP)) - 1
            js = list(range(j_lo, int(math.ceil(h_hi / self.H_STEP)) + 2))
            self._strike_masks(js)  # all levels' flights in one vectorized integration
            for j in js:
                self._level(j, None)
        self._stopped = None  # reason once a non-finite result stopped the model
        self._carry = None  # (sample id, force sum, torque sum) of a sample still open

    @property
    def _stiff(self) -> np.ndarray:
        """Per-filament force factor from the pattern at the current spindle speed:
        ``max(1 + k rho_i, 0.05) (v_tip / v_ref)^(p_packed rho_i)`` (brush_sim.realtime.calibration)."""
        if self._w_cache[0] != self.omega:
            cal = self.calibration
            w = np.maximum(1.0 + cal.stiffening * self.packing, 0.05)
            if cal.speed_exponent_packed:
                w = w * (max(self.tip_speed, 1e-3) / cal.reference_speed) ** (cal.speed_exponent_packed * self.packing)
            self._w_cache = (self.omega, w)
        return self._w_cache[1]

    @property
    def tip_speed(self) -> float:
        """|omega| R_tip [m/s] (round), |omega| times the largest tip circle radius (cup)."""
        return abs(self.omega) * (self.scene.tool.tip_radius if self.scene.tool.kind == "round" else self._rho_max)

    # ------------------------------------------------------------ commands
    def set_segment(self, t0: float, t1: float, p0, p1) -> None:
        """Workpiece origin moves linearly from p0 at sim time t0 to p1 at t1 (tool frame, m); held after t1."""
        p0, p1 = np.asarray(p0, float).reshape(3), np.asarray(p1, float).reshape(3)
        if not (np.all(np.isfinite(p0)) and np.all(np.isfinite(p1)) and math.isfinite(t0) and math.isfinite(t1)):
            raise UserError(f"set_segment: non-finite input (t0 {t0}, t1 {t1}, p0 {p0}, p1 {p1})")
        if t1 < t0:
            raise UserError(f"set_segment: t1 = {t1} s before t0 = {t0} s; expected t0 <= t1")
        self._seg = (float(t0), float(t1), p0, p1)

    def set_spindle_speed(self, omega: float) -> None:
        """Spindle speed [rad/s] from now on."""
        omega = float(omega)
        if not math.isfinite(omega):
            raise UserError(f"set_spindle_speed: {omega} rad/s; expected a finite speed")
        self.omega = omega

    def position(self, t) -> np.ndarray:
        """Workpiece origin [m] at sim times ``t`` (n,) -> (n, 3)."""
        t0, t1, p0, p1 = self._seg
        t = np.atleast_1d(np.asarray(t, float))
        a = np.clip((t - t0) / (t1 - t0), 0.0, 1.0) if t1 > t0 else (t >= t0).astype(float)
        return p0[None, :] + a[:, None] * (p1 - p0)[None, :]

    # ------------------------------------------------------------ stepping
    def advance(self, duration: float, *, max_block: int = 400):
        """Advance by ``duration`` [s] (whole internal steps); wrench samples (times (n,) [s], force
        (n, 3) [N], torque (n, 3) [N m]) in the dynamometer frame, one per completed sample interval."""
        if not (math.isfinite(duration) and duration >= 0):
            raise UserError(f"advance: duration {duration!r} s; expected a finite time >= 0")
        steps = int(round(duration / self.dt))
        S = self.substeps
        ts, fs, qs = [], [], []
        done = 0
        while done < steps:
            n = min(max_block * S, steps - done)
            k0 = self._k
            if self._stopped:
                raise UserError(f"realtime brush stopped: {self._stopped}")
            f, q = self._evaluate_planar(k0, n) if (self._planar and abs(self.omega) > 0) else self._evaluate(k0, n)
            if not (np.all(np.isfinite(f)) and np.all(np.isfinite(q))):
                self._stopped = f"non-finite wrench at sim time {(k0 + 1) * self.dt:.6g} s"
                raise UserError(f"realtime brush stopped: {self._stopped}")
            self._k += n
            done += n
            sid = np.arange(k0, k0 + n) // S
            starts = np.r_[0, np.nonzero(np.diff(sid))[0] + 1]
            fsum, qsum = np.add.reduceat(f, starts, axis=0), np.add.reduceat(q, starts, axis=0)
            ids = sid[starts]
            if self._carry is not None and self._carry[0] == ids[0]:
                fsum[0] += self._carry[1]
                qsum[0] += self._carry[2]
            complete = (ids + 1) * S <= self._k
            self._carry = None if complete[-1] else (int(ids[-1]), fsum[-1].copy(), qsum[-1].copy())
            if complete.any():
                ts.append((ids[complete] + 1) * S * self.dt)
                fs.append(fsum[complete] / S)
                qs.append(qsum[complete] / S)
        self.sim_time = self._k * self.dt
        if not ts:
            return np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3))
        return np.concatenate(ts), np.concatenate(fs), np.concatenate(qs)

    def _candidates(self, psi: np.ndarray, n_hat: np.ndarray, h: np.ndarray):
        """(index (m, K), mask (m, K)) of filaments whose straight tip may reach the surface."""
        N = self.count
        if abs(n_hat[2]) > 1e-9 or N <= 64:
            idx = np.broadcast_to(np.arange(N), (len(psi), N))
            return idx, np.ones(idx.shape, bool)
        # surface below the axis along -n: tips near it have angle (theta + psi) ~ alpha_n + pi
        c = float(np.min(h) - self.radius - 1e-4) / self._rho_max
        if c >= 1.0:
            return np.zeros((len(psi), 0), np.int64), np.zeros((len(psi), 0), bool)
        half = math.acos(max(-1.0, c)) + 1e-3
        centre = math.atan2(n_hat[1], n_hat[0]) + math.pi - psi  # in the tool's rest angles
        lo = np.mod(centre - half + math.pi, 2 * math.pi) - math.pi
        start = np.searchsorted(self._sorted_angle, lo)
        width = np.searchsorted(self._sorted_angle, lo + 2 * half) - start
        wrap = lo + 2 * half > math.pi
        width = np.where(wrap, np.searchsorted(self._sorted_angle, lo + 2 * half - 2 * math.pi) + N - start, width)
        K = int(width.max()) if len(width) else 0
        m = np.arange(K)[None, :]
        sidx = (start[:, None] + m) % N
        return self._order[sidx], m < width[:, None]

    def _evaluate(self, k0: int, n: int):
        """Force and torque on the workpiece [N, N m] (dynamometer frame) at internal steps
        k0 .. k0+n-1 (each at the step's end time); the node map is fed meanwhile."""
        t = (np.arange(k0, k0 + n) + 1) * self.dt
        psi = self._psi + self.omega * (t - self._psi_t)
        self._psi_end = psi[-1]
        Rw = self.orientation
        n_hat = Rw[:, 1]
        ex, ez = Rw[:, 0], Rw[:, 2]
        p = self.position(t)  # (m, 3)
        dt_pos = self.position(t + 1e-6)
        v_plate = (dt_pos - p) / 1e-6
        h = -(p @ n_hat)  # distance of the surface from the tool origin along -n
        idx, mask = self._candidates(psi, n_hat, h)
        self.eval_count += int(mask.sum())
        force = np.zeros((n, 3))
        torque = np.zeros((n, 3))
        if idx.shape[1] == 0:
            self._psi, self._psi_t = float(psi[-1]), float(t[-1])
            return force, torque
        cs, sn = np.cos(psi)[:, None], np.sin(psi)[:, None]
        c0, d0 = self._c0[idx], self._d0[idx]  # (m, K, 3)
        c = np.stack([cs * c0[..., 0] - sn * c0[..., 1], sn * c0[..., 0] + cs * c0[..., 1], c0[..., 2]], -1)
        d = np.stack([cs * d0[..., 0] - sn * d0[..., 1], sn * d0[..., 0] + cs * d0[..., 1], d0[..., 2]], -1)
        rel = c - p[:, None, :]
        g = rel @ n_hat  # clamp height above the surface
        cosb = -(d @ n_hat)
        e = self.s_load * cosb + self.radius - g
        act = mask & (e > 0) & (cosb > math.cos(self.table.beta[-1]))
        # tip sliding direction: rigid tip velocity omega z x X minus the plate's, in the surface plane
        tip = c + self.s_load * d
        vt = self.omega * np.stack([-tip[..., 1], tip[..., 0], np.zeros_like(tip[..., 0])], -1) - v_plate[:, None, :]
        vt = vt - (vt @ n_hat)[..., None] * n_hat
        vs = np.linalg.norm(vt, axis=-1)
        ts = vt / np.maximum(vs, 1e-12)[..., None]
        lean = d + cosb[..., None] * n_hat
        sinb = np.linalg.norm(lean, axis=-1)
        cdir = np.where(sinb > 1e-9, np.einsum("mkj,mkj->mk", lean, ts) / np.maximum(sinb, 1e-12), 1.0)
        beta = np.arccos(np.clip(cosb, -1.0, 1.0))
        cal = self.calibration
        speed = (max(self.tip_speed, 1e-3) / cal.reference_speed) ** cal.speed_exponent
        ea = np.where(act, e, 0.0)
        F, u = self.table.lookup(np.sign(cdir) * beta, ea, self.omega)
        if self.table0 is not None:
            F0, u0 = self.table0.lookup(beta, ea, 0.0)
            w = np.abs(cdir)
            F = w * F + (1 - w) * F0
        F = np.where(act, F * cal.force_scale * speed * self._stiff[idx], 0.0)
        # contact point: the clamp's foot on the surface + u along the sliding direction (+ axial splay)
        u_straight = self.s_load * np.sin(np.sign(cdir) * beta)
        P = c - g[..., None] * n_hat + u[..., None] * ts
        if cal.splay:
            P = P + (cal.splay * np.abs(u - u_straight) * self._push_z[idx])[..., None] * np.array([0.0, 0.0, 1.0])
        # on the plate only
        loc = P - p[:, None, :]
        xl, zl = loc @ ex, loc @ ez
        on = act & (np.abs(xl) <= self.plate_half[0]) & (np.abs(zl) <= self.plate_half[1])
        F = np.where(on, F, 0.0)
        # force of the filaments on the workpiece: -F n + mu F t_s
        fw = -F[..., None] * n_hat + (self.mu * F)[..., None] * ts
        force_tool = fw.sum(axis=1)
        origin = p - self.thickness * n_hat  # dynamometer origin: plate bottom centre
        torque_tool = np.cross(P - origin[:, None, :], fw).sum(axis=1)
        force = force_tool @ Rw  # tool -> workpiece axes (R^T v)
        torque = torque_tool @ Rw
        if self.map_on and self._map_window:
            self._deposit(xl[on], zl[on], F[on] * self.dt)
            self._map_time += n * self.dt
        if on.any():
            self.maxima["filaments_in_contact"] = max(self.maxima["filaments_in_contact"], int(on.sum(axis=1).max()))
            self.maxima["filament_force"] = max(self.maxima["filament_force"], float(F.max()))
            self.maxima["infeed"] = max(self.maxima["infeed"], float(np.where(on, e, 0).max()))
        self._psi, self._psi_t = float(psi[-1]), float(t[-1])
        return force, torque

    # ------------------------------------------------------------ planar fast path
    H_STEP = 5e-5  #: [m] plate-distance grid of the cached force profiles (sums interpolated between)
    N_PHI = 1025  #: points of the force profile over the contact zone
    N_REV = 2**13  #: points per revolution of the tool sums (0.77 mrad, 0.06 mm at the seed-1 tips)
    MAX_LEVELS = 256  #: cached profiles (plate distances x spindle speeds)
    MAP_H_TOL = 2e-4  #: [m] plate-distance change before the node map's open traces are deposited

    def _hists(self, clip):
        """FFTs of the filaments' bottom-crossing angles, weighted for the sums (cached per clip key)."""
        key = ("hist", clip, self.omega)
        if key in self._levels:
            return self._levels[key]
        M = self.N_REV
        dpsi = 2 * math.pi / M
        inz = np.ones(self.count, bool) if clip is None else np.abs(self._zc - clip[1]) <= self.plate_half[1]
        psi0 = np.mod(-0.5 * math.pi - self._theta, 2 * math.pi) / dpsi  # phi_i = 0 at psi = psi0
        j0 = np.floor(psi0).astype(np.int64)
        a = psi0 - j0
        out = {}
        K = len(self._cls_rho)
        for k, w in {"F": self._stiff * inz, "Fz": self._stiff * inz * self._zc, "n": inz.astype(float)}.items():
            hk = []
            for c in range(K):  # one histogram per class (their flights differ)
                wc = np.where(self._cls == c, w, 0.0)
                hh = (np.bincount(j0 % M, weights=wc * (1 - a), minlength=M)
                      + np.bincount((j0 + 1) % M, weights=wc * a, minlength=M))
                hk.append(np.fft.rfft(hh))
            out[k] = np.array(hk)  # (K, M/2 + 1)
        self._levels[key] = out
        return out

    PACKING_CLASSES = 1  #: packing classes of the striking model (1: the tool's mean packing damps every flight)
    SCATTER_CLASSES = 4  #: classes of the tips' entry scatter per packing class

    def _level_phase(self, j: int):
        """(phi (N_PHI,), e (N_PHI,)) of one filament's pass for the surface at j H_STEP from the axis,
        or None when the straight tips do not reach it."""
        h = j * self.H_STEP
        reach = self._Rc + self.s_load
        cmax = (h - self.radius) / reach
        if cmax >= 1.0:
            return None
        pmax = min(math.acos(max(-1.0, cmax)) + 2e-3, float(self.table.beta[-1]))
        phi = np.linspace(-pmax, pmax, self.N_PHI)
        return phi, reach * np.cos(phi) + self.radius - h

    def strike_restitution(self, j: int) -> np.ndarray:
        """Restitution of the tips' strikes per class for the surface at j H_STEP (calibration:
        ``strike_restitution exp(-strike_damping rho max(e_max / d_f - strike_damping_onset, 0))``,
        e_max the pass's largest infeed, rho the packing: the neighbours damp the rebound once the
        zone bends the filaments by more than the onset, the more the denser the packing)."""
        cal = self.calibration
        e_max = max(self._Rc + self.s_load + self.radius - j * self.H_STEP, 0.0)
        bent = max(e_max / self.scene.tool.filament_diameter - cal.strike_damping_onset, 0.0)
        return cal.strike_restitution * np.exp(-cal.strike_damping * self._cls_rho * bent)

    MASK_OMEGA_STEP = 0.005  #: relative spindle-speed step of the cached touch masks (a ramp reuses them)

    def _mask_omega(self) -> float:
        """The spindle speed the touch masks are integrated at: the current one on a 0.5 % log grid."""
        w = abs(self.omega)
        if w == 0:
            return 0.0
        q = math.log1p(self.MASK_OMEGA_STEP)
        return math.copysign(math.exp(round(math.log(w) / q) * q), self.omega)

    def _strike_masks(self, js) -> None:
        """Touch masks (brush_sim.realtime.strike.contact_masks) of the levels ``js`` at the current
        spindle speed (on the grid of :meth:`_mask_omega`), per class, into the mask cache (one
        vectorized integration)."""
        from brush_sim.realtime.strike import TableSlice, contact_masks

        if not self.striking:
            return
        if len(self._masks) > 4 * self.MAX_LEVELS:  # before adding: the callers read what is added
            self._masks.clear()
        wq = self._mask_omega()
        todo = [j for j in js if (j, wq) not in self._masks]
        rows, phis, es, rest, entry = [], [], [], [], []
        for j in todo:
            ph = self._level_phase(j)
            if ph is None:
                self._masks[(j, wq)] = None
                continue
            r = self.strike_restitution(j)
            rows.append(j)
            phis.append(np.broadcast_to(ph[0], (len(r), self.N_PHI)))
            es.append(np.broadcast_to(ph[1], (len(r), self.N_PHI)))
            rest.append(r)
            entry.append(self._cls_entry)
        if not rows:
            return
        key = ("slice", wq)
        if key not in self._levels:
            self._levels[key] = TableSlice(self.table, wq)
        touch = contact_masks(self._levels[key], np.vstack(phis), np.vstack(es), wq,
                              self._Rc + self.s_load, self.tip_mass, np.concatenate(rest), np.concatenate(entry))
        K = len(self._cls_rho)
        for i, j in enumerate(rows):
            self._masks[(j, wq)] = touch[i * K:(i + 1) * K]

    def _level(self, j: int, clip):
        """Force profile and tool sums for the surface at h = j H_STEP from the axis (cached): over the
        phase phi (rotation-direction angle from the bottom) the infeed, force and contact x of one
        filament; over the hub angle the sums S0 = sum F, Sz = sum F z, Sx = sum F x (tool frame) and
        the contact count, as circular convolutions of the filament angles with the profiles."""
        key = (j, clip, self.omega)
        lv = self._levels.get(key)
        if lv is not None:
            self._levels.move_to_end(key)
            return lv
        h = j * self.H_STEP
        cal = self.calibration
        sgn = 1.0 if self.omega >= 0 else -1.0
        ph = self._level_phase(j)
        if ph is None:
            lv = {"h": h, "empty": True}
        else:
            phi, e = ph
            scale = cal.force_scale * (max(self.tip_speed, 1e-3) / cal.reference_speed) ** cal.speed_exponent
            F, u = self.table.lookup(phi, e, self.omega)
            F = F * scale
            x = sgn * (self._Rc * np.sin(phi) + u)  # contact point x in the tool frame
            act = e > 0
            F_pass = np.where(act, F, 0.0)  # the whole pass (for the impulse of the striking profiles)
            if clip is not None:
                act &= np.abs(x - clip[0]) <= self.plate_half[0]
            Fa = np.where(act, F, 0.0)
            # striking: per class the tip touches only where its first-mode flight lets it; the
            # pass's impulse (the calibrated quasi-static one) is dealt over the touches
            if self.striking:
                wq = self._mask_omega()
                if (j, wq) not in self._masks:
                    self._strike_masks([j])
                touch = self._masks[(j, wq)]
                tw = touch & (F_pass > 0)
                imp = F_pass.sum()
                got = (F_pass[None, :] * tw).sum(axis=1)
                norm = np.where(got > 0, imp / np.maximum(got, 1e-300), 1.0)
                tw = np.where((got > 0)[:, None], tw, (F_pass > 0)[None, :])
                Fk = Fa[None, :] * tw * norm[:, None]  # (K, N_PHI)
                actk = act[None, :] & tw
            else:
                Fk, actk = Fa[None, :], act[None, :]
            M = self.N_REV
            dpsi = 2 * math.pi / M
            koff = np.arange(M)
            kphi = sgn * np.where(koff < M // 2, koff, koff - M) * dpsi  # phi of a filament k dpsi past its crossing

            def prof(vals):
                return np.fft.rfft(np.interp(kphi, phi, vals, left=0.0, right=0.0))

            hs = self._hists(clip)
            PF = np.array([prof(f) for f in Fk])  # (K, M/2 + 1)
            PX = np.array([prof(f * x) for f in Fk])
            PN = np.array([prof(a.astype(float)) for a in actk])
            sums = {"S0": np.fft.irfft((hs["F"] * PF).sum(axis=0), M),
                    "Sz": np.fft.irfft((hs["Fz"] * PF).sum(axis=0), M),
                    "Sx": np.fft.irfft((hs["F"] * PX).sum(axis=0), M),
                    "count": np.fft.irfft((hs["n"] * PN).sum(axis=0), M)}
            sums = np.vstack([sums[k] for k in ("S0", "Sz", "Sx", "count")]).astype(np.float32)  # (4, M)
            k_mid = len(phi) // 2
            lv = {"h": h, "empty": False, "phi": phi, "e": e, "F": Fa, "Fk": Fk, "x": x, "sgn": sgn, "sums": sums,
                  "dpsi": dpsi, "bend": abs(u[k_mid] - self.s_load * math.sin(phi[k_mid])),
                  "Fmax": float(Fk.max() * self._stiff.max()), "emax": float(np.where(act, e, 0).max()), "C": {},
                  "duty": (actk.sum(axis=1) / max(int(act.sum()), 1)).tolist()}
        self._levels[key] = lv
        while len(self._levels) > self.MAX_LEVELS:
            self._levels.popitem(last=False)
        return lv

    def _trace_matrix(self, lv: dict, px: float):
        """(C, first column): C (N_PHI + 1, ncol) the cumulative time-integral [N s] of one filament's
        force dealt to each node column up to phi, built once per level for the plate at x = 0 and
        shifted by whole columns for the plate at ``px`` (the trace lands within half a pitch)."""
        g = self.grid
        if "C0" not in lv:
            phi, x = lv["phi"], lv["x"]
            col = (x - g.origin[0]) / g.pitch
            c_lo = int(np.floor(col.min()) - 1)
            ncol = int(np.ceil(col.max())) + 2 - c_lo
            j0 = np.floor(col).astype(np.int64)
            a = col - j0
            rows = np.arange(len(phi))
            Cs = []
            for Fc in lv["Fk"]:  # one per class (striking), else one
                w = Fc * (phi[1] - phi[0]) / abs(self.omega)
                inc = np.zeros((len(phi), ncol))
                for dj, wt in ((0, 1 - a), (1, a)):
                    np.add.at(inc, (rows, j0 + dj - c_lo), w * wt)
                Cs.append(np.vstack([np.zeros((1, ncol)), np.cumsum(inc, axis=0)]))
            lv["C0"] = (np.array(Cs), c_lo)  # (K, N_PHI + 1, ncol)
        C, c_lo = lv["C0"]
        return C, c_lo - int(round(px / g.pitch))

    def _phase(self, psi) -> np.ndarray:
        """phi of every filament at hub angles ``psi`` (m,) -> (m, N), wrapped to (-pi, pi]."""
        sgn = 1.0 if self.omega >= 0 else -1.0
        a_bottom = -0.5 * math.pi
        ang = self._theta[None, :] + np.asarray(psi)[:, None] - a_bottom
        return sgn * (np.mod(ang + math.pi, 2 * math.pi) - math.pi)

    def _plate_level(self, j: int, pm):
        """The level for plate distance j H_STEP: unclipped while all its contact points and the whole
        tool width lie on the plate, else clipped to the plate's edges (plate position on a pitch/8 grid)."""
        lv = self._level(j, None)
        if lv["empty"]:
            return lv
        if "xr" not in lv:
            xs = lv["x"][lv["F"] > 0]
            lv["xr"] = (float(xs.min()), float(xs.max())) if len(xs) else (0.0, 0.0)
        px, pz = float(pm[0]), float(pm[2])
        hx, hz = self.plate_half
        if (px - hx <= lv["xr"][0] and lv["xr"][1] <= px + hx and pz - hz <= self._zc.min()
                and self._zc.max() <= pz + hz):
            return lv
        q = 0.125 * self.grid.pitch
        return self._level(j, (round(px / q) * q, round(pz / q) * q))

    def _evaluate_planar(self, k0: int, n: int):
        """:meth:`_evaluate` for a round brush of radial filaments on a plate below it (the usual
        case): per step an interpolation in the tool sums of the two cached profiles whose plate
        distances bracket the step's (docs/fidelity.md)."""
        t = (np.arange(k0, k0 + n) + 1) * self.dt
        psi = self._psi + self.omega * (t - self._psi_t)
        p = self.position(t)
        h = -p[:, 1]
        pm = p[len(p) // 2]
        psi_start = self._psi
        self._psi, self._psi_t = float(psi[-1]), float(t[-1])
        force = np.zeros((n, 3))
        torque = np.zeros((n, 3))
        hj = h / self.H_STEP
        jlo = np.floor(hj).astype(np.int64)
        wj = hj - jlo
        M = self.N_REV
        kpos = np.mod(psi, 2 * math.pi) * (M / (2 * math.pi))
        k0i = np.floor(kpos).astype(np.int64)
        fr = kpos - k0i
        i0, i1 = k0i % M, (k0i + 1) % M
        acc = np.zeros((4, n))
        near = None
        hm = float(h.mean())
        js = np.unique(np.concatenate([jlo, jlo + 1]))
        if self.striking:  # the touch masks of new levels (a new spindle speed) in one integration
            self._strike_masks([int(j) for j in js])
        for j in js:
            lv = self._plate_level(int(j), pm)
            wt = np.where(jlo == j, 1 - wj, 0.0) + np.where(jlo + 1 == j, wj, 0.0)
            if near is None or abs(j * self.H_STEP - hm) < abs(near["h"] - hm):
                near = lv
            if lv["empty"] or not wt.any():
                continue
            sm = lv["sums"]
            acc += wt * (sm[:, i0] * (1 - fr) + sm[:, i1] * fr)
            if lv["Fmax"] > 0:
                self.maxima["filament_force"] = max(self.maxima["filament_force"], lv["Fmax"])
                self.maxima["infeed"] = max(self.maxima["infeed"], lv["emax"])
        S0, Sz, Sx, cnt = acc
        S0 = np.maximum(S0, 0.0)
        sgn, mu = (1.0 if self.omega >= 0 else -1.0), self.mu
        force[:, 0], force[:, 1] = sgn * mu * S0, -S0
        tz = Sz - p[:, 2] * S0  # moments about the dynamometer origin (plate bottom centre)
        torque[:, 0] = tz
        torque[:, 1] = sgn * mu * tz
        torque[:, 2] = -(Sx - p[:, 0] * S0) - self.thickness * sgn * mu * S0
        self.eval_count += int(round(float(cnt.sum())))
        if S0.max() > 0:
            self.maxima["filaments_in_contact"] = max(self.maxima["filaments_in_contact"], int(round(cnt.max())))
        if self.map_on and self._map_window and not near["empty"]:
            tr = self._trace
            g = self.grid
            # the map follows the plate distance in steps of MAP_H_TOL (a time mean: cheaper than every level)
            same = (tr is not None and abs(tr["pr"]["h"] - near["h"]) <= self.MAP_H_TOL
                    and round(tr["pm"][0] / g.pitch) == round(pm[0] / g.pitch)
                    and abs(tr["pm"][2] - pm[2]) < 0.125 * g.pitch)
            if same:
                tr["rot"] += abs(float(psi[-1]) - psi_start)
            else:
                self._flush_traces()
                self._trace = {"pr": near, "psi_a": psi_start, "rot": abs(float(psi[-1]) - psi_start), "pm": pm}
            self._map_time += n * self.dt
        elif self.map_on and self._map_window:
            self._flush_traces()
            self._map_time += n * self.dt
        else:
            self._flush_traces()
        return force, torque

    _trace = None

    def _flush_traces(self) -> None:
        """Deposit the open trace interval (one profile, a run of hub angle) into the map."""
        tr, self._trace = self._trace, None
        if tr is None or tr["rot"] <= 0:
            return
        full, rem = divmod(tr["rot"], 2 * math.pi)
        self._deposit_traces(tr["psi_a"], rem, tr["pr"], tr["pm"], full_turns=int(full))

    def _deposit_traces(self, psi_a: float, rot: float, pr: dict, pm, full_turns: int = 0) -> None:
        """Add each filament's trace over ``full_turns`` revolutions plus ``rot`` [rad] of hub rotation
        from hub angle ``psi_a`` (the profile's time-integral of the node forces) to the map."""
        phi_g = pr["phi"]
        C, c_lo = self._trace_matrix(pr, float(pm[0]))  # (K, N_PHI + 1, ncol)
        pa = self._phase(np.array([psi_a]))[0]
        step = phi_g[1] - phi_g[0]
        if full_turns:
            sel = np.arange(self.count)
            D = full_turns * C[self._cls, -1]
        else:
            sel = np.nonzero(((pa + rot > phi_g[0]) & (pa < phi_g[-1]))
                             | ((pa - 2 * math.pi + rot > phi_g[0]) & (pa - 2 * math.pi < phi_g[-1])))[0]
            if not len(sel):
                return
            D = np.zeros((len(sel), C.shape[2]))
        ps = pa[sel]
        cls = self._cls[sel]
        for shift in (0.0, -2 * math.pi):
            ia = np.clip(np.round((ps + shift - phi_g[0]) / step), 0, len(phi_g)).astype(np.int64)
            ib = np.clip(np.round((ps + shift + rot - phi_g[0]) / step), 0, len(phi_g)).astype(np.int64)
            m = ib > ia
            if m.any():
                D[m] += C[cls[m], ib[m]] - C[cls[m], ia[m]]
        D *= self._stiff[sel][:, None]
        g = self.grid
        z = self._zc[sel] + self.calibration.splay * pr["bend"] * self._push_z[sel] - pm[2]
        zr = (z - g.origin[1]) / g.pitch
        i0 = np.floor(zr).astype(np.int64)
        a = zr - i0
        rows, ncols = g.shape
        from scipy.sparse import coo_matrix

        ii = np.concatenate([i0, i0 + 1])
        jj = np.concatenate([np.arange(len(sel))] * 2)
        ww = np.concatenate([1 - a, a])
        ok = (ii >= 0) & (ii < rows)
        sub = coo_matrix((ww[ok], (ii[ok], jj[ok])), shape=(rows, len(sel))).tocsr() @ D
        lo, hi = max(c_lo, 0), min(c_lo + C.shape[2], ncols)
        if hi > lo:
            self._map_sum[:, lo:hi] += sub[:, lo - c_lo:hi - c_lo]

    _map_window = True

    def set_window(self, on: bool) -> None:
        """Accumulate the node map only while on (run_realtime's averaging window)."""
        self._map_window = bool(on)

    def _deposit(self, x, z, f):
        g = self.grid
        fx = (x - g.origin[0]) / g.pitch
        fz = (z - g.origin[1]) / g.pitch
        i0 = np.floor(fz).astype(np.int64)
        j0 = np.floor(fx).astype(np.int64)
        a, b = fz - i0, fx - j0
        rows, cols = g.shape
        flat = np.zeros(rows * cols)
        for di, dj, w in ((0, 0, (1 - a) * (1 - b)), (1, 0, a * (1 - b)), (0, 1, (1 - a) * b), (1, 1, a * b)):
            ii, jj = i0 + di, j0 + dj
            ok = (ii >= 0) & (ii < rows) & (jj >= 0) & (jj < cols)
            flat += np.bincount(ii[ok] * cols + jj[ok], weights=(w * f)[ok], minlength=rows * cols)
        self._map_sum += flat.reshape(rows, cols)

    # ------------------------------------------------------------ outputs
    def force_map(self, reset: bool = False) -> np.ndarray:
        """(rows, cols) [N] time-mean normal force per node since the last reset."""
        self._flush_traces()
        m = self._map_sum / self._map_time if self._map_time > 0 else np.zeros(self.grid.shape)
        if reset:
            self._map_sum = np.zeros(self.grid.shape)
            self._map_time = 0.0
        return m

    def contact_area(self) -> float:
        """A_c [m^2] of the current map (brush_sim.dem.sensors.contact_metrics)."""
        from brush_sim.dem.sensors import contact_metrics

        return float(contact_metrics(self.force_map(), self.grid.node_area)["contact_area"])

    @property
    def health(self) -> dict:
        """Status, the table bounds and the maxima reached, warnings."""
        w = list(self.warnings)
        if self.maxima["infeed"] > self.table.e[-1]:
            w.append(f"infeed {self.maxima['infeed'] * 1e3:.3g} mm beyond the table's {self.table.e[-1] * 1e3:.3g} mm "
                     "(force extrapolated)")
        if len(self.table.omega) > 1 and abs(self.omega) > self.table.omega[-1] * (1 + 1e-9):
            w.append(f"spindle speed {abs(self.omega):.4g} rad/s beyond the tables' {self.table.omega[-1]:.4g} rad/s "
                     "(centrifugal stiffening extrapolated)")
        if self.table.failed:
            w.append(f"{self.table.failed} table points not solved (filled from neighbours)")
        return {"status": "stopped" if self._stopped else ("warn" if w else "ok"),
                "bounds": {"infeed_max": float(self.table.e[-1]), "lean_angle_max": float(self.table.beta[-1]),
                           "omega_tabulated": [float(v) for v in self.table.omega]},
                "maxima": dict(self.maxima), "warnings": w + ([self._stopped] if self._stopped else [])}

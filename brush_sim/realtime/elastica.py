"""Quasi-static large-deflection filament against a flat surface: the force tables of the realtime level.

One clamped filament (Reissner rod: bending, shear, axial strain) whose rounded tip rests on a flat
surface, solved with ``scipy.integrate.solve_bvp`` as :func:`brush_sim.dem.references.elastica_on_plate`
does, with two terms that reference leaves out:

- **Coulomb friction**: the tip slides, so the surface pushes with ``F (n - mu t)`` where ``n`` is the
  surface normal and ``t`` the sliding direction of the tip along the surface (in the bending plane);
- **centrifugal stiffening**: the rod turns at ``omega`` about an axis normal to the bending plane at
  ``axis_offset`` behind the clamp (round brush: the hub radius), so it carries the distributed load
  ``rho A omega^2 (X - X_axis)`` (quasi-static in the turning frame).

Clamp frame: x along the undeformed axis, y towards the side the sliding direction points to; the
undeformed axis meets the surface at the signed angle ``beta`` from the surface normal,
``n = (-cos beta, sin beta)``, ``t = (sin beta, cos beta)``. ``beta > 0``: the filament leans the way
its tip slides (exit side of a round brush), ``beta < 0``: against it (entry side). ``e`` is the
surface advance past first touch of the straight filament, as in ``elastica_on_plate``.

:func:`plate_table` continues in ``e`` for every ``beta`` of a grid and returns the contact force
``F(beta, e)`` [N] and the contact point's position ``u(beta, e)`` [m] along ``t`` from the clamp's
foot point. Tables are cached on disk (:func:`cached_plate_table`), keyed by every input.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

__all__ = ["RodSpec", "PlateTable", "plate_contact", "plate_table", "cached_plate_table", "cache_dir"]


@dataclass(frozen=True, kw_only=True)
class RodSpec:
    """A clamped filament: free ``length`` [m], ``diameter`` [m], ``E`` [Pa], ``nu``, ``rho`` [kg/m^3],
    surface contact stiffness ``contact_stiffness`` K_L [N/m] (in series with the rod), friction ``mu``,
    ``axis_offset`` [m] (distance of the spin axis behind the clamp, 0 = no centrifugal arm)."""

    length: float
    diameter: float
    E: float
    nu: float
    rho: float
    contact_stiffness: float
    mu: float
    axis_offset: float = 0.0

    @property
    def EI(self) -> float:
        return self.E * math.pi * self.diameter**4 / 64.0

    @property
    def EA(self) -> float:
        return self.E * math.pi * self.diameter**2 / 4.0

    @property
    def kGA(self) -> float:
        from brush_sim.mechanics import SHEAR_COEFFICIENT

        return SHEAR_COEFFICIENT * self.E / (2.0 * (1.0 + self.nu)) * math.pi * self.diameter**2 / 4.0

    @property
    def mass_per_length(self) -> float:
        return self.rho * math.pi * self.diameter**2 / 4.0


def _rhs(z, rod: RodSpec, q_coef: float):
    """d/ds of (x, y, theta, M, Nx, Ny): Reissner rod with the section force N varying by the
    centrifugal load ``q = q_coef (x + axis_offset, y)`` [N/m] (``q_coef = rho A omega^2``)."""
    x, y, th, M, nx, ny = z
    c, s = np.cos(th), np.sin(th)
    eps = (nx * c + ny * s) / rod.EA
    gam = (ny * c - nx * s) / rod.kGA
    dx = (1.0 + eps) * c - gam * s
    dy = (1.0 + eps) * s + gam * c
    return np.vstack([dx, dy, M / rod.EI, -(ny * dx - nx * dy), -q_coef * (x + rod.axis_offset), -q_coef * y])


class _Problem:
    """One (rod, omega) problem on a fixed mesh; :meth:`solve` at one (beta, e) from a guess."""

    def __init__(self, rod: RodSpec, omega: float, nodes: int):
        self.rod = rod
        self.r = 0.5 * rod.diameter
        self.s_load = rod.length - self.r
        self.comp = 1.0 / rod.contact_stiffness if math.isfinite(rod.contact_stiffness) else 0.0
        self.q_coef = rod.mass_per_length * omega**2
        self.s = np.linspace(0.0, self.s_load, nodes)

    def straight_guess(self, beta: float):
        """Straight shape in centrifugal tension with a small bow towards the transverse load, and
        the small-infeed force per unit infeed (bending + shear across, axial along)."""
        rod, s, sl = self.rod, self.s, self.s_load
        n = np.array([-math.cos(beta), math.sin(beta)])
        fdir = n - rod.mu * np.array([math.sin(beta), math.cos(beta)])
        cl = fdir[1] * n[1] * (sl**3 / (3 * rod.EI) + sl / rod.kGA) + fdir[0] * n[0] * sl / rod.EA + self.comp
        cl = cl if cl > 1e-12 else sl**3 / (3 * rod.EI)
        T0 = self.q_coef * (rod.axis_offset * (sl - s) + 0.5 * (sl**2 - s**2))
        y0 = np.vstack([s, 1e-6 * np.sign(fdir[1] or 1.0) * (s / sl) ** 2, 0 * s, 0 * s, T0, 0 * s])
        return y0, 1.0 / cl

    def solve(self, beta: float, e: float, guess, F: float):
        """(shape (6, nodes), force [N], contact point u [m]) or None where solve_bvp fails."""
        from scipy.integrate import solve_bvp

        rod, r, comp = self.rod, self.r, self.comp
        n = np.array([-math.cos(beta), math.sin(beta)])
        t = np.array([math.sin(beta), math.cos(beta)])
        fdir = n - rod.mu * t
        g = self.s_load * math.cos(beta) + r - e
        q = self.q_coef

        def rhs(_, z, p):
            return _rhs(z, rod, q)

        def bc(za, zb, p):
            return np.array([za[0], za[1], za[2], zb[3], zb[4] - p[0] * fdir[0], zb[5] - p[0] * fdir[1],
                             g + n[0] * zb[0] + n[1] * zb[1] - r + p[0] * comp])

        sol = solve_bvp(rhs, bc, self.s, guess, p=[F], tol=1e-6, max_nodes=3000)
        if not sol.success or not np.isfinite(sol.p[0]) or sol.p[0] < 0:
            return None
        y, F = sol.sol(self.s), float(sol.p[0])
        contact = y[:2, -1] - (r - F * comp) * n
        return y, F, float(contact @ t)


def plate_contact(rod: RodSpec, *, beta: float, infeeds, omega: float = 0.0, nodes: int = 41):
    """Contact force [N] and contact point ``u`` [m] (module doc) at each of the increasing
    ``infeeds`` [m] (> 0) by continuation in the infeed; nan where solve_bvp fails."""
    pr = _Problem(rod, omega, nodes)
    guess, k = pr.straight_guess(beta)
    F = None
    out_f, out_u = [], []
    for e in np.asarray(infeeds, dtype=float):
        res = pr.solve(beta, float(e), guess, e * k if F is None else F)
        if res is None:
            out_f.append(np.nan), out_u.append(np.nan)
            continue
        guess, F, u = res
        out_f.append(F), out_u.append(u)
    return np.array(out_f), np.array(out_u)


def _table_at(rod: RodSpec, betas, es, omega: float, nodes: int, bar=None):
    """(force, u) (n_beta, n_e): continuation in e at the first beta (the entry side), then for
    every e a continuation in beta from there, so the table follows the branch that a filament
    entering on the entry side and turning through the zone stays on (backward bent past the
    point where the load runs along its axis)."""
    pr = _Problem(rod, omega, nodes)
    nb, ne = len(betas), len(es)
    F = np.full((nb, ne), np.nan)
    U = np.full((nb, ne), np.nan)
    F[:, 0] = 0.0
    U[:, 0] = rod.length * np.sin(betas)  # straight filament's end over the surface
    guess, k = pr.straight_guess(float(betas[0]))
    col = [None] * ne
    f_prev = None
    for j in range(1, ne):
        res = pr.solve(float(betas[0]), float(es[j]), guess, es[j] * k if f_prev is None else f_prev)
        if res is not None:
            guess, f_prev, U[0, j] = res
            F[0, j] = f_prev
            col[j] = (guess, f_prev)
    for j in range(1, ne):
        state = col[j]
        for i in range(1, nb):
            if state is None:
                g0, k0 = pr.straight_guess(float(betas[i]))
                state = (g0, es[j] * k0)
            res = pr.solve(float(betas[i]), float(es[j]), state[0], state[1])
            if res is None:
                state = None
                continue
            y, f, u = res
            F[i, j], U[i, j] = f, u
            state = (y, f)
        if bar is not None:
            bar.update(1)
    return F, U


@dataclass(frozen=True)
class PlateTable:
    """``force[i, j]`` [N] and ``u[i, j]`` [m] at ``beta[i]`` [rad] (signed, module doc) and ``e[j]`` [m]
    (``e[0] = 0``: no force), for the spin speeds ``omega[k]`` [rad/s] (leading axis)."""

    beta: np.ndarray
    e: np.ndarray
    omega: np.ndarray
    force: np.ndarray  #: (n_omega, n_beta, n_e)
    u: np.ndarray  #: (n_omega, n_beta, n_e)
    failed: int  #: table points that solve_bvp did not solve (filled from neighbours)
    path: str | None = None  #: cache file it was read from or written to

    def lookup(self, beta, e, omega: float):
        """Bilinear in (beta, e), linear in omega^2 between the tabulated speeds; (force, u).
        ``e`` beyond the table continues the last slope; e <= 0 gives no force."""
        beta = np.asarray(beta, float)
        e = np.asarray(e, float)
        w2 = self.omega**2
        if len(w2) == 1:
            fk, uk = self.force[0], self.u[0]
        elif omega**2 > w2[-1] * (1 + 1e-9):
            k, a = len(w2) - 2, (omega**2 - w2[-2]) / (w2[-1] - w2[-2])  # linear continuation in omega^2
            fk = (1 - a) * self.force[k] + a * self.force[k + 1]
            uk = (1 - a) * self.u[k] + a * self.u[k + 1]
        else:
            k = int(np.clip(np.searchsorted(w2, omega**2) - 1, 0, len(w2) - 2))
            a = (omega**2 - w2[k]) / (w2[k + 1] - w2[k])
            fk = (1 - a) * self.force[k] + a * self.force[k + 1]
            uk = (1 - a) * self.u[k] + a * self.u[k + 1]
        bi = np.clip((beta - self.beta[0]) / (self.beta[1] - self.beta[0]), 0, len(self.beta) - 1.000001)
        ej = np.clip(e / self.e[1], 0, None)
        i0 = bi.astype(np.int64)
        j0 = np.minimum(ej.astype(np.int64), len(self.e) - 2)
        fb = bi - i0
        fe = ej - j0  # > 1 beyond the table: linear continuation
        out = []
        for tab in (fk, uk):
            v00, v01 = tab[i0, j0], tab[i0, j0 + 1]
            v10, v11 = tab[i0 + 1, j0], tab[i0 + 1, j0 + 1]
            v0 = v00 + fe * (v01 - v00)
            v1 = v10 + fe * (v11 - v10)
            out.append(v0 + fb * (v1 - v0))
        f = np.where(e > 0, np.maximum(out[0], 0.0), 0.0)
        return f, out[1]


def _fill(a: np.ndarray) -> int:
    """Fill nan entries along beta by linear interpolation (per e column); count them."""
    bad = int(np.isnan(a).sum())
    for j in range(a.shape[1]):
        col = a[:, j]
        m = np.isnan(col)
        if m.any() and (~m).any():
            col[m] = np.interp(np.nonzero(m)[0], np.nonzero(~m)[0], col[~m])
        elif m.all():
            col[:] = a[:, j - 1] if j else 0.0
    return bad


def plate_table(rod: RodSpec, *, beta_max: float, e_max: float, n_beta: int, n_e: int,
                omegas=(0.0,), nodes: int = 41, progress: bool = False) -> PlateTable:
    """Tables over ``beta`` in [-beta_max, beta_max] [rad] and ``e`` in [0, e_max] [m] (module doc)."""
    betas = np.linspace(-beta_max, beta_max, n_beta)
    es = np.linspace(0.0, e_max, n_e)
    F = np.zeros((len(omegas), n_beta, n_e))
    U = np.zeros_like(F)
    bar = None
    if progress:
        try:
            from tqdm import tqdm

            bar = tqdm(total=len(omegas) * (n_e - 1), desc="realtime: elastica tables", unit="col", leave=False)
        except ImportError:
            bar = None
    failed = 0
    for k, w in enumerate(omegas):
        F[k], U[k] = _table_at(rod, betas, es, float(w), nodes, bar)
        failed += _fill(F[k])
        _fill(U[k])
    if bar is not None:
        bar.close()
    return PlateTable(beta=betas, e=es, omega=np.asarray(omegas, float), force=F, u=U, failed=failed)


def cache_dir() -> Path:
    """``$BRUSH_SIM_CACHE`` or ``$XDG_CACHE_HOME/brush_sim`` (default ``~/.cache/brush_sim``)."""
    root = os.environ.get("BRUSH_SIM_CACHE")
    if root:
        return Path(root)
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "brush_sim"


TABLE_VERSION = 2


def cached_plate_table(rod: RodSpec, **kw) -> PlateTable:
    """:func:`plate_table`, stored as ``<cache_dir>/realtime/<hash>.npz`` of every input; tables of the
    packaged scenes also ship in ``brush_sim/realtime/data/tables/`` (:func:`ship_tables`)."""
    key = json.dumps({"v": TABLE_VERSION, "rod": asdict(rod),
                      **{k: (list(map(float, v)) if k == "omegas" else v) for k, v in kw.items() if k != "progress"}},
                     sort_keys=True)
    name = hashlib.sha256(key.encode()).hexdigest()[:20] + ".npz"
    path = cache_dir() / "realtime" / name
    shipped = Path(__file__).parent / "data" / "tables" / name  # tables of the packaged scenes
    if shipped.exists() and not path.exists():
        path = shipped
    if path.exists():
        try:
            z = np.load(path)
            tab = PlateTable(beta=z["beta"], e=z["e"], omega=z["omega"], force=z["force"], u=z["u"],
                             failed=int(z["failed"]))
            object.__setattr__(tab, "path", str(path))
            return tab
        except (OSError, KeyError, ValueError):
            pass  # a broken cache file is rebuilt
    tab = plate_table(rod, **kw)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp.npz")
        np.savez(tmp, beta=tab.beta, e=tab.e, omega=tab.omega, force=tab.force, u=tab.u, failed=tab.failed)
        os.replace(tmp, path)
        object.__setattr__(tab, "path", str(path))
    except OSError:
        pass  # read-only home: no cache, the table is still returned
    return tab


def table_files(brush) -> list[Path]:
    """The cache files of a RealtimeBrush's tables."""
    out = []
    for tab in (brush.table, brush.table0):
        if tab is not None and getattr(tab, "path", None):
            out.append(Path(tab.path))
    return out


def ship_tables(brush) -> list[Path]:
    """Copy a RealtimeBrush's tables into the package (``brush_sim/realtime/data/tables/``)."""
    import shutil

    dest = Path(__file__).parent / "data" / "tables"
    dest.mkdir(parents=True, exist_ok=True)
    done = []
    for f in table_files(brush):
        if f.parent != dest:
            shutil.copyfile(f, dest / f.name)
        done.append(dest / f.name)
    return done

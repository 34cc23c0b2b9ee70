"""Figures of clamp patterns: a mantle window with the filament discs, NN distances, g(r).

Matplotlib with the Agg backend (no display needed). Lengths are plotted in mm.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from brush_sim.tool import stats

__all__ = ["plot_patterns"]


def _window(uv: np.ndarray, u_window: float) -> np.ndarray:
    return uv[uv[:, 0] < u_window]


def plot_patterns(path: str | Path, patterns: dict[str, np.ndarray], *, circumference: float,
                  width: float, filament_diameter: float | None = None,
                  u_window: float | None = None, title: str | None = None, dpi: int = 100) -> Path:
    """Write a PNG: one column per pattern (mantle window on top), NN-distance histograms,
    G-functions and g(r) of all patterns overlaid below.

    ``patterns`` maps a label to (N, 2) [m]; ``u_window`` [m] is the length of
    mantle drawn (default: 4 x width, the whole mantle if shorter); ``dpi`` of the PNG.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import EllipseCollection

    from brush_sim.outputs import output_file

    path = output_file(path, what="plot")
    n = len(patterns)
    u_window = min(circumference, 4 * width) if u_window is None else u_window
    fig = plt.figure(figsize=(12.0, 2.4 * n + 4.0), layout="constrained")
    grid = fig.add_gridspec(n + 1, 3, height_ratios=[1.0] * n + [1.6])
    nn_all = {k: stats.nn_distances(v, circumference=circumference) for k, v in patterns.items()}
    finite = np.concatenate([x[np.isfinite(x)] for x in nn_all.values()] or [np.zeros(1)])
    hi = float(np.percentile(finite, 99.5)) * 1.15 if len(finite) else 1e-3
    for k, (label, uv) in enumerate(patterns.items()):
        ax = fig.add_subplot(grid[k, :])
        win = _window(uv, u_window) * 1e3
        if filament_diameter:
            d = filament_diameter * 1e3
            ax.add_collection(EllipseCollection(np.full(len(win), d), np.full(len(win), d),
                                                np.zeros(len(win)), units="xy", offsets=win,
                                                offset_transform=ax.transData, facecolors="#9ecae1",
                                                edgecolors="#08519c", linewidths=0.4))
        ax.plot(win[:, 0], win[:, 1], ",", color="k")
        ax.set_xlim(0, u_window * 1e3)
        ax.set_ylim(0, width * 1e3)
        ax.set_aspect("equal")
        ax.set_xlabel("u (arc length) [mm]")
        ax.set_ylabel("v (axial) [mm]")
        s = stats.summarize(uv, circumference=circumference, width=width, filament_diameter=filament_diameter)
        ax.set_title(f"{label}: N = {s.count}, NN mean {s.nn_mean * 1e3:.3f} mm, 5 % {s.nn_p05 * 1e3:.3f} mm, "
                     f"min {s.nn_min * 1e3:.3f} mm (first {u_window * 1e3:.0f} mm of the mantle)", fontsize=9)
    ax_h = fig.add_subplot(grid[n, 0])
    ax_g = fig.add_subplot(grid[n, 1])
    ax_p = fig.add_subplot(grid[n, 2])
    r = np.linspace(0.0, hi, 200)
    r_max = min(4 * float(np.median(finite)) if len(finite) else hi, 0.9 * width)
    for label, uv in patterns.items():
        nn = nn_all[label]
        ax_h.hist(nn[np.isfinite(nn)] * 1e3, bins=50, range=(0, hi * 1e3), density=True,
                  histtype="step", label=label)
        ax_g.plot(r * 1e3, stats.g_function(uv, r, circumference=circumference, width=width), label=label)
        rc, g = stats.pair_correlation(uv, circumference=circumference, width=width, r_max=r_max, bins=60)
        ax_p.plot(rc * 1e3, g, label=label)
    lam = np.mean([len(v) for v in patterns.values()]) / (circumference * width)
    ax_g.plot(r * 1e3, stats.poisson_g_function(lam, r), "k:", lw=1, label="Poisson, same density")
    for ax in (ax_h, ax_g, ax_p):
        if filament_diameter:
            ax.axvline(filament_diameter * 1e3, color="grey", lw=0.8, ls="--")
        ax.legend(fontsize=7)
    ax_h.set_xlabel("NN distance [mm]")
    ax_h.set_ylabel("probability density [1/mm]")
    ax_g.set_xlabel("r [mm]")
    ax_g.set_ylabel("G(r) (Hanisch edge correction)")
    ax_p.set_xlabel("r [mm]")
    ax_p.set_ylabel("pair correlation g(r)")
    ax_p.axhline(1.0, color="k", lw=0.5)
    if filament_diameter:
        ax_h.set_title(f"dashed: filament diameter {filament_diameter * 1e3:.3g} mm", fontsize=8)
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path

"""Figures of a simulation result (matplotlib, written as PNG, shown nowhere by default).

One function per figure, each returning the ``Figure`` and writing a PNG when
given a path; :func:`plot_summary` puts the four on one page. matplotlib is an
optional extra (``pip install pinrobust[plot]``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np

from .exceptions import PinrobustError
from .simulation import SimulationResult

__all__ = ["plot_error", "plot_components", "plot_torques", "plot_w", "plot_summary"]


def _plt():
    try:
        import matplotlib
    except ImportError as err:  # pragma: no cover - exercised only without the extra
        raise PinrobustError("matplotlib is not installed; pip install pinrobust[plot]") from err
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _finish(fig, path: Optional[str | Path]):
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig


def _axes(ax, figsize=(7, 4)):
    plt = _plt()
    if ax is None:
        fig, ax = plt.subplots(figsize=figsize)
        return fig, ax
    return ax.figure, ax


def plot_error(res: SimulationResult, path=None, ax=None):
    """``|e(t)|`` with the bound (2.24) (and (2.25) where it applies) on a log scale."""
    fig, ax = _axes(ax)
    t = res.t
    ax.semilogy(t, np.maximum(res.error_norm, 1e-16), label="|e(t)| achieved", color="C0")
    if np.all(np.isfinite(res.bound)):
        held = res.bound_held
        ax.semilogy(t, res.bound, "--", color="C2" if held else "C3",
                    label=f"bound (2.24): {'below it at every step' if held else 'EXCEEDED'} (verdict: {res.verdict})")
    if res.guarantee is None or res.r0 == 0:
        ax.semilogy(t, np.maximum(res.exact_bound, 1e-16), ":", color="C1", label="exact-model bound (2.25)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|e| [units of e]")
    ax.set_title("tracking error and Theorem 2.1's bound")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return _finish(fig, path)


def plot_components(res: SimulationResult, path=None, ax=None):
    """Per-component ``|e_i(t)|`` with the per-component bounds ``θ_i |v(t)|`` (Remark 3.2)."""
    fig, ax = _axes(ax)
    t = res.t
    for i in range(res.e.shape[1]):
        c = f"C{i % 10}"
        ax.semilogy(t, np.maximum(np.abs(res.e[:, i]), 1e-16), color=c, lw=1, label=f"|e_{i + 1}|")
        if np.all(np.isfinite(res.component_bound[:, i])):
            ax.semilogy(t, res.component_bound[:, i], "--", color=c, lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|e_i| (solid), θ_i|v| bound (dashed)")
    ax.set_title("per-component errors and bounds (Remark 3.2)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    return _finish(fig, path)


def plot_torques(res: SimulationResult, path=None, axes=None):
    """Torque ``u`` and its terms ``K1`` (computed torque) and ``K2`` (robust term), per joint [N·m]."""
    plt = _plt()
    if axes is None:
        fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    else:
        fig = axes[0].figure
    for ax, data, name in zip(axes, (res.u, res.k1, res.k2), ("u = K1 + K2", "K1 (3.26)", "K2 (3.27)")):
        for i in range(data.shape[1]):
            ax.plot(res.t, data[:, i], lw=0.8, label=f"joint {i + 1}")
        ax.set_ylabel(f"{name} [N·m]")
        ax.grid(True, alpha=0.3)
    axes[0].set_title("torques")
    axes[-1].set_xlabel("t [s]")
    axes[0].legend(fontsize=7, ncol=3)
    return _finish(fig, path)


def plot_w(res: SimulationResult, path=None, ax=None):
    """``|W(t)|`` (3.28) with the saturation threshold ``|W| = 1`` of η (2.18)."""
    fig, ax = _axes(ax)
    ax.semilogy(res.t, np.maximum(res.w_norm, 1e-16), color="C4", label="|W|")
    ax.axhline(1.0, color="k", ls="--", lw=1, label="|W| = 1: saturation (η = W/|W| above)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|W|")
    ax.set_title("boundary layer")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return _finish(fig, path)


def plot_summary(res: SimulationResult, path=None):
    """The four figures on one page."""
    plt = _plt()
    fig = plt.figure(figsize=(13, 9))
    gs = fig.add_gridspec(3, 2)
    plot_error(res, ax=fig.add_subplot(gs[0, 0]))
    plot_components(res, ax=fig.add_subplot(gs[1, 0]))
    plot_w(res, ax=fig.add_subplot(gs[2, 0]))
    plot_torques(res, axes=[fig.add_subplot(gs[i, 1]) for i in range(3)])
    name = res.controller.split("(")[0]
    fig.suptitle(f"{name} on {res.plant}: {res.mode}, dt = {res.dt:g} s, control period {res.control_period:g} s — "
                 f"Theorem 2.1 verdict: {res.verdict}", fontsize=10)
    fig.tight_layout()
    return _finish(fig, path)

"""Figures of a simulation result (matplotlib): each function returns its ``Figure``.

One function per figure, each returning the ``Figure`` (a notebook shows it inline)
and writing a PNG when given a path; :func:`plot_summary` puts the four on one page.
No backend is chosen here: matplotlib picks one itself (the inline one in a notebook,
a window in a desktop session, Agg with no display). In a notebook the returned
figure is shown once, as the cell's result (or with ``display(fig)``): a figure this
module creates is handed to the caller, not left to the inline backend, which would
show it a second time. Elsewhere it is an ordinary pyplot figure: ``plt.show()``
shows it, ``plt.close(fig)`` frees it. matplotlib is an optional extra
(``pip install -e ".[plot]"`` in a checkout).

What is drawn follows what the run can claim:

* the bound (2.24) is green (*certified*) only when the verdict is ``held``, red
  when ``violated``, and grey dashed otherwise, with the reason in its label (a
  ``sampled`` run: "continuous-time bound, not certified at this rate") — the
  style follows :func:`bound_style`, so a run whose verdict becomes ``held`` (a
  future sampled-data certificate) is drawn green without a change here;
* the exact-model bound (2.25) only where it applies
  (:attr:`SimulationResult.exact_bound_applies`: the plant is the controller's model);
* no bound at all, said in the legend, where no theorem covers the run (computed
  torque on a perturbed plant, the sampled-data law);
* y-axes in the error's units (:attr:`SimulationResult.units`: ``rad``, ``m``...),
  and log axes whose floor sits a few decades below the run's ultimate level
  (:data:`FLOOR_DECADES`), not at an exact zero's 1e-16.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Optional

import numpy as np

from .exceptions import PinrobustError
from .simulation import SimulationResult

__all__ = ["plot_error", "plot_components", "plot_torques", "plot_w", "plot_summary", "bound_style", "BoundStyle",
           "FLOOR_DECADES", "MAX_DECADES"]

logger = logging.getLogger(__name__)

#: A log axis reaches this many decades below the lowest ultimate level it shows.
FLOOR_DECADES = 2.0
#: ... and never more than this many decades below the highest one.
MAX_DECADES = 8.0

_CERTIFIED, _EXCEEDED, _UNCERTIFIED, _EXACT = "C2", "C3", "0.45", "C1"

#: Why a run's (2.24) is not certified, by verdict (the label of its grey line).
_NOT_CERTIFIED = {
    "sampled": "continuous-time bound (2.24), not certified at this rate",
    "unresolved": "bound (2.24), not certified: the step does not resolve the law",
    "unchecked": "bound (2.24), not certified: the stiffness check or the monitor was off",
    "stopped": "bound (2.24), not certified: the run stopped early",
    "n/a": "bound (2.24) of the declared bounds, which this plant breaks: not certified",
}


@dataclass(frozen=True)
class BoundStyle:
    """How a run's bound (2.24) is drawn.

    Attributes:
        color: A matplotlib colour.
        linestyle: A matplotlib line style.
        label: The legend text (says whether the bound is certified, and the verdict).
        certified: The verdict is ``held``: every check behind the bound was evaluated and passed.
    """

    color: str
    linestyle: str
    label: str
    certified: bool


def bound_style(res: SimulationResult) -> Optional[BoundStyle]:
    """The style of ``res``'s bound (2.24), from its verdict; ``None`` when the run has no (2.24).

    ``held`` → green, certified; ``violated`` → red, "EXCEEDED"; any other verdict
    (``sampled``, ``unresolved``, ``unchecked``, ``stopped``, ``n/a``) → grey dashed, not
    certified, with the reason.
    """
    if (res.guarantee is None and res.certificate is None) or not res.steps or not np.all(np.isfinite(res.bound)):
        return None
    verdict = res.verdict
    name = "sampled-data certificate (I21)" if res.certificate is not None else "bound (2.24)"
    if verdict == "held":
        return BoundStyle(_CERTIFIED, "--", f"{name}, certified: below it at every step (verdict: held)", True)
    if verdict == "violated":
        return BoundStyle(_EXCEEDED, "--", f"{name}: EXCEEDED (verdict: violated)", False)
    reason = _NOT_CERTIFIED.get(verdict, "bound (2.24), not certified")
    return BoundStyle(_UNCERTIFIED, "--", f"{reason} (verdict: {verdict})", False)


def _no_bound_note(res: SimulationResult) -> str:
    """Why no bound is drawn for a run without (2.24) nor (2.25)."""
    name = res.controller.split("(")[0] or "this controller"
    if res.exact_bound_applies is None:
        return "no bound drawn: not known whether the plant is the controller's model"
    if res.mode != "continuous":
        return f"no bound drawn: no theorem covers {name} at a sampled rate"
    if name == "ComputedTorque":
        return "no bound drawn: computed torque on a perturbed plant (no theorem)"
    return f"no bound drawn: no theorem covers {name} on this plant"


def _plt():
    try:
        import matplotlib.pyplot as plt
    except ImportError as err:  # pragma: no cover - exercised only without the extra
        raise PinrobustError('matplotlib is not installed; in this checkout: pip install -e ".[plot]"') from err
    return plt


def _finish(fig, path: Optional[str | Path]):
    if path is not None:
        fig.savefig(path, dpi=110)
        logger.info("wrote %s", path)
    return fig


def _new_figure(plt, fig):
    """A figure created here, handed to the caller: under a notebook's inline backend it is
    taken off pyplot's list, so only the returned object is displayed (once, not twice)."""
    import matplotlib

    if "inline" in matplotlib.get_backend():
        plt.close(fig)
    return fig


def _axes(ax, figsize=(7, 4)):
    if ax is None:
        plt = _plt()
        fig, ax = plt.subplots(figsize=figsize)
        return _new_figure(plt, fig), ax
    return ax.figure, ax


def _tail_max(x: np.ndarray, res: SimulationResult) -> float:
    """``max`` of ``x`` over the run's tail (its last :attr:`~SimulationResult.tail_fraction`), NaN-aware."""
    tail = x[res._tail]
    finite = tail[np.isfinite(tail)]
    return float(np.max(finite)) if finite.size else math.nan


def _log_limits(ax, levels: Iterable[float], shown: Iterable[np.ndarray]) -> None:
    """Set a log axis' y-limits: from :data:`FLOOR_DECADES` below the lowest of ``levels``
    (ultimate levels: the error's and the bound's, at the end of the run), but at most
    :data:`MAX_DECADES` below the highest, up to a little above the largest value ``shown``.

    An exact zero (an error that starts on the reference) then leaves the axis at the
    bottom instead of stretching it to 1e-16.
    """
    lv = [x for x in levels if math.isfinite(x) and x > 0]
    peaks = [float(np.nanmax(y[np.isfinite(y)])) for y in shown if np.any(np.isfinite(y) & (y > 0))]
    if not lv or not peaks:
        return
    top = max(max(peaks), max(lv)) * 1.6
    floor = max(min(lv) / 10**FLOOR_DECADES, max(lv) / 10**MAX_DECADES)
    ax.set_ylim(min(floor, top / 10), top)


def plot_error(res: SimulationResult, path: Optional[str | Path] = None, ax=None):
    """``|e(t)|`` [units of ``e``] with the bound that covers the run, on a log scale.

    The bound (2.24) is styled by :func:`bound_style` (certified green only when the
    verdict is ``held``); the exact-model bound (2.25) is drawn only where
    :attr:`SimulationResult.exact_bound_applies`; with neither, the legend says why
    no bound is drawn.

    Args:
        res: The run.
        path: Write the figure there as PNG (default: write nothing).
        ax: Draw into these axes (default: a new figure).

    Returns:
        The matplotlib ``Figure``.
    """
    fig, ax = _axes(ax)
    t, err = res.t, res.error_norm
    ax.semilogy(t, err, label="|e(t)| achieved", color="C0")
    levels, shown = [res.ultimate_error], [err]
    style = bound_style(res)
    if style is not None:
        ax.semilogy(t, res.bound, style.linestyle, color=style.color, label=style.label)
        levels.append(res.ultimate_bound)
        shown.append(res.bound)
    if res.exact_bound_applies:
        ax.semilogy(t, res.exact_bound, ":", color=_EXACT,
                    label="exact-model bound (2.25): the plant is the controller's model")
        shown.append(res.exact_bound)
    note = None if style is not None or res.exact_bound_applies else _no_bound_note(res)
    _log_limits(ax, levels, shown)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"|e| [{res.units}]")
    which = "the sampled-data certificate" if res.certificate is not None else "Theorem 2.1's bound"
    ax.set_title(f"tracking error and {which}" if note is None else "tracking error (no bound covers this run)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, title=note, title_fontsize=8)
    return _finish(fig, path)


def plot_components(res: SimulationResult, path: Optional[str | Path] = None, ax=None):
    """Per-component ``|e_i(t)|`` with the per-component bounds ``θ_i |v(t)|`` (Remark 3.2; a run checked against
    the sampled law's certificate: its ``b_i(t)``).

    The bounds are drawn where (2.24) is (dashed, in each component's colour; faint
    when not certified, see :func:`bound_style`).

    Args:
        res: The run.
        path: Write the figure there as PNG (default: write nothing).
        ax: Draw into these axes (default: a new figure).

    Returns:
        The matplotlib ``Figure``.
    """
    fig, ax = _axes(ax)
    t = res.t
    style = bound_style(res)
    levels, shown = [], []
    for i in range(res.e.shape[1]):
        c = f"C{i % 10}"
        ei = np.abs(res.e[:, i])
        ax.semilogy(t, ei, color=c, lw=1, label=f"|e_{i + 1}|")
        levels.append(_tail_max(ei, res))
        shown.append(ei)
        if style is not None and np.all(np.isfinite(res.component_bound[:, i])):
            bi = res.component_bound[:, i]
            ax.semilogy(t, bi, "--", color=c, lw=0.8, alpha=1.0 if style.certified else 0.45)
            levels.append(_tail_max(bi, res))
            shown.append(bi)
    _log_limits(ax, levels, shown)
    ax.set_xlabel("t [s]")
    if style is None:
        ax.set_ylabel(f"|e_i| [{res.units}]")
        ax.set_title("per-component errors (no bound covers this run)")
    else:
        sampled = res.certificate is not None  # the certificate's per-joint b_i(t) (I21), not Remark 3.2's θ_i|v|
        ax.set_ylabel(f"|e_i| [{res.units}]; dashed: " + ("b_i(t)" if sampled else "θ_i|v|"))
        certified = "certified" if style.certified else f"not certified: verdict {res.verdict}"
        source = "the sampled-data certificate (I21)" if sampled else "Remark 3.2"
        ax.set_title(f"per-component errors and bounds ({source}; {certified})")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    return _finish(fig, path)


def plot_torques(res: SimulationResult, path: Optional[str | Path] = None, axes=None):
    """Torque ``u`` and its terms ``K1`` (computed torque) and ``K2`` (robust term), per joint [N·m].

    Args:
        res: The run.
        path: Write the figure there as PNG (default: write nothing).
        axes: Three axes to draw into (default: a new figure).

    Returns:
        The matplotlib ``Figure``.
    """
    if axes is None:
        plt = _plt()
        fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
        _new_figure(plt, fig)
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


def plot_w(res: SimulationResult, path: Optional[str | Path] = None, ax=None):
    """``|W(t)|`` (3.28) (dimensionless) with the saturation threshold ``|W| = 1`` of η (2.18).

    Args:
        res: The run.
        path: Write the figure there as PNG (default: write nothing).
        ax: Draw into these axes (default: a new figure).

    Returns:
        The matplotlib ``Figure``.
    """
    fig, ax = _axes(ax)
    has_w = bool(np.any(np.isfinite(res.w_norm) & (res.w_norm > 0)))
    ax.set_yscale("log")
    sampled = res.controller.startswith("SampledRobustTracking")
    layered = sampled and ", theta=" in res.controller  # its repr names a boundary layer θ > 0
    if has_w:  # the sampled law's analogue: |Φ⁻¹v| / ((h + θ) γ⁻¹ψ), its correction against the ball
        label = ("|Φ⁻¹v|/((h + θ)γ⁻¹ψ)" if layered else "|Φ⁻¹v|/(hγ⁻¹ψ)") if sampled else "|W|"
        ax.semilogy(res.t, res.w_norm, color="C4", label=label)
    ax.axhline(1.0, color="k", ls="--", lw=1, label="1: the correction is clipped above" if layered else
               "1: the deadbeat step is clipped above" if sampled else "|W| = 1: saturation (η = W/|W| above)")
    _log_limits(ax, [_tail_max(res.w_norm, res), 1.0], [res.w_norm, np.ones(1)])
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|W| [dimensionless]")
    name = res.controller.split("(")[0] or "this controller"
    kind = "boundary layer θ" if layered else "thin layer"
    ax.set_title((f"robust term against its ball ({kind})" if sampled else "boundary layer") if has_w
                 else f"boundary layer: none ({name} has no W)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return _finish(fig, path)


def plot_summary(res: SimulationResult, path: Optional[str | Path] = None):
    """The four figures on one page (error, components, ``|W|``, torques), titled with the verdict.

    Args:
        res: The run.
        path: Write the figure there as PNG (default: write nothing).

    Returns:
        The matplotlib ``Figure``.
    """
    plt = _plt()
    fig = _new_figure(plt, plt.figure(figsize=(13, 9)))
    gs = fig.add_gridspec(3, 2)
    plot_error(res, ax=fig.add_subplot(gs[0, 0]))
    plot_components(res, ax=fig.add_subplot(gs[1, 0]))
    plot_w(res, ax=fig.add_subplot(gs[2, 0]))
    plot_torques(res, axes=[fig.add_subplot(gs[i, 1]) for i in range(3)])
    name = res.controller.split("(")[0]
    which = "sampled-data certificate" if res.certificate is not None else "Theorem 2.1"
    fig.suptitle(f"{name} on {res.plant}: {res.mode}, dt = {res.dt:g} s, control period {res.control_period:g} s — "
                 f"{which} verdict: {res.verdict}", fontsize=10)
    fig.tight_layout()
    return _finish(fig, path)

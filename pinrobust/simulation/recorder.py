"""The record of a run, one row per integrator step: :class:`_Recorder`."""

from __future__ import annotations

import numpy as np

from ..error_functions import ErrorFunction
from . import _integrate as _I
from .stepping import _ReferenceSample

__all__: list[str] = []


class _Recorder:
    """The record of a run, one row per integrator step; :meth:`arrays` gives the arrays of the result.

    ``R`` holds ``[q | v | u | e | ė]`` per row (written by the compiled
    :func:`~pinrobust.simulation._integrate.record`); ``k1``, ``w_norm``, ``psi``,
    ``gain`` (``gain × h``) and ``mon`` (the monitor: ``r``, ``ψ_N``, declared ``ψ̄_N``, the extreme eigenvalues of
    ``L⁻¹ΔML⁻ᵀ``) beside it.
    With a joint-space error on a Euclidean configuration the error is computed
    in the compiled record (``e = yd − q``); otherwise by ``error.evaluate``.
    """

    def __init__(self, steps: int, nq: int, nv: int, m: int, error: ErrorFunction, joint: bool,
                 noise: tuple[bool, bool] = (False, False)):
        self.nq, self.nv, self.m = nq, nv, m
        self.error, self.joint = error, joint
        # record matrix: one row per step, columns [q | v | u | e | ė]
        self.R = np.zeros((steps, nq + 2 * nv + 2 * m))
        self.k1 = np.full((steps, nv), np.nan)
        self.w_norm = np.zeros(steps)
        self.psi = np.zeros(steps)
        self.gain = np.full(steps, np.nan)
        self.mon = np.full((steps, 5), np.nan)
        # (steps, nv) velocity [rad/s] and position [rad] measurement noise held over each step, for the kinds the
        # run has (``noise``: velocity, position)
        self.velocity_noise = np.zeros((steps, nv)) if noise[0] else None
        self.position_noise = np.zeros((steps, nv)) if noise[1] else None
        self.zero_e = np.zeros(m)

    def record(self, k: int, q: np.ndarray, v: np.ndarray, u: np.ndarray, ref: _ReferenceSample, k1: np.ndarray,
               w_norm: float, psi: float) -> None:
        """Row ``k``: the state at ``t``, the torque ``u`` [N·m] held over the step, the error against
        the reference sample ``ref`` at ``t``, ``K1`` [N·m], ``|W|`` and ``ψ``."""
        if self.joint:
            zero_e = self.zero_e
            _I.record(self.R, k, q, v, u, ref.flat, zero_e, zero_e, True)
        else:
            error = self.error
            error.evaluate(q, v, ref.yd, ref.yd_dot, ref.yd_ddot)
            _I.record(self.R, k, q, v, u, ref.flat, error.e, error.e_dot, False)
        self.k1[k] = k1
        self.w_norm[k] = w_norm
        self.psi[k] = psi

    def record_noise(self, k: int, n: np.ndarray, delta: np.ndarray) -> None:
        """Row ``k``'s measurement noise: velocity ``n`` [rad/s], position ``δ`` [rad] (the kinds the run has)."""
        if self.velocity_noise is not None:
            self.velocity_noise[k] = n
        if self.position_noise is not None:
            self.position_noise[k] = delta

    def arrays(self, n: int, dt: float) -> dict[str, np.ndarray]:
        """The first ``n`` rows as the arrays of :class:`SimulationResult` (``t`` [s] from the step ``dt`` [s])."""
        nq, nv, m = self.nq, self.nv, self.m
        R = self.R[:n]
        return {
            "t": np.arange(n) * dt,
            "q": R[:, :nq],
            "v": R[:, nq : nq + nv],
            "u": R[:, nq + nv : nq + 2 * nv],
            "e": R[:, nq + 2 * nv : nq + 2 * nv + m],
            "e_dot": R[:, nq + 2 * nv + m :],
            "k1": self.k1[:n],
            "k2": R[:, nq + nv : nq + 2 * nv] - self.k1[:n],
            "w_norm": self.w_norm[:n],
            "psi": self.psi[:n],
            "gain_step": self.gain[:n],
            "r_actual": self.mon[:n, 0],
            "psi_actual": self.mon[:n, 1],
            "psi_declared": self.mon[:n, 2],
            "mass_spectrum": self.mon[:n, 3:5],
            "velocity_noise": None if self.velocity_noise is None else self.velocity_noise[:n],
            "position_noise": None if self.position_noise is None else self.position_noise[:n],
        }

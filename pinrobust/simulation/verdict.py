"""The Theorem 2.1 verdict of a run: :func:`theorem_verdict`, the one rule, and :data:`VERDICTS`, its words.

A run's checks (guarantee, sampling, stop, stiffness check, assumption monitor,
bound) become one word; :attr:`SimulationResult.verdict
<pinrobust.simulation.SimulationResult.verdict>` and every report use this rule.
"""

from __future__ import annotations

__all__ = ["theorem_verdict", "VERDICTS"]

#: Every word :func:`theorem_verdict` can return, with what it means.
VERDICTS = {
    "held": "the run reached its end, the monitor confirmed its declared bounds, and it stayed within (2.24) having "
            "resolved the law (gain × h safe; continuous mode), or within the sampled law's certificate (I21), "
            "which covers it (period, layer, reference, span, start, noise)",
    "violated": "a resolved continuous-mode run whose declared bounds the monitor confirmed, and whose "
                "|e(t)| exceeded (2.24) (reported even when the run stopped later: the violation is real)",
    "stopped": "the run stopped before its end (divergence, a singular D1E0, a non-finite reference...): "
               "no claim that the bound held",
    "unchecked": "the stiffness check (gain_every=0) or the assumption monitor (monitor_every=0) was off, "
                 "so nothing says the run tested the theorem",
    "unresolved": "the step did not resolve the boundary layer (gain × h > SAFE_GAIN_STEP): the error is a "
                  "numerical artefact, not a test of the theorem (docs/guarantee.md, stiffness)",
    "n/a": "no guarantee: the controller has none (the sampled law without a certificate that covers the run: one "
           "that does not apply (a condition fails), or one for another reference, period, layer or span, whose box "
           "does not admit the start, whose torque bound exceeds the run's torque limit, or whose noise bounds the "
           "run's velocity or position noise exceeds; simulate logs which), or the monitor found the declared bounds "
           "false for this plant",
    "sampled": "zero-order hold: the continuous theorem does not cover the sampled loop (docs/sampled-data.md)",
}


def theorem_verdict(
    *,
    guaranteed: bool,
    sampled: bool,
    stopped: bool,
    gain_evaluated: bool,
    resolved: bool,
    monitored: bool,
    assumptions_held: bool,
    bound_held: bool,
    certified: bool = False,
) -> str:
    """The one rule that turns a run's checks into its Theorem 2.1 verdict (see :data:`VERDICTS`).

    ``held`` needs every check evaluated, not assumed: the run reached its end, the
    stiffness check ran and passed, the monitor ran and confirmed the declared bounds,
    and ``|e(t)| ≤ (2.24)`` at every recorded step. A violation on a resolved,
    confirmed run is reported as ``violated`` even if the run stopped afterwards.

    ``certified``: the guarantee is the sampled law's discrete-time certificate for this ZOH loop, so
    sampling does not void it and there is no boundary layer to resolve.
    """
    if not guaranteed:
        return "n/a"
    if certified:  # the certificate is for this ZOH loop, and its law has no boundary layer to resolve
        gain_evaluated = resolved = True
    elif sampled:
        return "sampled"
    if gain_evaluated and resolved and monitored and assumptions_held and not bound_held:
        return "violated"
    if stopped:
        return "stopped"
    if not gain_evaluated:
        return "unchecked"
    if not resolved:
        return "unresolved"
    if not monitored:
        return "unchecked"
    if not assumptions_held:
        return "n/a"
    return "held" if bound_held else "violated"

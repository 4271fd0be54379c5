"""The benchmark report: :func:`benchmarks_markdown` turns :func:`~pinrobust.studies.benchmarks.measure_all`'s
results into markdown tables; :func:`run_benchmarks` (``pinrobust bench``) measures and writes
results.json and results.md.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable, Optional

from .benchmarks import measure_all

__all__ = ["benchmarks_markdown", "run_benchmarks"]


def _md_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _f(x, spec=".2f") -> str:
    return "—" if x is None else format(x, spec)


def benchmarks_markdown(results: dict) -> str:
    """The results of :func:`~pinrobust.studies.benchmarks.measure_all` as markdown (results.md)."""
    md = [f"Machine: {results['machine']['cpu']} ({results['machine']['cores']} cores), Python "
          f"{results['machine']['python']}, Pinocchio {results['machine']['pinocchio']}"
          + (" — quick run" if results["quick"] else "")]
    for s in results["steps"]:
        md.append(f"\n**{s['robot']}** ({s['nv']} joints) — µs per step, median of interleaved rounds; "
                  f"ratio to crba + nonLinearEffects measured in the same rounds")
        md.append(_md_table(["method", "µs", "ratio"],
                            [[r["method"], _f(r["us_median"]), _f(r.get("ratio")) if r.get("ratio") is not None
                              else r.get("note", "—")] for r in s["rows"]]))
        if s["notes"].get("mujoco"):
            md.append(f"\npeer: {s['notes']['mujoco']}")
    fs = results["frame_step"]
    md.append(f"\n**Frame-position law**, {fs['robot']}: µs per step, and ratio to the budget "
              f"2.5 × reference + one `computeFrameJacobian` = {fs['budget_us']:.2f} µs")
    md.append(_md_table(["method", "µs", "ratio to budget"],
                        [[k, _f(v), _f(fs["ratio_to_budget"].get(k)) if k in fs["ratio_to_budget"] else "—"]
                         for k, v in fs["us"].items()]))
    md.append("\n**Latency per step** (GC disabled; µs)")
    md.append(_md_table(["robot", "Φ", "p50", "p99", "p99.9", "max", "p99/p50", "ref p50"],
                        [[lat["robot"], lat["phi"], _f(lat["step_us"]["p50"]), _f(lat["step_us"]["p99"]),
                          _f(lat["step_us"]["p99.9"]), _f(lat["step_us"]["max"]), _f(lat["p99_over_p50"]),
                          _f(lat["reference_us"]["p50"])] for lat in results["latency"]]))
    for mres in results["memory"]:
        md.append(f"\n**Heap** over {mres['steps']:,} steps ({mres['robot']}, Φ = {mres['phi']}, tracemalloc): "
                  f"traced {mres['traced_current_before_B']} B before, {mres['traced_current_after_B']} B after, "
                  f"peak {mres['traced_peak_B']} B, snapshot growth {mres['snapshot_growth_B']} B")
    md.append("\n**Closed-loop simulation** (RK4, dt = 0.1 ms): µs per integrator step vs "
              "4 × ABA + the controller calls it makes")
    md.append(_md_table(["robot", "law", "mode", "µs/step", "4 ABA + ctrl", "ratio", "real-time ×"],
                        [[r["robot"], r["law"], r["mode"], _f(r["us_per_step"]), _f(r["us_4aba_plus_controller"]),
                          _f(r["ratio"]), _f(r["real_time_factor"])] for r in results["simulation"]]))
    return "\n".join(md) + "\n"


def run_benchmarks(
    out_dir: Path | str,
    robots: Optional[dict] = None,
    quick: bool = False,
    memory_steps: int = 1_000_000,
    log: Callable[[str], None] = print,
) -> dict:
    """Run every benchmark, write ``results.json`` and ``results.md`` into ``out_dir``.

    Args:
        out_dir: Results folder (created; required, so that nothing writes into a checkout's
            ``bench/results`` unless asked).
        robots: ``{name: load_robot kwargs}`` (default :data:`~pinrobust.studies.benchmarks.ROBOTS`).
        quick: Fewer rounds and calls (a smoke run, numbers noisier).
        memory_steps: Steps of the tracemalloc run.
        log: Progress messages.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    results = measure_all(robots, quick=quick, memory_steps=memory_steps, log=log)
    text = benchmarks_markdown(results)
    (out / "results.json").write_text(json.dumps(results, indent=2))
    (out / "results.md").write_text(text)
    log(text)
    return results

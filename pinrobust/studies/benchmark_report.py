"""The benchmark report: :func:`benchmarks_markdown` turns :func:`~pinrobust.studies.benchmarks.measure_all`'s
results into markdown tables; :func:`run_benchmarks` (``pinrobust bench``) measures and writes
results.json and results.md. :func:`scale_markdown` and :func:`run_scale` do the same for
:func:`~pinrobust.studies.benchmarks.bench_scale` (``bench/scale.py``: scale.json, scale.md).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable, Optional

from .benchmarks import bench_scale, measure_all
from .output import strict_row, write_atomic

__all__ = ["benchmarks_markdown", "run_benchmarks", "scale_markdown", "run_scale"]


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


#: Short column headers of the scale table (the notes under it say what each column times).
_SCALE_HEADERS = {"identity": "Φ = I", "proven_psi": "Cholesky + proven ψ̄_N(q, q̇)",
                  "sampled": "sampled law, 1 kHz", "mujoco": "MuJoCo computed torque (peer)"}


def _scale_header(key: str, default_norm: str) -> str:
    if key == "cholesky":
        return f"Φ = Cholesky (default: {default_norm} ‖Φ⁻¹‖)"
    if key.startswith("cholesky_"):
        return f"Φ = Cholesky, {key[len('cholesky_'):]} ‖Φ⁻¹‖"
    return _SCALE_HEADERS.get(key, key)


def scale_markdown(results: dict) -> str:
    """The results of :func:`~pinrobust.studies.benchmarks.bench_scale` as markdown (scale.md).

    Two tables, a row per robot: the ratio of each step to ``crba + nonLinearEffects`` measured in the
    same rounds, and each step's ``p99/p50`` of per-call times; then the notes (the MuJoCo peer's
    check, or why it is missing).
    """
    m = results["machine"]
    robots = results["robots"]
    keys = list(results["columns"])
    norm = results.get("cholesky_norm") or next((r["notes"].get("cholesky_norm") for r in robots), "?")
    headers = [_scale_header(k, norm) for k in keys]
    md = [f"Machine: {m['cpu']} ({m['cores']} cores), Python {m['python']}, Pinocchio {m['pinocchio']}; "
          f"{results['rounds']} interleaved rounds of {results['calls_per_round']} calls per method, GC disabled"]

    def name(r):
        return f"{r['robot']}" + (" (branched)" if r["branched"] else "")

    def cell(r, key, field, spec=".2f"):
        c = r["columns"].get(key)
        return "—" if c is None or c.get(field) is None else format(c[field], spec)

    md.append("\n**Step cost at scale**: ratio to `pin.crba` + `pin.nonLinearEffects` on the same robot and "
              "states, measured in the same rounds (median over rounds of the mean call time); "
              "reference p50 in µs")
    md.append(_md_table(["joints", "robot", "reference µs"] + headers,
                        [[str(r["nv"]), name(r), _f(r["us_reference_p50"])] + [cell(r, k, "ratio") for k in keys]
                         for r in robots]))
    md.append("\n**Latency spread at scale**: p99/p50 of per-call times (one clock pair per call)")
    md.append(_md_table(["joints", "robot", "reference"] + headers,
                        [[str(r["nv"]), name(r), cell(r, "reference", "p99_over_p50")]
                         + [cell(r, k, "p99_over_p50") for k in keys] for r in robots]))
    md.append("\nWhat each column times:\n")
    for k in keys:
        md.append(f"- {_scale_header(k, norm)}: {results['columns'][k]}")
    md.append("")
    for r in robots:
        note = r["notes"].get("mujoco")
        if note:
            md.append(f"- peer on {r['robot']}: {note}")
    return "\n".join(md) + "\n"


def run_scale(
    out_dir: Path | str,
    robots: Optional[list] = None,
    rounds: int = 31,
    calls: int = 1000,
    log: Callable[[str], None] = print,
) -> dict:
    """Run :func:`~pinrobust.studies.benchmarks.bench_scale`, write ``scale.json`` and ``scale.md`` into ``out_dir``.

    Args:
        out_dir: Results folder (created).
        robots: Robots to time (default :func:`~pinrobust.studies.benchmarks.scale_robots`).
        rounds: Interleaved rounds per robot.
        calls: Calls of each method per round.
        log: Progress messages.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    results = bench_scale(robots, rounds=rounds, calls=calls, log=log)
    for r in results["robots"]:
        r["columns"] = {k: strict_row(c) for k, c in r["columns"].items()}
    text = scale_markdown(results)
    write_atomic(out / "scale.json", json.dumps(results, indent=2, allow_nan=False))
    write_atomic(out / "scale.md", text)
    log(text)
    return results

"""The search's generations: early termination (compacting the walkers still going) and the share of
a generation's wall time spent in its tail."""

from __future__ import annotations

import math
import time
from typing import Any

from rollouts_timing import median_time

EARLY_SPREAD = 0.1  # std of the normalized random walkers around the literature set
SEED = 0
TAIL_LIVE = 0.1  # "the tail": the part of a generation when fewer than this share is still going


def bench_early(s: Any, center: Any, population: int, repeats: int) -> dict[str, Any]:
    """GA generation time with and without compaction of the survivors (random walkers).

    Every run is a new population, as in a GA, so a cost that depends on how many walkers are
    still going after each chunk (a recompilation, say) shows in the timed runs too.
    """
    import numpy as np

    from walkopt.config import Config
    from walkopt.model import params
    from walkopt.walking.batch import BatchRunner

    rng = np.random.default_rng(SEED)

    def population_() -> np.ndarray:
        z = rng.standard_normal((population, params.DIM))
        return np.asarray(params.to_physical(np.clip(center + EARLY_SPREAD * z, 0.0, 1.0)), "f4")

    pops = [population_() for _ in range(repeats + 1)]
    chunk_s = float(Config().simulation.chunk_s)
    runner = BatchRunner(s, max(1, round(chunk_s / s.cfg.dt)))
    out: dict[str, Any] = {"population": population, "chunk_s": chunk_s}
    for name, compact in (("compact", True), ("no_compact", False)):
        start = time.perf_counter()
        _, m = runner.run(pops[0], compact=compact)  # compiles every batch size it meets
        out[f"{name}_first_s"] = time.perf_counter() - start
        timed = iter(pops[1:])
        out[f"{name}_s"] = median_time(
            lambda c=compact, it=timed: runner.run(next(it), c)[0], repeats
        )
    out["speedup"] = out["no_compact_s"] / out["compact_s"]
    out["fell_fraction"] = float(np.mean(m["fell"]))
    out["walked_fraction"] = float(np.mean(m["walked"]))
    fall = m["fall_time_s"][m["fell"]]
    out["median_fall_time_s"] = float(np.median(fall)) if fall.size else None
    # the runner advances whole chunks, so its horizon is the time limit rounded up to a chunk
    horizon = math.ceil(s.cfg.n_steps / runner.chunk_steps) * runner.chunk_steps * s.cfg.dt
    out["horizon_s"] = horizon
    out["mean_sim_time_s"] = float(np.mean(m["sim_time_s"]))
    out["simulated_fraction"] = out["mean_sim_time_s"] / horizon
    return out


def bench_tail(config: str) -> list[dict[str, Any]]:
    """Per GA stage of a staged config: one generation's wall time, and the share of it spent while
    fewer than TAIL_LIVE of its rollouts are still going.

    The population is the stage's, drawn around the first stage's start with the stage's
    init_std (a later stage really starts around the previous one's best); all its rollouts
    (candidates x start speeds) run in one compacting batch, as in the search. A first generation
    compiles the batch shapes; the second is timed, chunk by chunk.
    """
    import numpy as np

    from walkopt.config import load_config
    from walkopt.model import params
    from walkopt.walking import batch, settings

    stages = load_config(config).stage_configs()
    x0 = np.asarray(params.to_normalized(settings.start_point(stages[0][1])))
    rng = np.random.default_rng(SEED)
    out = []
    for name, cfg in stages:
        runner = batch.batch_runner(cfg)
        factors = np.asarray(cfg.simulation.start_speed_factors, np.float32)

        def population(cfg: Any = cfg) -> np.ndarray:
            z = rng.standard_normal((cfg.ga.population, params.DIM))
            return np.asarray(params.to_physical(np.clip(x0 + cfg.ga.init_std * z, 0, 1)), "f4")

        batch.worst_case(runner, population(), factors)
        marks: list[tuple[float, int, int]] = []

        def mark(live: int, size: int, marks: list = marks) -> None:
            marks.append((time.perf_counter(), live, size))

        start = time.perf_counter()
        m = batch.worst_case(runner, population(), factors, mark)
        end = time.perf_counter()
        ends = [t for t, _, _ in marks[1:]] + [end]
        tail = sum(e - t for (t, live, size), e in zip(marks, ends) if live < TAIL_LIVE * size)
        out.append(
            {
                "stage": name,
                "candidates": cfg.ga.population,
                "rollouts": cfg.ga.population * len(factors),
                "generation_s": end - start,
                "tail_s": tail,
                "tail_share": tail / (end - start),
                "chunks": len(marks),
                "walked_fraction": float(np.mean(m["walked"])),
            }
        )
    return out

"""Full rollouts of the default parameter set and of the shipped walkers (examples/*_run, found by
the search), each under its own run's simulation config: per leg and cycle, from the leg's second
toe off on, the events come in the paper's order TO -> 48 deg -> max extension -> HS -> FF -> max
stance flexion (Fig. 3), and so the knee FSM visits 2, 3, 4, 1 and the ankle FSM 3, 1, 2."""

import dataclasses
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from sequences import visits

from walkopt import config
from walkopt.model import control, params, sim
from walkopt.walking import settings

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
ORDER = ["TO", "K48", "MAXEXT", "HS", "FF", "MAXFLEX"]


RUNS = sorted(p.parent.name for p in EXAMPLES.glob("*_run/best_params.json"))


@pytest.mark.parametrize("run", ["defaults", *RUNS])
def test_event_sequence_per_cycle_follows_the_paper(run: str):
    if run == "defaults":
        cfg, walker = sim.SimConfig(), params.defaults()
    else:
        cfg = settings.sim_config(config.load_config(EXAMPLES / run / "config.yaml"))
        walker = params.load_json(EXAMPLES / run / "best_params.json")
    s = sim.build(dataclasses.replace(cfg, time_limit=8.0))
    p = jnp.asarray(walker, jnp.float32)
    st, out = jax.jit(lambda p: sim.record(s, params.Params.from_vector(p), every=1))(p)
    events, fsm = np.asarray(out.events), np.asarray(out.fsm)
    for leg in (0, 1):
        # from the second toe off of the leg on (its first swing starts from the human start
        # posture, not from the model's own stance), whole cycles in the paper's order
        second_to = int(np.flatnonzero(events[:, leg, 0])[1])
        t, e = np.nonzero(events[second_to:, leg, :])
        seq = [control.EVENTS[j] for j in e[np.argsort(t, kind="stable")]]
        cycles = len(seq) // len(ORDER)
        assert cycles >= 3, (leg, seq)
        assert seq[: cycles * len(ORDER)] == ORDER * cycles, (leg, seq)
        after = fsm[second_to + 1 :, leg]  # fsm is sampled before the step
        knee, ankle = visits(after[:, 1]), visits(after[:, 0])
        assert knee[: 4 * cycles] == [2, 3, 4, 1] * cycles, (leg, knee)
        assert ankle[: 3 * cycles] == [3, 1, 2] * cycles, (leg, ankle)
    assert int(st.metrics.steps) >= 8

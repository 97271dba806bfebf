"""The final pick: candidates re-run alone, cheapest search cost first, until one walks."""

import jax.numpy as jnp
import numpy as np
import pytest

from walkopt.opt import pick


def _evaluate_with(walks: dict[float, bool], calls: list[float]):
    """An evaluate over 1-D points whose first coordinate names the candidate; cost alone = 2 x."""

    def evaluate(x):
        key = round(float(np.asarray(x)[0, 0]), 6)
        calls.append(key)
        return {"cost": jnp.asarray([2.0 * key]), "walked": jnp.asarray([walks[key]])}

    return evaluate


def _candidates(*xs: float) -> list[pick.Candidate]:
    return [pick.Candidate(f"c{x}", np.array([x], np.float32), x) for x in xs]


def test_the_cheapest_candidate_that_walks_alone_wins_and_the_rest_are_not_run():
    calls: list[float] = []
    evaluate = _evaluate_with({0.1: False, 0.2: True, 0.3: True}, calls)
    chosen = pick.pick(evaluate, _candidates(0.3, 0.1, 0.2), limit=8)
    assert chosen.candidate.label == "c0.2" and chosen.walked
    assert chosen.cost == pytest.approx(0.4)  # the cost re-run alone, not the search's
    assert calls == [0.1, 0.2]
    assert [t["label"] for t in chosen.tried] == ["c0.1", "c0.2"]
    assert chosen.tried[0]["search_cost"] == 0.1 and chosen.tried[0]["cost"] == pytest.approx(0.2)
    assert chosen.tried[0]["walked"] is False and chosen.tried[1]["walked"] is True


def test_when_none_walks_the_cheapest_is_kept_and_the_limit_holds():
    calls: list[float] = []
    evaluate = _evaluate_with({0.1: False, 0.2: False, 0.3: True}, calls)
    # 0.1 twice (the GA's best is also in its population): run once; the limit stops before 0.3
    chosen = pick.pick(evaluate, _candidates(0.2, 0.1, 0.3, 0.1), limit=2)
    assert chosen.candidate.label == "c0.1" and not chosen.walked
    assert calls == [0.1, 0.2]


def test_a_walker_that_fails_the_check_gives_way_to_one_that_passes():
    calls: list[float] = []
    evaluate = _evaluate_with({0.1: True, 0.2: False, 0.3: True}, calls)
    checked: list[float] = []

    def check(x):  # 0.1 walks but changes its gait at half the time step; 0.3 converges
        checked.append(round(float(x[0]), 6))
        return {"converged": round(float(x[0]), 6) == 0.3, "change": {}}

    chosen = pick.pick(evaluate, _candidates(0.1, 0.2, 0.3), limit=8, check=check)
    assert chosen.candidate.label == "c0.3" and chosen.walked and chosen.check["converged"]
    assert checked == [0.1, 0.3]  # only walkers are checked
    assert [t.get("converged") for t in chosen.tried] == [False, None, True]


def test_when_no_walker_passes_the_check_the_first_walker_is_kept():
    evaluate = _evaluate_with({0.1: False, 0.2: True, 0.3: True}, [])
    chosen = pick.pick(
        evaluate, _candidates(0.1, 0.2, 0.3), limit=8, check=lambda x: {"converged": False}
    )
    assert chosen.candidate.label == "c0.2" and chosen.walked
    assert chosen.check == {"converged": False}
    assert len(chosen.tried) == 3

"""The energy ledger: every rollout's books close, and no unit delivers energy it did not have.

The body's kinetic + potential energy must change by the work of all sources to <= 1 % of the
positive CE work (or 1 J); per muscle-tendon unit, the net work delivered to the joints must not
exceed its fibre's work minus the change of its tendon's (and, for the soleus, the AKP clutch's)
elastic energy, and passive structure (joint stops, ground) must not deliver net energy, to the
same tolerance (the step's work is booked at the midpoint velocity, so a unit's books and its
energy differ by O(dt) terms of either sign; what they catch is energy made by the integration,
as the tendon chatter of an explicit fibre step made hundreds of joules).
"""

import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from walkopt.model import ledger, params, sim

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _random_sets(n: int, seed: int = 0, hip: str = "paper") -> np.ndarray:
    """n parameter sets uniform in the box of hip controller `hip`; a quarter with every tendon at
    its upper bound."""
    sp = params.space(hip)
    x = np.random.default_rng(seed).uniform(0.0, 1.0, (n, sp.dim))
    for name in ("k_hfl_se", "k_hex_se", "k_achilles"):
        x[: n // 4, sp.index[name]] = 1.0
    return np.asarray(sp.to_physical(x), np.float32)


def _books(
    p: np.ndarray, seconds: float, hip: str = "paper", on_hs: bool = False, **stops: float
) -> ledger.Ledger:
    """Final metrics of `p`'s rollouts over `seconds`; `stops`: the SimConfig's joint-stop settings."""
    cfg = sim.SimConfig(time_limit=seconds, hip_control=hip, hip_switch_on_hs=on_hs, **stops)
    s = sim.build(cfg)
    sp = params.space(hip)
    run = jax.jit(jax.vmap(lambda q: sim.rollout(s, sp.params(q)).metrics))
    return run(jnp.asarray(np.atleast_2d(p)))


def assert_books_close(m) -> None:
    """The closure conditions on a batch of final metrics."""
    books = m.ledger
    ce_pos = np.asarray(jnp.sum(books.work.ce_pos, -1))
    balance = np.abs(np.asarray(books.balance))
    assert np.all(balance <= np.maximum(1.0, 0.01 * ce_pos)), (balance, ce_pos)
    for unit, excess in ledger.unit_closure(books).items():
        excess = np.asarray(excess)
        assert np.all(excess <= np.maximum(1.0, 0.01 * ce_pos)), (unit, excess)
    w = books.work
    passive = np.asarray(w.stops + w.ground_normal + w.ground_friction + w.ground_stiction)
    assert np.all(passive <= np.maximum(1.0, 0.01 * ce_pos)), passive


def test_books_close_for_the_default_set():
    assert_books_close(_books(params.defaults(), 14.0))


def test_books_close_for_64_random_parameter_sets():
    m = _books(_random_sets(64), 6.0)
    assert np.asarray(m.steps).max() >= 1  # they move, so the books have something to close
    assert_books_close(m)


@pytest.mark.parametrize(
    "stops",
    [
        pytest.param({"knee_stop_deg": 0.0}, id="knee_stop_0deg"),
        pytest.param({"knee_stop_deg": 10.0}, id="knee_stop_10deg", marks=pytest.mark.slow),
        pytest.param(
            {"stop_stiffness_nm_per_deg": 0.3}, id="softest_stops", marks=pytest.mark.slow
        ),
    ],
)
def test_books_close_with_other_joint_stops(stops):
    """The knee stop at either end of its range, and every stop at its softest (GH2010's
    0.3 N*m/deg): the default set and 7 random sets over 3 s."""
    p = np.concatenate([params.defaults()[None], _random_sets(7, seed=2)])
    m = _books(np.asarray(p, np.float32), 3.0, **stops)
    assert_books_close(m)
    assert float(np.asarray(m.work_limits).max()) > 1.0  # the stops have work to book


def test_books_close_for_the_reflex_jobs_walker():
    """The reflex hip controller's verified walker (configs/reflex.yaml, seed 0), 10 cycles."""
    results = EXAMPLES.parent / "benchmarks" / "results"
    p = params.load_json(results / "reflex_job_seed0_best_params.json", params.space("reflex"))
    m = _books(np.asarray(p, np.float32), 14.0, "reflex", on_hs=True)  # the job's hip switch
    assert_books_close(m)
    assert int(np.asarray(m.cycles)[0]) == 10 and not bool(np.asarray(m.fallen)[0])


def test_books_close_under_the_reflex_hip_controller():
    """The literature set and 31 random sets of the reflex controller's box: its stimulation only
    drives the hip muscles, whose CE work the books already hold."""
    sp = params.space("reflex")
    p = np.concatenate([sp.literature()[None], _random_sets(31, seed=1, hip="reflex")])
    m = _books(np.asarray(p, np.float32), 6.0, "reflex", on_hs=True)
    assert_books_close(m)
    assert np.asarray(m.steps).max() >= 1
    assert float(np.asarray(jnp.sum(m.ledger.work.ce_pos, -1)).max()) > 50.0  # the muscles work
    assert_books_close(m)


@pytest.mark.parametrize("run", sorted(p.parent.name for p in EXAMPLES.glob("*/best_params.json")))
def test_books_close_for_every_shipped_walker(run):
    p = params.load_json(EXAMPLES / run / "best_params.json")
    m = _books(p, 20.0)
    assert_books_close(m)


def test_the_books_see_what_a_unit_does_by_hand():
    """A walker's CE positive work is the cost's W+, and the flows add up to their parts."""
    m = _books(params.defaults(), 2.0)
    w = m.ledger.work
    np.testing.assert_allclose(np.asarray(m.work_ce), np.asarray(jnp.sum(w.ce_pos, -1)), rtol=1e-5)
    total = w.skeleton()
    parts = (
        jnp.sum(w.mtu, -1) + jnp.sum(w.clutch, -1) + w.stops + w.ankle_pd
        + w.ground_normal + w.ground_friction + w.ground_stiction
    )  # fmt: skip
    np.testing.assert_allclose(np.asarray(total), np.asarray(parts), rtol=1e-6)


def test_examples_state_their_ledger():
    """Every shipped walker's summary carries its energy books."""
    for path in EXAMPLES.glob("*/summary.json"):
        doc = json.loads(path.read_text())
        assert "energy" in doc, path

"""The progress display: a GA stage shows the fraction of its population walking, a refinement
whether its one point walks, whatever the stage is named."""

from walkopt.opt import display


def test_a_population_shows_its_fraction_walking_and_a_point_yes_or_no():
    p = display.progress(disable=True)
    ga = display.add_stage(p, "robust (SAMR_GA)", 0, 10)
    refine = display.add_stage(p, "refine adam", 0, 5)
    row = {"stage": "robust", "best_cost": 0.0648579, "frac_walked": 0.25, "rollouts_per_s": 7.91}
    display.show_row(p, ga, 3, row, population=True)
    display.show_row(p, refine, 1, {**row, "frac_walked": 1.0}, population=False)
    fields = {t.id: (t.completed, t.fields) for t in p.tasks}
    assert fields[ga] == (3, {"best": "0.064858", "walking": "25%", "rate": "7.91"})
    assert fields[refine][1]["walking"] == "yes"

import numpy as np
import pytest

from tenseg_sim.errors import ScenarioError
from tenseg_sim.robot import geometry
from tenseg_sim.studies.random_scenario import random_scenario


@pytest.mark.parametrize("seed", range(10))
@pytest.mark.parametrize("n", [3, 10, 25])
def test_random_scenario_is_valid_and_clear(n, seed):
    sc = random_scenario(n, 5, seed)  # construction validates it
    r = sc.robot
    assert len(sc.obstacles) == 5
    assert np.linalg.norm(sc.goal) < r.reach
    clear = geometry.body_clearance(sc.start, r.a, r.b, sc.centers, sc.radii)
    assert np.all(clear > 0)


def test_random_scenario_is_deterministic_per_seed():
    assert random_scenario(10, 4, 7) == random_scenario(10, 4, 7)
    assert random_scenario(10, 4, 7) != random_scenario(10, 4, 8)


def test_negative_obstacle_count_is_rejected():
    with pytest.raises(ScenarioError, match="obstacles: must be >= 0"):
        random_scenario(5, -1, 0)


def test_a_layout_that_blocks_the_goal_is_drawn_again():
    """Seed 179 (5 segments, 10 obstacles) first draws a layout after which no clear pose reaches the goal."""
    sc = random_scenario(5, 10, 179)  # raised "goal.position: cannot be reached clear" before the redraw
    assert len(sc.obstacles) == 10

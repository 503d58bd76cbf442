"""Shared fixtures: headless rendering backend and common scenarios."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest  # noqa: E402

from tenseg_sim.config.scenario import Robot, Scenario  # noqa: E402


@pytest.fixture
def robot() -> Robot:
    return Robot(segments=10, a=0.03, b=0.05)


@pytest.fixture
def default_scenario() -> Scenario:
    return Scenario.load("default")

import pytest

from tenseg_sim.config.settings import PlannerTable
from tenseg_sim.control.controller import Controller, available
from tenseg_sim.errors import ScenarioError, UnknownNameError


def test_shipped_presets_load_and_name_their_parts():
    assert {"paper", "osqp", "daqp", "pinv"} <= set(available())
    for name in available():
        c = Controller.load(name)
        assert c.name == name and c.solver in ("paper", "osqp", "daqp", "pinv")
        assert c.planner.method in ("exact", "coarse-to-fine", "naive") and c.loop.rate > 0


def test_preset_from_file_and_bad_keys(tmp_path):
    f = tmp_path / "mine.toml"
    f.write_text('name = "mine"\nsolver = "daqp"\n[loop]\nrate = 50.0\n')
    assert Controller.load(f).loop.rate == 50.0
    f.write_text('solver = "daqp"\n[loop]\nrat = 50.0\n')
    with pytest.raises(ScenarioError, match=r"mine.toml: loop.rat: unknown key"):
        Controller.load(f)
    f.write_text('solver = "fast"\n')
    with pytest.raises(ScenarioError, match="solver: unknown 'fast'"):
        Controller.load(f)


def test_unknown_preset_lists_the_available_ones():
    with pytest.raises(UnknownNameError, match="available: daqp, global, osqp, paper, pinv"):
        Controller.load("pinvv")


def test_scenario_planner_table_overrides_only_what_it_sets():
    c = Controller.load("paper")
    merged = c.planner_for(PlannerTable.from_dict({"width": 0.5}))
    assert merged.width == 0.5 and merged.grid == c.planner.grid and merged.method == c.planner.method

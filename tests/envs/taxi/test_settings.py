"""Task settings: names, presets (maps, actions, observations) and their parts agreeing."""

from __future__ import annotations

import jax
import numpy as np
import pytest

from rmgeco.envs.taxi.maps import STATION_F, STATION_G, named_map, parse_map
from rmgeco.envs.taxi.settings import SMALL_4X4_FUEL, TaskSetting, get_setting, setting_names

PAPER_ACTIONS = ["south", "north", "east", "west", "pickup", "dropoff", "standby", "refuel"]


def test_names_and_unknown_setting():
    assert setting_names() == ["gn", "ap", "pd", "pdfc"]
    assert get_setting("gn").name == "gn"
    setting = get_setting("pd")
    assert get_setting(setting) is setting
    with pytest.raises(ValueError, match="unknown setting 'taxi'; allowed: gn, ap, pd, pdfc"):
        get_setting("taxi")


def test_gn_preset_is_the_papers():
    setting = get_setting("gn")
    assert dict(setting.env_options) == {
        "domain_map": "SMALL_4X4_RMGECO",
        "num_passengers": 1,
        "pickup_only": True,
        "max_steps": 100,
    }
    env, params = setting.make_env()
    assert env.action_names() == ["south", "north", "east", "west", "pickup"]
    assert env.observation_meanings() == [
        "taxi_row",
        "taxi_col",
        "taxi_is_dead",
        "passenger0_row",
        "passenger0_col",
        "passenger0_picked_up",
    ]  # the original's 6 values
    assert int(params.max_steps[0]) == 100


def test_ap_pd_pdfc_presets():
    env, _ = get_setting("ap").make_env()
    assert env.config.num_passengers == 3 and env.config.pickup_only
    env, params = get_setting("pd").make_env()
    assert "dropoff" in env.action_names() and bool(params.no_intermediate_dropoff)
    assert int(params.max_steps[0]) == 150
    env, params = get_setting("pdfc").make_env()
    assert env.action_names() == PAPER_ACTIONS
    assert int(params.max_fuel[0]) == 10
    with pytest.raises(TypeError):
        get_setting("pdfc").env_options["max_fuel"] = 3  # type: ignore[index]


def test_fuel_map_is_the_paper_map_with_two_stations():
    fuel, paper = parse_map(list(SMALL_4X4_FUEL)), parse_map(named_map("SMALL_4X4_RMGECO"))
    assert np.array_equal(fuel.wall_east, paper.wall_east)
    assert np.argwhere(fuel.station_type == STATION_F).tolist() == [[1, 1]]
    assert np.argwhere(fuel.station_type == STATION_G).tolist() == [[0, 3]]


@pytest.mark.parametrize("name", ["gn", "ap", "pd", "pdfc"])
def test_setting_parts_agree(name):
    setting: TaskSetting = get_setting(name)
    env, params = setting.make_env()
    machine = setting.machine(params, 2)
    assert machine.propositions == setting.propositions(env.config, 2)
    _, state = env.reset(jax.random.key(0), params)
    label = setting.labels(env.config, 2)(state, params)
    assert label.shape == (len(machine.propositions),)
    assert int(np.asarray(label[:4]).sum()) == 1  # exactly one sector holds the taxi

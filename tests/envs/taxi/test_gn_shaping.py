"""Shaped rewards of the Grid Navigation machine, computed by hand."""

from __future__ import annotations

import numpy as np
import pytest

from rmgeco.envs.taxi.settings import get_setting
from rmgeco.rm.shaping import potentials, shaped_edges


def _machine(sector_size):
    setting = get_setting("gn")
    _, params = setting.make_env(passenger_start_cells=[(0, 0)])
    return setting.machine(params, sector_size)


def test_whole_map_gn_machine_shaping_by_hand():
    machine = _machine(None)
    names = [machine.name(u) for u in range(machine.num_states)]
    phi = dict(zip(names, potentials(machine, gamma=0.9), strict=True))
    # One step to on_passenger, one more to the terminal (reward 1): V = 0.9, 1, 0.
    assert phi == pytest.approx({"S0": 0.9, "on_passenger": 1.0, "picked_up": 0.0})
    shaped = {
        (machine.name(e.source), machine.name(e.target)): value
        for e, value in zip(machine.edges, shaped_edges(machine, gamma=0.9), strict=True)
    }
    assert shaped == pytest.approx(
        {
            ("S0", "S0"): 0.9 * 0.9 - 0.9,  # waiting costs (1 - gamma) * phi
            ("S0", "on_passenger"): 0.0,  # optimal: 0 + 0.9 * 1 - 0.9
            ("on_passenger", "on_passenger"): 0.9 - 1.0,
            ("on_passenger", "S0"): 0.9 * 0.9 - 1.0,  # driving away from the passenger
            ("on_passenger", "picked_up"): 0.0,  # 1 + 0.9 * 0 - 1
        }
    )


def test_potentials_fall_with_sector_distance_to_the_passenger():
    machine = _machine(2)
    phi = {machine.name(u): v for u, v in enumerate(potentials(machine, gamma=0.9))}
    # Passenger in S0: S0 is one RM step from on_passenger, S1 and S2 two, S3 three.
    np.testing.assert_allclose(
        [phi["S0"], phi["S1"], phi["S2"], phi["S3"]], [0.9, 0.81, 0.81, 0.729]
    )

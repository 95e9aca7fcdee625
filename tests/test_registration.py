"""An environment and an algorithm registered at run time are seen wherever a shipped one is:
``--help``, ``rmgeco train``, ``rmgeco transfer`` and ``rmgeco rm show``, with the task's own
defaults (context space, resolution) and options (``--task-option``)."""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from flax import struct

import rmgeco.algorithms as algorithms_module
from rmgeco.algorithms import dqn
from rmgeco.algorithms.protocol import AlgorithmSpec
from rmgeco.cli import main
from rmgeco.core import Context, Domain, ReturnBounds, make_set, registry
from rmgeco.core.domain import TaskDefaults
from rmgeco.core.sampling import Candidates, check_request, draw_distinct
from rmgeco.rm.text_format import read_text

ORDERS = {
    "a_then_b": "0\n[2]\n(0,0,'!a',ConstantRewardFunction(0))\n(0,1,'a',ConstantRewardFunction(0))\n"
    "(1,1,'!b',ConstantRewardFunction(0))\n(1,2,'b',ConstantRewardFunction(1))\n",
    "b_then_a": "0\n[2]\n(0,0,'!b',ConstantRewardFunction(0))\n(0,1,'b',ConstantRewardFunction(0))\n"
    "(1,1,'!a',ConstantRewardFunction(0))\n(1,2,'a',ConstantRewardFunction(1))\n",
}


class LineParams(struct.PyTreeNode):
    max_steps: jax.Array


@dataclass(frozen=True)
class Line:
    """Cells 0..4, start in the middle; action 0 left, 1 right; the observation is the cell."""

    num_actions: int = 2
    observation_sizes: tuple[int, ...] = (5,)

    def reset(self, key, params):
        return jnp.full(1, 2, jnp.int32), (jnp.int32(2), jnp.int32(0))

    def step(self, key, state, action, params):
        cell, time = jnp.clip(state[0] + 2 * action - 1, 0, 4), state[1] + 1
        return (
            cell[None],
            (cell, time),
            jnp.float32(0),
            jnp.bool_(False),
            time >= params.max_steps,
            {},
        )

    def max_steps(self, params):
        return params.max_steps


@dataclass(frozen=True)
class Ends:
    """Visit the two ends in the context's order (``a`` left, ``b`` right)."""

    max_steps: int = 12
    name: str = "ends"
    env: Line = Line()
    propositions: tuple[str, ...] = ("a", "b")
    reward_source: str = "rm"

    def labels(self, state, params):
        return jnp.stack([state[0] == 0, state[0] == 4])

    def context(self, description):
        order = description.get("order", "a_then_b")
        if order not in ORDERS:
            raise ValueError(f"order: {order!r}; allowed: {', '.join(ORDERS)}")
        machine = read_text(ORDERS[order], source=order)
        return Context(LineParams(jnp.int32(self.max_steps)), machine, {"order": order})

    def success(self, info, rm_reward, rm_done):
        return rm_done & (rm_reward > 0)

    def return_bounds(self, context):
        return ReturnBounds(worst=0.0, optimal=1.0)


def ends_task(options, resolution) -> Ends:
    if resolution != 1:
        raise ValueError(f"resolution: {resolution!r}; allowed: 1")
    unknown = sorted(set(options) - {"max_steps"})
    if unknown:
        raise ValueError(f"ends: unknown option(s) {unknown}; allowed: max_steps")
    return Ends(**options)


@dataclass(frozen=True)
class Orders:
    """A context is which end comes first."""

    name: str = "orders"
    summary: str = "which end of the line comes first"

    def supports(self, setting: str) -> bool:
        return setting == "ends"

    def sample(self, setting, num_source, num_target=1, seed=0, resolution=1, **options):
        check_request(num_source, num_target, seed)
        ends_task(options, resolution)  # names a bad option before drawing
        orders = sorted(ORDERS)
        candidates = Candidates(lambda rng: {"order": orders[int(rng.integers(2))]},
                                lambda d: True, len(orders), "orders")  # fmt: skip
        found = draw_distinct(np.random.default_rng(seed), candidates,
                              num_source + num_target, 100, self.name)  # fmt: skip
        return make_set(self.name, setting, resolution, seed, dict(options), dict(options),
                        found[num_target:], found[:num_target])  # fmt: skip


@dataclass(frozen=True)
class SmallDQNConfig(dqn.DQNConfig):
    """DQN under another name, with a small buffer and network: a user's own algorithm."""

    name: ClassVar[str] = "small-dqn"
    buffer_size: int = 500
    batch_size: int = 8
    obs_hidden: tuple[int, ...] = (8,)
    q_hidden: tuple[int, ...] = (8,)
    epsilon_decay_steps: int = 200


SMALL_DQN = AlgorithmSpec(
    name="small-dqn", summary="a user's DQN", config=SmallDQNConfig, build=dqn.build,
    supports=dqn.ALGORITHM.supports,
)  # fmt: skip


@pytest.fixture
def registered(monkeypatch):
    monkeypatch.setattr(registry, "_REGISTERED", {})
    monkeypatch.setattr(algorithms_module, "_REGISTERED", {})
    registry.register(Domain("line", "a five-cell line", {"ends": ends_task}, {"orders": Orders()},
                             {"ends": TaskDefaults("orders", ("1",))}))  # fmt: skip
    algorithms_module.register_algorithm(SMALL_DQN)


STEPS = ["--num-seeds", "2", "--total-steps", "200", "--eval-interval", "100",
         "--eval-episodes", "1", "--algo", "small-dqn", "--algo.learning-rate", "0.001"]  # fmt: skip


@pytest.mark.parametrize("command", [["train"], ["transfer"], ["reproduce", "smoke"],
                                     ["rm", "show"], ["contexts", "sample"]])  # fmt: skip
def test_help_lists_what_is_registered(registered, command, capsys) -> None:
    with pytest.raises(SystemExit) as stop:
        main([*command, "--help"])
    assert stop.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "line (a five-cell line): tasks ends; context spaces orders" in text
    assert "taxi (" in text and "office (" in text
    if command[0] in ("train", "transfer", "reproduce"):
        assert (
            "small-dqn: a user's DQN" in text
            and "dqn, dqn-paper, dqn-office, dqn-grid, dqn-water:" in text
        )


def test_algo_name_help_lists_its_own_fields(registered, capsys) -> None:
    with pytest.raises(SystemExit):
        main(["train", "--algo", "small-dqn", "--help"])
    text = capsys.readouterr().out
    assert "--algo.buffer-size" in text and "(default: 500)" in text


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open() as file:
        return list(csv.DictReader(file))


@pytest.mark.slow
def test_train_and_transfer_run_the_registered_task_with_its_defaults(registered, tmp_path):
    out = tmp_path / "train"
    assert main(["train", "--setting", "ends", "--num-source", "1", "--task-option",
                 "max_steps=8", *STEPS, "--out", str(out)]) == 0  # fmt: skip
    run = json.loads((out / "run.json").read_text())
    assert run["config"]["algo"]["name"] == "small-dqn"
    assert run["config"]["algo"]["learning_rate"] == 0.001
    contexts = json.loads((out / "contexts.json").read_text())
    assert (contexts["space"], contexts["resolution"]) == ("orders", 1)  # the task's defaults
    assert contexts["env_options"] == {"max_steps": 8}
    rows = _rows(out / "eval.csv")
    assert {r["set"] for r in rows} == {"source", "target"}
    assert max(float(r["length"]) for r in rows) <= 8  # the option reached the task
    study = tmp_path / "study"
    assert main(["transfer", "--setting", "ends", "--variants", "AS", "--source-sizes", "1",
                 "--target-steps", "200", *STEPS, "--out", str(study)]) == 0  # fmt: skip
    evals = _rows(study / "evals.csv")
    assert {r["phase"] for r in evals} == {"source", "transfer", "scratch"}
    assert {r["sector_size"] for r in evals} == {"1x1"} and {r["variant"] for r in evals} == {
        "AS"}  # fmt: skip
    summary = (study / "summary.md").read_text()
    assert "| 1x1 | AS | 1 |" in summary


def test_rm_show_prints_the_registered_task_s_machine(registered, capsys) -> None:
    assert main(["rm", "show", "--setting", "ends"]) == 0
    assert capsys.readouterr().out.startswith("3 states, 4 edges; initial u0; terminal u2")
    assert main(["rm", "show", "--env", "line", "--context-space", "orders", "--index", "1"]) == 0
    assert "3 states" in capsys.readouterr().out


def test_the_registered_task_s_refusals_name_what_is_allowed(registered, capsys) -> None:
    assert main(["train", "--setting", "ends", "--context-space", "obstacles", *STEPS]) == 2
    assert ("unknown context space 'obstacles' for task 'ends'; allowed: orders"
            in capsys.readouterr().err)  # fmt: skip
    assert main(["train", "--setting", "ends", "--task-option", "colour=red", *STEPS]) == 2
    assert "ends: unknown option(s) ['colour']; allowed: max_steps" in capsys.readouterr().err
    assert main(["train", "--setting", "ends", "--resolution", "2", *STEPS]) == 2
    assert "resolution: 2; allowed: 1" in capsys.readouterr().err
    assert main(["train", "--setting", "ends", "--task-option", "max_steps", *STEPS]) == 2
    assert "--task-option 'max_steps': give KEY=VALUE" in capsys.readouterr().err


def test_a_registered_algorithm_is_checked_by_what_it_supports(registered) -> None:
    from rmgeco.algorithms import get_algorithm, register_algorithm
    from rmgeco.training.train_config import TrainConfig

    table = AlgorithmSpec(name="small-table", summary="a table", config=SmallTableConfig,
                          build=dqn.build, supports=get_algorithm("qlearning").supports)  # fmt: skip
    register_algorithm(table)
    with pytest.raises(
        ValueError,
        match="GECO needs a network that reads the embedding: "
        "small-table \\(a table\\) has none; algorithms with GECO: dqn, pqn, small-dqn",
    ):
        TrainConfig(algo=SmallTableConfig(), geco=True)
    with pytest.raises(ValueError, match=r"AS needs an input it could add to .*: small-table"):
        TrainConfig(algo=SmallTableConfig(), abstract_state=True)
    with pytest.raises(ValueError, match="algorithm 'small-x': dqn already taken"):
        register_algorithm(AlgorithmSpec(name="small-x", summary="x", config=SmallXConfig,
                                         build=dqn.build, supports=table.supports,
                                         presets={"dqn": SmallXConfig()}))  # fmt: skip


@dataclass(frozen=True)
class SmallTableConfig(dqn.DQNConfig):
    name: ClassVar[str] = "small-table"


@dataclass(frozen=True)
class SmallXConfig(dqn.DQNConfig):
    name: ClassVar[str] = "small-x"

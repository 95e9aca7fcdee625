"""A task that breaks the interfaces fails at setup with an error naming the mismatch."""

from __future__ import annotations

import dataclasses

import pytest

from rmgeco.core import registry
from rmgeco.core.checks import ProtocolError, check_contexts, check_task
from rmgeco.core.context import Context
from rmgeco.core.context_sets import make_set
from rmgeco.core.domain import Domain
from rmgeco.envs.office.task import OfficeTask
from rmgeco.rm.machine import RewardMachine
from rmgeco.training.setup import make_setup
from rmgeco.training.train_config import TrainConfig


@dataclasses.dataclass(frozen=True, eq=False)
class Broken(OfficeTask):
    """Office with one part broken at a time."""

    flaw: str = ""

    def labels(self, state, params):
        if self.flaw == "shape":
            return super().labels(state, params)[:3]
        if self.flaw == "python-if" and state.position[0] > 3:  # a tracer in a Python `if`
            return super().labels(state, params)
        return super().labels(state, params)

    def context(self, description):
        context = super().context(description)
        if self.flaw == "alphabet":
            machine = RewardMachine.build([(0, 1, "f", 1.0)], terminals=[1])
            return Context(context.params, machine, context.description)
        return context


def _check(flaw: str) -> None:
    task = Broken({}, flaw=flaw)
    check_task(task)
    check_contexts(task, [task.context({"task": "t1"})])


def test_the_working_task_passes():
    _check("")


def test_a_label_vector_of_the_wrong_shape_is_named():
    with pytest.raises(ProtocolError, match=r"labels give bool\[3\], need bool\[8\]"):
        _check("shape")


def test_a_labeller_that_does_not_trace_under_jit_is_named():
    with pytest.raises(ProtocolError, match=r"labels\(state, params\) does not trace under jit"):
        _check("python-if")


def test_a_machine_over_other_propositions_is_named():
    with pytest.raises(
        ProtocolError, match=r"context 0: the reward machine's propositions \('f',\)"
    ):
        _check("alphabet")


def test_declared_parts_are_checked():
    with pytest.raises(ProtocolError, match="reward_source 'bonus'; allowed: 'env', 'rm'"):
        check_task(dataclasses.replace(OfficeTask({}), reward_source="bonus"))  # type: ignore[arg-type]
    with pytest.raises(ProtocolError, match=r"propositions .* name one twice"):
        check_task(dataclasses.replace(OfficeTask({}), propositions=("a", "a")))


def test_setup_refuses_a_registered_task_that_breaks_the_protocol(monkeypatch):
    monkeypatch.setattr(registry, "_REGISTERED", {})  # this test's registration stays here
    registry.register(
        Domain("broken-office", "test", {"broken": lambda o, r: Broken(o, flaw="shape")}, {})
    )
    contexts = make_set("given", "broken", 1, 0, {}, {}, [{"task": "t1"}], [])
    with pytest.raises(ProtocolError, match=r"task 'office': labels give bool\[3\]"):
        make_setup(TrainConfig(progress=False), contexts, ("source",))

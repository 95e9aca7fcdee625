"""Learning-study variants with algorithm settings of their own (``MODS,FIELD=VALUE``): how
they are read, named and refused, and that a study trains each with its own settings."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from rmgeco.algorithms.dqn import DQNConfig
from rmgeco.algorithms.hrm import HRMConfig
from rmgeco.cli import main
from rmgeco.experiments.algo_options import split_options
from rmgeco.experiments.learning import OFFICE_PROTOCOL, LearningStudy
from rmgeco.experiments.store import ResultsStore


def _dqn_study(*variants: str) -> LearningStudy:
    train = dataclasses.replace(OFFICE_PROTOCOL, algo=DQNConfig())
    return LearningStudy(variants=variants, train=train)


def test_options_set_the_variants_algorithm_and_names_are_canonical() -> None:
    assert split_options("AS+CRM, batch-size=256 ,q_hidden=64x64") == (
        "AS+CRM", {"batch_size": "256", "q_hidden": "64x64"})  # fmt: skip
    study = _dqn_study("AS", "crm+as,q-hidden=64x64,batch_size=256,double_dqn=true,dueling=false")
    assert study.variant_names() == [
        "AS", "AS+CRM,batch_size=256,double_dqn=true,dueling=false,q_hidden=64x64"]  # fmt: skip
    plain, tuned = (study.train_config(v) for v in study.variants)
    assert plain.algo == DQNConfig() and plain.abstract_state and not plain.counterfactual
    assert tuned.algo == DQNConfig(batch_size=256, double_dqn=True, q_hidden=(64, 64))
    assert tuned.counterfactual and tuned.abstract_state
    assert _dqn_study("AS,loss=l2").train_config("AS,loss=l2").algo.loss == "l2"
    assert [u.variant for u in study.units()] == study.variant_names()
    assert _dqn_study("AS,obs_hidden=()").train_config("AS,obs_hidden=()").algo.obs_hidden == ()
    with pytest.raises(ValueError, match="each once"):  # two spellings of one variant
        _dqn_study("CRM,batch_size=64", "crm,batch-size=64")


def test_hrm_options_set_its_hierarchical_algorithm() -> None:
    study = LearningStudy(variants=("CRM,learning_rate=0.1", "HRM,learning_rate=0.25"))
    crm, hrm = (study.train_config(v) for v in study.variants)
    assert crm.algo.learning_rate == 0.1 and crm.algo.name == "qlearning"
    assert hrm.algo == HRMConfig(learning_rate=0.25)
    with pytest.raises(
        ValueError,
        match=r"'HRM,double_dqn=true': hrm has no field double_dqn; "
        r"its fields: learning_rate",
    ):
        LearningStudy(variants=("HRM,double_dqn=true",))


@pytest.mark.parametrize(("variant", "message"), [
    ("AS,batch=3", "dqn has no field batch; its fields: learning_rate, batch_size"),
    ("AS,batch_size=lots", "dqn batch_size='lots': a whole number"),
    ("AS,double_dqn=yes", "dqn double_dqn='yes': true or false"),
    ("AS,q_hidden=64,64", "option '64' is not FIELD=VALUE"),
    ("AS,q_hidden=6.4", "dqn q_hidden='6.4': layer widths joined by x, or ()"),
    ("AS,gamma=0.9,gamma=0.8", "gamma given twice"),
    ("AS,loss=l1", "dqn loss='l1'; allowed: huber, l2"),
    ("AS,batch_size=0", "dqn batch_size=0: a whole number, at least 1"),  # the config's check
])  # fmt: skip
def test_bad_options_are_refused_naming_the_variant(variant: str, message: str) -> None:
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        _dqn_study(variant)


def test_a_study_trains_each_variant_with_its_own_settings(tmp_path: Path) -> None:
    # One table, one normaliser: the option reaches the training (the seeds are the same, so
    # without it the two variants' metrics would be equal row for row).
    out = tmp_path / "office"
    args = ["reproduce", "office-single", "--task-option", 'tasks=["t1"]', "--num-seeds", "2",
            "--total-steps", "4000", "--eval-interval", "2000", "--out", str(out),
            "--variants", "CRM"]  # fmt: skip
    assert main([*args, "CRM,learning-rate=0"]) == 2  # the config's own check: refused
    assert main([*args, "CRM,q-init=0.0,learning-rate=0.1"]) == 0
    tuned = "CRM,learning_rate=0.1,q_init=0.0"
    values: dict[str, list] = {}
    for row in ResultsStore.load(out).read_metrics():
        values.setdefault(row["variant"], []).append((row["metric"], row["statistic"],
                                                      row["step"], row["value"]))  # fmt: skip
    assert set(values) == {"CRM", tuned} and len(values["CRM"]) == len(values[tuned])
    assert values["CRM"] != values[tuned]  # its training episodes earn less (q_init 0)
    text = (out / "summary.md").read_text()
    assert "| CRM |" in text and "| CRM,learning_rate=0.1,q_init=0.0 |" in text

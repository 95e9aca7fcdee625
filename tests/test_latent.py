"""`rmgeco latent`: PCA on hand-made points, the visited states against the run's own
evaluation, the files it writes, and its errors."""

from __future__ import annotations

import csv
import json
import re
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

from rmgeco.algorithms.inputs import Params
from rmgeco.algorithms.qlearning import QLearningConfig
from rmgeco.cli import main
from rmgeco.core.registry import get_context_space
from rmgeco.latent.points import Points, gnn_points, q_points
from rmgeco.latent.projection import pca, project
from rmgeco.latent.trained import TrainedRun, load_trained
from rmgeco.training.setup import make_setup
from rmgeco.training.train_config import TrainConfig

TINY = ["train", "--num-source", "2", "--num-target", "1", "--num-seeds", "2",
        "--resolution", "2", "--total-steps", "1000", "--eval-interval", "500",
        "--eval-episodes", "3", "--no-progress"]  # fmt: skip


def read_csv(path: Path) -> list[dict[str, str]]:
    with open(path) as handle:
        return list(csv.DictReader(handle))


# Session-wide: computed once per test process, whatever order its users run in; its users
# share the xdist group "latent_geco_run", so the suite computes it once.
@pytest.fixture(scope="session")
def geco_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("latent") / "run"
    assert main([*TINY, "--mods", "AS", "RS", "GECO", "--gnn-depth", "1", "--out", str(out)]) == 0
    return out


def test_pca_explained_variance_and_coordinates_on_hand_made_points() -> None:
    rng = np.random.default_rng(0)
    # Variances 9 and 1 along two orthogonal directions of a 3-d space, nothing in the third.
    basis = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    latent = rng.normal(size=(4000, 2)) * np.array([3.0, 1.0])
    latent -= latent.mean(axis=0)
    latent = np.linalg.qr(latent)[0] * np.sqrt(len(latent)) * np.array([3.0, 1.0])
    points = latent @ basis[:, :2].T + np.array([5.0, -2.0, 1.0])
    projection = pca(points)
    assert projection.explained_variance_ratio == pytest.approx((0.9, 0.1), abs=1e-9)
    # The coordinates are the hidden ones, up to each axis' sign.
    assert np.abs(projection.coords) == pytest.approx(np.abs(latent), abs=1e-6)
    assert np.abs(projection.coords).sum() > 0


def test_pca_of_points_on_one_line_and_of_one_point() -> None:
    line = np.outer(np.arange(5.0), [1.0, 2.0])
    projection = pca(line)
    assert projection.explained_variance_ratio == pytest.approx((1.0, 0.0))
    assert projection.coords[:, 0] == pytest.approx((np.arange(5.0) - 2) * np.sqrt(5))
    assert projection.coords[:, 1] == pytest.approx(np.zeros(5), abs=1e-9)
    assert pca(np.ones((1, 3))).coords.shape == (1, 2)
    with pytest.raises(ValueError, match="allowed: pca, umap"):
        project(line, "tsne")  # type: ignore[arg-type]


@pytest.mark.slow
@pytest.mark.xdist_group("latent_geco_run")
def test_config_round_trips_through_the_run_file(geco_run: Path) -> None:
    stored = json.loads((geco_run / "run.json").read_text())["config"]
    config = TrainConfig.from_dict(stored)
    assert config.geco and config.abstract_state and config.num_seeds == 2
    again = json.loads(json.dumps(config.to_dict()))  # tuples become JSON lists again
    assert {k: v for k, v in again.items() if k in stored} == stored
    with pytest.raises(ValueError, match=re.escape("unknown config field(s) algo.lr")):
        TrainConfig.from_dict({**stored, "algo": {"name": "dqn", "lr": 1.0}})
    with pytest.raises(
        ValueError, match=re.escape("algo.name 'ppo'; allowed: dqn, qlearning, pqn")
    ):
        TrainConfig.from_dict({**stored, "algo": {"name": "ppo"}})


def mean_lengths(points: Points) -> dict[tuple[str, int], float]:
    """Mean episode length per (set, context) from the visited states' rows."""
    steps: dict[tuple[str, int, int], int] = defaultdict(int)
    for row in points.rows:
        steps[row["set"], row["context"], row["episode"]] += 1
    lengths: dict[tuple[str, int], list[int]] = defaultdict(list)
    for (name, context, _), length in steps.items():
        lengths[name, context].append(length)
    return {key: float(np.mean(value)) for key, value in lengths.items()}


@pytest.mark.slow
@pytest.mark.xdist_group("latent_geco_run")
def test_visited_states_are_the_episodes_of_the_best_evaluation(geco_run: Path) -> None:
    for seed in (0, 1):
        run = load_trained(geco_run, seed)
        points = q_points(run, max_points=None)
        assert points.vectors.shape == (len(points.rows), 64)  # the Q head's last hidden layer
        evals = [r for r in read_csv(geco_run / "eval.csv")
                 if int(r["step"]) == run.best_step and int(r["seed"]) == seed]  # fmt: skip
        assert len(evals) == 3  # 2 source contexts, 1 target
        lengths = mean_lengths(points)
        assert lengths == {(r["set"], int(r["context"])): pytest.approx(float(r["length"]))
                           for r in evals}  # fmt: skip
        assert len({(r["context"], r["episode"]) for r in points.rows}) == 3 * 2  # 3 episodes each
        # Each episode starts at t = 0 in the RM's initial state given its first label.
        firsts = [row for row in points.rows if row["t"] == 0]
        assert len(firsts) == 3 * 3 and all(row["region"].startswith("s") for row in firsts)


@pytest.mark.slow
@pytest.mark.xdist_group("latent_geco_run")
def test_node_embeddings_cover_every_state_of_every_machine(geco_run: Path) -> None:
    run = load_trained(geco_run)
    points = gnn_points(run)
    assert points is not None
    expected = [(name, c, u) for name in ("source", "target")
                for c, m in enumerate(run.contexts.machines(name)) for u in range(m.num_states)]  # fmt: skip
    assert [(r["set"], r["context"], r["rm_state"]) for r in points.rows] == expected
    assert points.vectors.shape == (len(expected), 32)
    assert {r["rm_state_name"] for r in points.rows} >= {"S0", "on_passenger", "picked_up"}
    # Shaping potentials: 1 on the passenger (its edge pays 1), 0 once picked up (terminal),
    # 0.9 ** distance in sectors elsewhere.
    phi = defaultdict(set)
    for row in points.rows:
        phi[row["rm_state_name"]].add(row["potential"])
    assert sorted(phi["on_passenger"]) == pytest.approx([1.0]) and phi["picked_up"] == {0.0}
    distances = [np.log(p) / np.log(0.9) for p in phi["S0"]]
    assert distances == pytest.approx(np.round(distances)) and min(distances) >= 1


@pytest.mark.slow
@pytest.mark.xdist_group("latent_geco_run")
def test_latent_writes_tables_pictures_and_the_explained_variance(
    geco_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "latent"
    assert main(["latent", str(geco_run), "--seed", "1", "--max-points", "50",
                 "--out", str(out)]) == 0  # fmt: skip
    report = capsys.readouterr().out
    assert "seed 1" in report and "PCA explains" in report
    names = {p.name for p in out.iterdir()}
    assert names == {"gnn.csv", "q.csv", "latent.json", "gnn-pca.png", "gnn-pca.pdf",
                     "q-pca.png", "q-pca.pdf"}  # fmt: skip
    for picture in ("gnn-pca.png", "q-pca.png"):
        assert (out / picture).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "q-pca.pdf").read_bytes()[:5] == b"%PDF-"
    summary = json.loads((out / "latent.json").read_text())
    assert summary["seed"] == 1 and summary["points"]["q"] == 50
    for kind in ("gnn", "q"):
        first, second = summary["pca"][kind]
        assert 0 < second <= first and first + second <= 1 + 1e-9
    q = read_csv(out / "q.csv")
    assert len(q) == 50 and list(q[0])[-2:] == ["pca1", "pca2"]
    # The CSV's coordinates are the PCA of the vectors it lists.
    points = q_points(load_trained(geco_run, 1), max_points=50)
    coords = np.array([[float(r["pca1"]), float(r["pca2"])] for r in q])
    assert coords == pytest.approx(pca(points.vectors).coords, abs=1e-5)


@pytest.mark.xdist_group("latent_geco_run")
def test_latent_refuses_what_it_cannot_read(
    geco_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["latent", str(tmp_path)]) == 2
    assert "an rmgeco train folder with a checkpoint (no run.json)" in capsys.readouterr().err
    assert main(["latent", str(geco_run), "--unit", "source/AS+RS+GECO/1x1/n=1"]) == 2
    assert "is not a study folder (no manifest.json)" in capsys.readouterr().err
    assert main(["latent", str(geco_run), "--seed", "2", "--out", str(tmp_path / "x")]) == 2
    assert "--seed 2: the run has seeds 0..1" in capsys.readouterr().err
    assert main(["latent", str(geco_run), "--max-points", "0"]) == 2
    assert "--max-points 0: at least 1" in capsys.readouterr().err
    out = tmp_path / "pictures"
    assert main(["latent", str(geco_run), "--out", str(out), "--formats", "png", "bmpx"]) == 2
    assert "--formats bmpx: not a picture format matplotlib writes" in capsys.readouterr().err
    assert not out.exists()  # nothing left behind


def test_umap_projection_when_the_extra_is_installed() -> None:
    pytest.importorskip("umap", reason="the umap extra (umap-learn) is not installed")
    rng = np.random.default_rng(0)
    clusters = np.concatenate([rng.normal(size=(30, 5)), rng.normal(size=(30, 5)) + 20])
    coords = project(clusters, "umap").coords
    assert coords.shape == (60, 2)
    # Two far-apart clusters stay apart: every point is nearer its own cluster's centre.
    centres = coords[:30].mean(axis=0), coords[30:].mean(axis=0)
    own = np.linalg.norm(coords[:30] - centres[0], axis=1).max()
    assert own < np.linalg.norm(centres[0] - centres[1])


def test_a_tabular_run_has_no_layers_to_show(tmp_path: Path) -> None:
    contexts = get_context_space("tasks", "office").sample("office", 2, 0, 0, 1)
    config = TrainConfig(algo=QLearningConfig())
    setup, _, sets = make_setup(config, contexts, ("source",))
    run = TrainedRun(tmp_path, setup, contexts, sets, Params(q=None), 0, 0)
    with pytest.raises(ValueError, match=re.escape("algorithm (qlearning) has none")):
        q_points(run)
    assert gnn_points(run) is None  # no GECO, no node embeddings

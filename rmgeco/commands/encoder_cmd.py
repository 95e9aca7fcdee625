"""``rmgeco encoder pretrain | list``: pretrain a GNN encoder on many drawn machines, and
the encoders shipped in the package.

``pretrain`` draws contexts from a context space (one draw per ``--draws`` entry and
resolution), takes their machines' alphabet-free graphs (``--gnn-features places``),
pretrains the encoder on what a policy needs of each state (:mod:`rmgeco.nn.pretrain`) and
saves it (:mod:`rmgeco.nn.encoder_file`); ``rmgeco train --gnn-encoder FILE`` (or the
variant option ``encoder=FILE``) starts a GECO run's GNN from it.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from rmgeco.core.registry import get_context_space, task_defaults
from rmgeco.core.task import parse_resolution
from rmgeco.nn.encoder_file import load, save, shipped
from rmgeco.nn.gnn import RMEncoder
from rmgeco.nn.pretrain import PretrainOptions, pretrain
from rmgeco.rm.graph import has_places
from rmgeco.rm.machine import RewardMachine
from rmgeco.rm.ways import way_targets
from rmgeco.training.pretrained import encoder_architecture
from rmgeco.training.setup import machine_graph
from rmgeco.training.train_config import GNNLayer, GNNSkip, GraphFeatures, TrainConfig

FEATURES: GraphFeatures = "places"
"""The only graph columns an encoder is pretrained on: they name no proposition, so one
encoder reads every machine of every alphabet."""


@dataclass(frozen=True)
class EncoderPretrainConfig:
    """What to draw, the encoder, and how long to train it."""

    out: Path = Path("encoder.msgpack")
    """Where to write the encoder file."""
    setting: str = "gn"
    """Task whose machines are drawn (the list is under the usage line)."""
    space: str | None = None
    """Context space to draw from; None: the task's default."""
    draws: tuple[str, ...] = ("{}",)
    """One draw per entry: a JSON object of the task's and the space's options (as
    ``--task-option``), e.g. '{"domain_map": "SMALL_MAP"}' '{"domain_map": "DEFAULT_MAP"}'."""
    resolutions: tuple[str, ...] = ("1",)
    """RM resolutions, each drawn for every entry of ``draws``."""
    contexts: int = 500
    """Contexts (machines) per draw and resolution."""
    seed: int = 0
    """Seed of the draws (each draw and resolution folds in its position) and of training."""
    gnn_layer: GNNLayer = "gine"
    """Message-passing layer (a run that loads the file needs the same): GINE, whose
    messages carry the edge's move (GAT's edge features only weigh its messages)."""
    gnn_depth: int = 8
    """Layers: as many as the machines' diameter, so every node hears of the goal."""
    gnn_hidden: int = 32
    """Width of every layer."""
    gnn_heads: int = 1
    """Attention heads."""
    gnn_skip: GNNSkip = "residual"
    """Residual layers keep a deep stack's features (``rmgeco.nn.gnn.RMEncoder``)."""
    gnn_dropout: float = 0.5
    """Dropout between layers, as in a GECO run's updates."""
    shaping_gamma: float = 0.9
    """Discount of the potentials the encoder learns (a run's ``shaping_gamma``)."""
    steps: int = 3_000
    """Gradient steps."""
    batch_size: int = 64
    """Graphs per step."""
    learning_rate: float = 1e-3
    """Adam's step size."""
    held_out: float = 0.1
    """Fraction of the machines kept apart and scored at the end."""


def draw_machines(config: EncoderPretrainConfig) -> list[RewardMachine]:
    """The machines of every draw and resolution; ValueError for a draw that is not a JSON
    object or a machine without places."""
    space_name = config.space or task_defaults(config.setting).context_space
    space = get_context_space(space_name, config.setting)
    machines: list[RewardMachine] = []
    for i, text in enumerate(config.draws):
        try:
            options = json.loads(text)
        except json.JSONDecodeError as error:
            raise ValueError(f"--draws {text!r}: not a JSON object ({error})") from None
        if not isinstance(options, dict):
            raise ValueError(f"--draws {text!r}: a JSON object of options, e.g. "
                             '\'{"domain_map": "SMALL_MAP"}\'')  # fmt: skip
        for j, resolution in enumerate(config.resolutions):
            seed = config.seed * 1_000 + i * len(config.resolutions) + j
            drawn = space.sample(config.setting, config.contexts, 0, seed,
                                 parse_resolution(resolution), **options)  # fmt: skip
            machines += [c.machine for c in drawn.contexts("source")]
    unplaced = sum(not has_places(m) for m in machines)
    if unplaced:
        raise ValueError(f"{unplaced} of {len(machines)} drawn machines place none of their "
                         f"states; an encoder is pretrained on where states lie "
                         f"(RewardMachine.state_places: {config.setting}'s machines on "
                         f"{space_name} do not have them)")  # fmt: skip
    return machines


def encoder_of(config: EncoderPretrainConfig) -> RMEncoder:
    """The encoder the config describes (a GECO run's, with the dense backend there)."""
    return RMEncoder(layer=config.gnn_layer, depth=config.gnn_depth, hidden=config.gnn_hidden,
                     heads=config.gnn_heads, dropout=config.gnn_dropout, dropout_impl="hash",
                     skip=config.gnn_skip)  # fmt: skip


def run_pretrain(config: EncoderPretrainConfig) -> dict[str, Any]:
    """Draw, pretrain, save; the report written into the file."""
    started = time.perf_counter()
    machines = draw_machines(config)
    gamma = config.shaping_gamma
    graphs = [machine_graph(m, FEATURES, gamma) for m in machines]
    targets = [way_targets(m, gamma) for m in machines]
    options = PretrainOptions(steps=config.steps, batch_size=config.batch_size,
                              learning_rate=config.learning_rate, held_out=config.held_out,
                              seed=config.seed)  # fmt: skip

    def progress(step: int, parts: dict[str, float]) -> None:
        print(f"step {step:,}/{config.steps:,}: potential loss {parts['potential_loss']:.4f}, "
              f"ways loss {parts['ways_loss']:.4f}, best way picked "
              f"{parts['way_accuracy']:.1%}", file=sys.stderr, flush=True)  # fmt: skip

    params, scores = pretrain(encoder_of(config), graphs, targets, options, progress)
    run = TrainConfig(geco=True, gnn_layer=config.gnn_layer, gnn_depth=config.gnn_depth,
                      gnn_hidden=config.gnn_hidden, gnn_heads=config.gnn_heads,
                      gnn_skip=config.gnn_skip, gnn_features=FEATURES)  # fmt: skip
    architecture = encoder_architecture(run, graphs[0])  # what a run that loads it must be
    report = {
        "options": {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(config).items()},
        "machines": len(machines), "held_out": scores, "gnn_dropout": config.gnn_dropout,
        "seconds": round(time.perf_counter() - started, 1),
    }  # fmt: skip
    save(config.out, architecture, params, report)
    return report


def describe(report: dict[str, Any], out: Path) -> str:
    """The lines ``pretrain`` prints at the end."""
    held = report["held_out"]
    count = held["held_out_machines"]
    which = f"{count} held-out machines" if count else "the training machines (none held out)"
    return (f"{report['machines']} machines, {report['seconds']} s -> {out}\n"
            f"{which}: potential loss {held['potential_loss']:.4f}, best way picked "
            f"{held['way_accuracy']:.1%} of states")  # fmt: skip


def listing() -> str:
    """The shipped encoders, each with its architecture and held-out scores."""
    lines = []
    for name, path in shipped().items():
        file = load(str(path))
        arch, held = file.architecture, file.report.get("held_out", {})
        lines.append(f"{name}: {arch['layer']} x{arch['depth']}, hidden {arch['hidden']}, "
                     f"skip {arch['skip']}, features {arch['features']}; held-out best way "
                     f"{held.get('way_accuracy', float('nan')):.1%}")  # fmt: skip
    return "\n".join(lines) or "no encoders are shipped"

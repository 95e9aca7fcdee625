"""Learning curves of the two DQN presets, ``paper`` and ``default`` (issue 4).

Grid Navigation on the 4x4 map, ``obstacles`` contexts (seed 0), 1x1 sectors, on 1 and on
10 source contexts; greedy evaluation on the source contexts every 5,000 steps (10 episodes
per context). The variants change one thing at a time, as the issue's search did:

- ``paper``: :data:`~rmgeco.algorithms.dqn.PAPER`, plain DQN (raw -1 / +100 rewards);
- ``paper+scale``: PAPER with ``reward_scale=0.01``;
- ``paper+scale+bootstrap``: also ``bootstrap_on_truncation=True``;
- ``default``: :data:`~rmgeco.algorithms.dqn.DEFAULT`, plain DQN;
- ``paper AS+RS`` and ``default AS+RS``: the preset with the abstract state and the shaped
  RM reward (whose scale is ``rm_reward_scale``, 1: RM rewards are of order 1 already).

For each context count and variant it writes ``<out>/contexts_<N>/<variant>.csv`` (spaces
in the name as ``_``): per evaluation step, the mean, min and max over seeds of the greedy
success and return (each seed's mean over contexts and episodes), and the raw evaluation
and training tables in ``<out>/contexts_<N>/<variant>/``. It also measures a uniformly
random policy's success on the same contexts, and prints markdown tables of the mean greedy
success to stdout.

    XLA_FLAGS=--xla_force_host_platform_device_count=2 \\
        .venv/bin/python benchmarks/learning_curves.py --steps 100000 --seeds 8
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import sys
import time
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from rmgeco.algorithms.dqn import DEFAULT, PAPER, DQNConfig
from rmgeco.envs.taxi.spaces import ContextSet, get_context_space
from rmgeco.training.episodes import new_episode, rm_transition, task_reward_of
from rmgeco.training.evaluate import horizon
from rmgeco.training.runner import train
from rmgeco.training.setup import make_setup
from rmgeco.training.train_config import TrainConfig

EVAL_INTERVAL = 5_000
EVAL_EPISODES = 10


@dataclasses.dataclass(frozen=True)
class Variant:
    name: str
    dqn: DQNConfig
    as_rs: bool = False


VARIANTS = (
    Variant("paper", PAPER),
    Variant("paper+scale", dataclasses.replace(PAPER, reward_scale=0.01)),
    Variant(
        "paper+scale+bootstrap",
        dataclasses.replace(PAPER, reward_scale=0.01, bootstrap_on_truncation=True),
    ),
    Variant("default", DEFAULT),
    Variant("paper AS+RS", PAPER, as_rs=True),
    Variant("default AS+RS", DEFAULT, as_rs=True),
)


def slug(name: str) -> str:
    return name.replace(" ", "_")


def make_contexts(count: int) -> ContextSet:
    return get_context_space("obstacles").sample("gn", count, 1, seed=0, resolution=1)


def curve(eval_rows: list[dict[str, Any]]) -> list[dict[str, float]]:
    """Per step: mean, min and max over seeds of each seed's mean source success and return."""
    per_seed: dict[int, dict[int, list[tuple[float, float]]]] = {}
    for row in eval_rows:
        if row["set"] == "source":
            seeds = per_seed.setdefault(int(row["step"]), {})
            seeds.setdefault(int(row["seed"]), []).append((row["success"], row["return"]))
    out = []
    for step in sorted(per_seed):
        values = np.array([np.mean(v, axis=0) for v in per_seed[step].values()])
        success, returns = values[:, 0], values[:, 1]
        out.append({
            "step": step, "seeds": len(values),
            "success_mean": success.mean(), "success_min": success.min(),
            "success_max": success.max(), "return_mean": returns.mean(),
            "return_min": returns.min(), "return_max": returns.max(),
        })  # fmt: skip
    return out


def write_csv(path: Path, rows: list[dict[str, float]]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        for row in rows:
            writer.writerow(
                {k: (round(v, 4) if isinstance(v, float) else v) for k, v in row.items()}
            )


def random_success(contexts: ContextSet, episodes: int, seed: int = 0) -> tuple[float, float]:
    """Success rate and mean env return of uniformly random actions on the source contexts,
    ``episodes`` episodes per context, ending as evaluation episodes do (env termination,
    truncation or a terminal RM state)."""
    setup, source, _ = make_setup(TrainConfig(progress=False), contexts, ("source",))
    max_steps, num_actions = horizon(setup, {"source": source}), setup.env.num_actions

    def episode(context: jax.Array, key: jax.Array) -> tuple[jax.Array, jax.Array]:
        start_key, key = jax.random.split(key)
        one = jax.tree.map(lambda leaf: leaf[context][None], source)
        _, env_state, _, u, _ = new_episode(setup, one, start_key)
        params = jax.tree.map(lambda leaf: leaf[context], source.params)

        def body(_: int, carry: tuple) -> tuple:
            env_state, u, total, success, done, key = carry
            key, action_key, step_key = jax.random.split(key, 3)
            action = jax.random.randint(action_key, (), 0, num_actions)
            _, new_state, reward, term, trunc, info = setup.env.step(
                step_key, env_state, action, params
            )
            _, u_next, rm_reward, _, rm_done = rm_transition(setup, source, new_state, context, u)
            keep = lambda old, new: jnp.where(done, old, new)  # noqa: E731
            return (
                jax.tree.map(keep, env_state, new_state),
                keep(u, u_next),
                keep(total, total + task_reward_of(setup, reward, rm_reward)),
                keep(success, success | setup.task.success(info, rm_reward, rm_done)),
                done | term | trunc | rm_done,
                key,
            )

        init = (env_state, u, jnp.float32(0), jnp.bool_(False), jnp.bool_(False), key)
        _, _, total, success, _, _ = jax.lax.fori_loop(0, max_steps, body, init)
        return success, total

    count = source.num_contexts
    keys = jax.random.split(jax.random.key(seed), (count, episodes))
    context = jnp.broadcast_to(jnp.arange(count)[:, None], (count, episodes))
    success, total = jax.jit(jax.vmap(jax.vmap(episode)))(context, keys)
    return float(np.mean(success)), float(np.mean(total))


def markdown(
    curves: dict[str, list[dict[str, float]]], every: int, random: tuple[float, float] | None
) -> str:
    names = list(curves)
    lines = ["| step | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for i, row in enumerate(curves[names[0]]):
        if row["step"] % every == 0:
            cells = [f"{curves[n][i]['success_mean']:.2f}" for n in names]
            lines.append(f"| {row['step'] // 1000}k | " + " | ".join(cells) + " |")
    last = [curves[n][-1] for n in names]
    cells = [f"{r['success_min']:.2f}-{r['success_max']:.2f}" for r in last]
    lines.append("| final min-max | " + " | ".join(cells) + " |")
    reach = []
    for n in names:
        steps = [r["step"] for r in curves[n] if r["success_mean"] >= 0.9]
        reach.append(f"{steps[0] // 1000}k" if steps else "-")
    lines.append("| first >= 0.9 | " + " | ".join(reach) + " |")
    text = "\n".join(lines)
    if random is not None:
        text += f"\n\nUniformly random policy: success {random[0]:.2f}, return {random[1]:.1f}."
    return text


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=100_000, help="env steps per seed")
    parser.add_argument("--seeds", type=int, default=8, help="seeds per variant (even)")
    parser.add_argument("--out", type=Path, default=Path("runs/learning_curves"))
    parser.add_argument("--contexts", type=int, nargs="+", default=[1, 10])
    parser.add_argument("--variants", nargs="+", default=[v.name for v in VARIANTS],
                        choices=[v.name for v in VARIANTS])  # fmt: skip
    parser.add_argument("--every", type=int, default=10_000, help="table row interval")
    parser.add_argument("--random-episodes", type=int, default=1_000,
                        help="random-policy episodes per context (0: skip)")  # fmt: skip
    parser.add_argument("--quick", action="store_true",
                        help="smoke test: 10,000 steps, 2 seeds, 50 random episodes")  # fmt: skip
    args = parser.parse_args(argv)
    if args.quick:
        args.steps, args.seeds, args.random_episodes, args.every = 10_000, 2, 50, 5_000
    if args.seeds % 2:
        parser.error("--seeds must be even (the seeds are split over 2 host devices)")
    if args.steps % EVAL_INTERVAL:
        parser.error(f"--steps must be a multiple of {EVAL_INTERVAL}")
    variants = [v for v in VARIANTS if v.name in args.variants]
    print(f"devices: {jax.local_device_count()} ({jax.devices()[0].platform})", file=sys.stderr)
    tables = []
    for count in args.contexts:
        contexts = make_contexts(count)
        folder = args.out / f"contexts_{count}"
        curves = {}
        for variant in variants:
            config = TrainConfig(
                algo=variant.dqn, abstract_state=variant.as_rs, reward_shaping=variant.as_rs,
                num_seeds=args.seeds, total_steps=args.steps, eval_interval=EVAL_INTERVAL,
                eval_episodes=EVAL_EPISODES, progress=False,
            )  # fmt: skip
            began = time.perf_counter()
            results = train(config, contexts, eval_sets=("source",))
            seconds = time.perf_counter() - began
            results.save(folder / slug(variant.name))
            curves[variant.name] = curve(results.eval_rows)
            write_csv(folder / f"{slug(variant.name)}.csv", curves[variant.name])
            final = curves[variant.name][-1]
            rate = results.timings["steps_per_second"]
            print(f"{count} contexts, {variant.name}: final success {final['success_mean']:.2f} "
                  f"({seconds:.0f} s, {rate:,.0f} steps/s)", file=sys.stderr)  # fmt: skip
        random = random_success(contexts, args.random_episodes) if args.random_episodes else None
        title = f"### {count} context{'s' if count > 1 else ''}"
        tables.append(title + "\n\n" + markdown(curves, args.every, random))
    header = (
        f"Mean greedy success over {args.seeds} seeds ({EVAL_EPISODES} episodes per context), "
        f"{args.steps:,} steps per seed."
    )
    print(header + "\n\n" + "\n\n".join(tables))


if __name__ == "__main__":
    main()

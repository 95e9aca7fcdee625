"""The ``rmgeco`` command: ``rmgeco play | train | reproduce | transfer | plot | latent |
bench env|train|study | demo | rm show | contexts sample | encoder pretrain|list``."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import tyro

COMMANDS = {
    "play": "drive a taxi on any named map, or the Office agent (--env office), from the keyboard",
    "train": "train one configuration: `rmgeco train --mods AS RS GECO --num-seeds 4 --out runs/x`",
    "reproduce": "a paper figure end to end: `rmgeco reproduce fig3 [--quick] [--resume]`",
    "transfer": "a custom transfer study: `rmgeco transfer --setting gn --variants AS+RS ...`",
    "plot": "draw a study's curves and metrics: `rmgeco plot runs/fig3`",
    "latent": "pictures of a trained agent's latent space: `rmgeco latent runs/train`",
    "bench": "throughput benchmarks: `rmgeco bench env|train|study [--json]`",
    "demo": "a scripted episode on the paper's 4x4 map, printed with its return",
    "rm": "reward machines: `rmgeco rm show --setting gn --resolution 2 [--out rm.png]`",
    "contexts": "context sets: `rmgeco contexts sample --space obstacles --out contexts.json`",
    "encoder": "pretrained GNN encoders: `rmgeco encoder pretrain --out enc.msgpack`, `list`",
}


def _usage() -> str:
    lines = ["usage: rmgeco COMMAND [options]", "", "commands:"]
    lines += [f"  {name:<8} {text}" for name, text in COMMANDS.items()]
    return "\n".join(lines)


def _play(args: list[str]) -> int:
    from rmgeco.commands.play import PlayConfig, play, terminal_keys

    config = tyro.cli(
        PlayConfig,
        args=args,
        prog="rmgeco play",
        description="Drive taxi 0 (--env taxi) or the Office agent (--env office) from the keyboard.",
    )
    clear = "\x1b[2J\x1b[H" if sys.stdin.isatty() else ""
    play(config, terminal_keys(), show=lambda text: print(clear + text, flush=True))
    return 0


def _subcommand(command: str, args: list[str], choices: dict[str, str], usage: str) -> int | None:
    """None when ``args`` start with one of ``choices`` (name: what it does); else the exit
    status, after the usage and each subcommand's line (on stdout, for ``--help``) or an
    error naming what was given and what is allowed."""
    if args and args[0] in choices:
        return None
    if args and args[0] in {"-h", "--help"}:
        lines = [f"  {name:<8} {text}" for name, text in choices.items()]
        first = next(iter(choices))
        print(f"{usage}\n\nsubcommands:\n" + "\n".join(lines)
              + f"\n\n`rmgeco {command} {first} --help` lists a subcommand's options.")  # fmt: skip
        return 0
    problem = (f"unknown subcommand {args[0]!r}; allowed: {', '.join(choices)}" if args
               else f"a subcommand is needed: {', '.join(choices)}")  # fmt: skip
    print(f"rmgeco {command}: error: {problem}\n{usage}", file=sys.stderr)
    return 2


BENCH = {
    "env": "environment steps per second: the batched JAX env, one env, the Gymnasium adapter",
    "train": "training steps per second: plain, AS+RS, AS+RS+GECO with DQN and PQN, and the "
    "SB3 baseline",
    "study": "a learning study's size: FLOPs per env step of each variant, in all, and the "
    "wall times they project on this CPU and on one GPU",
}
RM = {"show": "print a task's reward machine (edges, formulas, rewards, shaped rewards, "
              "potentials, the optimum) and draw it"}  # fmt: skip
CONTEXTS = {"sample": "draw source and target contexts of a task and save them as JSON"}
ENCODER = {
    "pretrain": "pretrain a GNN encoder on many drawn machines (each state's potential and "
    "best way out) and save it for --gnn-encoder",
    "list": "the encoders shipped in the package, by name",
}


def _record_flag(args: list[str]) -> tuple[list[str], Path | None]:
    """``args`` without ``--record PAGE``, and the page (None without the flag)."""
    if "--record" not in args:
        return args, None
    at = args.index("--record")
    if at + 1 >= len(args) or args[at + 1].startswith("-"):
        raise ValueError("--record needs the page to write, e.g. --record docs/benchmarks.md")
    return args[:at] + args[at + 2 :], Path(args[at + 1])


def _bench(args: list[str]) -> int:
    usage = "usage: rmgeco bench {env,train,study} [--json] [--record PAGE] [options]"
    if (status := _subcommand("bench", args, BENCH, usage)) is not None:
        return status
    # Split the work over one XLA host device per core; the flag must precede JAX's start.
    os.environ.setdefault("XLA_FLAGS", f"--xla_force_host_platform_device_count={os.cpu_count()}")
    from rmgeco.bench.record import check_page, make_record, write_section
    from rmgeco.bench.sections import SECTIONS

    as_json = "--json" in args
    rest, page = _record_flag([a for a in args[1:] if a != "--json"])
    if page is not None:
        check_page(page)
    result: dict[str, Any]
    if args[0] == "train":
        from rmgeco.bench.train_bench import TrainBenchConfig, run_train_bench

        train_config = tyro.cli(
            TrainBenchConfig, args=rest, prog="rmgeco bench train",
            description="Training throughput of plain, AS+RS and AS+RS+GECO with DQN (paper "
            "hyperparameters) and PQN (its defaults), GN 4x4, 10 obstacles contexts, 15 seeds, "
            "Water's deep training (water --quick's networks) and the SB3 baseline; --json prints one JSON object, --record PAGE also writes "
            "the table as the page's train section (docs/benchmarks.md).",
        )  # fmt: skip
        result, name = run_train_bench(train_config), "train"
    elif args[0] == "study":
        from rmgeco.bench.study_flops import StudyFlopsConfig, run_study_flops

        study_config = tyro.cli(
            StudyFlopsConfig, args=rest, prog="rmgeco bench study",
            description="A learning study's floating-point work per variant (XLA's count) "
            "and the wall times it projects at this CPU's matmul peak and at a GPU rate; "
            "--json prints one JSON object, --record PAGE also writes the table as the "
            "page's study-PRESET section (docs/benchmarks.md).",
        )  # fmt: skip
        result = run_study_flops(study_config)
        name = f"study-{study_config.preset}" + ("-quick" * study_config.quick)
    else:
        from rmgeco.bench.env_bench import EnvBenchConfig, check_sizes, run_env_bench

        config = tyro.cli(
            EnvBenchConfig, args=rest, prog="rmgeco bench env",
            description="Environment throughput; --json prints one JSON object, --record PAGE "
            "also writes the table as the page's env-taxi or env-office section "
            "(docs/benchmarks.md).",
        )  # fmt: skip
        check_sizes(config)
        result, name = run_env_bench(config), f"env-{config.env}"
    # Any study preset can be sized; the page's sections are the Water ones.
    title, table = SECTIONS.get(name) or (f"{name}: size", SECTIONS["study-water"][1])
    print(json.dumps(result) if as_json else table(result))
    if page is not None:
        write_section(page, make_record(name, title, ["bench", *args], result), table)
        print(f"recorded: the {name} section of {page}", file=sys.stderr)
    return 0


def _train(args: list[str]) -> int:
    os.environ.setdefault("XLA_FLAGS", f"--xla_force_host_platform_device_count={os.cpu_count()}")
    from rmgeco.commands.algo_flag import parse_command
    from rmgeco.commands.train_cmd import TrainCommand, run_train
    from rmgeco.compile_cache import enable_compile_cache

    enable_compile_cache()

    TrainCommand.check_typed_modifications(args)
    command = parse_command(
        TrainCommand, TrainCommand.defaults, args, prog="rmgeco train",
        description="Train one algorithm (with any of AS, RS, GECO, CRM) on a context set, all "
        "seeds at once, evaluating greedily on the source and target contexts.",
    )  # fmt: skip
    print(run_train(command)[1])
    return 0


def _experiment(name: str) -> Callable[[list[str]], int]:
    def handler(args: list[str]) -> int:
        os.environ.setdefault(
            "XLA_FLAGS", f"--xla_force_host_platform_device_count={os.cpu_count()}"
        )
        from rmgeco.commands import experiment_cmd
        from rmgeco.compile_cache import enable_compile_cache

        if name != "plot":
            enable_compile_cache()

        command: Callable[[list[str]], int] = getattr(experiment_cmd, name)
        return command(args)

    return handler


def _latent(args: list[str]) -> int:
    from rmgeco.commands.latent_cmd import LatentCommand, run_latent

    command = tyro.cli(
        LatentCommand, args=args, prog="rmgeco latent",
        description="Project a trained agent's GNN node embeddings and Q-network penultimate "
        "layer (PCA, or UMAP with the umap extra) and draw them by context, RM state and region.",
    )  # fmt: skip
    print(run_latent(command)[1])
    return 0


def _rm(args: list[str]) -> int:
    usage = "usage: rmgeco rm show [options]"
    if (status := _subcommand("rm", args, RM, usage)) is not None:
        return status
    from rmgeco.commands.rm_show import RMShowConfig, show
    from rmgeco.core.registry import listing

    config = tyro.cli(
        RMShowConfig,
        args=args[1:],
        prog="rmgeco rm show",
        description=f"Print a task's reward machine and draw it. {listing()}",
    )
    print(show(config))
    return 0


def _contexts(args: list[str]) -> int:
    usage = "usage: rmgeco contexts sample [options]"
    if (status := _subcommand("contexts", args, CONTEXTS, usage)) is not None:
        return status
    from rmgeco.commands.contexts_sample import ContextsSampleConfig, sample
    from rmgeco.core.registry import listing

    config = tyro.cli(
        ContextsSampleConfig,
        args=args[1:],
        prog="rmgeco contexts sample",
        description=f"Draw source and target contexts and save them as JSON. {listing()}",
    )
    print(sample(config)[1])
    return 0


def _encoder(args: list[str]) -> int:
    usage = "usage: rmgeco encoder {pretrain,list} [options]"
    if (status := _subcommand("encoder", args, ENCODER, usage)) is not None:
        return status
    from rmgeco.commands.encoder_cmd import EncoderPretrainConfig, describe, listing, run_pretrain
    from rmgeco.core.registry import listing as task_listing

    if args[0] == "list":
        tyro.cli(NoOptions, args=args[1:], prog="rmgeco encoder list",
                 description="The encoders shipped in the package (--gnn-encoder NAME).")  # fmt: skip
        print(listing())
        return 0
    config = tyro.cli(
        EncoderPretrainConfig, args=args[1:], prog="rmgeco encoder pretrain",
        description="Pretrain a GNN encoder on drawn machines (docs/gnn.md) and save "
        f"it; `rmgeco train --gnn-encoder FILE` starts GECO from it. {task_listing()}",
    )  # fmt: skip
    print(describe(run_pretrain(config), config.out))
    return 0


@dataclasses.dataclass(frozen=True)
class NoOptions:
    """A subcommand without options."""


def _demo(args: list[str]) -> int:
    from rmgeco.commands.demo import DemoConfig, scripted_episode

    config = tyro.cli(
        DemoConfig, args=args, prog="rmgeco demo",
        description="A scripted Pickup-and-Drop-off episode on the paper's 4x4 map (shortest "
        "paths to the passenger and on to its destination), each step printed, then its return.",
    )  # fmt: skip
    scripted_episode(config.seed)
    return 0


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if not args or args[0] in {"-h", "--help"}:
        print(_usage())
        return 0
    command, rest = args[0], args[1:]
    handlers = {
        "play": _play,
        "train": _train,
        "reproduce": _experiment("reproduce"),
        "transfer": _experiment("transfer"),
        "plot": _experiment("plot"),
        "latent": _latent,
        "bench": _bench,
        "demo": _demo,
        "rm": _rm,
        "contexts": _contexts,
        "encoder": _encoder,
    }
    if command not in handlers:
        print(f"unknown command {command!r}\n{_usage()}", file=sys.stderr)
        return 2
    try:
        status = handlers[command](rest)
        sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's exit
        return status
    except BrokenPipeError:
        return _reader_gone()
    except (ValueError, KeyError, OSError) as error:
        # Bad input (a value, a name, a file) gets one line and exit code 2; anything else
        # is a bug and keeps its traceback.
        print(f"rmgeco {command}: error: {input_error_message(error)}", file=sys.stderr)
        return 2


def _reader_gone() -> int:
    """The reader of our output went away (``rmgeco rm show | head``): stop quietly, with the
    status of a command that SIGPIPE ended (141), as ``cat`` or ``grep`` would."""
    if sys.__stdout__ is not None and sys.stdout is sys.__stdout__:  # not when replaced
        # Point stdout at /dev/null, so that the interpreter's flush at exit finds no pipe.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.__stdout__.fileno())
        os.close(devnull)
    return 128 + signal.SIGPIPE


def input_error_message(error: ValueError | KeyError | OSError) -> str:
    """The one line the CLI prints for an expected error."""
    if isinstance(error, KeyError):
        return str(error.args[0]) if error.args else "unknown key"
    if isinstance(error, OSError) and error.strerror:
        where = f": {error.filename}" if error.filename is not None else ""
        return f"{error.strerror}{where}"
    return str(error)


if __name__ == "__main__":
    sys.exit(main())

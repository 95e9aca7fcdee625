"""The ``rmgeco`` command: ``rmgeco play | bench env | demo``; ``rmgeco COMMAND --help``."""

from __future__ import annotations

import json
import os
import sys

import tyro

COMMANDS = {
    "play": "drive a taxi from the keyboard on any named map",
    "bench": "throughput benchmarks: `rmgeco bench env [--json]`",
    "demo": "a scripted episode on the paper's 4x4 map, printed with its return",
}


def _usage() -> str:
    lines = ["usage: rmgeco COMMAND [options]", "", "commands:"]
    lines += [f"  {name:<8} {text}" for name, text in COMMANDS.items()]
    return "\n".join(lines)


def _play(args: list[str]) -> int:
    from rmgeco.play import PlayConfig, play, terminal_keys

    config = tyro.cli(
        PlayConfig, args=args, prog="rmgeco play", description="Drive taxi 0 from the keyboard."
    )
    clear = "\x1b[2J\x1b[H" if sys.stdin.isatty() else ""
    play(config, terminal_keys(), show=lambda text: print(clear + text, flush=True))
    return 0


def _bench(args: list[str]) -> int:
    if not args or args[0] != "env":
        print(
            "usage: rmgeco bench env [--json] [options]; `rmgeco bench env --help`", file=sys.stderr
        )
        return 2
    # Split the batch over one XLA host device per core; the flag must precede JAX's start.
    os.environ.setdefault("XLA_FLAGS", f"--xla_force_host_platform_device_count={os.cpu_count()}")
    from rmgeco.bench.env_bench import EnvBenchConfig, check_sizes, run_env_bench

    as_json = "--json" in args
    rest = [a for a in args[1:] if a != "--json"]
    config = tyro.cli(
        EnvBenchConfig,
        args=rest,
        prog="rmgeco bench env",
        description="Environment throughput; --json prints one JSON object.",
    )
    check_sizes(config)
    result = run_env_bench(config)
    if as_json:
        print(json.dumps(result))
    else:
        for name in ("batched_steps_per_s", "single_steps_per_s", "gymnasium_steps_per_s"):
            print(f"{name:<24} {result[name]:>14,}")
        print(f"(original environment: about {result['original_reference_steps_per_s']:,} steps/s)")
    return 0


def _demo(args: list[str]) -> int:
    from rmgeco.demo import scripted_episode

    seed = int(args[0]) if args else 0
    scripted_episode(seed)
    return 0


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if not args or args[0] in {"-h", "--help"}:
        print(_usage())
        return 0
    command, rest = args[0], args[1:]
    handlers = {"play": _play, "bench": _bench, "demo": _demo}
    if command not in handlers:
        print(f"unknown command {command!r}\n{_usage()}", file=sys.stderr)
        return 2
    return handlers[command](rest)


if __name__ == "__main__":
    sys.exit(main())

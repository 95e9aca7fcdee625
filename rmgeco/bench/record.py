"""The benchmark page: one dated table per benchmark, each written by the command that measures it.

``rmgeco bench env --record docs/benchmarks.md`` (likewise ``--env office`` and ``rmgeco bench
train``) replaces its own section of the page with what this run measured: when, on which
CPU, at which commit, by which command, the table the command prints, and the measurement
itself as JSON in an HTML comment. The other pages quote figures from these tables and link
to them; ``tests/test_bench_tables.py`` checks that every section is the rendering of its own
JSON (a table edited by hand fails) and that every speed figure the README and the docs quote
is in a table.
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import re
import shlex
import subprocess
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from rmgeco.atomic import write_text_atomic

PAGE_HEADER = """# Benchmarks

Every table below is written by the command named under it, with `--record
docs/benchmarks.md`: that command replaces its own section of this page and nothing else.
Timings hold for the machine and the day that made them (the development machine's speed
moves several-fold between days): compare figures of one table, or ratios, never figures of
tables made on different days. Each section ends with the measurement as JSON (an HTML
comment), from which the table is rendered.
"""
_DATA = re.compile(r"<!-- bench-data (\{.*?\}) -->", re.DOTALL)


@dataclass(frozen=True)
class Record:
    """One benchmark's measurement and where it comes from."""

    name: str
    """Section name (``env-taxi``, ``env-office``, ``train``)."""
    title: str
    """The section's heading."""
    command: str
    """The command line that measured it."""
    date: str
    """ISO date of the measurement."""
    machine: dict[str, Any]
    """``cpu`` (model name), ``cores`` (logical CPUs), ``system``."""
    commit: str
    """The package's git commit (``-dirty`` with uncommitted changes), or why there is none."""
    result: dict[str, Any]
    """The command's JSON result."""


def this_machine() -> dict[str, Any]:
    """The CPU's model name (from ``/proc/cpuinfo`` where there is one), its logical CPUs and
    the operating system."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "system": platform.system()}


def package_commit() -> str:
    """``git describe --always --dirty`` of the checkout the package runs from."""
    root = Path(__file__).resolve().parents[2]
    try:
        done = subprocess.run(["git", "describe", "--always", "--dirty", "--abbrev=7"],
                              cwd=root, capture_output=True, text=True, timeout=30)  # fmt: skip
    except (OSError, subprocess.TimeoutExpired):
        return "unknown (git did not answer)"
    return done.stdout.strip() if done.returncode == 0 else "unknown (not a git checkout)"


def make_record(name: str, title: str, argv: list[str], result: dict[str, Any]) -> Record:
    """A record of ``result``, measured now on this machine by ``rmgeco`` + ``argv``."""
    return Record(name=name, title=title, command=shlex.join(["rmgeco", *argv]),
                  date=datetime.date.today().isoformat(), machine=this_machine(),
                  commit=package_commit(), result=result)  # fmt: skip


def render_section(record: Record, table: Callable[[dict[str, Any]], str]) -> str:
    """The page section of ``record``: heading, provenance, ``table(result)``, the data."""
    machine = record.machine
    data = json.dumps(asdict(record), sort_keys=True)
    if "-->" in data:  # would end the comment early
        raise ValueError(f"the {record.name} record contains '-->', which a comment cannot hold")
    return "\n".join([
        f"<!-- bench:{record.name} -->",
        f"## {record.title}",
        "",
        f"Measured {record.date} by `{record.command}` on {machine['cpu']} ({machine['cores']}"
        f" logical CPUs, {machine['system']}), rmgeco {record.commit}.",
        "",
        table(record.result),
        "",
        f"<!-- bench-data {data} -->",
        f"<!-- /bench:{record.name} -->",
    ])  # fmt: skip


def check_page(page: Path) -> None:
    """Refuse, before anything is measured, a page that :func:`write_section` could not write:
    its folder missing, or a section begun and never ended."""
    if not page.parent.is_dir():
        raise ValueError(f"--record {page}: the folder {page.parent} does not exist")
    if page.exists():
        text = page.read_text()
        for name in re.findall(r"<!-- bench:([\w-]+) -->", text):
            if f"<!-- /bench:{name} -->" not in text:
                raise ValueError(f"{page}: the section {name} has no end "
                                 f"(<!-- /bench:{name} -->); mend it")  # fmt: skip


def write_section(page: Path, record: Record, table: Callable[[dict[str, Any]], str]) -> None:
    """Replace ``record``'s section of ``page`` (or add it at the end; the page is made if
    missing), atomically, leaving every other section as it was."""
    text = page.read_text() if page.exists() else PAGE_HEADER
    section = render_section(record, table)
    begin, end = f"<!-- bench:{record.name} -->", f"<!-- /bench:{record.name} -->"
    if begin in text:
        if end not in text:
            raise ValueError(f"{page}: the section {record.name} has no end ({end}); mend it")
        head, rest = text.split(begin, 1)
        text = head + section + rest.split(end, 1)[1]
    else:
        text = text.rstrip("\n") + "\n\n" + section + "\n"
    write_text_atomic(page, text)


def read_records(page: Path) -> dict[str, Record]:
    """Every record of ``page``, by section name."""
    records = [Record(**json.loads(m[1])) for m in _DATA.finditer(page.read_text())]
    return {record.name: record for record in records}


def significant(value: float, digits: int = 3) -> str:
    """``value`` rounded to ``digits`` significant digits, with thousands separators: a
    timing's noise is in the rest."""
    if value == 0:
        return "0"
    rounded = float(f"{value:.{digits}g}")
    return f"{rounded:,.0f}" if abs(rounded) >= 10 ** (digits - 1) else f"{rounded:,}"

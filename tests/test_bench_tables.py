"""The benchmark page (docs/benchmarks.md): written by the commands that measure, section by
section, and the only source of the speed figures the README and the docs quote."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import pytest

from rmgeco.bench.record import (
    PAGE_HEADER,
    Record,
    check_page,
    read_records,
    render_section,
    significant,
    write_section,
)
from rmgeco.bench.sections import SECTIONS
from rmgeco.cli import main
from tests.scripts import ROOT

PAGE = ROOT / "docs" / "benchmarks.md"
SIZES = ["--batch-size", "8", "--batched-steps", "5", "--single-steps", "5",
         "--gymnasium-steps", "5", "--repeats", "1"]  # fmt: skip


def test_significant_keeps_three_digits() -> None:
    assert [significant(v) for v in (19_636.4, 15_012_345, 98.42, 3.061, 0.6642, 0)] == [
        "19,600", "15,000,000", "98.4", "3.06", "0.664", "0"]  # fmt: skip


def test_the_commands_write_their_own_sections_and_leave_the_others(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    page = tmp_path / "benchmarks.md"
    assert main(["bench", "env", *SIZES, "--record", str(page)]) == 0
    printed = capsys.readouterr()
    assert "recorded: the env-taxi section" in printed.err
    assert page.read_text().startswith(PAGE_HEADER)
    assert printed.out.strip() in page.read_text()  # the table it printed is the one recorded
    assert main(["bench", "env", "--env", "office", *SIZES, "--record", str(page)]) == 0
    office = read_records(page)["env-office"]
    assert office.command == "rmgeco bench env --env office " + " ".join(SIZES) + (
        f" --record {page}")  # fmt: skip
    assert office.machine["cores"] >= 1 and re.fullmatch(r"\d{4}-\d\d-\d\d", office.date)
    before = page.read_text()
    assert main(["bench", "env", *SIZES, "--record", str(page)]) == 0
    capsys.readouterr()
    after = page.read_text()
    # Only the taxi section changed: the office one is where it was, byte for byte.
    office_section = render_section(office, SECTIONS["env-office"][1])
    assert office_section in before and office_section in after
    assert list(read_records(page)) == ["env-taxi", "env-office"]


def test_the_craft_world_is_measured_like_the_others(capsys: pytest.CaptureFixture) -> None:
    assert main(["bench", "env", "--env", "craft", *SIZES]) == 0
    table = capsys.readouterr().out
    assert table.startswith("Craft, map 1 (41 x 41, 1000 steps): random actions")
    assert '`gymnasium.make("rmgeco/Craft-v0")`' in table and "Quoted" not in table


def test_the_water_world_is_measured_like_the_others(capsys: pytest.CaptureFixture) -> None:
    assert main(["bench", "env", "--env", "water", *SIZES]) == 0
    table = capsys.readouterr().out
    assert table.startswith("Water, start state 1 (12 balls, 600 steps): random actions")
    assert '`gymnasium.make("rmgeco/Water-v0")`' in table


def test_bench_study_counts_each_variants_flops_and_projects_them(capsys) -> None:
    assert main(["bench", "study", "--preset", "office-crm", "--gpu-tflops", "2", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    rows = {row["variant"]: row for row in result["variants"]}
    assert [row["variant"] for row in result["variants"]] == ["plain", "RS", "CRM", "CRM+RS"]
    assert rows["RS"]["flops_per_step"] == pytest.approx(rows["plain"]["flops_per_step"], rel=0.01)
    assert rows["plain"]["flops_per_step"] > 0
    assert rows["CRM"]["flops_per_step"] > rows["plain"]["flops_per_step"]  # its 4 rows a step
    for row in rows.values():
        assert row["total_flops"] == pytest.approx(row["flops_per_step"] * 60 * 100_000)
        assert row["gpu_seconds"] == pytest.approx(row["total_flops"] / 2e12)
        assert row["cpu_seconds"] == pytest.approx(
            row["total_flops"] / (result["cpu_peak_gflops"] * 1e9))  # fmt: skip
    assert main(["bench", "study", "--preset", "smoke"]) == 2
    assert "preset 'smoke' is a transfer experiment" in capsys.readouterr().err


def test_a_page_that_cannot_be_written_is_refused_before_measuring(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["bench", "env", *SIZES, "--record", str(tmp_path / "no" / "page.md")]) == 2
    assert f"the folder {tmp_path / 'no'} does not exist" in capsys.readouterr().err
    broken = tmp_path / "broken.md"
    broken.write_text("# Benchmarks\n<!-- bench:env-taxi -->\nhalf a section\n")
    with pytest.raises(ValueError, match="the section env-taxi has no end"):
        check_page(broken)
    assert main(["bench", "env", "--record"]) == 2
    assert "--record needs the page to write" in capsys.readouterr().err


def test_every_section_of_the_page_is_its_commands_rendering_of_its_data() -> None:
    records = read_records(PAGE)
    assert set(records) == set(SECTIONS)
    text = PAGE.read_text()
    for name, record in records.items():
        assert record.command.startswith("rmgeco bench ") and "--record" in record.command
        # A table edited by hand (or a figure typed in) is no longer the rendering of its data.
        assert render_section(record, SECTIONS[name][1]) in text, name


def test_an_edited_table_is_told_apart_from_its_data(tmp_path: Path) -> None:
    record = Record(name="env-taxi", title="t", command="rmgeco bench env --record p",
                    date="2026-12-24", machine={"cpu": "c", "cores": 2, "system": "Linux"},
                    commit="abc1234", result=json.loads(json.dumps(_env_result())))  # fmt: skip
    page = tmp_path / "page.md"
    write_section(page, record, SECTIONS["env-taxi"][1])
    assert render_section(record, SECTIONS["env-taxi"][1]) in page.read_text()
    page.write_text(page.read_text().replace("| 150,000 |", "| 160,000 |"))
    again = read_records(page)["env-taxi"]
    assert again == record and render_section(again, SECTIONS["env-taxi"][1]) not in (
        page.read_text())  # fmt: skip
    other = dataclasses.replace(record, date="2026-12-25")
    write_section(page, other, SECTIONS["env-taxi"][1])  # the command mends it
    assert read_records(page)["env-taxi"].date == "2026-12-25"


def _env_result() -> dict:
    return {"batched_steps_per_s": 15_012_345, "single_steps_per_s": 149_870,
            "gymnasium_steps_per_s": 19_020, "batched_over_single": 100.2,
            "single_over_gymnasium": 7.9, "original_quoted": None, "devices": 2,
            "config": {"batch_size": 4096, "env": "taxi", "repeats": 3}}  # fmt: skip


# A figure of speed: a number before steps/s, steps per second or GFLOP/s (M: millions), or
# a ratio to SB3, to DQN or to one env.
SPEED = re.compile(
    r"(?<![\w.,])(\d[\d,]*(?:\.\d+)?) ?(M )?(?:env )?(?:steps/s|steps per second|GFLOP/s)"
    r"|(?<![\w.,])(\d[\d,]*(?:\.\d+)?) ?(?:x|times) (?:SB3|DQN|one env|the Gymnasium|as fast"
    r"|the paper's own stack)"
)
GOALS = {"100,000"}
"""Figures that are targets set for the project, not measurements (issue: 100,000 steps/s)."""


def quoted_speed_figures() -> list[tuple[str, str]]:
    """(page, figure) for every speed figure of the README and the docs but the bench page."""
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    found = []
    for page in pages:
        if page == PAGE:
            continue
        text = page.read_text()
        for match in SPEED.finditer(text):
            number = match[1] or match[3]
            millions = significant(float(number.replace(",", "")) * 1e6) if match[2] else None
            figure = millions or number
            found.append((page.name, figure))
    return found


def test_every_speed_figure_the_docs_quote_is_in_a_table_of_the_bench_page() -> None:
    tables = re.sub(r"<!-- bench-data .*? -->", "", PAGE.read_text(), flags=re.DOTALL)
    cells = set(re.findall(r"(?<![\w.,])\d[\d,]*(?:\.\d+)?", tables))
    quoted = quoted_speed_figures()
    assert quoted, "the README quotes no speed figure: the pattern no longer finds them"
    missing = [(page, f) for page, f in quoted if f not in cells and f not in GOALS]
    assert not missing, f"speed figures not in docs/benchmarks.md: {missing}"

"""The seams hold: the training loop, experiments and commands import no environment
package; environments are found through ``rmgeco.registry`` only."""

from __future__ import annotations

import ast
from pathlib import Path

import rmgeco

PACKAGE = Path(rmgeco.__file__).parent
ENVIRONMENT_PACKAGES = ("rmgeco.env", "rmgeco.tasks", "rmgeco.envs")
"""Multi-Taxi's world and tasks, and every other environment package."""
ENV_FREE = ("agents", "experiments", "commands", "core", "rm", "nn")


def environment_imports(source: str) -> list[str]:
    """The modules under an environment package that ``source`` imports (any nesting)."""
    found = []
    for node in ast.walk(ast.parse(source)):
        names = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        found += [
            n for n in names if any(n == p or n.startswith(p + ".") for p in ENVIRONMENT_PACKAGES)
        ]
    return found


def test_the_walker_finds_environment_imports_at_any_depth():
    source = "import os\ndef f():\n    from rmgeco.tasks.settings import SETTINGS\nimport rmgeco.envs.office\n"
    assert sorted(environment_imports(source)) == ["rmgeco.envs.office", "rmgeco.tasks.settings"]
    assert environment_imports("from rmgeco.environment import x\nimport rmgeco.rm") == []


def test_agents_experiments_and_commands_import_no_environment_package():
    offenders = {}
    for package in ENV_FREE:
        for path in sorted((PACKAGE / package).rglob("*.py")):
            found = environment_imports(path.read_text())
            if found:
                offenders[str(path.relative_to(PACKAGE))] = found
    assert offenders == {}
    assert environment_imports((PACKAGE / "registry.py").read_text()) == []

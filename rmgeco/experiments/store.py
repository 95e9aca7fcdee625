"""The results store of one experiment: ``runs/<experiment>/`` (see ``docs/experiments.md``).

Layout: ``manifest.json`` (config, its hash, seeds, context sets, versions, git commit,
creation time); ``units/<file name>.csv`` and ``units/<file name>.done`` (one work unit's
evaluation rows and its done marker); ``blobs/<file name>/<blob>`` (a unit's binary
artifacts); ``evals.csv``, ``metrics.csv`` and ``summary.md``. Every write is a temporary
file in the same folder, then a rename; a unit's marker is written last, so a unit killed
while saving is not done and is redone on resume.

A unit name becomes a file name by replacing each ``/`` with ``__`` and every other character
outside ``A-Z a-z 0-9 . _ + = , -`` with ``_`` (and a leading ``.`` with ``_``). Two names with
the same file name (ignoring case) in one store are refused.

CSV cells: ``None`` is empty, floats are ``repr`` (shortest round trip; ``nan``, ``inf``),
bools ``True``/``False``. :func:`read_table` types them back: empty -> ``None``, then bool,
int, float, else ``str``; the text columns (:data:`TEXT_COLUMNS`) are always ``str``.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import platform
import re
import subprocess
from collections.abc import Callable, Iterable, Mapping, Sequence
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any

from rmgeco.atomic import write_bytes_atomic, write_text_atomic

MANIFEST, EVALS, METRICS, SUMMARY, UNITS, BLOBS = (
    "manifest.json", "evals.csv", "metrics.csv", "summary.md", "units", "blobs",
)  # fmt: skip
EVAL_COLUMNS = ("phase", "variant", "source_size", "sector_size", "seed", "step",
                "context_set", "context", "return", "success", "length")  # fmt: skip
"""The first columns of ``evals.csv``, in order; a row's other keys follow them."""
METRIC_COLUMNS = ("variant", "metric", "statistic", "value")
TEXT_COLUMNS = frozenset({"phase", "variant", "context_set", "metric", "statistic"})
PACKAGES = ("rmgeco", "jax", "flax", "optax", "numpy")
_UNSAFE = re.compile(r"[^A-Za-z0-9._+=,-]")
_BLOB_NAME = re.compile(r"[A-Za-z0-9_+=,-][A-Za-z0-9._+=,-]*")
_INT = re.compile(r"[-+]?[0-9]+")
_FLOAT = re.compile(r"[-+]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][-+]?[0-9]+)?|[-+]?(nan|inf)")


class StoreError(ValueError):
    """A results folder that cannot be used as asked; the message says why and what to do."""


def canonical_json(value: Any) -> str:
    """Sorted keys, no spaces, no NaN: the same value always gives the same text."""
    try:
        return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)
    except (TypeError, ValueError) as error:
        raise StoreError(f"not JSON-able (finite numbers, str, lists, dicts): {error}") from None


def config_hash(config: Mapping[str, Any]) -> str:
    """sha256 (hex) of the config's canonical JSON: what identifies an experiment."""
    return hashlib.sha256(canonical_json(dict(config)).encode()).hexdigest()


def unit_file_name(unit: str) -> str:
    """The file name of a unit (see the module docstring): ``a/b c`` -> ``a__b_c``."""
    if not isinstance(unit, str) or not unit:
        raise StoreError(f"a unit name is a non-empty str, not {unit!r}")
    safe = "__".join(_UNSAFE.sub("_", part) for part in unit.split("/"))
    safe = "_" + safe[1:] if safe.startswith(".") else safe
    if len(safe) > 200:
        raise StoreError(f"unit name longer than 200 characters: {unit!r}")
    return safe


def _version(package: str) -> str | None:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


def package_versions() -> dict[str, str | None]:
    """Installed versions of :data:`PACKAGES` (``None`` where one is not installed)."""
    return {package: _version(package) for package in PACKAGES}


def _git(*args: str) -> str | None:
    env = {**os.environ, "GIT_OPTIONAL_LOCKS": "0"}  # read only: no index refresh
    try:
        done = subprocess.run(["git", *args], cwd=Path(__file__).parent, env=env,
                              capture_output=True, text=True, timeout=10, check=False)  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def git_state() -> tuple[str | None, bool | None]:
    """The commit of the package's checkout and whether tracked files differ from it
    (``None, None`` outside a git checkout or without git)."""
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no") if commit else None
    return commit, (None if status is None else bool(status))


def _cell(value: Any) -> str:
    if hasattr(value, "item") and not isinstance(value, str | bytes):
        value = value.item()  # numpy scalars and 0-d arrays
    if value is None:
        return ""
    if isinstance(value, bool | int | str):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    raise StoreError(f"a table cell is None, bool, int, float or str, not {value!r}")


def _table(rows: Iterable[Mapping[str, Any]], fixed: Sequence[str], what: str) -> str:
    rows = list(rows)
    extras: dict[str, None] = {}
    for index, row in enumerate(rows):
        missing = [column for column in fixed if column not in row]
        if missing:
            raise StoreError(f"{what} row {index} lacks column(s) {missing}: {dict(row)}")
        extras.update((key, None) for key in row if key not in fixed)
    columns = [*fixed, *extras]
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(columns)
    writer.writerows([_cell(row.get(column)) for column in columns] for row in rows)
    return text.getvalue()


def _parse(text: str, column: str) -> Any:
    if column in TEXT_COLUMNS:
        return text
    if text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    if _INT.fullmatch(text):
        return int(text)
    return float(text) if _FLOAT.fullmatch(text) else text


REBUILD = "rebuild it from the units with the study's command and --resume"
"""What to do about a damaged evals.csv or metrics.csv (both are made from the units)."""


def read_table(path: str | os.PathLike[str], advice: str = REBUILD) -> list[dict[str, Any]]:
    """A CSV written by the store as a list of dicts, typed (see the module docstring). A
    file cut short or damaged is a :class:`StoreError` naming it, the row, and ``advice``."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as error:
        raise StoreError(f"{path} is damaged (not UTF-8 text: {error.reason}); {advice}") from None
    reader = csv.DictReader(io.StringIO(text))
    rows = []
    for number, row in enumerate(reader, start=2):  # line 1 is the header
        if None in row or None in row.values():
            fields = len([v for v in row.values() if v is not None])
            raise StoreError(f"{path} is damaged: line {number} has {fields} of "
                             f"{len(reader.fieldnames or ())} fields (cut short?); {advice}")  # fmt: skip
        rows.append({key: _parse(value, key) for key, value in row.items()})
    return rows


DIGESTS = "digests"
"""The manifest's key of its fields' digests (folders written before 2026-12-23 have none)."""


def field_digests(manifest: Mapping[str, Any]) -> dict[str, str]:
    """A short digest of each field that says what a study is: each top-level key of its
    config, its seeds, its context sets; so that an edit by hand is noticed and named."""
    fields = {f"config.{key}": value for key, value in manifest["config"].items()}
    fields |= {"seeds": manifest["seeds"], "context_sets": manifest["context_sets"]}
    return {name: config_hash({"v": value})[:16] for name, value in fields.items()}


def _check_digests(path: Path, manifest: dict[str, Any]) -> None:
    recorded = manifest.get(DIGESTS)
    if recorded is None:
        return
    try:
        now = field_digests(manifest)
    except (KeyError, AttributeError, StoreError):
        raise StoreError(f"{path} is damaged (its config, seeds or context sets are missing or "
                         "not JSON objects); restore it, or run the study into a new --out") from None  # fmt: skip
    changed = sorted(set(now) ^ set(recorded) | {k for k in now if now[k] != recorded.get(k)})
    if changed:
        raise StoreError(f"{path}: {', '.join(changed)} changed after the study wrote it (edited "
                         "by hand?); the results are those of the recorded values: restore "
                         "them, or run the study into a new --out")  # fmt: skip


def _read_json(path: Path, advice: str) -> Any:
    """A JSON file the store wrote; a damaged one is a :class:`StoreError` naming it."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise StoreError(f"{path} is damaged ({error}); {advice}") from None


def differences(old: Mapping[str, Any], new: Mapping[str, Any], prefix: str = "") -> list[str]:
    """The keys whose values differ, nested dicts' as dotted paths (``train.algo.gamma``)."""
    keys = []
    for key in sorted({*old, *new}):
        a, b = old.get(key), new.get(key)
        if isinstance(a, Mapping) and isinstance(b, Mapping):
            keys += differences(a, b, f"{prefix}{key}.")
        elif (key in old) != (key in new) or canonical_json(a) != canonical_json(b):
            keys.append(prefix + key)
    return keys


class ResultsStore:
    """One experiment's folder. Open it with :meth:`open` (to run) or :meth:`load` (to read)."""

    def __init__(self, folder: Path, manifest: dict[str, Any]) -> None:
        self.folder, self.manifest = folder, manifest
        (folder / UNITS).mkdir(exist_ok=True)
        self._names: dict[str, str] = {}  # casefolded file name -> unit name
        for marker in sorted((folder / UNITS).glob("*.done")):
            self._file_name(self._marker(marker)["unit"])

    @classmethod
    def open(
        cls, folder: str | os.PathLike[str], config: Mapping[str, Any], *,
        seeds: Sequence[int] = (), context_sets: Any = None, resume: bool = False,
    ) -> ResultsStore:  # fmt: skip
        """Create the experiment in ``folder`` (absent or empty), or continue it there with
        ``resume`` (same config, seeds and context sets); anything else is refused."""
        folder = Path(folder)
        plain: dict[str, Any] = json.loads(canonical_json(dict(config)))  # tuples -> lists
        seeds, context_sets = (json.loads(canonical_json(v)) for v in (list(seeds), context_sets))
        digest = config_hash(plain)
        if (folder / MANIFEST).exists():
            store = cls.load(folder)
            store._check(plain, digest, {"seeds": seeds, "context_sets": context_sets})
            if not resume:
                raise StoreError(f"{folder} already holds this experiment (config "
                                 f"{digest[:12]}): pass --resume to continue it, or choose "
                                 "another --out")  # fmt: skip
            return store
        if folder.exists() and (not folder.is_dir() or any(
                not p.name.endswith(".tmp") for p in folder.iterdir())):  # fmt: skip
            raise StoreError(f"{folder} exists, is not empty and has no {MANIFEST}: it is not "
                             "a results folder; choose another --out")  # fmt: skip
        folder.mkdir(parents=True, exist_ok=True)
        commit, dirty = git_state()
        manifest = {
            "config_hash": digest, "config": plain, "seeds": seeds,
            "context_sets": context_sets, "versions": package_versions(),
            "python": platform.python_version(), "git_commit": commit, "git_dirty": dirty,
            "created": datetime.now(UTC).isoformat(timespec="seconds"),
        }  # fmt: skip
        manifest[DIGESTS] = field_digests(manifest)
        write_text_atomic(folder / MANIFEST, json.dumps(manifest, indent=2) + "\n")
        return cls(folder, manifest)

    @classmethod
    def load(cls, folder: str | os.PathLike[str]) -> ResultsStore:
        """An existing experiment's store, e.g. for plots and metrics."""
        folder = Path(folder)
        try:
            manifest = _read_json(folder / MANIFEST, "it records the study's config and cannot "
                                  "be rebuilt: restore it, or run the study into a new --out")  # fmt: skip
        except FileNotFoundError:
            raise StoreError(f"{folder} has no {MANIFEST}: not a results folder") from None
        if not isinstance(manifest, dict):
            raise StoreError(f"{folder / MANIFEST} is damaged (not a JSON object)")
        _check_digests(folder / MANIFEST, manifest)
        return cls(folder, manifest)

    @staticmethod
    def _marker(path: Path) -> dict[str, Any]:
        marker = _read_json(path, f"remove it and {path.with_suffix('.csv').name} to redo the unit")
        if not isinstance(marker, dict) or "unit" not in marker:
            raise StoreError(f"{path} is damaged (no unit name); remove it and "
                             f"{path.with_suffix('.csv').name} to redo the unit")  # fmt: skip
        return marker

    def _check(self, config: dict[str, Any], digest: str, others: dict[str, Any]) -> None:
        if digest != self.manifest["config_hash"]:
            keys = differences(self.manifest["config"], config)
            problem = f"config keys that differ: {', '.join(keys)}"
        else:
            keys = [key for key, value in others.items()
                    if canonical_json(value) != canonical_json(self.manifest.get(key))]  # fmt: skip
            problem = f"same config, but differing {' and '.join(keys)}"
        if keys:
            raise StoreError(f"{self.folder} holds another experiment (config "
                             f"{self.manifest['config_hash'][:12]}; {problem}); it is never "
                             "overwritten: choose another --out")  # fmt: skip

    def _file_name(self, unit: str) -> str:
        safe = unit_file_name(unit)
        other = self._names.setdefault(safe.casefold(), unit)
        if other != unit:
            raise StoreError(f"unit names {other!r} and {unit!r} have the same file name "
                             f"{safe!r} in {self.folder}; rename one")  # fmt: skip
        return safe

    def _paths(self, unit: str) -> tuple[Path, Path]:
        safe = self._file_name(unit)
        return self.folder / UNITS / f"{safe}.csv", self.folder / UNITS / f"{safe}.done"

    def is_done(self, unit: str) -> bool:
        """Whether ``unit`` was saved completely (its rows and its done marker)."""
        table, marker = self._paths(unit)
        return marker.exists() and table.exists()

    def done_units(self) -> list[str]:
        """The names of the done units, sorted."""
        names = (self._marker(m)["unit"] for m in (self.folder / UNITS).glob("*.done"))
        return sorted(name for name in names if self.is_done(name))

    def save_unit(
        self, unit: str, rows: Iterable[Mapping[str, Any]],
        extra_files: Mapping[str, bytes] | None = None,
        seconds: Mapping[str, float] | None = None,
    ) -> None:  # fmt: skip
        """Save a unit's evaluation rows (each with every :data:`EVAL_COLUMNS` key; values
        may be ``None``) and its blobs (``extra_files``: name -> bytes), then mark it done;
        ``seconds`` (e.g. ``wall``, ``compile``) go into the done marker."""
        if self.is_done(unit):
            raise StoreError(f"unit {unit!r} is already done in {self.folder}; results are "
                             "never overwritten")  # fmt: skip
        text = _table(rows, EVAL_COLUMNS, f"unit {unit!r}: evaluation")
        for name, data in (extra_files or {}).items():
            self._write_blob(unit, name, data)
        table, marker = self._paths(unit)
        write_text_atomic(table, text)
        digest = hashlib.sha256(text.encode()).hexdigest()
        done: dict[str, Any] = {"unit": unit, "csv_sha256": digest,
                                "blobs": sorted(extra_files or {})}  # fmt: skip
        if seconds is not None:
            done["seconds"] = {k: round(float(v), 3) for k, v in seconds.items()}
        write_text_atomic(marker, json.dumps(done, indent=2) + "\n")  # last: done

    def unit_seconds(self) -> dict[str, dict[str, float]]:
        """The ``seconds`` each done unit recorded (units saved without them are left out)."""
        out = {}
        for marker in sorted((self.folder / UNITS).glob("*.done")):
            done = self._marker(marker)
            if "seconds" in done and self.is_done(done["unit"]):
                out[done["unit"]] = done["seconds"]
        return out

    def _blob_path(self, unit: str, name: str) -> Path:
        if not isinstance(name, str) or not _BLOB_NAME.fullmatch(name):
            raise StoreError(f"a blob name is a plain file name ({_BLOB_NAME.pattern}), "
                             f"not {name!r}")  # fmt: skip
        return self.folder / BLOBS / self._file_name(unit) / name

    def _write_blob(self, unit: str, name: str, data: bytes) -> None:
        path = self._blob_path(unit, name)
        path.parent.mkdir(parents=True, exist_ok=True)
        write_bytes_atomic(path, bytes(data))

    def save_blob(self, unit: str, name: str, data: bytes) -> None:
        """Save a binary artifact of an unfinished unit (e.g. a source agent's best params);
        save blobs before :meth:`save_unit` (or pass them as its ``extra_files``)."""
        if self.is_done(unit):
            raise StoreError(f"unit {unit!r} is already done in {self.folder}; its blobs are "
                             "never overwritten: pass them to save_unit")  # fmt: skip
        self._write_blob(unit, name, data)

    def load_blob(self, unit: str, name: str) -> bytes:
        """A blob saved with :meth:`save_blob` or as one of :meth:`save_unit`'s files."""
        path = self._blob_path(unit, name)
        if not path.exists():
            raise StoreError(f"no blob {name!r} of unit {unit!r} in {self.folder}")
        return path.read_bytes()

    def decode_blob(self, unit: str, name: str, decode: Callable[[bytes], Any]) -> Any:
        """``decode(load_blob(unit, name))``; a blob that does not decode (cut short,
        overwritten) is a :class:`StoreError` naming it and how to redo its unit."""
        data = self.load_blob(unit, name)
        try:
            return decode(data)
        except (ValueError, TypeError, KeyError) as error:  # msgpack's and flax's words
            table, marker = self._paths(unit)
            raise StoreError(f"{self._blob_path(unit, name)} is damaged ({error}); remove "
                             f"{table.name}, {marker.name} and the blob's folder to redo the "
                             f"unit {unit!r}") from None  # fmt: skip

    def write_evals(self) -> Path:
        """Rebuild ``evals.csv`` from the done units: units sorted by name, each unit's rows
        in its order; columns :data:`EVAL_COLUMNS`, then the others in first-seen order."""
        write_text_atomic(self.folder / EVALS, self._evals_text())
        return self.folder / EVALS

    def _evals_text(self) -> str:
        """The text of ``evals.csv`` as the done units make it (each checked against the
        checksum in its marker)."""
        tables = [list(csv.DictReader(io.StringIO(self._unit_text(unit))))
                  for unit in self.done_units()]  # fmt: skip
        return _table([row for rows in tables for row in rows], EVAL_COLUMNS, EVALS)

    def _unit_text(self, unit: str) -> str:
        table, marker = self._paths(unit)
        data = table.read_bytes()
        if hashlib.sha256(data).hexdigest() != self._marker(marker).get("csv_sha256"):
            raise StoreError(f"{table} differs from what was saved (cut short or edited?); "
                             f"remove it and {marker.name} to redo the unit")  # fmt: skip
        return data.decode("utf-8")

    def read_unit(self, unit: str) -> list[dict[str, Any]]:
        """A done unit's evaluation rows, typed (see :func:`read_table`), once its file is
        checked against the checksum in its done marker."""
        if not self.is_done(unit):
            raise StoreError(f"unit {unit!r} is not done in {self.folder}")
        table, marker = self._paths(unit)
        rows = read_table(table, f"remove it and {marker.name} to redo the unit")
        self._unit_text(unit)  # after read_table, which names a file that is not UTF-8
        return rows

    def read_evals(self) -> list[dict[str, Any]]:
        """``evals.csv`` as typed rows (see :func:`read_table`), once checked to hold what
        the done units make: a file cut short at a line's end, or edited, is refused rather
        than read as a part of the study."""
        rows = read_table(self.folder / EVALS)
        if (self.folder / EVALS).read_text(encoding="utf-8") != self._evals_text():
            raise StoreError(f"{self.folder / EVALS} does not hold the rows of the done units "
                             f"(cut short or edited?); {REBUILD}")  # fmt: skip
        return rows

    def write_metrics(self, rows: Iterable[Mapping[str, Any]]) -> Path:
        """``metrics.csv``: one row per variant, metric, statistic (with ``value``), plus any
        other columns, in first-seen order."""
        write_text_atomic(self.folder / METRICS, _table(rows, METRIC_COLUMNS, METRICS))
        return self.folder / METRICS

    def read_metrics(self) -> list[dict[str, Any]]:
        return read_table(self.folder / METRICS)

    def write_summary(self, text: str) -> Path:
        """``summary.md``."""
        write_text_atomic(self.folder / SUMMARY, text)
        return self.folder / SUMMARY

"""Safe file output shared by runs, sweeps and scans.

* :func:`jsonable`: the one JSON sanitiser (numpy scalars and arrays to Python, nan and
  inf to None, tuples to lists, objects with ``to_dict`` through it, dataclasses as dicts).
* :func:`write_text_atomic`, :func:`write_csv_atomic`, :func:`write_field`: written to a
  temporary file in the same directory and moved into place with :func:`os.replace`, so
  a reader (or a resumed run after a kill) sees the old file or the new one, never half.
* :func:`read_field`: a field written by :func:`write_field` and its time.
* :func:`settings_digest`: the settings hash of the default output directories.
* :func:`claim_output_dir`: the one rule for reusing a directory: the same kind of
  result with the same settings (a resume), or an empty directory; nothing else.
* :class:`Journal`: an append-only JSON-lines log, flushed and fsynced row by row; on
  opening, a last line cut short by a kill is removed, so the next row starts on a line
  of its own.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import json
import math
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import h5py
import numpy as np
from pde import ScalarField

__all__ = [
    "Journal",
    "claim_output_dir",
    "jsonable",
    "prepare_output_dir",
    "read_field",
    "read_field_attrs",
    "settings_digest",
    "write_csv_atomic",
    "write_field",
    "write_figure",
    "write_json_atomic",
    "write_text_atomic",
]

#: HDF5 attribute holding the simulated time of a stored field.
TIME_ATTRIBUTE = "gsh_t"


def jsonable(obj: Any) -> Any:
    """A JSON-ready copy of ``obj`` (see the module docstring)."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, Path):
        return str(obj)
    if hasattr(obj, "to_dict"):
        return jsonable(obj.to_dict())
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return jsonable(dataclasses.asdict(obj))
    return str(obj)


def _tmp_path(path: Path) -> Path:
    return path.with_name(f".{path.name}.tmp{os.getpid()}")


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    path = Path(path)
    tmp = _tmp_path(path)
    tmp.write_text(text)
    os.replace(tmp, path)


def settings_digest(settings: Any) -> str:
    """Eight hex digits that identify ``settings`` (through :func:`jsonable`, key order
    ignored): the suffix of the default output directories."""
    text = json.dumps(jsonable(settings), sort_keys=True)
    return hashlib.sha1(text.encode()).hexdigest()[:8]


def write_json_atomic(path: str | os.PathLike, obj: Any) -> None:
    """Write ``jsonable(obj)`` as indented JSON, atomically."""
    write_text_atomic(path, json.dumps(jsonable(obj), indent=2, allow_nan=False) + "\n")


def write_csv_atomic(
    path: str | os.PathLike, rows: Iterable[dict[str, Any]], columns: Sequence[str]
) -> None:
    """Write rows (dicts) as CSV with a header; missing or None values are empty."""
    path = Path(path)
    tmp = _tmp_path(path)
    with tmp.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(columns), extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({c: "" if row.get(c) is None else row.get(c) for c in columns})
    os.replace(tmp, path)


def write_figure(fig: Any, path: str | os.PathLike, *, dpi: float | str = "figure") -> None:
    """Save a matplotlib figure atomically (format from the suffix of ``path``), at the
    figure's own dpi unless ``dpi`` is given."""
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp{os.getpid()}{path.suffix}")
    fig.savefig(tmp, dpi=dpi, bbox_inches="tight")
    os.replace(tmp, path)


def write_field(
    state: Any, path: str | os.PathLike, t: float, attrs: dict[str, float] | None = None
) -> None:
    """Write a py-pde field with its time (HDF5 attribute ``gsh_t``) and optional
    numeric attributes (stored as ``gsh_<name>``), atomically."""
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp{os.getpid()}.h5")
    state.to_file(str(tmp))
    with h5py.File(tmp, "a") as fh:
        fh.attrs[TIME_ATTRIBUTE] = float(t)
        for key, value in (attrs or {}).items():
            fh.attrs[f"gsh_{key}"] = float(value)
    os.replace(tmp, path)


def read_field(path: str | os.PathLike) -> tuple[Any, float]:
    """Read a field written by :func:`write_field`: ``(ScalarField, t)``."""
    state = ScalarField.from_file(str(path))
    with h5py.File(path, "r") as fh:
        t = float(fh.attrs.get(TIME_ATTRIBUTE, 0.0))
    return state, t


def read_field_attrs(path: str | os.PathLike) -> dict[str, float]:
    """The numeric attributes given to :func:`write_field` (without the ``gsh_`` prefix)."""
    with h5py.File(path, "r") as fh:
        return {
            k[4:]: float(v)
            for k, v in fh.attrs.items()
            if k.startswith("gsh_") and k != TIME_ATTRIBUTE
        }


def prepare_output_dir(path: str | os.PathLike, *, create_parents: bool = False) -> Path:
    """Create (or accept) an output directory; ValueError with one line otherwise.

    Refuses a path that is a file, a directory that cannot be created or written, and,
    unless ``create_parents``, a path whose parent directory does not exist (a typo
    there would otherwise scatter runs into new directories).
    """
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise ValueError(f"the output path {str(out)!r} is a file, not a directory")
    if not out.exists():
        parent = out.parent
        blocking = next((p for p in (parent, *parent.parents) if p.exists()), None)
        if blocking is not None and not blocking.is_dir():
            raise ValueError(
                f"cannot create the output directory {str(out)!r}: {str(blocking)!r} is a "
                "file, not a directory"
            )
        if not create_parents and not parent.is_dir():
            raise ValueError(
                f"the parent directory {str(parent)!r} of the output directory does not "
                "exist (create it first, or choose another path)"
            )
        try:
            out.mkdir(parents=create_parents, exist_ok=True)
        except OSError as err:
            raise ValueError(
                f"cannot create the output directory {str(out)!r}: {err.strerror or err}"
            ) from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise ValueError(f"the output directory {str(out)!r} is not writable")
    return out


def claim_output_dir(
    out: Path, name: str, kind: str, settings: Any, extra: dict[str, Any] | None = None
) -> dict[str, Any] | None:
    """Make ``out`` the directory of one result: ``kind`` ('run', 'sweep', ...) with these
    ``settings``, recorded in ``out/name`` as ``{"kind", "settings", **extra}``.

    Returns the previous record when ``out`` already holds this kind with the same
    settings (the caller may resume), None for an empty directory. Raises ValueError,
    naming the directory, when it holds another kind of result, the same kind with
    other settings (and which settings differ), or files without such a record (hidden
    files are ignored), so that no command overwrites another's files or a user's.
    """
    path = out / name
    mine = jsonable(settings)
    if path.is_file():
        try:
            old = json.loads(path.read_text())
            old_kind, old_settings = old["kind"], old["settings"]
        except (json.JSONDecodeError, KeyError, TypeError):
            raise ValueError(
                f"{str(path)!r} is not a {kind} record of this version (or not one at "
                "all); choose another output directory"
            ) from None
        if old_kind != kind:
            raise ValueError(
                f"{str(out)!r} holds a {old_kind}, not a {kind}; choose another output directory"
            )
        if old_settings != mine:
            diff = ""
            if isinstance(old_settings, dict) and isinstance(mine, dict):
                keys = sorted(
                    k for k in {*old_settings, *mine} if old_settings.get(k) != mine.get(k)
                )
                diff = f" (differs in: {', '.join(keys)})"
            raise ValueError(
                f"{str(out)!r} holds a {kind} with other settings{diff}; choose another "
                "output directory, or delete it to start afresh"
            )
    else:
        old = None
        found = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
        if found:
            shown = ", ".join(found[:4]) + (", ..." if len(found) > 4 else "")
            raise ValueError(
                f"{str(out)!r} holds files ({shown}) but no {name} of a {kind}; choose "
                "another output directory (or an empty one)"
            )
    write_json_atomic(path, {"kind": kind, "settings": mine, **(extra or {})})
    return old


class Journal:
    """Append-only JSON-lines file of result rows (dicts).

    Args:
        path: the file (created on the first :meth:`append`).

    Opening repairs a file whose last line was cut short by a kill: the partial line is
    truncated away, so that it neither hides the rows after it nor gets the next row
    glued to it. :meth:`rows` skips lines that are not JSON objects.
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self._repair()

    def _repair(self) -> None:
        if not self.path.is_file():
            return
        raw = self.path.read_bytes()
        if raw and not raw.endswith(b"\n"):
            cut = raw.rfind(b"\n") + 1
            with self.path.open("r+b") as fh:
                fh.truncate(cut)

    def rows(self) -> list[dict[str, Any]]:
        """All complete rows, in file order."""
        if not self.path.is_file():
            return []
        out = []
        for line in self.path.read_text().splitlines():
            if not line.strip():
                continue
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(row, dict):
                out.append(row)
        return out

    def append(self, row: dict[str, Any]) -> None:
        """Append one row and force it to disk."""
        with self.path.open("a") as fh:
            fh.write(json.dumps(jsonable(row), allow_nan=False) + "\n")
            fh.flush()
            os.fsync(fh.fileno())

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
* :class:`DirectoryLock`: one writer per output directory (an exclusive ``flock`` on a
  hidden lock file holding the writer's PID); a second command is refused at once.
* :class:`Generation` and :func:`recover_output_dir`: files that belong together are
  written as one generation (staged, fsynced, renamed, then ``manifest.json``), so that
  after a kill at any instant the directory holds the previous generation or the new
  one, never a mix; :func:`recover_output_dir` completes a commit a kill cut short and
  removes the temporary files of writes that were cut short.
* :func:`read_json_record`, :func:`read_csv_rows`, :func:`read_field`: files read back,
  with one-line ValueErrors naming a damaged file and what to do about it.
* :class:`CannotWriteError` and :func:`writes_to`: a full disk or a permission error
  while writing becomes one error naming the directory (exit status 4).
* :func:`write_point`: the fault-injection hook of the tests (environment variable
  :data:`FAULT_ENV`), called at every write point.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import errno
import fcntl
import hashlib
import io
import itertools
import json
import logging
import math
import os
import re
import shutil
import signal
import time
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

import h5py
import numpy as np
from pde import ScalarField

__all__ = [
    "FAULT_ENV",
    "LOCK_FILE",
    "MANIFEST",
    "CannotWriteError",
    "DirectoryLock",
    "FieldSeries",
    "Generation",
    "Journal",
    "claim_output_dir",
    "jsonable",
    "prepare_output_dir",
    "read_csv_rows",
    "read_field",
    "read_field_attrs",
    "read_json_record",
    "read_manifest",
    "read_series_frame",
    "read_series_times",
    "recover_output_dir",
    "settings_digest",
    "write_csv_atomic",
    "write_field",
    "write_figure",
    "write_json_atomic",
    "write_point",
    "write_text_atomic",
    "writes_to",
]

_logger = logging.getLogger(__name__)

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


# ---------------------------------------------------------------------- write points
#: Fault injection for tests: ``"kill@N"`` kills this process with SIGKILL at its Nth
#: write point, ``"enospc@N"`` raises "No space left on device" there, ``"eacces@N"``
#: "Permission denied". Write points are counted from 1 per process
#: (:func:`reset_write_points` restarts the count).
FAULT_ENV = "GSH_PYPDE_FAULT"

_write_counter = itertools.count(1)
_FAULTS = {"enospc": errno.ENOSPC, "eacces": errno.EACCES}


def reset_write_points() -> None:
    """Count write points from 1 again (for a test's forked child process)."""
    global _write_counter
    _write_counter = itertools.count(1)


def write_point(label: str) -> int:
    """One write point passed (a file written, renamed or a record committed): its
    number. Under :data:`FAULT_ENV` the chosen point kills the process or raises."""
    n = next(_write_counter)
    spec = os.environ.get(FAULT_ENV)
    if spec:
        action, _, at = spec.partition("@")
        if at.strip().isdigit() and int(at) == n:
            if action == "kill":
                os.kill(os.getpid(), signal.SIGKILL)
            code = _FAULTS.get(action, errno.EIO)
            raise OSError(code, f"{os.strerror(code)} (injected at write point {n}: {label})")
    return n


# ---------------------------------------------------------------------- atomic writes
#: temporary files of this module: ``.<name>.tmp<pid>[<suffix>]``
_TMP_PATTERN = re.compile(r"^\..+\.tmp\d+(\.\w+)?$")


def _tmp_path(path: Path) -> Path:
    return path.with_name(f".{path.stem}.tmp{os.getpid()}{path.suffix}")


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def _atomic(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success it is fsynced and moved
    onto ``path``, on failure removed."""
    path = Path(path)
    tmp = _tmp_path(path)
    try:
        yield tmp
        _fsync_file(tmp)
        write_point(f"wrote {path.name}")
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _write_bytes(fh_path: Path, data: bytes) -> None:
    with open(fh_path, "wb") as fh:
        fh.write(data)


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` atomically (temporary file, fsync, rename)."""
    with _atomic(path) as tmp:
        _write_bytes(tmp, text.encode())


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
    buf = io.StringIO(newline="")
    writer = csv.DictWriter(buf, fieldnames=list(columns), extrasaction="ignore")
    writer.writeheader()
    for row in rows:
        writer.writerow({c: "" if row.get(c) is None else row.get(c) for c in columns})
    write_text_atomic(path, buf.getvalue())


def write_figure(fig: Any, path: str | os.PathLike, *, dpi: float | str = "figure") -> None:
    """Save a matplotlib figure atomically (format from the suffix of ``path``), at the
    figure's own dpi unless ``dpi`` is given."""
    buf = io.BytesIO()
    fig.savefig(buf, format=Path(path).suffix.lstrip(".") or "png", dpi=dpi, bbox_inches="tight")
    with _atomic(path) as tmp:
        _write_bytes(tmp, buf.getvalue())


def write_field(
    state: Any, path: str | os.PathLike, t: float, attrs: dict[str, float] | None = None
) -> None:
    """Write a py-pde field with its time (HDF5 attribute ``gsh_t``) and optional
    numeric attributes (stored as ``gsh_<name>``), atomically.

    The HDF5 file is built in memory and written as bytes, so that a full disk gives an
    ordinary OSError (the HDF5 library itself does not always survive one)."""
    buf = io.BytesIO()
    with h5py.File(buf, "w") as fh:
        state._write_hdf_dataset(fh)  # what ScalarField.to_file writes
        fh.attrs[TIME_ATTRIBUTE] = float(t)
        for key, value in (attrs or {}).items():
            fh.attrs[f"gsh_{key}"] = float(value)
    with _atomic(path) as tmp:
        _write_bytes(tmp, buf.getvalue())


# ---------------------------------------------------------------------- growing series
#: Size of one chunk of a field series, in bytes: whole rows of one frame (HDF5 chunks
#: must stay below 4 GiB; a few MiB read and write at full speed).
SERIES_CHUNK_BYTES = 4 << 20
#: Data type of the frames of a series (pictures and analysis: 7 digits are plenty;
#: the checkpoint keeps the full state).
SERIES_DTYPE = np.float32


class FieldSeries:
    """Frames of a field appended to one HDF5 file that readers may open while it grows.

    Layout: dataset ``u`` of shape ``(frames, *grid shape)`` (:data:`SERIES_DTYPE`,
    chunks of whole rows of one frame, about :data:`SERIES_CHUNK_BYTES`) carrying
    py-pde's field attributes (grid, class, label: :func:`read_series_frame` rebuilds
    each frame as a :class:`~pde.ScalarField`), and dataset ``t`` of the frames' times.

    Unlike the files of a :class:`Generation`, which are replaced whole, this file
    grows in place: it is written in HDF5's single-writer/multiple-reader (SWMR) mode,
    in which the library orders its writes so that the file is readable at every
    instant. A frame counts once its time is in ``t``: its data is written and flushed
    before ``t`` grows by one, and the file is fsynced after each frame. After a kill
    (at any instant) a reader that opens the file with ``swmr=True`` finds ``len(t)``
    complete frames; ``u`` may hold one more, partly written, which readers ignore
    (:func:`read_series_times`, :func:`read_series_frame`). A file whose writer was
    killed is still marked as open for writing, so only SWMR readers open it; a run
    resumed from its checkpoint at ``t_start`` rewrites it (via a temporary file and a
    rename) with the frames up to ``t_start`` and goes on appending, and a run that
    ends closes it, after which any HDF5 reader opens it.

    Args:
        path: the file.
        field: a field on the grid of the series (its attributes are stored).
        keep_until: None (a new file), or resume: keep the frames of an existing file at
            times <= ``keep_until`` (a missing or unreadable file starts afresh).
    """

    def __init__(self, path: str | os.PathLike, field: Any, *, keep_until: float | None = None):
        self.path = Path(path)
        shape = tuple(field.data.shape)
        kept = self._kept_frames(keep_until) if keep_until is not None else 0
        tmp = _tmp_path(self.path)
        fh = h5py.File(tmp, "w", libver="latest")
        try:
            row = int(np.prod(shape[1:], dtype=np.int64)) * np.dtype(SERIES_DTYPE).itemsize
            rows = max(1, min(shape[0], SERIES_CHUNK_BYTES // max(row, 1)))
            self._u = fh.create_dataset(
                "u",
                shape=(0, *shape),
                maxshape=(None, *shape),
                chunks=(1, rows, *shape[1:]),
                dtype=SERIES_DTYPE,
            )
            for key, value in field.attributes_serialized.items():
                self._u.attrs[key] = value
            self._t = fh.create_dataset(
                "t", shape=(0,), maxshape=(None,), chunks=(256,), dtype=np.float64
            )
            self._t.attrs["frames"] = "the frames of u are those with a time here"
            if kept:
                self._copy_kept(kept)
            fh.swmr_mode = True
        except BaseException:
            fh.close()
            tmp.unlink(missing_ok=True)
            raise
        self._fh = fh
        self._sync()
        os.replace(tmp, self.path)
        _fsync_dir(self.path.parent)
        self.count = kept
        self.last_t = float(self._t[kept - 1]) if kept else -math.inf

    def _kept_frames(self, keep_until: float) -> int:
        """How many leading frames of the existing file have times <= keep_until."""
        if not self.path.is_file():
            return 0
        try:
            with h5py.File(self.path, "r", libver="latest", swmr=True) as old:
                times = np.asarray(old["t"][:])
        except Exception as err:  # noqa: BLE001 - h5py raises many kinds
            _logger.warning("%s is not readable (%s): the series starts afresh",
                            self.path, _first_line(err))  # fmt: skip
            return 0
        return int(np.searchsorted(times, keep_until, side="right"))

    def _copy_kept(self, kept: int) -> None:
        with h5py.File(self.path, "r", libver="latest", swmr=True) as old:
            self._u.resize(kept, axis=0)
            self._t.resize(kept, axis=0)
            for i in range(kept):
                self._u[i] = old["u"][i]
            self._t[:] = old["t"][:kept]

    def _sync(self) -> None:
        self._fh.flush()
        os.fsync(self._fh.id.get_vfd_handle())

    def append(self, field: Any, t: float) -> bool:
        """Append the frame ``field`` at time ``t``; False (nothing written) if ``t`` is
        not after the last frame's time."""
        if t <= self.last_t:
            return False
        n = self.count
        self._u.resize(n + 1, axis=0)
        self._u[n] = field.data
        self._u.flush()
        self._t.resize(n + 1, axis=0)
        self._t[n] = float(t)
        self._t.flush()
        self._sync()
        self.count, self.last_t = n + 1, float(t)
        return True

    def close(self) -> None:
        """Close the file (after which it is an ordinary HDF5 file)."""
        if self._fh.id.valid:
            self._fh.close()

    def __enter__(self) -> FieldSeries:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _open_series(path: str | os.PathLike) -> h5py.File:
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"the series file {str(p)!r} does not exist")
    try:
        return h5py.File(p, "r", libver="latest", swmr=True)
    except Exception as err:  # noqa: BLE001 - h5py raises many kinds
        raise damaged(p, f"not a readable series file: {_first_line(err)}") from None


def read_series_times(path: str | os.PathLike) -> np.ndarray:
    """Times of the complete frames of a :class:`FieldSeries` file, also while a run
    writes it or after it was killed."""
    with _open_series(path) as fh:
        return np.asarray(fh["t"][:], dtype=float)


def read_series_frame(path: str | os.PathLike, index: int = -1) -> tuple[Any, float]:
    """Frame ``index`` (negative: from the last complete one) of a :class:`FieldSeries`
    file as ``(ScalarField, t)``; ValueError for an index outside the complete frames."""
    with _open_series(path) as fh:
        times = np.asarray(fh["t"][:], dtype=float)
        n = len(times)
        if not -n <= index < n:
            raise ValueError(f"frame index {index} is outside the {n} complete frames of {path}")
        ds = fh["u"]
        attrs = dict(ds.attrs)
        field_cls = ScalarField._subclasses[json.loads(attrs.pop("class"))]
        attrs = field_cls.unserialize_attributes(attrs)
        data = np.asarray(ds[index % n], dtype=float)
        return field_cls.from_state(attrs, data=data), float(times[index])


# ---------------------------------------------------------------------- reading back
def damaged(path: str | os.PathLike, what: str, fix: str | None = None) -> ValueError:
    """The one-line error of a damaged file: which, what is wrong, what to do."""
    advice = fix or "move it away, or delete the directory to start afresh"
    return ValueError(f"{str(path)!r} is damaged ({what}): {advice}")


def read_field(path: str | os.PathLike) -> tuple[Any, float]:
    """Read a field written by :func:`write_field`: ``(ScalarField, t)``.

    ValueError naming the file when it is missing, truncated or not such a field."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"the field file {str(p)!r} does not exist")
    try:
        state = ScalarField.from_file(str(p))
        with h5py.File(p, "r") as fh:
            t = float(fh.attrs.get(TIME_ATTRIBUTE, 0.0))
    except Exception as err:  # noqa: BLE001 - h5py and py-pde raise many kinds
        raise damaged(p, f"not a readable field file: {_first_line(err)}") from None
    if not isinstance(state, ScalarField) or not math.isfinite(t):
        raise damaged(p, "not a scalar field with a finite time")
    return state, t


def read_field_attrs(path: str | os.PathLike) -> dict[str, float]:
    """The numeric attributes given to :func:`write_field` (without the ``gsh_`` prefix)."""
    try:
        with h5py.File(path, "r") as fh:
            return {
                k[4:]: float(v)
                for k, v in fh.attrs.items()
                if k.startswith("gsh_") and k != TIME_ATTRIBUTE
            }
    except Exception as err:  # noqa: BLE001 - h5py raises many kinds
        raise damaged(path, f"not a readable field file: {_first_line(err)}") from None


def _first_line(err: BaseException) -> str:
    text = str(err).strip().splitlines()
    return f"{type(err).__name__}: {text[0]}" if text else type(err).__name__


def read_json_record(path: str | os.PathLike, fix: str | None = None) -> dict[str, Any]:
    """A JSON object from ``path``; ValueError naming the file when it is not one."""
    p = Path(path)
    try:
        obj = json.loads(p.read_bytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise damaged(p, f"not JSON: {_first_line(err)}", fix) from None
    if not isinstance(obj, dict):
        raise damaged(p, f"a JSON {type(obj).__name__}, not an object", fix)
    return obj


def read_csv_rows(
    path: str | os.PathLike, columns: Sequence[str], fix: str | None = None
) -> list[dict[str, float]]:
    """Rows of a numeric CSV file with at least ``columns`` (empty cells: nan);
    ValueError naming the file, the line and the column of a bad cell."""
    p = Path(path)
    try:
        text = p.read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        raise damaged(p, "not a text file", fix) from None
    reader = csv.DictReader(io.StringIO(text, newline=""))
    missing = [c for c in columns if c not in (reader.fieldnames or [])]
    if missing:
        raise damaged(p, f"no column(s) {', '.join(missing)} in its header", fix)
    rows = []
    for row in reader:
        try:
            rows.append({k: float(v) if v != "" else math.nan for k, v in row.items()})
        except (TypeError, ValueError):
            raise damaged(p, f"line {reader.line_num} is not a row of numbers", fix) from None
    return rows


# ---------------------------------------------------------------------- directories
def prepare_output_dir(path: str | os.PathLike, *, create_parents: bool = False) -> Path:
    """Create (or accept) an output directory; ValueError with one line otherwise.

    Refuses a path that is a file, a directory that cannot be created or written, and,
    unless ``create_parents``, a path whose parent directory does not exist (a typo
    there would otherwise scatter runs into new directories).
    """
    if not isinstance(path, (str, os.PathLike)):
        raise ValueError(f"out must be a directory path (a str or Path), got {path!r}")
    out = Path(path)
    if out.is_symlink() and not out.exists():
        raise ValueError(
            f"the output path {str(out)!r} is a symbolic link to {os.readlink(out)!r}, which "
            "does not exist (create its target, or choose another path)"
        )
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
        fix = "move it away, or choose another output directory"
        old = read_json_record(path, fix)
        if "kind" not in old or "settings" not in old:
            raise damaged(path, f"not a {kind} record of this version", fix)
        old_kind, old_settings = old["kind"], old["settings"]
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


# ---------------------------------------------------------------------- one writer
#: The lock file of an output directory (hidden: :func:`claim_output_dir` ignores it).
LOCK_FILE = ".gsh-pypde.lock"


#: how long a refused command waits for the lock's holder to write its PID (it writes
#: it right after taking the lock; under load that can take a few milliseconds)
LOCK_PID_WAIT = 0.5


def _lock_holder(fd: int) -> str:
    """The PID recorded in a lock file held by another process ('' if none appears)."""
    deadline = time.monotonic() + LOCK_PID_WAIT
    while True:
        holder = os.pread(fd, 32, 0).decode(errors="replace").strip()
        if holder.isdigit() or time.monotonic() > deadline:
            return holder
        time.sleep(0.01)


class DirectoryLock:
    """One writer per output directory: an exclusive ``fcntl.flock`` on ``LOCK_FILE``.

    Args:
        out: the directory (it must exist).

    Entering takes the lock or raises ValueError at once, naming the PID that holds it.
    The kernel releases a flock when its holder dies, so the lock of a killed command
    is taken over by the next one (the file only records the PID for the message).
    Leaving removes the lock file and releases the lock. Two locks on one directory
    exclude each other also within one process (each opens the file anew).
    """

    def __init__(self, out: str | os.PathLike):
        self.out = Path(out)
        self.path = self.out / LOCK_FILE
        self._fd: int | None = None

    def acquire(self) -> None:
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _lock_holder(fd)
                os.close(fd)
                who = f"PID {holder}" if holder.isdigit() else "another process"
                raise ValueError(
                    f"the output directory {str(self.out)!r} is in use by another command "
                    f"({who}); wait until it ends, or choose another output directory"
                ) from None
            try:  # its previous holder may have removed the file between open and flock
                st, mine = os.stat(self.path), os.fstat(fd)
                same = (st.st_dev, st.st_ino) == (mine.st_dev, mine.st_ino)
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        old = os.pread(fd, 32, 0).decode(errors="replace").strip()
        if old:
            _logger.info("%s: took over the lock of PID %s, which has ended", self.out, old)
        with contextlib.suppress(OSError):  # a full disk: the lock holds all the same
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._fd = fd

    def release(self) -> None:
        if self._fd is None:
            return
        with contextlib.suppress(OSError):
            os.unlink(self.path)
        os.close(self._fd)
        self._fd = None

    def __enter__(self) -> DirectoryLock:
        self.acquire()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.release()


# ---------------------------------------------------------------------- generations
#: The record of the current generation of an output directory, written last.
MANIFEST = "manifest.json"
_PENDING = ".manifest.pending.json"
_STAGING = ".staging-"
_stage_counter = itertools.count()


def read_manifest(out: str | os.PathLike) -> dict[str, Any]:
    """The manifest of ``out`` (empty before the first generation)."""
    path = Path(out) / MANIFEST
    return read_json_record(path) if path.is_file() else {}


class Generation:
    """Files written together: all of them or none become the directory's current state.

    Usage::

        with Generation(out, remove=["summary.json"]) as gen:
            write_field(state, gen.path("checkpoint.h5"), t)
            write_csv_atomic(gen.path("timeseries.csv"), rows, columns)
            gen.commit({"t": t})

    Files are written (and fsynced) into a hidden staging directory. :meth:`commit`
    writes the pending record (the commit point), moves the files into place, removes
    the files of ``remove`` (outputs of an earlier generation that the new one makes
    stale), writes :data:`MANIFEST` with the generation's number, files and ``record``,
    and then drops the pending record. A kill before the commit point leaves the old
    generation (the staging directory is removed by :func:`recover_output_dir`); a kill
    after it is completed by :func:`recover_output_dir`. Leaving the block with an
    exception before the commit removes the staged files.
    """

    def __init__(self, out: str | os.PathLike, *, remove: Sequence[str] = ()):
        self.out = Path(out)
        self.staging = self.out / f"{_STAGING}{os.getpid()}-{next(_stage_counter)}"
        self.remove = list(remove)
        self._names: list[str] = []
        self._committed = False

    def __enter__(self) -> Generation:
        self.staging.mkdir()
        return self

    def path(self, name: str) -> Path:
        """Where to write the file ``name`` of this generation (a plain file name)."""
        if Path(name).name != name:
            raise ValueError(f"a generation holds plain file names, got {name!r}")
        self._names.append(name)
        return self.staging / name

    def commit(self, record: dict[str, Any] | None = None) -> int:
        """Make the staged files the current generation; its number."""
        number = int(read_manifest(self.out).get("generation", 0)) + 1
        files = [n for n in dict.fromkeys(self._names) if (self.staging / n).is_file()]
        pending = {
            "generation": number,
            "staging": self.staging.name,
            "files": files,
            "remove": [n for n in self.remove if n not in files],
            "record": jsonable(record or {}),
        }
        _fsync_dir(self.staging)
        write_json_atomic(self.out / _PENDING, pending)
        _fsync_dir(self.out)
        self._committed = True
        _apply(self.out, pending)
        return number

    def __exit__(self, exc_type: Any, *exc: Any) -> None:
        if not self._committed:
            shutil.rmtree(self.staging, ignore_errors=True)


def _apply(out: Path, pending: dict[str, Any]) -> None:
    """Move a pending generation into place (again, after a kill: each step is
    idempotent) and write its manifest."""
    staging = out / str(pending["staging"])
    for name in pending["files"]:
        if (staging / name).is_file():
            os.replace(staging / name, out / name)
            write_point(f"moved {name}")
    for name in pending["remove"]:
        (out / name).unlink(missing_ok=True)
    _fsync_dir(out)
    manifest = {
        "generation": pending["generation"],
        "files": pending["files"],
        **pending["record"],
    }
    write_json_atomic(out / MANIFEST, manifest)
    (out / _PENDING).unlink(missing_ok=True)
    shutil.rmtree(staging, ignore_errors=True)


def recover_output_dir(out: str | os.PathLike) -> None:
    """Complete a generation whose commit a kill cut short, drop staged files that were
    never committed and the temporary files of writes cut short (here and one level of
    subdirectories). Call it holding the directory's :class:`DirectoryLock`."""
    out = Path(out)
    pending = out / _PENDING
    if pending.is_file():
        try:
            record = read_json_record(pending)
            _apply(out, record)
            _logger.info("%s: completed generation %s (a kill cut its commit short)",
                         out, record["generation"])  # fmt: skip
        except (ValueError, KeyError, TypeError):
            # a pending record is written atomically; one that cannot be read is
            # not a commit point: the old generation stands
            pending.unlink(missing_ok=True)
    subdirs = [d for d in out.iterdir() if d.is_dir() and not d.name.startswith(_STAGING)]
    for p in [out, *(d for d in subdirs if not d.is_symlink())]:
        for f in p.iterdir():
            if f.name.startswith(_STAGING) and f.is_dir():
                shutil.rmtree(f, ignore_errors=True)
            elif _TMP_PATTERN.match(f.name) and f.is_file():
                f.unlink(missing_ok=True)


# ---------------------------------------------------------------------- cannot write
#: errno values that mean "this directory cannot take the files" (full disk, quota,
#: permissions, a read-only file system, a file too large, an I/O error)
WRITE_ERRNOS = frozenset(
    {errno.ENOSPC, errno.EDQUOT, errno.EACCES, errno.EPERM, errno.EROFS, errno.EFBIG, errno.EIO}
)


class CannotWriteError(OSError):
    """A command could not write its files (full disk, permissions): exit status 4.

    The output directory keeps its last complete generation; the message names the
    directory and what to do."""


def is_write_error(err: BaseException) -> bool:
    """Whether ``err`` is an OSError of :data:`WRITE_ERRNOS` (h5py's included)."""
    if isinstance(err, CannotWriteError):
        return True
    if not isinstance(err, OSError):
        return False
    if err.errno in WRITE_ERRNOS:
        return True
    text = str(err)  # h5py puts the errno into its message only
    return any(f"errno = {code}," in text for code in WRITE_ERRNOS)


@contextlib.contextmanager
def writes_to(out: Path | None, what: str = "the command") -> Iterator[None]:
    """Turn a write error in the block into one :class:`CannotWriteError` naming ``out``
    (other errors pass through)."""
    try:
        yield
    except OSError as err:
        if out is None or isinstance(err, CannotWriteError) or not is_write_error(err):
            raise
        reason = err.strerror or _first_line(err)
        where = f" ({Path(err.filename).name})" if err.filename else ""
        raise CannotWriteError(
            err.errno,
            f"cannot write in {str(out)!r}{where}: {reason}; {what} stopped and the directory "
            "keeps its last complete state: free space (or fix the permissions) and run the "
            "same command again to resume",
        ) from None


class Journal:
    """Append-only JSON-lines file of result rows (dicts).

    Args:
        path: the file (created on the first :meth:`append`).

    Opening repairs a file whose last line was cut short by a kill: the partial line is
    truncated away, so that it neither hides the rows after it nor gets the next row
    glued to it. :meth:`rows` skips lines that are not JSON objects (also bytes that
    are not text).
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
        out, skipped = [], 0
        for line in self.path.read_bytes().splitlines():
            if not line.strip():
                continue
            try:
                row = json.loads(line.decode("utf-8"))
            except (UnicodeDecodeError, json.JSONDecodeError):
                row = None
            if isinstance(row, dict):
                out.append(row)
            else:
                skipped += 1
        if skipped:
            _logger.warning(
                "%s: %d line(s) that are not rows were skipped (their results run again)",
                self.path,
                skipped,
            )
        return out

    def append(self, row: dict[str, Any]) -> None:
        """Append one row and force it to disk."""
        line = json.dumps(jsonable(row), allow_nan=False) + "\n"
        with self.path.open("a") as fh:
            fh.write(line)
            fh.flush()
            os.fsync(fh.fileno())
        write_point(f"appended to {self.path.name}")

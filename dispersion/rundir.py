"""A run directory on disk: its manifest, its parts, atomic writes, the lock, verification.

Everything that reads or writes a run goes through here (``runner`` writes it, ``stats``,
``report``, ``export``, ``limits`` and ``check`` read it)::

    RUN_DIR/
      manifest.json         what was flown and how far it got (rewritten atomically)
      samples/part-NNNNN.parquet   one file per chunk, renamed into place when complete
      samples/.attempt-NNNNN-<pid>-<uuid>   one marker per attempt to fly chunk NNNNN
      inputs/<role>-<name>  byte copies of every input file (SPEC 3.1)
      summary.json, report.html, figures/, landing.kml, landing.geojson
      .lock                 flock held by the process writing the run

Writes are atomic (a temporary file in the same directory, then ``os.replace``), so a run
killed at any instant leaves each file either as it was or whole. :func:`verify_parts` checks
the parts on disk against the manifest's hashes and row counts; a run whose parts do not match
is a :class:`DamagedRun`, and :func:`resume_command` is what repairs it.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import math
import os
import re
import shlex
import tempfile
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from dispersion.errors import ConfigError

__all__ = [
    "MANIFEST", "SAMPLES", "PART", "ATTEMPT", "INPUTS", "MEMBER_COLUMN", "RUN_ID", "BATCH_ROWS",
    "DamagedRun", "check_run_id", "load_manifest", "sample_files", "iter_batches", "parts_have",
    "to_arrow", "to_numpy",
    "is_text_column", "json_clean", "atomic_write_bytes", "atomic_write_text", "write_json",
    "write_part", "run_lock", "attempts", "clear_attempts", "file_sha256", "part_problem",
    "verify_parts", "resume_command", "damage_remedy", "damage_advice", "require_intact",
]

MANIFEST = "manifest.json"
SAMPLES = "samples"
PART = "part-{:05d}.parquet"
ATTEMPT = ".attempt-"  # samples/.attempt-NNNNN-<pid>-<uuid>: one per attempt to fly chunk NNNNN
INPUTS = "inputs"  # the run's copies of its input files
MEMBER_COLUMN = "wind_member"  # the weather member's label of each rocket (member runs only)
RUN_ID = re.compile(r"^[A-Za-z0-9_.\-]+$")

BATCH_ROWS = 65_536  # rows per record batch read from a part
_HASH_BLOCK = 1 << 20  # bytes per read while hashing a part


class DamagedRun(ConfigError):
    """A run whose part files do not match its manifest: exit 2 in ``stats`` and ``report``."""


def check_run_id(run_id: str) -> str:
    """A run id is letters, digits, '-', '_' and '.' only, and not '.' or '..' (SPEC 3.1)."""
    if not RUN_ID.fullmatch(run_id or "") or run_id in (".", ".."):
        raise ConfigError(f"--run-id: {run_id!r} is not a valid run id; use letters, digits, "
                          f"'-', '_' and '.' only")
    return run_id


# --------------------------------------------------------------------------------------------
# Reading


def load_manifest(run_dir) -> dict:
    """The run's ``manifest.json`` as a dict ({} when absent)."""
    path = Path(run_dir) / MANIFEST
    if not path.exists():
        return {}
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


def sample_files(run_dir) -> list[Path]:
    """Complete chunk files of the run, sorted by name (temporary ``.``/``_`` files skipped)."""
    samples = Path(run_dir) / SAMPLES
    if not samples.is_dir():
        return []
    return sorted(
        p
        for p in samples.iterdir()
        if p.suffix == ".parquet" and p.is_file() and not p.name.startswith((".", "_"))
    )


def iter_batches(run_dir, columns):
    """Yield dicts of numpy arrays (one per requested column) batch by batch over the dataset.

    A column missing from a file comes back as NaN (float) or "" (``status`` and the other text
    columns). The status columns and ``wind_member`` are object arrays of str; every other column
    float64 (``sample_id`` int64). A file pyarrow cannot read raises DamagedRun naming it (one
    line, no pyarrow traceback).
    """
    for path in sample_files(run_dir):
        try:
            yield from _file_batches(path, columns)
        except (pa.ArrowException, OSError, ValueError) as exc:  # (ValueError: a null id)
            reason = " ".join(str(exc).split())[:200]
            raise DamagedRun(damage_advice(run_dir, [(path, f"unreadable Parquet "
                                                            f"({type(exc).__name__}: {reason})")])
                             ) from None


def parts_have(run_dir, column) -> bool:
    """Whether any part file of the run has the column (read from the Parquet footers only)."""
    for path in sample_files(run_dir):
        try:
            if column in pq.read_schema(path).names:
                return True
        except (pa.ArrowException, OSError):
            continue  # unreadable: iter_batches names it
    return False


def is_text_column(column) -> bool:
    """Whether a Parquet column of the run holds text (the statuses, ``wind_member``)."""
    return column in ("status", MEMBER_COLUMN) or column.endswith("_status")


def _missing(column, n):
    if is_text_column(column):
        return np.full(n, "", dtype=object)
    return np.full(n, np.nan)


def _file_batches(path, columns):
    """:func:`iter_batches` for one part file."""
    pf = pq.ParquetFile(path)
    names = set(pf.schema_arrow.names)
    present = [c for c in columns if c in names]
    if not present:
        # still need the row count for NaN-filled columns
        n = pf.metadata.num_rows
        if n:
            yield {c: _missing(c, n) for c in columns}
        return
    for batch in pf.iter_batches(batch_size=BATCH_ROWS, columns=present):
        n = batch.num_rows
        out = {}
        for c in columns:
            if c not in names:
                out[c] = _missing(c, n)
                continue
            col = batch.column(batch.schema.get_field_index(c))
            if is_text_column(c):
                out[c] = to_numpy(col, object)
            elif c == "sample_id":
                out[c] = to_numpy(col, np.int64)
            else:
                out[c] = to_numpy(col, np.float64)
        yield out


# --------------------------------------------------------------------------------------------
# Arrow <-> numpy. pyarrow's own conversions (pa.array of a numpy array or a list, to_numpy,
# pa.scalar, fill_null with a Python value) import pandas on first use (pyarrow 26: 30 MB and
# 0.3-0.5 s per process, parent and workers); these build on the buffers instead.

_ARROW_TYPES = {np.dtype(np.float64): pa.float64(), np.dtype(np.int64): pa.int64(),
                np.dtype(np.int32): pa.int32(), np.dtype(np.bool_): pa.bool_()}


def _bitmap(flags) -> pa.Buffer:
    return pa.py_buffer(np.packbits(np.asarray(flags, dtype=bool), bitorder="little"))


def to_arrow(values, names=None, valid=None) -> pa.Array:
    """A pyarrow array of a numpy array, as ``pa.array(values)`` gives it (NaN stays a NaN
    value, not a null).

    values : ndarray, shape (N,)
        float64, int64, int32 or bool; with ``names``, integer codes into ``names``.
    names : sequence of str, optional
        The array is then of strings, ``names[values]`` (plain ``string``, not dictionary).
    valid : ndarray of bool, shape (N,), optional
        False where the value is null (as ``None`` in a list given to ``pa.array``).
    """
    values = np.asarray(values)
    n = values.size
    if names is not None:
        encoded = [str(name).encode("utf-8") for name in names]
        offsets = np.zeros(len(encoded) + 1, dtype=np.int32)
        np.cumsum([len(e) for e in encoded], out=offsets[1:])
        dictionary = pa.Array.from_buffers(pa.string(), len(encoded), [
            None, pa.py_buffer(offsets), pa.py_buffer(b"".join(encoded))])
        codes = to_arrow(values.astype(np.int32), valid=valid)
        return pa.DictionaryArray.from_arrays(codes, dictionary).dictionary_decode()
    if values.dtype not in _ARROW_TYPES:
        raise TypeError(f"to_arrow: float64, int64, int32 or bool values, got {values.dtype}")
    data = (_bitmap(values) if values.dtype == np.bool_
            else pa.py_buffer(np.ascontiguousarray(values)))
    nulls = 0 if valid is None else int(n - np.count_nonzero(valid))
    return pa.Array.from_buffers(_ARROW_TYPES[values.dtype], n,
                                 [None if valid is None else _bitmap(valid), data],
                                 null_count=nulls)


def _valid(array) -> np.ndarray:
    """Per value of a pyarrow array, whether it is not null (its validity bitmap, from its
    offset)."""
    bits = np.frombuffer(array.buffers()[0], dtype=np.uint8)
    return np.unpackbits(bits, bitorder="little")[array.offset:array.offset + len(array)] == 1


def _chunk_numbers(array, dtype) -> np.ndarray:
    if len(array) == 0:
        return np.empty(0, dtype=dtype)
    array = pc.cast(array, _ARROW_TYPES[dtype])
    values = np.frombuffer(array.buffers()[1], dtype=dtype, count=len(array),
                           offset=array.offset * dtype.itemsize)
    if array.null_count == 0:
        return values
    if dtype != np.float64:
        raise ValueError(f"to_numpy: {array.null_count} null(s) in a column read as {dtype}")
    values = values.copy()
    values[~_valid(array)] = np.nan
    return values


def _chunk_strings(array) -> np.ndarray:
    if pa.types.is_dictionary(array.type):
        array = array.dictionary_decode()
    encoded = pc.dictionary_encode(array)  # each distinct string made a Python str once
    names = np.array(encoded.dictionary.to_pylist() + [""], dtype=object)
    codes = encoded.indices
    index = np.frombuffer(codes.buffers()[1], dtype=np.int32, count=len(codes),
                          offset=codes.offset * 4) if len(codes) else np.empty(0, np.int32)
    if codes.null_count:
        index = np.where(_valid(codes), index, len(names) - 1)
    return names[index]


def to_numpy(column, dtype) -> np.ndarray:
    """A pyarrow array or chunked array as a numpy array of ``dtype``, shape (N,).

    ``np.float64``: the column cast to float64, nulls as NaN. ``np.int64``: cast to int64,
    no nulls (ValueError). ``object``: strings (plain or dictionary), nulls as "".
    """
    if dtype is not object and np.dtype(dtype) not in (np.float64, np.int64):
        raise TypeError(f"to_numpy: np.float64, np.int64 or object, got {dtype!r}")
    chunks = column.chunks if isinstance(column, pa.ChunkedArray) else [column]
    if dtype is object:
        parts = [_chunk_strings(c) for c in chunks]
    else:
        parts = [_chunk_numbers(c, np.dtype(dtype)) for c in chunks]
    if len(parts) == 1:
        return parts[0]
    return np.concatenate(parts) if parts else np.empty(0, dtype=dtype)


# --------------------------------------------------------------------------------------------
# Writing


def json_clean(obj):
    """Recursively turn numpy scalars and arrays into Python ones and NaN/inf into None, so that
    ``json.dumps(..., allow_nan=False)`` accepts the result."""
    if isinstance(obj, dict):
        return {str(k): json_clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [json_clean(v) for v in obj.tolist()]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return f if math.isfinite(f) else None
    return obj


def atomic_write_bytes(path, data) -> None:
    """Write bytes to path via a temporary file in the same directory and os.replace."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, 0o644)  # mkstemp creates 0600; outputs are meant to be shared
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def atomic_write_text(path, text) -> None:
    """UTF-8 text counterpart of :func:`atomic_write_bytes` (newlines written as is)."""
    atomic_write_bytes(path, text.encode("utf-8"))


def write_json(path, obj, indent=1) -> None:
    """``obj`` as JSON (no NaN: strict JSON readers accept it), written atomically."""
    atomic_write_text(path, json.dumps(obj, indent=indent, allow_nan=False))


def write_part(path, data) -> None:
    """Write a part's bytes and make them durable before the rename says "complete"."""
    with open(path, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())


@contextlib.contextmanager
def run_lock(run_dir):
    """Hold an exclusive lock on the run while this process writes it.

    Two processes resuming one run would delete each other's temporary files and race on the
    manifest. The lock is an ``flock`` on ``RUN_DIR/.lock``, released by the kernel when the
    process ends however it ends, so a killed run never leaves a stale lock behind.
    """
    run_dir = Path(run_dir)
    with open(run_dir / ".lock", "a") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ConfigError(f"{run_dir}: another process is writing this run") from None
        yield


def attempts(samples) -> dict[int, int]:
    """How many times each chunk was started, from the attempt markers in ``samples/``.

    Every attempt to fly a chunk leaves ``.attempt-NNNNN-<pid>-<uuid>`` (dot-prefixed, so
    Parquet readers skip it) before it flies, wherever it runs. A chunk with two or more was
    started again: under Dask, the scheduler re-runs a task whose worker was lost (or whose
    finished result was lost with it). Counting files works for every backend and needs nothing
    from the scheduler but a directory shared with the workers, which the parts need anyway.
    """
    counts: dict[int, int] = {}
    for marker in Path(samples).glob(f"{ATTEMPT}*"):
        k = int(marker.name[len(ATTEMPT):].split("-", 1)[0])
        counts[k] = counts.get(k, 0) + 1
    return counts


def clear_attempts(samples) -> None:
    """Remove the attempt markers, and the temporary files of attempts killed while writing."""
    samples = Path(samples)
    for path in [*samples.glob(f"{ATTEMPT}*"), *samples.glob(".part-*.tmp")]:
        path.unlink(missing_ok=True)


# --------------------------------------------------------------------------------------------
# Do the parts on disk match the manifest? (`stats`, `report`, `check`, `--resume`)


def file_sha256(path) -> str:
    """SHA-256 (hex) of a file, read in 1 MiB blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(_HASH_BLOCK), b""):
            h.update(block)
    return h.hexdigest()


def part_problem(path, rows, sha256=None, decode=False):
    """Why a part file does not match its manifest entry, as a few words; None when it does.

    With ``sha256`` (recorded when the part was written) the file's bytes must hash to it; then,
    or without one (runs written before hashes were recorded), its Parquet footer must read and
    give ``rows`` rows. ``decode``: a part without a hash must also decode in full (``--resume``'s
    rule for a part renamed just before its run was killed, so never recorded: flying it again
    is cheap, a bad part kept is not).
    """
    path = Path(path)
    if not path.is_file():
        return "missing"
    if sha256 is not None:
        digest = file_sha256(path)
        if digest != sha256:
            return (f"its bytes changed since it was written (SHA-256 {digest[:12]}..., "
                    f"the manifest has {sha256[:12]}...)")
    try:
        n = pq.ParquetFile(path).metadata.num_rows
    except Exception as exc:  # noqa: BLE001 - whatever pyarrow raises, the file is unreadable
        return f"unreadable Parquet ({type(exc).__name__})"
    if rows is not None and n != rows:
        return f"{n} rows, the manifest has {rows}"
    if decode and sha256 is None:
        try:
            pq.ParquetFile(path).read()  # not read_table: pyarrow.dataset imports pandas
        except Exception as exc:  # noqa: BLE001 - any decoding failure means: fly it again
            return f"unreadable Parquet ({type(exc).__name__})"
    return None


def verify_parts(run_dir):
    """The run's part files against its manifest: a list of (path, problem), empty when all match.

    Checked: every chunk the manifest has done is on disk; every part on disk (done or not, as a
    killed run may leave one unrecorded) has the manifest's hash and row count; no part on disk is
    unknown to the manifest. A manifest without chunks (not written by ``dispersion run``) has
    nothing to check against.
    """
    run_dir = Path(run_dir)
    chunks = load_manifest(run_dir).get("chunks")
    if not chunks:
        return []
    samples = run_dir / SAMPLES
    problems, known = [], set()
    for c in chunks:
        path = samples / Path(c["file"]).name
        known.add(path.name)
        if not path.is_file():
            if c.get("status") == "done":
                problems.append((path, f"missing (chunk {c['index']} of {c.get('rows')} rockets "
                                       f"is done in the manifest)"))
            continue
        problem = part_problem(path, c.get("rows"), c.get("sha256"))
        if problem is not None:
            problems.append((path, problem))
    for path in sample_files(run_dir):
        if path.name not in known:
            problems.append((path, "not a part of this run (no chunk of the manifest)"))
    return problems


def resume_command(run_dir) -> str:
    """The command that finishes or repairs a run, runnable as printed from any directory:
    ``dispersion run --resume --run-id ID --out PARENT`` with PARENT absolute."""
    run_dir = Path(run_dir).absolute()
    # quoted for a POSIX shell where a path needs it (a space, a quote), so it runs as printed
    return (f"dispersion run --resume --run-id {shlex.quote(run_dir.name)} "
            f"--out {shlex.quote(str(run_dir.parent))}")


def damage_remedy(run_dir, problems) -> str:
    """What repairs a damaged run: resume flies missing or changed parts again; a stray part
    must be moved away by hand."""
    todo = []
    if any(not p.startswith("not a part") for _, p in problems):
        todo.append(f"`{resume_command(run_dir)}` flies the missing or changed parts again")
    if any(p.startswith("not a part") for _, p in problems):
        todo.append(f"move the stray part out of {Path(run_dir) / SAMPLES}")
    return " and ".join(todo)


def damage_advice(run_dir, problems) -> str:
    """One line for a damaged run: the first problem, how many more, and what to do."""
    path, problem = problems[0]
    more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
    return f"{path}: {problem}{more}; {damage_remedy(run_dir, problems)}"


def require_intact(run_dir) -> None:
    """Raise DamagedRun (one line naming the file and the remedy) unless the parts match."""
    problems = verify_parts(run_dir)
    if problems:
        raise DamagedRun(damage_advice(run_dir, problems))

"""A study's table on disk: ``OUT/results.parquet``, append-only while the study runs.

While runs finish, the table is a Parquet dataset, a directory of part files
``part-000000.parquet``, ``part-000001.parquet``, ... each holding the rows of one flush: a flush
costs what it adds, not the size of the table. When the study completes, the parts are merged
into one file at the same path (``compact``). pandas (``pd.read_parquet``), pyarrow, Dask and
DuckDB (``read_parquet('OUT/results.parquet/*.parquet')``, or the file) read either form as one
table: every part has the table's schema (when a flush brings a new column, or a wider type,
the earlier parts are rewritten to the new schema first; that happens in the first flushes of a
study, when they are small).

Crash safety: a part is written under a dot-name (which the readers above skip) and renamed
into place; the two changes that swap one form for another (the first part, a table from an
older fosmc, written as one file, that gets new rows; the merge) build the new form beside the
table (``results.parquet.new``), move the old one aside (``.old``) and rename; ``finish_moves``
completes or undoes one that a kill interrupted (the study calls it first, holding its lock: a
reader never does, as it could meet a swap in progress). A kill at any moment loses at most the
rows not yet flushed. Only the study holding the directory's lock writes (``append``,
``compact``).
"""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path
from typing import Iterator

import numpy as np

from .errors import OutputError

PART = "part-{:06d}.parquet"


def _beside(path: Path, tag: str) -> Path:
    return path.with_name(f"{path.name}.{tag}")


def _remove(p: Path) -> None:
    if p.is_dir():
        shutil.rmtree(p)
    elif p.exists():
        p.unlink()


def finish_moves(path: Path) -> None:
    """Complete (``.new`` was complete before ``.old`` was moved aside) or undo an interrupted
    swap, then drop what is left of it."""
    new, old = _beside(path, "new"), _beside(path, "old")
    if not path.exists() and old.exists():
        os.replace(new if new.exists() else old, path)
    _remove(new)  # without a table: an interrupted first flush, nothing was in it yet
    _remove(old)


def _swap_in(path: Path, new: Path) -> None:
    old = _beside(path, "old")
    if path.exists():
        os.replace(path, old)
    os.replace(new, path)
    _remove(old)


def parts(path: Path) -> list[Path]:
    """The table's files in row order: the file itself, or the dataset's parts."""
    if path.is_file():
        return [path]
    if path.is_dir():
        return sorted(path.glob("part-*.parquet"))
    return []


def _read_part(f: Path):
    import pyarrow.parquet as pq

    # ParquetFile, not read_table: read_table goes through pyarrow.dataset, whose libraries
    # are 50 MB more of a study's main process
    return pq.ParquetFile(f).read().replace_schema_metadata(None)


def _write_part(table, target: Path) -> None:
    import pyarrow.parquet as pq

    tmp = target.with_name(f".{target.name}.tmp-{os.getpid()}")
    pq.write_table(table, tmp)
    os.replace(tmp, target)


def _conform(table, schema):
    """``table`` with ``schema``'s columns in its order (missing ones null) and types."""
    import pyarrow as pa

    cols = [table.column(f.name).cast(f.type) if f.name in table.column_names else pa.nulls(len(table), f.type)
            for f in schema]
    return pa.Table.from_arrays(cols, schema=schema)


def _schema(files: list[Path]):
    import pyarrow.parquet as pq

    return pq.read_schema(files[-1]).remove_metadata() if files else None


def append(path: Path, df) -> None:
    """Add the rows of DataFrame ``df`` to the table at ``path`` (one new part)."""
    import pyarrow as pa

    files = parts(path)
    table = pa.Table.from_pandas(df, preserve_index=False).replace_schema_metadata(None)
    old_schema = _schema(files)
    schema = table.schema if old_schema is None else pa.unify_schemas([old_schema, table.schema],
                                                                      promote_options="permissive")
    if path.is_dir():
        if not schema.equals(old_schema):  # a new column or a wider type: every part gets it first
            for f in files:
                _write_part(_conform(_read_part(f), schema), f)
        _write_part(_conform(table, schema), path / PART.format(int(files[-1].stem.split("-")[1]) + 1 if files else 0))
        return
    new = _beside(path, "new")
    _remove(new)
    new.mkdir()
    k = 0
    if files:  # a table written as one file (an older fosmc, or merged): it becomes the first part
        _write_part(_conform(_read_part(path), schema), new / PART.format(0))
        k = 1
    _write_part(_conform(table, schema), new / PART.format(k))
    _swap_in(path, new)


def compact(path: Path) -> None:
    """Merge a dataset's parts into one file at ``path``, reading one part at a time."""
    import pyarrow.parquet as pq

    files = parts(path)
    if not path.is_dir() or not files:
        return
    schema = _schema(files)
    new = _beside(path, "new")
    _remove(new)
    with pq.ParquetWriter(new, schema) as writer:
        for f in files:
            writer.write_table(_conform(_read_part(f), schema))
    _swap_in(path, new)


def _damaged(path: Path, what: Path, err: Exception) -> OutputError:
    return OutputError(f"{path} cannot be read ({type(err).__name__}: {err}{'' if what == path else f' in {what.name}'})."
                       " Run the same command with --rebuild to keep the rows that can be recovered and run the rest "
                       "again, or move it away to start the study afresh")


def column_parts(path: Path, name: str, *, rebuild: bool = False) -> Iterator[list]:
    """One column of the whole table (e.g. ``run_id`` for a resume, ``status`` for the counts),
    part by part, as lists. A part that cannot be read is an OutputError saying how to recover;
    with ``rebuild`` it is moved aside (``results.parquet.damaged-...``) and its readable row
    groups are added back as a new part."""
    for values in column_arrays(path, name, rebuild=rebuild):
        yield values if isinstance(values, list) else values.to_pylist()


def column_arrays(path: Path, name: str, *, rebuild: bool = False) -> Iterator:
    """[`column_parts`][fosmc.studytable.column_parts] as pyarrow arrays (a list for rows recovered by ``rebuild``)."""
    import pyarrow.parquet as pq

    for f in parts(path):
        try:
            values = pq.ParquetFile(f).read(columns=[name]).column(name).combine_chunks()
        except Exception as e:  # noqa: BLE001 - pyarrow raises several types for a damaged file
            if not rebuild:
                raise _damaged(path, f, e) from None
            values = _set_aside(path, f, name)
        yield values


def column(path: Path, name: str, *, rebuild: bool = False) -> list:
    """column_parts joined into one list."""
    return [v for chunk in column_parts(path, name, rebuild=rebuild) for v in chunk]


def _set_aside(path: Path, f: Path, name: str) -> list:
    """Move the damaged file f out of the table and add back its readable row groups; their
    ``name`` column."""
    aside = path.with_name(f"{path.name}.damaged-{int(time.time())}" + ("" if f == path else f"-{f.name}"))
    os.replace(f, aside)
    rows = _recover(aside)
    if rows is None or not len(rows):
        return []
    append(path, rows)
    return rows[name].tolist()


def _recover(path: Path):
    """The row groups of a damaged parquet file that can still be read (None when none can)."""
    import pandas as pd
    import pyarrow.parquet as pq

    try:
        f = pq.ParquetFile(path)
    except Exception:  # noqa: BLE001 - no footer: nothing is recoverable
        return None
    got = []
    for i in range(f.num_row_groups):
        try:
            got.append(f.read_row_group(i).to_pandas())
        except Exception:  # noqa: BLE001
            break
    return pd.concat(got, ignore_index=True) if got else None


def head(path: Path):
    """The table's first row as a DataFrame (None for an empty or absent table), read without
    the rest."""
    import pyarrow.parquet as pq

    for f in parts(path):
        for batch in pq.ParquetFile(f).iter_batches(batch_size=1):
            return batch.to_pandas()
    return None


def read(path: Path):
    """The whole table as a DataFrame (None when there is none), whatever its form."""
    import pyarrow as pa

    files = parts(path)
    if not files:
        return None
    return pa.concat_tables([_read_part(f) for f in files], promote_options="permissive").to_pandas()


class RunIds:
    """A set of run ids (16 hex digits, `fosmc.sweep.run_id`) as sorted 64-bit integers:
    8 bytes a run, so a study of 10^7 runs resumes in 80 MB. ``chunks``: iterables of ids."""

    def __init__(self, chunks=()) -> None:
        parts = [_hex_keys(chunk) for chunk in chunks]
        keys = np.concatenate(parts) if parts else np.empty(0, dtype=np.uint64)
        del parts
        keys.sort()  # in place, then the repeats dropped: np.unique's copies were a resume's peak
        if keys.size > 1:
            keep = np.empty(keys.size, dtype=bool)
            keep[0] = True
            np.not_equal(keys[1:], keys[:-1], out=keep[1:])
            keys = keys[keep]
        self._keys = keys

    def __len__(self) -> int:
        return int(self._keys.size)

    def __contains__(self, run_id: str) -> bool:
        key = np.uint64(int(run_id, 16))
        i = int(np.searchsorted(self._keys, key))
        return i < self._keys.size and self._keys[i] == key


_HEX = np.full(256, 255, dtype=np.uint8)
_HEX[np.frombuffer(b"0123456789", np.uint8)] = np.arange(10)
_HEX[np.frombuffer(b"abcdef", np.uint8)] = np.arange(10, 16)
_HEX[np.frombuffer(b"ABCDEF", np.uint8)] = np.arange(10, 16)


def _hex_keys(chunk) -> np.ndarray:
    """Run ids (a pyarrow string array or any iterable of str) as uint64. An array of ids of 16
    hex digits each is decoded from its data buffer, without a Python object per id (a resume
    of 10^6 runs held 45 MB more as strings); anything else one by one."""
    import pyarrow as pa

    if isinstance(chunk, pa.StringArray) and chunk.null_count == 0 and len(chunk):
        _, offsets, data = chunk.buffers()
        start = np.frombuffer(offsets, dtype=np.int32, count=len(chunk) + 1, offset=4 * chunk.offset)
        if np.array_equal(np.diff(start), np.full(len(chunk), 16, dtype=np.int32)):
            digits = _HEX[np.frombuffer(data, dtype=np.uint8, count=16 * len(chunk), offset=int(start[0]))]
            if digits.max() < 16:
                digits = digits.reshape(-1, 16)
                keys = np.zeros(len(chunk), dtype=np.uint64)
                for k in range(16):
                    keys <<= np.uint64(4)
                    keys |= digits[:, k]
                return keys
    if isinstance(chunk, pa.Array):
        chunk = chunk.to_pylist()
    return np.fromiter((int(i, 16) for i in chunk), dtype=np.uint64)

"""The study table (fosmc.studytable): append-only parts, one schema for every reader, older
single-file tables, the merge, kills between the steps of a swap, the compact id set."""

from __future__ import annotations

import os

import numpy as np
import pandas as pd
import pyarrow.dataset as ds
import pytest

from extras import require
from fosmc import studytable
from fosmc.errors import OutputError
from fosmc.sweep import _write, load_study, sweep

RNG = np.random.default_rng(7)


def _ids(k: int) -> list[str]:
    return [f"{x:016x}" for x in RNG.integers(0, 2**63, size=k, dtype=np.int64)]


def _ok_rows(k: int, beta) -> pd.DataFrame:
    return pd.DataFrame({"run_id": _ids(k), "study": "s", "status": "ok", "message": None, "warnings": "",
                         "controller.beta": beta, "e_rms_1": RNG.random(k), "e_rms_2": RNG.random(k),
                         "wall_time": RNG.random(k)})


def _failed_rows(k: int) -> pd.DataFrame:
    return pd.DataFrame({"run_id": _ids(k), "study": "s", "status": "error", "message": "diverged at t = 0.1 s",
                         "warnings": "", "controller.beta": 1, "wall_time": RNG.random(k)})


def _same(a: pd.DataFrame, b: pd.DataFrame) -> None:
    pd.testing.assert_frame_equal(a.reset_index(drop=True), b.reset_index(drop=True), check_dtype=True)


def _single(df: pd.DataFrame, where) -> pd.DataFrame:
    """The table as fosmc wrote it before parts: all rows, one DataFrame, one file."""
    where.mkdir(exist_ok=True)
    _write(df.to_dict("records"), None, where / "single.parquet")
    return pd.read_parquet(where / "single.parquet")


def _values(df: pd.DataFrame) -> dict:
    """Columns as lists, missing values as None (readers spell them None, NaN or NA)."""
    return df.astype(object).where(df.notna(), None).reset_index(drop=True).to_dict("list")


def _every_reader(path) -> list[pd.DataFrame]:
    dd = require("dask.dataframe")
    duckdb = require("duckdb")
    glob = str(path / "*.parquet") if path.is_dir() else str(path)
    return [pd.read_parquet(path), ds.dataset(path, format="parquet").to_table().to_pandas(),
            dd.read_parquet(str(path)).compute(), duckdb.sql(f"select * from read_parquet('{glob}')").df()]


def test_each_flush_is_one_part_with_its_own_rows_and_every_reader_sees_one_table(tmp_path):
    path = tmp_path / "results.parquet"
    flushes = [_ok_rows(5, 0.9), _ok_rows(3, 0.7), _ok_rows(4, 0.5)]
    for df in flushes:
        studytable.append(path, df)
    files = studytable.parts(path)
    assert [f.name for f in files] == ["part-000000.parquet", "part-000001.parquet", "part-000002.parquet"]
    for f, df in zip(files, flushes):
        _same(pd.read_parquet(f), df)
    whole = pd.concat(flushes, ignore_index=True)
    for got in _every_reader(path):
        assert _values(got) == _values(whole)
    _same(studytable.read(path), whole)
    assert studytable.column(path, "run_id") == list(whole["run_id"])
    assert not [p for p in path.iterdir() if p.name.startswith(".")]  # no temporary part left behind


def test_a_new_column_or_a_wider_type_reaches_every_part_first(tmp_path):
    """The first flush holds failed runs only (no metric columns, an integer override), the
    second successful ones (metrics, a float override): every part gets the table's schema, so
    a reader that takes the schema from one file loses nothing, and the table equals the one
    DataFrame of all rows that a single write would have made."""
    path = tmp_path / "results.parquet"
    first, second = _failed_rows(3), _ok_rows(4, 0.5)
    studytable.append(path, first)
    studytable.append(path, second)
    whole = _single(pd.concat([first, second], ignore_index=True), tmp_path / "ref")
    schemas = {str(ds.dataset(f, format="parquet").schema) for f in studytable.parts(path)}
    assert len(schemas) == 1
    got = pd.read_parquet(path)
    assert list(got.columns) == list(whole.columns)
    _same(got, whole)
    assert _values(ds.dataset(studytable.parts(path)[-1:], format="parquet").schema.empty_table().to_pandas()) == {
        c: [] for c in whole.columns}  # the last part alone has every column
    assert got["controller.beta"].tolist() == [1.0, 1.0, 1.0, 0.5, 0.5, 0.5, 0.5]
    assert got["e_rms_1"].isna().tolist() == [True] * 3 + [False] * 4


def test_a_table_written_as_one_file_gets_new_rows_and_the_merge_gives_one_file_again(tmp_path):
    path = tmp_path / "results.parquet"
    old, new = _ok_rows(6, 0.9), _ok_rows(2, 0.9)
    _write(old.to_dict("records"), None, path)  # how fosmc wrote a study's table before parts
    studytable.append(path, new)
    assert path.is_dir() and len(studytable.parts(path)) == 2
    whole = _single(pd.concat([old, new], ignore_index=True), tmp_path / "ref")
    _same(pd.read_parquet(path), whole)
    studytable.compact(path)
    assert path.is_file() and studytable.parts(path) == [path]
    _same(pd.read_parquet(path), whole)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ref", "results.parquet"]


@pytest.mark.parametrize("stop_after", ["new built", "old moved aside", "new in place"])
def test_a_kill_between_the_steps_of_a_swap_leaves_one_complete_table(tmp_path, stop_after):
    """The merge replaces the directory by a file in three steps; a kill after any of them
    leaves, once finish_moves has run, exactly the rows of the table."""
    path = tmp_path / "results.parquet"
    flushes = [_ok_rows(3, 0.9), _ok_rows(2, 0.7)]
    for df in flushes:
        studytable.append(path, df)
    whole = pd.concat(flushes, ignore_index=True)
    new, old = tmp_path / "results.parquet.new", tmp_path / "results.parquet.old"
    _write(whole.to_dict("records"), None, new)  # the merged file, complete
    if stop_after != "new built":
        os.replace(path, old)
    if stop_after == "new in place":
        os.replace(new, path)
    studytable.finish_moves(path)  # what a study does first, holding its lock
    _same(studytable.read(path), whole)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.parquet"]


def test_a_first_flush_killed_before_its_rename_leaves_no_table(tmp_path):
    path = tmp_path / "results.parquet"
    (tmp_path / "results.parquet.new").mkdir()  # a part was being written into it
    studytable.finish_moves(path)
    assert not studytable.parts(path) and studytable.read(path) is None
    assert not list(tmp_path.iterdir())


def test_run_ids_as_integers_answer_like_a_set_of_strings():
    have, absent = _ids(5000), _ids(5000)
    chunks = [have[:1200], have[1200:], have[:10]]  # parts, one id twice
    ids = studytable.RunIds(chunks)
    as_set = set(have)
    assert len(ids) == len(as_set)
    assert all((i in ids) == (i in as_set) for i in have + absent)
    assert len(studytable.RunIds()) == 0 and have[0] not in studytable.RunIds()


def test_a_study_left_as_parts_equals_the_merged_one_and_resumes(tmp_path):
    spec = load_study("beta", {"study.set": {"sim.t_final": 0.05}, "study.grid": {"controller.beta": [0.5, 0.9]}})
    parts_dir, merged = tmp_path / "parts", tmp_path / "merged"
    sweep(spec, parts_dir, workers=1, compact=False)
    sweep(spec, merged, workers=1)
    a, b = parts_dir / "results.parquet", merged / "results.parquet"
    assert a.is_dir() and b.is_file()
    keep = [c for c in pd.read_parquet(b).columns if c != "wall_time"]
    _same(pd.read_parquet(a)[keep].sort_values("run_id"), pd.read_parquet(b)[keep].sort_values("run_id"))
    again = sweep(spec, parts_dir, workers=1)  # nothing left to run: it merges
    n = len(pd.read_parquet(b))
    assert n >= 2 and again["ran"] == 0 and again["skipped"] == n and a.is_file() and len(pd.read_parquet(a)) == n


def test_a_damaged_part_names_the_way_out_and_rebuild_sets_it_aside(tmp_path):
    path = tmp_path / "results.parquet"
    good, bad = _ok_rows(3, 0.9), _ok_rows(2, 0.9)
    studytable.append(path, good)
    studytable.append(path, bad)
    damaged = studytable.parts(path)[1]
    damaged.write_bytes(damaged.read_bytes()[:100])  # truncated
    with pytest.raises(OutputError, match="part-000001.parquet.*--rebuild"):
        studytable.column(path, "run_id")
    assert studytable.column(path, "run_id", rebuild=True) == list(good["run_id"])  # the rest runs again
    assert [f.name for f in studytable.parts(path)] == ["part-000000.parquet"]
    assert len(list(tmp_path.glob("results.parquet.damaged-*-part-000001.parquet"))) == 1
    _same(pd.read_parquet(path), good)

"""rundir.to_arrow and rundir.to_numpy: the conversions pyarrow's own (which import pandas)
would make, value for value, null for null; checked against pyarrow's own."""

import io

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from dispersion import flight, limits, rundir
from dispersion.rundir import to_arrow, to_numpy

NAMES = list(flight.STATUS_NAMES)


def _same(a: pa.Array, b: pa.Array):
    """Equal type, nulls and values, NaN in the same places (Array.equals counts NaN unequal)."""
    assert a.type == b.type
    assert len(a) == len(b)
    assert a.null_count == b.null_count
    assert a.is_null().to_pylist() == b.is_null().to_pylist()
    x, y = a.to_pylist(), b.to_pylist()
    assert [v != v if isinstance(v, float) else v for v in x] == \
           [v != v if isinstance(v, float) else v for v in y]


@pytest.mark.parametrize("dtype", [np.float64, np.int64, np.int32, np.bool_])
def test_to_arrow_is_what_pa_array_gives(dtype):
    values = np.random.default_rng(0).normal(size=37) * 100
    if dtype is np.float64:
        values[[0, 5, 36]] = [np.nan, np.inf, -np.inf]
    # (a bool array of both values, so a wrong bit order or packing shows)
    values = values > 0 if dtype is np.bool_ else values.astype(dtype)
    got = to_arrow(values)
    _same(got, pa.array(values))
    assert got.null_count == 0


def test_nan_stays_a_value_not_a_null():
    got = to_arrow(np.array([1.0, np.nan, 3.0]))
    assert got.null_count == 0
    assert np.isnan(got.to_pylist()[1])


def test_to_arrow_takes_non_contiguous_and_empty_arrays():
    values = np.arange(20, dtype=np.float64)[::3]
    _same(to_arrow(values), pa.array(values))
    for dtype in (np.float64, np.int64, np.int32, np.bool_):
        _same(to_arrow(np.array([], dtype=dtype)), pa.array(np.array([], dtype=dtype)))


def test_to_arrow_nulls_where_not_valid_as_none_in_a_list():
    values = np.array([1.5, 0.0, np.nan, 4.0, 0.0] * 3)
    valid = np.array([True, False, True, True, False] * 3)
    expected = pa.array([v if ok else None for v, ok in zip(values.tolist(), valid)],
                        type=pa.float64())
    _same(to_arrow(values, valid=valid), expected)
    flags = np.array([True, False, True])
    _same(to_arrow(flags, valid=np.array([True, True, False])),
          pa.array([True, False, None], type=pa.bool_()))


def test_to_arrow_refuses_other_types():
    with pytest.raises(TypeError, match="float32"):
        to_arrow(np.zeros(2, dtype=np.float32))


def test_strings_from_codes_are_the_plain_strings_of_a_list():
    codes = np.random.default_rng(1).integers(0, len(NAMES), size=50).astype(np.int8)
    got = to_arrow(codes, NAMES)
    assert got.type == pa.string()
    _same(got, pa.array([NAMES[c] for c in codes], type=pa.string()))
    labels = ["2023-10-13T08:00Z", "é ü", ""]  # weather members' labels: any text
    _same(to_arrow(np.array([2, 0, 1, 1]), labels), pa.array(["", labels[0], "é ü", "é ü"]))
    _same(to_arrow(np.array([], dtype=np.int8), NAMES), pa.array([], type=pa.string()))
    _same(to_arrow(np.array([], dtype=np.int64), []), pa.array([], type=pa.string()))


def test_a_chunk_tables_schema_is_what_pa_array_gave():
    """Written to Parquet, the columns have the types and values pa.array made of them."""
    n = 9
    ids, codes = np.arange(100, 100 + n), np.arange(n) % 3
    x = np.linspace(0, 1, n)
    x[4] = np.nan
    ours = pa.table({"sample_id": to_arrow(ids), "status": to_arrow(codes, NAMES),
                     "x": to_arrow(x)})
    theirs = pa.table({"sample_id": pa.array(ids),
                       "status": pa.array([NAMES[c] for c in codes], type=pa.string()),
                       "x": pa.array(x)})
    a, b = io.BytesIO(), io.BytesIO()
    pq.write_table(ours, a)
    pq.write_table(theirs, b)
    assert a.getvalue() == b.getvalue()


def test_the_limits_table_keeps_none_as_null():
    cell = dict.fromkeys(limits.CELL_KEYS, 1.0)
    cell.update(scenario="main", n=200, outside_count=0, go=True)
    cells = [cell, {**cell, "scenario": "ballistic", "go": False, "margin_99_m": None,
                    "center_east_m": None, "center_north_m": None}]
    table = limits._table({"cells": cells, "bound": "clopper-pearson", "run_id": "r"})
    types = {"scenario": pa.string(), "n": pa.int64(), "outside_count": pa.int64(),
             "go": pa.bool_()}
    for k in limits.CELL_KEYS:
        _same(table[k].chunk(0), pa.array([c[k] for c in cells], type=types.get(k, pa.float64())))
    _same(table["bound"].chunk(0), pa.array(["clopper-pearson"] * 2))


# --------------------------------------------------------------------------------------------
# to_numpy


def _floats_with_nulls(n=40):
    values = [float(i) if i % 7 else None for i in range(n)]
    values[3] = float("nan")
    return pa.array(values, type=pa.float64())


def _same_floats(got, expected):
    assert got.dtype == np.float64
    assert np.array_equal(got, expected, equal_nan=True)


def test_floats_nulls_become_nan_and_nan_stays():
    col = _floats_with_nulls()
    got = to_numpy(col, np.float64)
    _same_floats(got, col.to_numpy(zero_copy_only=False))
    assert np.isnan(got[[0, 3, 7, 14]]).all() and not np.isnan(got[[1, 2, 4]]).any()


@pytest.mark.parametrize("start,length", [(0, 40), (3, 11), (9, 0), (13, 27), (8, 8)])
def test_slices_read_from_their_offset(start, length):
    """An offset that is not a multiple of 8 shifts into the validity bitmap's bytes."""
    col = _floats_with_nulls().slice(start, length)
    _same_floats(to_numpy(col, np.float64), col.to_numpy(zero_copy_only=False))
    ints = pa.array(np.arange(40, dtype=np.int64)).slice(start, length)
    assert np.array_equal(to_numpy(ints, np.int64), np.arange(start, start + length))
    text = pa.array([None if i % 5 == 0 else f"s{i}" for i in range(40)]).slice(start, length)
    assert to_numpy(text, object).tolist() == [v or "" for v in text.to_pylist()]


def test_chunked_arrays_join_their_chunks():
    chunks = [_floats_with_nulls(10), pa.array([], type=pa.float64()),
              _floats_with_nulls(20).slice(5)]
    col = pa.chunked_array(chunks)
    _same_floats(to_numpy(col, np.float64), col.to_numpy())
    assert to_numpy(pa.chunked_array([], type=pa.float64()), np.float64).shape == (0,)
    text = pa.chunked_array([pa.array(["a", None]), pa.array(["b"])])
    got = to_numpy(text, object)
    assert got.dtype == object and got.tolist() == ["a", "", "b"]


def test_empty_columns():
    for dtype, pa_type in ((np.float64, pa.float64()), (np.int64, pa.int64()),
                           (object, pa.string())):
        got = to_numpy(pa.array([], type=pa_type), dtype)
        assert got.shape == (0,) and got.dtype == np.dtype(dtype)


def test_numbers_are_cast_to_the_dtype_asked():
    _same_floats(to_numpy(pa.array([1, None, 3], type=pa.int32()), np.float64),
                 np.array([1.0, np.nan, 3.0]))
    got = to_numpy(pa.array([1, 2], type=pa.int32()), np.int64)
    assert got.dtype == np.int64 and got.tolist() == [1, 2]
    with pytest.raises(ValueError, match="null"):
        to_numpy(pa.array([1, None], type=pa.int64()), np.int64)
    with pytest.raises(TypeError):
        to_numpy(pa.array([True]), np.bool_)


def test_strings_plain_or_dictionary_nulls_as_empty():
    values = ["ok", None, "max_time", "ok", ""]
    expected = ["ok", "", "max_time", "ok", ""]
    for col in (pa.array(values), pa.array(values).dictionary_encode(),
                pa.array(values, type=pa.large_string())):
        got = to_numpy(col, object)
        assert got.dtype == object and got.tolist() == expected


def test_a_parts_columns_round_trip(tmp_path):
    """What iter_batches reads of a written part is what was written."""
    n = 5
    status = np.array([0, 1, 0, 2, 0])
    x = np.array([1.0, np.nan, 2.0, 3.0, 4.0])
    table = pa.table({"sample_id": to_arrow(np.arange(n, dtype=np.int64)),
                      "status": to_arrow(status, NAMES), "x": to_arrow(x)})
    (tmp_path / "samples").mkdir()
    pq.write_table(table, tmp_path / "samples" / "part-00000.parquet")
    (batch,) = rundir.iter_batches(tmp_path, ["sample_id", "status", "x", "absent"])
    assert batch["sample_id"].dtype == np.int64 and batch["sample_id"].tolist() == list(range(n))
    assert batch["status"].tolist() == [NAMES[c] for c in status]
    _same_floats(batch["x"], x)
    assert np.isnan(batch["absent"]).all()


def test_a_part_with_a_null_sample_id_is_a_damaged_run(tmp_path):
    """Our parts never hold a null id; a file that does is refused as damaged, naming it, not
    with a traceback."""
    (tmp_path / rundir.SAMPLES).mkdir()
    path = tmp_path / rundir.SAMPLES / "part-00000.parquet"
    pq.write_table(pa.table({"sample_id": pa.array([0, None, 2], type=pa.int64()),
                             "apogee_altitude_m": to_arrow(np.array([1.0, 2.0, 3.0]))}), path)
    with pytest.raises(rundir.DamagedRun, match="part-00000.parquet"):
        list(rundir.iter_batches(tmp_path, ["sample_id", "apogee_altitude_m"]))


def test_a_limits_text_column_keeps_none_as_null():
    col = limits._column(["main", None, "drogue", "main"], str)
    assert col.to_pylist() == ["main", None, "drogue", "main"]

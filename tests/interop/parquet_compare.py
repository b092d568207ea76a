"""Compares d3p's parquet values with DuckDB's (parquet_judge.sh).

  parquet_compare.py duck EXPECTED OURS   DuckDB wrote and read EXPECTED's files; OURS is what
                                          d3p read from them (parquet_tool dump)
  parquet_compare.py d3p EXPECTED DUCK    d3p wrote EXPECTED's values; DUCK is what DuckDB read
                                          (parquet_duckdb.js read), with row groups, key-value
                                          metadata, statistics, encodings and codecs

Values must agree exactly (floats included: both sides widen float32 to double exactly).
"""
import json
import sys

# Columns d3p must refuse, with the feature its message must name.
REFUSED = {
    ("duck_v2.parquet", "delta"): "DELTA_BINARY_PACKED encoding",
    ("duck_struct.parquet", "pose"): "struct column",
}


def fail(msg):
    print("parquet_compare: FAIL: " + msg)
    sys.exit(1)


def first_diff(a, b):
    if len(a) != len(b):
        return "%d rows vs %d" % (len(a), len(b))
    for i, (x, y) in enumerate(zip(a, b)):
        if x != y or type(x) is bool and type(y) is not bool or type(y) is bool and type(x) is not bool:
            return "row %d: %r vs %r" % (i, x, y)
    return None


def duck(expected, ours):
    compared = refused = 0
    for name, exp in expected.items():
        got = ours.get(name)
        if got is None:
            fail(name + ": d3p did not read it")
        for key in ("rows", "row_groups"):
            if exp[key] != got[key]:
                fail("%s: %s %s (DuckDB) vs %s (d3p)" % (name, key, exp[key], got[key]))
        for col, values in exp["columns"].items():
            why = REFUSED.get((name, col))
            if why:
                msg = got["errors"].get(col, got["unsupported"].get(col, ""))
                if why not in msg:
                    fail("%s: column %s should be refused naming '%s', got %r" % (name, col, why, msg))
                refused += 1
                continue
            if col not in got["columns"]:
                fail("%s: column %s not read: %s" % (name, col, got["errors"].get(col, got["unsupported"].get(col))))
            d = first_diff(values, got["columns"][col])
            if d:
                fail("%s: column %s: DuckDB vs d3p: %s" % (name, col, d))
            compared += 1
    print("parquet_compare: d3p reads %d DuckDB columns exactly, refuses %d as expected" % (compared, refused))


def d3p(expected, duckdb):
    compared = stats_checked = 0
    for name, exp in expected.items():
        got = duckdb.get(name)
        if got is None:
            fail(name + ": DuckDB did not read it")
        if not (got.get("created_by") or "").startswith("d3p "):
            fail("%s: created_by %r" % (name, got.get("created_by")))
        for key in ("rows", "row_groups", "kv"):
            if exp[key] != got[key]:
                fail("%s: %s %r (d3p wrote) vs %r (DuckDB)" % (name, key, exp[key], got[key]))
        for col, values in exp["columns"].items():
            if col not in got["columns"]:
                fail("%s: DuckDB lacks column %s" % (name, col))
            d = first_diff(values, got["columns"][col])
            if d:
                fail("%s: column %s: d3p wrote vs DuckDB read: %s" % (name, col, d))
            compared += 1
        # Statistics per row group (300 rows each) of the scalar columns DuckDB prints exactly.
        codec = name.split("_")[1]
        want_codec = {"none": "UNCOMPRESSED"}.get(codec, codec.upper())
        ncols = len(exp["columns"])
        for i, (path, lo, hi, nulls, enc, got_codec) in enumerate(got["stats"]):
            if got_codec != want_codec:
                fail("%s: %s compressed %s, expected %s" % (name, path, got_codec, want_codec))
            col = path.split(",")[0].strip()
            rg = i // ncols
            rows = exp["columns"][col][rg * 300:(rg + 1) * 300]
            if col == "task":
                dict_used = "RLE_DICTIONARY" in enc
                if dict_used != ("_dict" in name):
                    fail("%s: column task encodings %s" % (name, enc))
            if col in ("i64", "i32", "task", "note", "maybe", "maybe_s"):
                present = [v for v in rows if v is not None]
                if nulls != len(rows) - len(present):
                    fail("%s: %s row group %d null_count %s, expected %d" % (name, col, rg, nulls, len(rows) - len(present)))
                if str(min(present)) != lo or str(max(present)) != hi:
                    fail("%s: %s row group %d min/max %r/%r, expected %r/%r" % (name, col, rg, lo, hi, min(present), max(present)))
                stats_checked += 1
    if stats_checked == 0:
        fail("no statistics were compared")
    print("parquet_compare: DuckDB reads %d d3p columns exactly; %d column chunk statistics, the "
          "metadata, created_by and codecs agree" % (compared, stats_checked))


def main():
    mode, a, b = sys.argv[1:4]
    with open(a) as f:
        expected = json.load(f)
    with open(b) as f:
        other = json.load(f)
    {"duck": duck, "d3p": d3p}[mode](expected, other)


if __name__ == "__main__":
    main()

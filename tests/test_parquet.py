"""One reader for Parquet files (sumo_ridepool/parquet.py): a `k=v` folder adds no column."""

from __future__ import annotations

import ast
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

import sumo_ridepool
from sumo_ridepool.parquet import read_arrow, read_frame

PACKAGE = Path(sumo_ridepool.__file__).parent
READERS = {"read_parquet", "read_table", "ParquetDataset", "dataset"}


def _write(tmp_path: Path) -> Path:
    folder = tmp_path / "dispatcher.name=rtv" / "theta=1.0"
    folder.mkdir(parents=True)
    path = folder / "requests.parquet"
    table = pa.table({"id": [1, 2]}).replace_schema_metadata({b"rate": b"gen_s"})
    pq.write_table(table, path)
    return path


def test_a_key_value_folder_adds_no_column(tmp_path: Path) -> None:
    path = _write(tmp_path)
    assert "theta" in pd.read_parquet(path).columns  # what pyarrow does by default
    assert list(read_frame(path).columns) == ["id"]
    table = read_arrow(path)
    assert table.column_names == ["id"]
    assert table.schema.metadata == {b"rate": b"gen_s"}


def test_no_other_module_reads_parquet_directly() -> None:
    """The package, and the benchmarks and tools that read run directories a user names."""
    root = Path(__file__).resolve().parents[1]
    offenders = []
    files = [*PACKAGE.rglob("*.py"), *(root / "benchmarks").rglob("*.py"),
             *(root / "tools").rglob("*.py")]
    for py in sorted(files):
        if py.name == "parquet.py" and py.parent == PACKAGE:
            continue
        for node in ast.walk(ast.parse(py.read_text(), filename=str(py))):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                    and node.func.attr in READERS
                    and isinstance(node.func.value, ast.Name)
                    and node.func.value.id in {"pd", "pq", "pandas", "ds"}):
                offenders.append(f"{py}:{node.lineno}")
    assert offenders == [], f"read Parquet through sumo_ridepool.parquet: {offenders}"

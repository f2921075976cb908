"""Reading one Parquet file as a table, never as a hive-partitioned folder.

pyarrow (and ``pandas.read_parquet`` through it) treats every ``key=value`` component of a
path as a partition column by default: a run directory named like a sweep's variant
(``runs/theta=1.0/requests.parquet``) would gain a ``theta`` column, or fail when the value
does not parse. Every read of a Parquet file in the package goes through this module, and
``tests/test_parquet.py`` checks that no other module calls pyarrow's or pandas' readers.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import pandas as pd
    import pyarrow as pa


def read_frame(path: str | Path) -> pd.DataFrame:
    """Read the Parquet file ``path`` into a DataFrame (no partition columns from its path).

    Raises
    ------
    OSError, ValueError, pyarrow.ArrowException
        As ``pandas.read_parquet``: the caller names the file in its own message.
    """
    import pandas as pd

    return pd.read_parquet(path, partitioning=None)


def read_arrow(path: str | Path) -> pa.Table:
    """Read the Parquet file ``path`` into a pyarrow Table (keeps the schema's metadata).

    Raises
    ------
    OSError, pyarrow.ArrowException
        As ``pyarrow.parquet.read_table``.
    """
    import pyarrow.parquet as pq

    return pq.read_table(path, partitioning=None)

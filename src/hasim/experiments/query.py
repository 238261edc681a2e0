"""``hasim results query``: DuckDB SQL over a store's rows, with the least privilege needed.

The store's chunks are checked (:mod:`.integrity`) and read into memory first; DuckDB then
sees them only as the in-memory table ``results``. Before the user's SQL runs, the
connection loses all access outside itself -- ``enable_external_access = false`` (no file
reads or writes: no ``COPY ... TO``, ``read_csv('/etc/...')``, ``ATTACH``, ``INSTALL``),
extension auto-loading off -- and ``lock_configuration = true`` so the SQL cannot turn any
of it back on. The query can only read the rows of this store.
"""

from __future__ import annotations

import pyarrow as pa

from ..io.bounded import shorten
from .store import ResultStore, StoreError

# set in this order, before the user's SQL; the last one freezes them all
_LOCKDOWN = (
    ("autoinstall_known_extensions", "false"),
    ("autoload_known_extensions", "false"),
    ("allow_community_extensions", "false"),
    ("enable_external_access", "false"),
    ("lock_configuration", "true"),
)
_REQUIRED = {"enable_external_access", "lock_configuration"}


def _locked_connection(table: pa.Table):
    import duckdb

    con = duckdb.connect(":memory:")
    try:
        con.register("results_arrow", table)
        con.execute("CREATE TABLE results AS SELECT * FROM results_arrow")
        con.unregister("results_arrow")
        for name, value in _LOCKDOWN:
            try:
                con.execute(f"SET {name} = {value}")
            except duckdb.Error:
                if name in _REQUIRED:  # an old DuckDB without them: do not run unconfined
                    raise StoreError(
                        f"hasim results query needs a DuckDB with the '{name}' setting "
                        f"(have {duckdb.__version__}): pip install -U duckdb"
                    ) from None
    except BaseException:
        con.close()
        raise
    return con


def query(store: ResultStore, sql: str) -> pa.Table:
    """Run DuckDB SQL over the store's rows (table ``results``); an Arrow table."""
    try:
        import duckdb
    except ImportError:
        raise StoreError("hasim results query needs DuckDB: pip install duckdb") from None
    con = _locked_connection(store.read_table())
    try:
        try:
            rel = con.sql(sql)
        except duckdb.Error as e:
            raise StoreError(f"SQL error: {shorten(str(e).splitlines()[0])}") from None
        if rel is None:  # a statement without a result (e.g. CREATE)
            return pa.table({})
        # duckdb >= 1.4 names it to_arrow_table; older releases fetch_arrow_table
        fetch = getattr(rel, "to_arrow_table", None) or rel.fetch_arrow_table
        try:
            return fetch()
        except duckdb.Error as e:
            raise StoreError(f"SQL error: {shorten(str(e).splitlines()[0])}") from None
    finally:
        con.close()

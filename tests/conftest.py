"""Shared fixtures and the Hypothesis profiles of the suite.

Property tests are derandomized by default (profile ``repeatable``): the same code gives the
same examples on every run, so a pass or a failure never depends on the draw. Bugs a property
test once found are pinned beside it with ``@example``. To explore new random examples, run
``python -m pytest --hypothesis-profile=explore``.
"""

from __future__ import annotations

import pyarrow as pa
import pytest
from hypothesis import settings

settings.register_profile("repeatable", derandomize=True, database=None, deadline=None)
settings.register_profile("explore", deadline=None)
settings.load_profile("repeatable")


@pytest.fixture(scope="session")
def mitll_encounters():
    """The 50 packaged MIT Lincoln Laboratory sample encounters (read-only)."""
    from hasim.realdata.mitll import load_encounters

    return load_encounters()


def _ipc_bytes(table: pa.Table) -> bytes:
    sink = pa.BufferOutputStream()
    with pa.ipc.new_stream(sink, table.schema) as w:
        w.write_table(table.combine_chunks())
    return sink.getvalue().to_pybytes()


@pytest.fixture(scope="session")
def ipc_bytes():
    """Canonical bytes of an Arrow table (NaN-safe, unlike ``Table.equals``)."""
    return _ipc_bytes

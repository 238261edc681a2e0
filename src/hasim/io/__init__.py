"""Files in and out: the safe writer every output uses, bounded readers for user files."""

from .bounded import (
    ECHO_LIMIT,
    CorruptFileError,
    InputError,
    load_yaml,
    read_text,
    reject_constant,
    shorten,
)
from .names import safe_name
from .safe_write import (
    OutputError,
    check_output_path,
    save_figure,
    write_atomic,
    write_bytes,
    write_group,
    write_json,
    write_parquet,
    write_text,
)

__all__ = [
    "ECHO_LIMIT",
    "CorruptFileError",
    "InputError",
    "OutputError",
    "check_output_path",
    "load_yaml",
    "read_text",
    "reject_constant",
    "safe_name",
    "save_figure",
    "shorten",
    "write_atomic",
    "write_bytes",
    "write_group",
    "write_json",
    "write_parquet",
    "write_text",
]

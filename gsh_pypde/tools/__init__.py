"""Low-level helpers shared by the whole package: input validation and safe file output.

Nothing here knows about the physics; every other module may import from here.

.. autosummary::
   :nosignatures:

   ~validation.check_real
   ~validation.check_range
   ~validation.check_int
   ~validation.check_choice
   ~io.jsonable
   ~io.write_text_atomic
   ~io.write_field
   ~io.read_field
   ~io.FieldSeries
   ~io.read_series_frame
   ~io.read_series_times
   ~io.Journal
"""

from __future__ import annotations

from .io import (
    FieldSeries,
    Journal,
    jsonable,
    prepare_output_dir,
    read_field,
    read_field_attrs,
    read_series_frame,
    read_series_times,
    write_csv_atomic,
    write_field,
    write_figure,
    write_json_atomic,
    write_text_atomic,
)
from .validation import (
    check_choice,
    check_int,
    check_nonnegative,
    check_positive,
    check_range,
    check_real,
    is_number,
)

__all__ = [
    "FieldSeries",
    "Journal",
    "check_choice",
    "check_int",
    "check_nonnegative",
    "check_positive",
    "check_range",
    "check_real",
    "is_number",
    "jsonable",
    "prepare_output_dir",
    "read_field",
    "read_field_attrs",
    "read_series_frame",
    "read_series_times",
    "write_csv_atomic",
    "write_field",
    "write_figure",
    "write_json_atomic",
    "write_text_atomic",
]

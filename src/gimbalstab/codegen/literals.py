"""C literals, tables and sums: the pieces of generated C that print numbers."""

from __future__ import annotations

import re

import numpy as np


def c_literal(value: float, *, real: str = "double") -> str:
    """A C literal of type ``real`` that round-trips.

    For ``"double"``: ``%.17g``, with ``.0`` added to integral values. For ``"float"``:
    the value rounded to the nearest float, printed with ``%.9g`` and the suffix ``f``,
    so that the compiler converts nothing (clean under ``-Wconversion``) and the float
    build holds exactly ``float32(value)``.

    Examples
    --------
    >>> c_literal(0.1), c_literal(0.1, real="float"), c_literal(10.0, real="float")
    ('0.10000000000000001', '0.100000001f', '10.0f')

    Raises
    ------
    ValueError
        For a ``real`` other than ``"double"`` and ``"float"`` (a typo would give a double silently).
    """
    if real == "float":
        text, suffix = "%.9g" % float(np.float32(value)), "f"
    elif real == "double":
        text, suffix = "%.17g" % float(value), ""
    else:
        raise ValueError(f"real must be 'double' or 'float', found {real!r}")
    # an integral value gets ".0" (a C int literal would be an int); one with a point, an exponent, nan or inf does not
    return (text if re.search("[.en]", text) else text + ".0") + suffix


def c_table(name: str, values: np.ndarray, *, real_t: str, real: str, comment: str) -> str:
    """``static const real_t name[..] = {..};`` of a 1-D or 2-D table, with ``comment`` above it."""
    dims = "".join(f"[{d}]" for d in values.shape)
    if values.ndim == 1:
        body = "{" + ", ".join(c_literal(v, real=real) for v in values) + "}"
    else:
        rows = ",\n".join("    {" + ", ".join(c_literal(v, real=real) for v in row) + "}" for row in values)
        body = "{\n" + rows + "\n}"
    return f"/* {name}: {comment} */\nstatic const {real_t} {name}{dims} = {body};\n"


def group_sums(*sums: str) -> str:
    """``(a) + (b)`` of the non-empty sums, left to right, as in NumPy's ``a + b``."""
    parts = [s for s in sums if s]
    if len(parts) == 1:
        return parts[0]
    return " + ".join(f"({p})" for p in parts)

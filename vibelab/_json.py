"""Plain JSON values from vibelab's results: one sanitiser for every layer.

:func:`json_safe` turns what the analysis returns (numpy scalars and arrays, tuples,
NaN and infinities, paths) into what :func:`json.dumps` writes with ``allow_nan=False``.
It imports nothing of vibelab, so every layer may use it.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping

__all__ = ["json_safe"]


def json_safe(value):
    """``value`` as plain JSON types: numpy scalars/arrays to Python, NaN and inf to None.

    Parameters
    ----------
    value : object
        A result: numbers, strings, None, mappings, sequences, numpy scalars or arrays,
        paths, nested in any way.

    Returns
    -------
    object
        A copy made of ``None``, ``bool``, ``int``, ``float`` (finite), ``str``, ``list``
        and ``dict`` with string keys: mappings keep their keys as ``str(key)``; tuples,
        lists, sets and arrays become lists (an array's nesting kept, a 0-d array its
        scalar); numpy scalars their Python value; a NaN or infinite float None; a path
        its ``os.fspath``; anything else its ``str``.

    Notes
    -----
    JSON has no NaN or infinity (RFC 8259, section 6): a number that is not finite is
    written ``null``, which readers take as "not known".

    References
    ----------
    .. [1] T. Bray (ed.), "The JavaScript Object Notation (JSON) Data Interchange
       Format", RFC 8259, IETF, 2017, section 6.
    """
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple | set | frozenset):
        return [json_safe(v) for v in value]
    tolist = getattr(value, "tolist", None)  # numpy scalars and arrays
    if callable(tolist):
        return json_safe(tolist())
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return str(value)

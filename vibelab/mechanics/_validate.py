"""The former mechanics argument checks, now :mod:`vibelab._validation` (private).

No mechanics module uses this any more. It keeps the two names that modules outside
the package still import, as thin calls of the shared checks, until they import
those: ``drive.stepper`` (-> :func:`vibelab._validation.check_positive`) and
``modal.predict`` (-> :func:`vibelab._validation.check_nut_position`). Delete it then.
"""

from __future__ import annotations

from .._validation import check_nut_position as _nut_positions  # noqa: F401
from .._validation import check_positive


def _positive_number(name: str, value) -> float:
    return check_positive(value, name)


__all__: list[str] = []

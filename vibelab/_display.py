"""Short text and HTML summaries of result objects, for ``print`` and Jupyter.

A result's ``__repr__`` is a heading line and a small table (one row per mode, peak,
resonance...), never its arrays: ``print(estimate)`` of a modal estimate is a few
hundred characters, and ``_repr_html_`` gives the same table as HTML in a notebook.
Imports nothing of vibelab, so every layer may use it.
"""

from __future__ import annotations

import html
import math
import numbers

__all__ = ["fmt", "Summary", "Summarised"]


def fmt(value, digits: int = 4) -> str:
    """One value as a short string: numbers to ``digits`` significant figures.

    Parameters
    ----------
    value : object
        A number, None, a string or anything else (its ``str``).
    digits : int
        Significant figures of a real number.

    Returns
    -------
    str
        ``"-"`` for None or NaN, ``f"{value:.{digits}g}"`` for a real number, the
        string itself otherwise.
    """
    if value is None:
        return "-"
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        v = float(value)
        return "-" if math.isnan(v) else f"{v:.{digits}g}"
    return str(value)


class Summary:
    """A heading, ``key: value`` facts and an optional table, shown as text or HTML.

    Parameters
    ----------
    title : str
        The heading (the class and what it is of, e.g. ``"ModalEstimate of accel_y"``).
    facts : sequence of (str, object)
        Scalars worth a glance (resolution, counts); values through :func:`fmt`.
    columns : sequence of str
        Table headings (units in brackets).
    rows : sequence of sequence
        Table rows, one value per column.
    max_rows : int
        Rows shown; the rest are counted in a last line.
    max_width : int
        Widest cell of the text table; a longer one (a note) is cut and ends in "..."
        (the HTML table keeps it whole).
    """

    def __init__(self, title, facts=(), columns=(), rows=(), max_rows: int = 12,
                 max_width: int = 40):
        self.title = str(title)
        self.facts = [(str(k), fmt(v)) for k, v in facts]
        self.columns = [str(c) for c in columns]
        self.rows = [[fmt(v) for v in r] for r in rows]
        self.max_rows = int(max_rows)
        self.max_width = int(max_width)

    def text(self) -> str:
        """The summary as plain text (``__repr__``).

        Returns
        -------
        str
            The heading with the facts, then the table in aligned columns.
        """
        head = self.title
        if self.facts:
            head += " (" + ", ".join(f"{k} {v}" for k, v in self.facts) + ")"
        lines = [head]
        if self.columns and self.rows:
            w = self.max_width
            shown = [[v if len(v) <= w else v[: w - 3] + "..." for v in r]
                     for r in self.rows[: self.max_rows]]
            widths = [max(len(c), *(len(r[j]) for r in shown))
                      for j, c in enumerate(self.columns)]
            lines.append("  " + "  ".join(c.rjust(w) for c, w in zip(self.columns, widths,
                                                                       strict=True)))
            for r in shown:
                lines.append("  " + "  ".join(v.rjust(w) for v, w in zip(r, widths,
                                                                         strict=True)))
            if len(self.rows) > len(shown):
                lines.append(f"  ... {len(self.rows) - len(shown)} more")
        return "\n".join(lines)

    def html(self) -> str:
        """The summary as an HTML fragment (``_repr_html_``).

        Returns
        -------
        str
            A heading paragraph and a ``<table>`` (escaped), no arrays.
        """
        e = html.escape
        facts = "".join(f"<br><small>{e(k)}: {e(v)}</small>" for k, v in self.facts)
        out = [f"<p><b>{e(self.title)}</b>{facts}</p>"]
        if self.columns and self.rows:
            shown = self.rows[: self.max_rows]
            out.append("<table><thead><tr>"
                       + "".join(f"<th>{e(c)}</th>" for c in self.columns)
                       + "</tr></thead><tbody>")
            for r in shown:
                out.append("<tr>" + "".join(f"<td>{e(v)}</td>" for v in r) + "</tr>")
            out.append("</tbody></table>")
            if len(self.rows) > len(shown):
                out.append(f"<p><small>... {len(self.rows) - len(shown)} more</small></p>")
        return "".join(out)


class Summarised:
    """Mixin: ``__repr__`` and ``_repr_html_`` of a result from its ``_summary()``.

    The class defines ``_summary()`` returning a :class:`Summary`; ``print(result)``
    shows its text, a notebook its HTML. A dataclass using it is declared with
    ``repr=False``, else the generated ``__repr__`` (every field, arrays in full)
    would hide this one.
    """

    __slots__ = ()

    def __repr__(self) -> str:
        return self._summary().text()

    def _repr_html_(self) -> str:
        return self._summary().html()

"""Text beside a figure's axes: the tables of peaks, modes and resonances."""

from __future__ import annotations

__all__ = ["side_table"]


def side_table(ax, heading, rows, max_rows=None, max_chars=36):
    """Write ``rows`` as one text block beside (right of) ``ax``.

    Labels in a block cannot collide with each other or cover the data, however close
    the peaks are. The block fits the axes: at most as many rows as its height holds
    (``max_rows`` when given), the rest summed up as "and N more", and each row cut to
    ``max_chars`` characters, so a long list neither runs off the figure's bottom nor
    squeezes the axes sideways.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes the block is written beside.
    heading : str
        First line of the block.
    rows : list of str
        One line each ("none" when empty).
    max_rows : int, optional
        Lines shown; default None: as many as the axes' height holds.
    max_chars : int
        Longest line; longer ones end in "...".

    Returns
    -------
    matplotlib.text.Text
        The block.
    """
    fontsize = 7
    if max_rows is None:
        fig = ax.get_figure()
        height_pt = ax.get_position().height * fig.get_figheight() * 72.0
        max_rows = max(3, int(height_pt / (fontsize * 1.25)) - 2)
    if len(rows) > max_rows:
        rows = rows[: max_rows - 1] + [f"and {len(rows) - max_rows + 1} more"]
    rows = [r if len(r) <= max_chars else r[: max_chars - 3] + "..." for r in rows]
    text = "\n".join([heading] + (rows or ["none"]))
    return ax.text(1.02, 1.0, text, transform=ax.transAxes, va="top", ha="left", fontsize=fontsize,
            family="monospace")

"""Short printouts of result objects: a title and a few ``key: value`` rows, as text
(``__repr__``) and as an HTML table (``_repr_html_``, what Jupyter shows), so that a result
as the last expression of a cell reads as a summary rather than as whole arrays."""
from __future__ import annotations

import html

import numpy as np

# Vectors longer than this print their first entries and "..." (a base-parameter vector of
# a 7-joint arm has 60 and more).
MAX_ENTRIES = 8


def vec(x, digits: int = 4) -> str:
    """``[0.8, -0.4]``: a 1-D array's first ``MAX_ENTRIES`` entries to ``digits`` digits."""
    a = np.asarray(x, dtype=float).reshape(-1)
    cells = [f"{v:.{digits}g}" for v in a[:MAX_ENTRIES]]
    more = f", ... ({a.size} in all)" if a.size > MAX_ENTRIES else ""
    return "[" + ", ".join(cells) + more + "]"


def shape(x) -> str:
    """``(401, 2)``, or ``None``."""
    return "None" if x is None else str(tuple(np.shape(x)))


def span(x, unit: str = "") -> str:
    """``first -> last`` of a series (its finite samples), with a unit."""
    a = np.asarray(x, dtype=float).reshape(-1)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return "no finite sample"
    u = f" {unit}" if unit else ""
    return f"{a[0]:.4g} -> {a[-1]:.4g}{u}"


def text(title: str, rows) -> str:
    """``title`` then one ``  key: value`` line per row (keys aligned)."""
    rows = [(str(k), str(v)) for k, v in rows]
    w = max((len(k) for k, _ in rows), default=0)
    return "\n".join([title] + [f"  {k.ljust(w)}  {v}" for k, v in rows])


def table(title: str, rows) -> str:
    """The same rows as an HTML table with ``title`` as its caption."""
    e = html.escape
    body = "".join(f"<tr><th style=\"text-align:left\">{e(str(k))}</th>"
                   f"<td style=\"text-align:left\">{e(str(v))}</td></tr>" for k, v in rows)
    return f"<table><caption>{e(title)}</caption><tbody>{body}</tbody></table>"

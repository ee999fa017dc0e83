r"""Text a submission controls, made safe for feedback, the gradebook and Gradescope.

Every string that comes from a student (exception names and messages, type names,
notebook metadata, file names, student ids) goes through one of these before it is
written anywhere:

- :func:`clean`: one line, no control or bidirectional-override characters, short;
- :func:`code`: :func:`clean` inside a Markdown code span whose content cannot close it,
  so it is shown literally in Markdown and (after ``html.escape``) in HTML;
- :func:`md_escape`: a backslash before every ASCII punctuation character, for an id in
  a Markdown heading;
- :func:`csv_cell`: a leading ``'`` for a cell a spreadsheet would run as a formula
  (``=``, ``+``, ``-``, ``@``, tab, carriage return, and their full-width forms).

Examples
--------
>>> code("boom`\n**Total: 5 / 5**")
"`boom' **Total: 5 / 5**`"
>>> csv_cell('=HYPERLINK("http://x")')
'\'=HYPERLINK("http://x")'
"""

from __future__ import annotations

import re
import unicodedata

__all__ = ["clean", "code", "md_escape", "csv_cell", "identifier"]

_BIDI = {chr(c) for c in (*range(0x202A, 0x202F), *range(0x2066, 0x206A), 0x200E, 0x200F)}
_FORMULA = ("=", "+", "-", "@", "\t", "\r", "\n", "\uff1d", "\uff0b", "\uff0d", "\uff20")


def clean(text: object, limit: int = 200) -> str:
    """Return ``text`` as one short line of printable characters."""
    try:
        s = str(text)
    except Exception:  # noqa: BLE001 - a str() that raises is shown as nothing
        s = ""
    s = s[: limit * 4]
    out = []
    for ch in s:
        if ch in _BIDI:
            continue
        cat = unicodedata.category(ch)
        if cat in ("Cc", "Cf", "Zl", "Zp", "Cs", "Co", "Cn"):
            out.append(" ")
        else:
            out.append(ch)
    s = re.sub(r"\s+", " ", "".join(out)).strip()
    if len(s) > limit:
        s = s[: limit - 1].rstrip() + "…"
    return s


def code(text: object, limit: int = 200) -> str:
    """Return ``text`` cleaned, in a Markdown code span it cannot break out of."""
    s = clean(text, limit).replace("`", "'")
    return f"`{s}`" if s else "``"


def md_escape(text: object, limit: int = 100) -> str:
    """Return ``text`` cleaned with every ASCII punctuation character backslash-escaped."""
    return re.sub(r"([!-/:-@\[-`{-~])", r"\\\1", clean(text, limit))


def csv_cell(text: object) -> str:
    """Return ``text`` so that a spreadsheet shows it and never evaluates it."""
    s = str(text)
    return "'" + s if s.startswith(_FORMULA) else s


def identifier(text: object, limit: int = 60) -> str:
    """Return ``text`` if it is a Python identifier (shortened), else ``"?"``."""
    s = str(text)[:limit]
    return s if s.isidentifier() else "?"

"""Convert the shipped BSC5 JSON (``data/bsc5/bsc5-short.json``) to ``data/bsc5/bsc5.csv``.

Reproducible: the output depends only on the JSON (rows in HR order, fixed number
formats, ``\\n`` line endings, UTF-8), so running it twice gives the same bytes.
CI can check that the shipped CSV is up to date with ``--check``.

Columns
-------
hr             Harvard Revised number (int)
name           common (IAU) name, or empty
bayer          Bayer letter (Greek, possibly with a superscript digit), or empty
flamsteed      Flamsteed number, or empty
constellation  three-letter IAU abbreviation, or empty
ra_deg         right ascension, J2000, epoch 2000.0, degrees (from the "HHh MMm SS.Ss" string)
dec_deg        declination, J2000, epoch 2000.0, degrees (from "+DD° MM′ SS″";
               "-00°" keeps its sign)
vmag           visual magnitude V
temp_k         colour temperature the source repository computed (K), or empty

Usage::

    python scripts/convert_bsc5.py            # write data/bsc5/bsc5.csv
    python scripts/convert_bsc5.py --check    # exit 1 if the CSV is missing or stale
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "data" / "bsc5" / "bsc5-short.json"
DST = ROOT / "data" / "bsc5" / "bsc5.csv"

COLUMNS = [
    "hr",
    "name",
    "bayer",
    "flamsteed",
    "constellation",
    "ra_deg",
    "dec_deg",
    "vmag",
    "temp_k",
]

_RA = re.compile(r"^(\d{1,2})h (\d{1,2})m (\d{1,2}(?:\.\d+)?)s$")
_DEC = re.compile(r"^([+-])(\d{1,2})° (\d{1,2})′ (\d{1,2}(?:\.\d+)?)″$")


def ra_deg_from_string(text: str) -> float:
    """Parse ``"06h 45m 08.9s"`` to degrees (15 degrees per hour)."""
    m = _RA.match(text.strip())
    if m is None:
        raise ValueError(f"cannot parse right ascension {text!r}; expected like '06h 45m 08.9s'")
    h, mi, s = int(m[1]), int(m[2]), float(m[3])
    if h >= 24 or mi >= 60 or s >= 60:
        raise ValueError(f"right ascension out of range: {text!r}")
    return 15.0 * (h + mi / 60.0 + s / 3600.0)


def dec_deg_from_string(text: str) -> float:
    """Parse ``"-16° 42′ 58″"`` to degrees; the sign applies to the whole value (also ``-00°``)."""
    m = _DEC.match(text.strip())
    if m is None:
        raise ValueError(f"cannot parse declination {text!r}; expected like '-16° 42′ 58″'")
    sign = -1.0 if m[1] == "-" else 1.0
    d, mi, s = int(m[2]), int(m[3]), float(m[4])
    if d > 90 or mi >= 60 or s >= 60:
        raise ValueError(f"declination out of range: {text!r}")
    return sign * (d + mi / 60.0 + s / 3600.0)


def convert(records: list[dict]) -> str:
    """Return the CSV text for the JSON records."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(COLUMNS)
    for r in sorted(records, key=lambda r: int(r["HR"])):
        writer.writerow(
            [
                int(r["HR"]),
                r.get("N", ""),
                r.get("B", ""),
                r.get("F", ""),
                r.get("C", ""),
                f"{ra_deg_from_string(r['RA']):.6f}",
                f"{dec_deg_from_string(r['Dec']):.6f}",
                f"{float(r['V']):.2f}",
                r.get("K", ""),
            ]
        )
    return out.getvalue()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only check the CSV is up to date")
    args = parser.parse_args(argv)
    records = json.loads(SRC.read_text(encoding="utf-8"))
    text = convert(records)
    if args.check:
        if not DST.exists() or DST.read_text(encoding="utf-8") != text:
            print(
                f"{DST.relative_to(ROOT)} is stale: run python scripts/convert_bsc5.py",
                file=sys.stderr,
            )
            return 1
        print(f"{DST.relative_to(ROOT)} is up to date ({len(records)} stars)")
        return 0
    DST.write_text(text, encoding="utf-8", newline="")
    print(f"wrote {DST.relative_to(ROOT)}: {len(records)} stars")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

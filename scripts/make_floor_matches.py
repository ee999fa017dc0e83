"""Write ``data/surround_view_4fisheye/labkit_floor_matches.csv`` (lab 07's real correspondences).

The putative floor correspondences of the four real cameras come from
:func:`labkit.exercises.lab07.scene.ground_matches`: SIFT features matched on each camera's
bird's-eye view of the floor, loosely filtered by a similarity between neighbouring views,
mapped back to fisheye pixels. SIFT takes tens of seconds on a busy machine and its output
varies slightly between OpenCV versions, so the result is shipped and the lab reads it with
:func:`~labkit.exercises.lab07.scene.load_floor_matches`.

Usage::

    python scripts/make_floor_matches.py            # write the CSV
    python scripts/make_floor_matches.py --check    # exit 1 if it differs from a fresh run
"""

from __future__ import annotations

import argparse
import sys

from labkit.data import dataset_path
from labkit.exercises.lab07.scene import FLOOR_MATCHES_FILE, floor_matches_csv, ground_matches


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare, do not write")
    args = parser.parse_args(argv)
    text = floor_matches_csv(ground_matches())
    path = dataset_path("surround_view_4fisheye") / FLOOR_MATCHES_FILE
    if args.check:
        same = path.is_file() and path.read_text(encoding="utf-8") == text
        print(f"{path.name}: {'up to date' if same else 'differs from a fresh run'}")
        return 0 if same else 1
    path.write_text(text, encoding="utf-8", newline="\n")
    print(f"wrote {path} ({text.count(chr(10)) - 1} correspondences)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

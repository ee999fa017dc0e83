"""Find the data sets that ship with labkit.

A data set is a folder holding a ``PROVENANCE.md`` (where the data come from, the
licence, what was checked). In a clone the folders live in the top-level ``data/``;
in an installed wheel they are the package ``labkit._data`` (``pyproject.toml`` maps one
to the other). Notebooks and library code never hard-code a path; they call
:func:`dataset_path`::

    from labkit.data import dataset_path
    images = sorted(dataset_path("opencv_stereo_chessboard").glob("left*.jpg"))

Shipped sets:

- ``opencv_stereo_chessboard``: OpenCV's 13 + 13 stereo chessboard images (9x6 inner
  corners, 640x480) with OpenCV's and Bouguet's published calibrations.
- ``bsc5``: the Yale Bright Star Catalogue (9,096 stars); ``bsc5.csv`` is the compact
  form (hr, name, bayer, flamsteed, constellation, ra_deg, dec_deg, vmag, temp_k; J2000),
  regenerated from ``bsc5-short.json`` by ``scripts/convert_bsc5.py``.
- ``surround_view_4fisheye``: four 960x640 fisheye frames of one car (front, back, left,
  right) with their ``cv2.fisheye`` intrinsics and ground homographies (MIT), and
  ``labkit_floor_matches.csv``, lab 07's floor correspondences between neighbouring cameras
  (written by ``scripts/make_floor_matches.py``).
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["dataset_path", "list_datasets", "data_roots"]

_PACKAGE_DIR = Path(__file__).resolve().parent
_MARKER = "PROVENANCE.md"


def data_roots() -> list[Path]:
    """Return the folders searched for data sets, first match wins.

    Returns
    -------
    list of pathlib.Path
        The installed package's ``labkit/_data`` (a wheel) and the clone's ``data/`` folder
        next to the package (a clone or an editable install), those that hold data sets.

    Examples
    --------
    >>> all(root.is_dir() for root in data_roots())
    True
    """
    candidates = [_PACKAGE_DIR / "_data", _PACKAGE_DIR.parent / "data"]
    return [
        root
        for root in candidates
        if root.is_dir() and any((d / _MARKER).is_file() for d in root.iterdir())
    ]


def _available() -> dict[str, Path]:
    found: dict[str, Path] = {}
    for root in data_roots():
        for folder in sorted(root.iterdir()):
            if folder.is_dir() and (folder / _MARKER).is_file():
                found.setdefault(folder.name, folder)
    return found


def list_datasets() -> list[str]:
    """Return the names of the shipped data sets, sorted.

    Returns
    -------
    list of str

    Examples
    --------
    >>> "bsc5" in list_datasets() and "opencv_stereo_chessboard" in list_datasets()
    True
    """
    return sorted(_available())


def dataset_path(name: str) -> Path:
    """Return the folder of the shipped data set ``name``.

    Works in a clone, an editable install and an installed wheel.

    Parameters
    ----------
    name : str
        A name from :func:`list_datasets`, e.g. ``"opencv_stereo_chessboard"`` or ``"bsc5"``.

    Returns
    -------
    pathlib.Path
        An existing folder holding the data files and their ``PROVENANCE.md``.

    Raises
    ------
    TypeError
        If ``name`` is not a string.
    ValueError
        If there is no such data set; the message lists the available ones.

    Examples
    --------
    >>> (dataset_path("bsc5") / "bsc5.csv").is_file()
    True
    >>> dataset_path("nope")
    Traceback (most recent call last):
    ...
    ValueError: no data set named 'nope'; available: bsc5, opencv_stereo_chessboard...
    """
    if not isinstance(name, str):
        raise TypeError(f"expected `name` to be a str, got {type(name).__name__}")
    available = _available()
    if name in available:
        return available[name]
    if not available:
        looked = ", ".join(str(p) for p in (_PACKAGE_DIR / "_data", _PACKAGE_DIR.parent / "data"))
        raise ValueError(
            f"no data set named {name!r}: labkit found no data folder at all (looked in "
            f"{looked}); reinstall labkit (pip install labkit) or run from a full clone"
        )
    raise ValueError(f"no data set named {name!r}; available: {', '.join(sorted(available))}")

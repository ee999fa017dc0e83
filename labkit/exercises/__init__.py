"""The labs' specifications: one package ``labkit.exercises.labNN`` per lab.

Each lab package holds

- ``spec.py``: the :class:`~labkit.labformat.Lab` ``LAB`` with its exercises (references,
  public and hidden cases, comparisons, hints, banned calls);
- ``scene.py``: the scene (cameras, boards, point sets) shared by the notebook, the cases
  and the widgets;
- ``__init__.py``: exports ``LAB`` and the names notebooks import.

Labs are discovered, not registered: every subpackage named ``labNN`` (two digits) is a
lab, so adding ``labkit/exercises/lab05/`` (``labkit new-lab 05``) is all it takes. Exercise
names are unique across all labs, so ``labkit.check("build_dlt_matrix")`` needs no lab
number.

Examples
--------
>>> sorted(lab_modules())[:2]
['00', '01']
>>> get_lab(1).name
'least_squares_calibration'
>>> lab, ex = find_exercise("intrinsic_matrix")
>>> lab.number, ex.points
('00', 1.0)
"""

from __future__ import annotations

import importlib
import pkgutil
import re

from labkit.labformat import Exercise, Lab

__all__ = ["lab_modules", "get_lab", "all_labs", "find_exercise"]

_LAB_PACKAGE = re.compile(r"^lab(\d\d)$")


def lab_modules() -> dict[str, str]:
    """Return lab number -> module name of every lab package found in :mod:`labkit.exercises`.

    A lab package is a subpackage named ``labNN`` (two digits); plain modules and other
    names are ignored. Found by listing the package's folder, so no registry needs editing.

    Returns
    -------
    dict of str to str
        ``{"00": "labkit.exercises.lab00", ...}``, in number order.

    Examples
    --------
    >>> lab_modules()["02"]
    'labkit.exercises.lab02'
    """
    found: dict[str, str] = {}
    for info in pkgutil.iter_modules(__path__):
        m = _LAB_PACKAGE.match(info.name)
        if m and info.ispkg:
            found[m.group(1)] = f"{__name__}.{info.name}"
    return dict(sorted(found.items()))


def _key(number: str | int) -> str:
    text = str(number).strip()
    if not text.isdigit():
        raise KeyError(f"lab numbers are digits such as '01' or 1, got {number!r}")
    return f"{int(text):02d}"


def get_lab(number: str | int) -> Lab:
    """Return the :class:`~labkit.labformat.Lab` with this number (``"01"``, ``1`` or ``"1"``).

    Parameters
    ----------
    number : str or int
        The lab number.

    Returns
    -------
    Lab
        The ``LAB`` of ``labkit.exercises.labNN``.

    Raises
    ------
    KeyError
        If there is no such lab (the message lists the labs there are).
    TypeError
        If the lab package does not define a ``LAB`` whose number is its own.

    Examples
    --------
    >>> get_lab("00").title
    'Orientation: homogeneous coordinates and the pinhole camera'
    """
    key = _key(number)
    avail = lab_modules()
    if key not in avail:
        raise KeyError(f"no lab {number!r}; available labs: {', '.join(avail)}")
    module = importlib.import_module(avail[key])
    lab = getattr(module, "LAB", None)
    if not isinstance(lab, Lab):
        raise TypeError(
            f"{avail[key]} must define LAB = Lab(...) (see labkit.labformat); "
            f"found {type(lab).__name__}"
        )
    if lab.number != key:
        raise TypeError(
            f"{avail[key]}.LAB has number {lab.number!r}; a lab package labNN must hold lab NN "
            f"(set number={key!r})"
        )
    return lab


def all_labs() -> list[Lab]:
    """Return every lab whose package is installed, in number order.

    Examples
    --------
    >>> [lab.number for lab in all_labs()][:3]
    ['00', '01', '02']
    """
    return [get_lab(n) for n in lab_modules()]


def find_exercise(name: str) -> tuple[Lab, Exercise]:
    """Find an exercise by name (or ``"NN.name"``) across all labs.

    Parameters
    ----------
    name : str
        The exercise name (``"solve_dlt"``), or lab number and name (``"01.solve_dlt"``).

    Returns
    -------
    (Lab, Exercise)

    Raises
    ------
    KeyError
        If no lab has such an exercise.

    Examples
    --------
    >>> lab, ex = find_exercise("01.solve_dlt")
    >>> lab.number, ex.title
    ('01', 'Solve A p = 0 with ||p|| = 1 by the SVD')
    """
    if "." in name:
        number, _, short = name.partition(".")
        lab = get_lab(number)
        return lab, lab.exercise(short)
    for lab in all_labs():
        for ex in lab.exercises:
            if ex.name == name:
                return lab, ex
    raise KeyError(
        f"no exercise called {name!r}; check the spelling in the notebook's instructions"
    )

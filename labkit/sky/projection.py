"""Directions through a posed camera into pixels (:mod:`labkit.models.directions`)."""

from __future__ import annotations

from labkit.models.directions import project_directions

__all__ = ["project_directions"]

"""Synthetic night-sky images with ground truth (:mod:`labkit.synthetic.sky`).

``render_sky(camera, directions, vmag, R_cam_ref, image_size, ...)`` takes the catalogue
directions at a site and time (:func:`labkit.sky.star_directions`, a ``StarDirections`` is
accepted) and the catalogue ids (``hr=``) into its truth.
"""

from __future__ import annotations

from labkit.synthetic.sky import SkyImage, render_sky

__all__ = ["SkyImage", "render_sky"]

"""Image-domain maps: where each output pixel samples its source, and how images are mixed.

- :mod:`labkit.imaging.cylinder` wide-angle images on a cylinder (Yebes et al.'s Eqs. 1-4
  for the equidistant fisheye and the same map for any :mod:`labkit.models` camera), the
  levelling rotation of a pitched camera, and perspective ("undistorted") maps.
- :mod:`labkit.imaging.lut` lookup tables (:class:`~labkit.imaging.lut.Lut`): composition,
  remapping through ``cv2.remap`` and a float64 bilinear reference.
- :mod:`labkit.imaging.polar` the circular (polar) view of a 360 degree strip (Eqs. 7-8).
- :mod:`labkit.imaging.blend` feathering (Eq. 6) and seam errors.
- :mod:`labkit.imaging.surround` the whole surround-view chain: overlap geometry from the
  field of view and the yaw of each camera, the strip and the circular view as one
  precomputed lookup table per camera.

Import the submodule you need, e.g. ``from labkit.imaging.cylinder import cylinder_map``.
"""

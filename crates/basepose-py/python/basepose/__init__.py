"""basepose: where the base of a mobile manipulator really is.

From one image of a known target (the paper: the six top vertices of a hexagonal bolt head)
seen by a camera on the arm's hand, basepose estimates the camera's focal length, scale
factor and pose, composes it with the arm's forward kinematics and the hand-eye transform,
and returns the base pose.

Conventions: poses are 4x4 ``parent_from_child`` matrices (``ref_from_camera`` is the
paper's ^R H_C: rotation columns are the camera axes in {R}, translation is the camera
centre in {R}); rotations are 3x3; angles are radians unless a name says ``_deg``; pixel
(column c, row r) has its centre at (c, r) as in OpenCV. Every error is a
:class:`BaseposeError` (a ``ValueError``) subclass whose message names the argument.
"""

from ._basepose import *  # noqa: F401,F403
from ._basepose import __version__  # noqa: F401
from . import _basepose as _ext

__all__ = [name for name in dir(_ext) if not name.startswith("_")] + ["__version__"]

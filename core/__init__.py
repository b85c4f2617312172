"""Photo Pose core: Taylor's articulated reconstruction in pure Python and numpy.

Never imports bpy or mathutils; importable as ``import core`` from the
repository root and as a subpackage of the Blender extension.  The main types
and entry points are re-exported here; see each module for the details.
"""

from .errors import (ConstraintError, InferenceError, InputError, JSONFormatError, ModelError,  # noqa: F401
                     PhotoPoseError, ScaleError)
from .model import Model, Segment, load_model, preset_names  # noqa: F401
from .reconstruct import Reconstruction, parse_points  # noqa: F401
from .constraints import Constraint, Minimum, closing_constraints, search  # noqa: F401
from .ranking import Ranked, rank  # noqa: F401
from .family import Family  # noqa: F401
from . import keypoints  # noqa: F401  (photo-series importers: keypoints.load, keypoints.from_tracks)
from .keypoints import KeypointSeries  # noqa: F401

# ``core.reconstruct`` and ``core.family`` stay the modules; their functions are
# ``core.reconstruct.reconstruct`` and ``core.family.family``.

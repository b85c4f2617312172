"""Photo Pose core: Taylor's articulated reconstruction in pure Python and numpy.

Never imports bpy or mathutils; importable as ``import core`` from the
repository root and as a subpackage of the Blender extension.  The main types
and entry points are re-exported here.  The sub-packages, in the order they may
import each other (each imports only from those above it):

- :mod:`.errors`, :mod:`.jsonio`: the typed errors and strict JSON;
- :mod:`.model`: skeleton models, their JSON schema and the bundled presets;
- :mod:`.solve`: Taylor's solver (orthographic and perspective), the family of
  solutions, constraints on ``s`` and the 1-D search, hidden joints, ``reconstruct()``;
- :mod:`.rank`: the plausibility prior and ranked near-end choices;
- :mod:`.keypoints`: detector files (OpenPose, COCO, MediaPipe, CSV, tracks) as a series;
- :mod:`.series`: a photo series solved jointly over frames, smoothing;
- :mod:`.rigging`: bone maps, bone rotations from joint positions, proportions;
- :mod:`.camera`: a photo's lens, from its EXIF or typed, as a focal length in pixels.

(:mod:`.solve` and :mod:`.rank` need each other's leaves: ``solve.reconstruct``
and ``solve.occlusion`` use ``rank``, which uses ``solve.solver``; no module
imports one that imports it back.)  :mod:`.cli` is ``python3 -m core``.
"""

from .errors import (ConstraintError, InferenceError, InputError, JSONFormatError, ModelError,  # noqa: F401
                     PhotoPoseError, ScaleError)
from .model import Model, Segment, load_model, preset_names  # noqa: F401
from .solve.reconstruct import Reconstruction, parse_points  # noqa: F401
from .solve.constraints import Constraint, Minimum, closing_constraints, search  # noqa: F401
from .rank.ranking import Ranked, rank  # noqa: F401
from .solve.family import Family  # noqa: F401
from .solve import family, reconstruct  # noqa: F401  (the modules: family.family, reconstruct.reconstruct)
from . import keypoints  # noqa: F401  (photo-series importers: keypoints.load, keypoints.from_tracks)
from .keypoints import KeypointSeries  # noqa: F401

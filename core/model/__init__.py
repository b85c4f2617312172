"""Skeleton models: what a figure is made of.

- :mod:`.parts`: segments and the prior's terms (frozen data);
- :mod:`.skeleton`: :class:`Model`, the validated skeleton with its derived matrices;
- :mod:`.schema`: the JSON schema (parse, validate, write back);
- :mod:`.library`: the bundled presets (``presets/*.json``) and model files.

May import: :mod:`core.errors`, :mod:`core.jsonio` and numpy.  Everything else in
the core imports models from here.
"""

from .library import PRESET_PACKAGE, load_model, preset_names  # noqa: F401
from .parts import LEARNED_JOINTS, TORSO_DIRECTIONS, Hinge, Learned, Limit, Prior, Segment, Twist  # noqa: F401
from .skeleton import Model  # noqa: F401

__all__ = ["Segment", "Hinge", "Limit", "Twist", "Prior", "Learned", "LEARNED_JOINTS", "Model", "load_model",
           "preset_names", "TORSO_DIRECTIONS"]

"""core.errors: every error the core raises is a typed ``PhotoPoseError``."""

from __future__ import annotations

from core.errors import (ConstraintError, InferenceError, InputError, JSONFormatError, ModelError,
                         PhotoPoseError, ScaleError)


def test_every_error_class_is_a_photo_pose_error():
    for cls in (ModelError, InputError, ScaleError, ConstraintError, InferenceError, JSONFormatError):
        assert issubclass(cls, PhotoPoseError)
    assert issubclass(PhotoPoseError, Exception)

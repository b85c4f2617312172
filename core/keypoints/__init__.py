"""Keypoint importers for photo series: OpenPose, COCO, MediaPipe Pose, plain CSV, and 2D tracks.

``load(path)`` reads a file, a directory (its files of the format, in natural
order: ``frame_2`` before ``frame_10``; well-formed files of another kind, such
as a ``truth.json`` beside OpenPose output, are left out with a warning) or a
list of files (each must be of the format) into a
:class:`KeypointSeries` mapped onto a model's observed joints: pixels, top-left
origin, v down, NaN for missing.  ``detect_format(path)`` tells the format from
the contents; ``from_tracks`` builds a series from Blender Movie Clip tracks.

Formats (:data:`FORMATS`) and their rules:

* ``openpose`` (:mod:`.openpose`): one JSON file per frame; BODY_25 or
  COCO-18 told by the array length; ``(0, 0, 0)`` is missing; the frame number
  is the file name's trailing number.  Native models: ``body25``, ``coco17``
  (COCO-18's neck has no joint there and is dropped, with one warning).
* ``coco`` (:mod:`.coco`): annotation files (visibility 0 missing, 1 and 2
  confidence 1.0) and detector result lists (score = confidence); frame
  numbers from the image file names' trailing numbers, else image id order.
  Native model: ``coco17``.
* ``mediapipe`` (:mod:`.mediapipe_json`, :mod:`.mediapipe_csv`): 33
  normalised landmarks, converted to pixels with the image size from the file
  or the ``image_size`` argument.  Native model: ``mediapipe_pose``.
* ``csv`` (:mod:`.plain_csv`): ``frame,joint,u,v[,confidence]`` with the
  target model's joint names; default model ``taylor_human``.

Mapping a layout's keypoints onto a model is data, ``core/keypoints/formats/*.json``
(:mod:`.layouts`): every layout maps onto its native preset and onto
``taylor_human`` (hand = wrist, foot = ankle); a model that is not a preset
takes the keypoints whose names equal its joints.

Several people per frame, and tracking one of them: :mod:`.people`.  What is
checked, skipped and warned, in order: :mod:`.assemble`.  Every error is a
:class:`core.errors.PhotoPoseError` (``InputError``; ``JSONFormatError`` with
file, line and column for malformed JSON) naming the file and line or person.
"""

from __future__ import annotations

from .loader import FORMATS, detect_format, load
from .container import KeypointSeries
from .tracks import from_tracks

__all__ = ["FORMATS", "KeypointSeries", "detect_format", "from_tracks", "load"]

"""Joint detection from pixels: BlazePose (MediaPipe Pose, full model) run in plain numpy.

* :mod:`.network`: the TFLite graphs as numpy operators, weights from ``data/blazepose.npz``;
* :mod:`.crop`: OpenCV-exact fixed-point crops (what MediaPipe feeds its networks);
* :mod:`.blazepose`: detection, the landmark region, the 33 landmarks of one photo;
* :mod:`.tracking`: one person followed through a series or a movie, and 2D smoothing;
* :mod:`.images`: photos as 8-bit RGB, and a PNG reader for the command line;
* :mod:`.keypoints`: poses as MediaPipe JSON (read back by :mod:`core.keypoints`) and a model's joints.

The weights are MediaPipe's (Apache 2.0, ``data/LICENSE-Apache-2.0.txt``, ``data/NOTICE.md``).
"""

from .blazepose import Pose, detect
from .tracking import Tracker, track

__all__ = ["Pose", "Tracker", "detect", "track"]

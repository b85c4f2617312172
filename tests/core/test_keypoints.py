"""Keypoint importers (``core.keypoints``): every format and layout, the series rules, bad input, fuzzing.

Fixture files are written into ``tmp_path`` by the helpers below, from
known pixels, so each test checks exact values: a pixel given for a keypoint
lands in the right joint of the right frame.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from helpers import FEW, ROOT, SOME
from core import Model, keypoints, load_model, preset_names
from core.errors import InputError, JSONFormatError, PhotoPoseError
from core.keypoints import layouts
from core.solve.reconstruct import parse_points

BODY25 = layouts.layout("openpose_body25").keypoints
COCO18 = layouts.layout("openpose_coco18").keypoints
COCO17 = layouts.layout("coco17").keypoints
MEDIAPIPE = layouts.layout("mediapipe_pose33").keypoints


# ====================================================================== fixture writers
def flat(names, points):
    """``{keypoint: (x, y, c)}`` -> flat ``[x, y, c] * K`` in ``names`` order, zeros elsewhere."""
    out = []
    for name in names:
        out += list(points.get(name, (0, 0, 0)))
    return out


def write_openpose(path: Path, people, names=BODY25, indent=None):
    """An OpenPose file: ``people`` is a list of ``{keypoint: (x, y, c)}`` (or of raw flat lists)."""
    doc = {"version": 1.3, "people": [{"person_id": [-1], "pose_keypoints_2d":
                                       p if isinstance(p, list) else flat(names, p),
                                       "face_keypoints_2d": []} for p in people]}
    path.write_text(json.dumps(doc, indent=indent))
    return path


def op_name(folder: Path, frame: int) -> Path:
    return folder / f"video_{frame:012d}_keypoints.json"


def person_at(x, y, c=0.9, spread=10.0, names=BODY25):
    """Every keypoint of ``names`` near ``(x, y)``, ``spread`` pixels apart (a bounding box that size)."""
    return {name: (x + spread * (k % 5) / 4, y + spread * (k // 5) / 4, c) for k, name in enumerate(names)}


def landmarks(points, visibility=0.9):
    """33 MediaPipe landmarks (normalised), ``points``: ``{name: (x, y)}``, the rest at (0.5, 0.5)."""
    return [{"x": points.get(n, (0.5, 0.5))[0], "y": points.get(n, (0.5, 0.5))[1], "z": -0.1,
             "visibility": visibility} for n in MEDIAPIPE]


def coco_doc(images, annotations):
    return {"images": images, "annotations": annotations,
            "categories": [{"id": 1, "name": "person", "keypoints": list(COCO17), "skeleton": []}]}


def gt_keypoints(points):
    """COCO ground truth ``[x, y, v] * 17`` from ``{name: (x, y, v)}``, ``(0, 0, 0)`` elsewhere."""
    return flat(COCO17, points)


def joint(series, name):
    return series.model.observed.index(name)


# ====================================================================== OpenPose
def test_openpose_body25_pixel_lands_in_its_joint(tmp_path):
    write_openpose(op_name(tmp_path, 12), [{"left_wrist": (123.5, 45.25, 0.8), "neck": (100, 20, 0.95)}])
    write_openpose(op_name(tmp_path, 13), [{"left_wrist": (124.0, 46.0, 0.7)}])
    series = keypoints.load(tmp_path)
    assert series.format == "openpose" and series.model.name == "body25"
    assert series.frames.dtype == np.int64 and series.frames.tolist() == [12, 13]
    assert series.points.shape == (2, len(series.model.observed), 2)
    assert series.points[0, joint(series, "left_wrist")].tolist() == [123.5, 45.25]
    assert series.confidence[0, joint(series, "left_wrist")] == 0.8
    assert series.points[0, joint(series, "neck")].tolist() == [100, 20]
    assert series.points[1, joint(series, "left_wrist")].tolist() == [124.0, 46.0]
    # OpenPose's (0, 0, 0) is missing: NaN in both points and confidence
    assert np.isnan(series.points[1, joint(series, "neck")]).all()
    assert np.isnan(series.confidence[1, joint(series, "neck")])
    assert series.sources == (str(op_name(tmp_path, 12)), str(op_name(tmp_path, 13)))
    assert series.image_size is None and series.warnings == ()


def test_openpose_onto_taylor_human_hand_is_wrist_foot_is_ankle(tmp_path):
    write_openpose(op_name(tmp_path, 0), [{"left_wrist": (10, 11, 0.5), "right_ankle": (20, 21, 0.6),
                                           "left_shoulder": (30, 31, 0.7), "nose": (1, 2, 0.9)}])
    series = keypoints.load(tmp_path, model="taylor_human")
    assert series.model.name == "taylor_human"
    assert series.points[0, joint(series, "left_hand")].tolist() == [10, 11]
    assert series.points[0, joint(series, "right_foot")].tolist() == [20, 21]
    assert series.points[0, joint(series, "left_shoulder")].tolist() == [30, 31]
    assert series.confidence[0, joint(series, "right_foot")] == 0.6
    (warning,) = series.warnings
    assert "nose" in warning and "taylor_human" in warning and "dropped" in warning
    assert "neck" not in warning  # it carried no point


def test_openpose_coco18_maps_onto_coco17_and_drops_the_neck_once(tmp_path):
    for frame in (1, 2, 3):
        write_openpose(op_name(tmp_path, frame), [{"neck": (50, 40, 0.9), "right_hip": (60 + frame, 90, 0.8),
                                                   "left_ear": (41, 12, 0.4)}], names=COCO18)
    series = keypoints.load(tmp_path)
    assert series.model.name == "coco17"
    assert series.points[:, joint(series, "right_hip"), 0].tolist() == [61, 62, 63]
    assert series.points[2, joint(series, "left_ear")].tolist() == [41, 12]
    neck = [w for w in series.warnings if "neck" in w]
    assert len(neck) == 1 and "OpenPose COCO-18" in neck[0] and "coco17" in neck[0]
    assert keypoints.load(tmp_path, model="taylor_human").model.name == "taylor_human"


def test_openpose_frame_numbers_fall_back_to_natural_order(tmp_path):
    for name, x in (("shot10.json", 10.0), ("shot2.json", 2.0), ("last.json", 99.0)):
        write_openpose(tmp_path / name, [{"nose": (x, 1, 1)}])
    series = keypoints.load(tmp_path)
    assert series.frames.tolist() == [0, 1, 2]  # last, shot2, shot10: natural order
    assert series.points[:, joint(series, "nose"), 0].tolist() == [99.0, 2.0, 10.0]
    assert any("natural order" in w for w in series.warnings)


def test_a_list_of_files_and_a_single_file(tmp_path):
    paths = [write_openpose(op_name(tmp_path, f), [{"nose": (f, f, 1)}]) for f in (7, 3, 5)]
    series = keypoints.load([str(p) for p in paths])
    assert series.frames.tolist() == [3, 5, 7]
    single = keypoints.load(paths[0])
    assert single.frames.tolist() == [7] and single.points[0, 0].tolist() == [7, 7]
    with pytest.raises(InputError, match="the list is empty"):
        keypoints.load([])


def test_directory_ignores_other_files(tmp_path):
    write_openpose(op_name(tmp_path, 1), [{"nose": (1, 1, 1)}])
    (tmp_path / "notes.txt").write_text("not keypoints")
    (tmp_path / ".hidden.json").write_text("{")
    (tmp_path / "sub").mkdir()
    assert keypoints.load(tmp_path).frames.tolist() == [1]


# ====================================================================== confidence, people, gaps
def test_min_confidence_makes_points_missing_with_one_counted_warning(tmp_path):
    write_openpose(op_name(tmp_path, 0), [{"nose": (5, 5, 0.2), "neck": (6, 6, 0.5), "left_wrist": (7, 7, 0.29)}])
    write_openpose(op_name(tmp_path, 1), [{"nose": (5, 5, 0.9), "neck": (6, 6, 0.3)}])
    series = keypoints.load(tmp_path, min_confidence=0.3)
    assert np.isnan(series.points[0, joint(series, "nose")]).all()
    assert np.isnan(series.points[0, joint(series, "left_wrist")]).all()
    assert series.points[0, joint(series, "neck")].tolist() == [6, 6]
    assert series.points[1, joint(series, "neck")].tolist() == [6, 6]  # 0.3 is not below 0.3
    (warning,) = [w for w in series.warnings if "min_confidence" in w]
    assert "2 point(s) in 1 frame(s)" in warning


def test_person_selection_largest_confident_index(tmp_path):
    small = person_at(100, 100, c=0.95, spread=10)
    large = person_at(300, 300, c=0.5, spread=80)
    write_openpose(op_name(tmp_path, 0), [small, large])
    nose = BODY25.index("nose")
    assert keypoints.load(tmp_path).points[0, nose].tolist() == [300, 300]
    assert keypoints.load(tmp_path, person="confident").points[0, nose].tolist() == [100, 100]
    assert keypoints.load(tmp_path, person=0).points[0, nose].tolist() == [100, 100]
    assert keypoints.load(tmp_path, person=1).points[0, nose].tolist() == [300, 300]


def test_tracking_keeps_the_same_person_when_the_files_swap_order(tmp_path):
    nose = BODY25.index("nose")
    a = lambda f, spread: person_at(100 + f, 100, spread=spread)  # noqa: E731  walks right slowly
    b = lambda f, spread: person_at(400, 300 - f, spread=spread)  # noqa: E731
    write_openpose(op_name(tmp_path, 0), [a(0, 60), b(0, 20)])   # a is the largest
    write_openpose(op_name(tmp_path, 1), [b(1, 90), a(1, 60)])   # swapped, and b is now larger
    write_openpose(op_name(tmp_path, 2), [b(2, 90), a(2, 60)])
    tracked = keypoints.load(tmp_path)
    assert tracked.points[:, nose].tolist() == [[100, 100], [101, 100], [102, 100]]
    by_index = keypoints.load(tmp_path, person=0)  # no tracking with an index
    assert by_index.points[:, nose].tolist() == [[100, 100], [400, 299], [400, 298]]
    confident = keypoints.load(tmp_path, person="confident")  # equal confidence: first listed, then tracked
    assert confident.points[:, nose, 0].tolist() == [100, 101, 102]


def test_tracking_skips_people_with_no_keypoint(tmp_path):
    nose = BODY25.index("nose")
    write_openpose(op_name(tmp_path, 0), [[0.0] * 75, person_at(50, 50)])
    write_openpose(op_name(tmp_path, 1), [[0.0] * 75, [0.0] * 75])
    series = keypoints.load(tmp_path)
    assert series.frames.tolist() == [0] and series.points[0, nose].tolist() == [50, 50]
    assert any("frame 1: nobody detected" in w and "video_000000000001" in w for w in series.warnings)


def test_nobody_detected_and_gaps_are_warned(tmp_path):
    for frame in (10, 11, 14, 20):
        write_openpose(op_name(tmp_path, frame), [{"nose": (frame, 1, 1)}])
    write_openpose(op_name(tmp_path, 12), [])
    series = keypoints.load(tmp_path)
    assert series.frames.tolist() == [10, 11, 14, 20]
    assert any(str(op_name(tmp_path, 12)) in w and "nobody detected" in w for w in series.warnings)
    assert "frames 12-13 have no keypoints" in series.warnings
    assert "frames 15-19 have no keypoints" in series.warnings
    write_openpose(op_name(tmp_path, 12), [{"nose": (12, 1, 1)}])
    write_openpose(op_name(tmp_path, 13), [{"nose": (13, 1, 1)}])
    assert "frame 15 has no keypoints" not in keypoints.load(tmp_path).warnings


def test_index_past_the_people_skips_the_frame(tmp_path):
    write_openpose(op_name(tmp_path, 0), [person_at(1, 1), person_at(5, 5)])
    write_openpose(op_name(tmp_path, 1), [person_at(1, 1)])
    series = keypoints.load(tmp_path, person=1)
    assert series.frames.tolist() == [0]
    assert any("no person 1 (1 detected)" in w for w in series.warnings)


def test_nobody_in_any_frame_is_an_error(tmp_path):
    write_openpose(op_name(tmp_path, 0), [])
    write_openpose(op_name(tmp_path, 1), [])
    with pytest.raises(InputError, match="nobody detected"):
        keypoints.load(tmp_path)


# ====================================================================== bad OpenPose input
def test_truncated_json_names_file_and_line(tmp_path):
    good = write_openpose(op_name(tmp_path, 0), [{"nose": (1, 1, 1)}])
    bad = op_name(tmp_path, 1)
    text = json.dumps({"people": [{"pose_keypoints_2d": flat(BODY25, {"nose": (1, 1, 1)})}]}, indent=1)
    bad.write_text(text[:len(text) // 2])
    with pytest.raises(JSONFormatError) as info:
        keypoints.load(tmp_path)
    assert info.value.source == str(bad) and info.value.line > 1
    assert str(bad) in str(info.value) and f"line {info.value.line}" in str(info.value)
    series = keypoints.load(tmp_path, on_error="skip")
    assert series.frames.tolist() == [0] and series.sources == (str(good),)
    (warning,) = [w for w in series.warnings if "skipped" in w]
    assert str(bad) in warning and f"line {info.value.line}" in warning


def test_skip_with_every_file_bad_is_an_error(tmp_path):
    op_name(tmp_path, 0).write_text("{")
    op_name(tmp_path, 1).write_text('{"people": 3}')
    with pytest.raises(InputError, match="none of its 2 .json/.csv files is keypoints of a known format"):
        keypoints.load(tmp_path, on_error="skip")
    with pytest.raises(InputError, match="no file could be read"):
        keypoints.load(tmp_path, format="openpose", on_error="skip")
    with pytest.raises(InputError, match="no file of a known keypoint format"):
        keypoints.load([op_name(tmp_path, 0)], on_error="skip")


def test_a_directory_leaves_out_files_of_another_format(tmp_path):
    truth = tmp_path / "truth.json"
    truth.write_text(json.dumps({"frames": [0, 1], "model": "taylor_human"}))  # sorts before walk_*
    (tmp_path / "zz_points.csv").write_text("frame,joint,u,v\n0,left_hand,1,2\n")
    for frame in (4, 5):
        write_openpose(tmp_path / f"walk_{frame:012d}_keypoints.json", [{"nose": (frame, 1, 1)}])
    assert keypoints.detect_format(tmp_path) == "openpose"
    for fmt in ("auto", "openpose"):
        series = keypoints.load(tmp_path, format=fmt)
        assert series.frames.tolist() == [4, 5]  # the other files do not force index numbering
        assert any(str(truth) in w and "ignored" in w for w in series.warnings)
    assert not any("zz_points.csv" in w for w in keypoints.load(tmp_path).warnings)  # not an OpenPose extension
    with pytest.raises(InputError, match="not OpenPose JSON"):  # a list names its files: each must fit
        keypoints.load([tmp_path / "walk_000000000004_keypoints.json", truth], format="openpose")


@pytest.mark.parametrize("count", [74, 45, 0, 76])
def test_wrong_keypoint_array_length_names_file_and_person(tmp_path, count):
    path = write_openpose(op_name(tmp_path, 0), [person_at(1, 1), [1.0] * count])
    with pytest.raises(InputError) as info:
        keypoints.load(path)
    assert str(path) in str(info.value) and "person 1" in str(info.value) and f"has {count} numbers" in str(info.value)


@pytest.mark.parametrize("value, why", [("1e999", "not a finite number"), ('"12"', "not a number"),
                                        ("null", "not a number"), ("true", "not a number"),
                                        ("1e300", "absurdly large")])
def test_bad_numbers_name_file_person_and_keypoint(tmp_path, value, why):
    values = flat(BODY25, {"nose": (1, 1, 1)})
    text = json.dumps({"people": [{"pose_keypoints_2d": values}]}).replace("[1, 1, 1,", f"[1, {value}, 1,", 1)
    path = op_name(tmp_path, 0)
    path.write_text(text)
    with pytest.raises(InputError) as info:
        keypoints.load(path)
    message = str(info.value)
    assert str(path) in message and "person 0" in message and "'nose' y" in message and why in message


def test_duplicate_frame_numbers_name_both_files(tmp_path):
    a = write_openpose(tmp_path / "cam_a_0005.json", [{"nose": (1, 1, 1)}])
    b = write_openpose(tmp_path / "cam_b_0005.json", [{"nose": (2, 2, 1)}])
    write_openpose(tmp_path / "cam_a_0006.json", [{"nose": (3, 3, 1)}])
    with pytest.raises(InputError) as info:
        keypoints.load(tmp_path)
    assert "frame 5" in str(info.value) and str(a) in str(info.value) and str(b) in str(info.value)
    series = keypoints.load(tmp_path, on_error="skip")
    assert series.frames.tolist() == [5, 6] and series.sources[0] == str(a)
    assert any(str(b) in w and "given twice" in w for w in series.warnings)


def test_mixed_openpose_layouts_name_both_files(tmp_path):
    a = write_openpose(op_name(tmp_path, 0), [{"nose": (1, 1, 1)}])
    b = write_openpose(op_name(tmp_path, 1), [{"nose": (1, 1, 1)}], names=COCO18)
    with pytest.raises(InputError) as info:
        keypoints.load(tmp_path)
    assert str(a) in str(info.value) and str(b) in str(info.value) and "COCO-18" in str(info.value)
    assert keypoints.load(tmp_path, on_error="skip").frames.tolist() == [0]


def test_empty_directory_and_missing_path(tmp_path):
    with pytest.raises(InputError, match="empty directory") as info:
        keypoints.load(tmp_path)
    assert str(tmp_path) in str(info.value)
    with pytest.raises(InputError, match="no such file"):
        keypoints.load(tmp_path / "nothing.json")
    with pytest.raises(InputError, match="empty directory"):
        keypoints.detect_format(tmp_path)


def test_unknown_format_lists_the_known_ones(tmp_path):
    path = tmp_path / "thing.json"
    path.write_text('{"hello": [1, 2]}')
    for call in (lambda: keypoints.detect_format(path), lambda: keypoints.load(path)):
        with pytest.raises(InputError) as info:
            call()
        assert str(path) in str(info.value)
        for name in keypoints.FORMATS:
            assert name in str(info.value)
    text = tmp_path / "thing.csv"
    text.write_text("a,b,c\n1,2,3\n")
    with pytest.raises(InputError, match="unknown keypoint format"):
        keypoints.load(text)
    with pytest.raises(InputError, match="unknown keypoint format 'bvh'"):
        keypoints.load(path, format="bvh")


def test_explicit_format_on_the_wrong_file(tmp_path):
    path = write_openpose(op_name(tmp_path, 0), [{"nose": (1, 1, 1)}])
    with pytest.raises(InputError, match="not COCO"):
        keypoints.load(path, format="coco")
    with pytest.raises(InputError, match="not MediaPipe"):
        keypoints.load(path, format="mediapipe", image_size=(10, 10))


@pytest.mark.parametrize("kwargs, match", [
    ({"person": -1}, "person must be"), ({"person": "tallest"}, "person must be"), ({"person": True}, "person"),
    ({"on_error": "ignore"}, "on_error"), ({"min_confidence": "high"}, "min_confidence"),
    ({"min_confidence": math.nan}, "min_confidence"), ({"image_size": (0, 10)}, "width"),
    ({"image_size": (640,)}, "image_size"), ({"image_size": (640.5, 480)}, "width"),
    ({"model": "no_such_model"}, "no_such_model"), ({"model": 3}, "model"),
])
def test_bad_arguments_are_input_errors(tmp_path, kwargs, match):
    path = write_openpose(op_name(tmp_path, 0), [{"nose": (1, 1, 1)}])
    with pytest.raises(PhotoPoseError, match=match):
        keypoints.load(path, **kwargs)


def test_image_size_argument_checks_openpose_points(tmp_path):
    path = write_openpose(op_name(tmp_path, 4), [{"nose": (100.5, 10, 1), "neck": (100.6, 10, 1),
                                                  "left_eye": (-0.5, 50.5, 1), "right_eye": (3, 50.6, 1)}])
    series = keypoints.load(path, image_size=(100, 50))
    assert series.image_size == (100, 50)
    assert series.points[0, joint(series, "nose")].tolist() == [100.5, 10]
    assert series.points[0, joint(series, "left_eye")].tolist() == [-0.5, 50.5]
    assert np.isnan(series.points[0, joint(series, "neck")]).all()
    assert np.isnan(series.points[0, joint(series, "right_eye")]).all()
    outside = [w for w in series.warnings if "outside" in w]
    assert len(outside) == 2 and all(str(path) in w and "frame 4" in w for w in outside)
    assert "joint 'neck'" in outside[0] and "joint 'right_eye'" in outside[1]


def test_frames_with_every_point_removed_are_dropped(tmp_path):
    write_openpose(op_name(tmp_path, 0), [{"nose": (5, 5, 0.1)}])
    write_openpose(op_name(tmp_path, 1), [{"nose": (5, 5, 0.9)}])
    series = keypoints.load(tmp_path, min_confidence=0.5)
    assert series.frames.tolist() == [1]
    assert any("frame 0: no joint" in w for w in series.warnings)
    with pytest.raises(InputError, match="no frame has a point"):
        keypoints.load(tmp_path, min_confidence=0.95)


def test_many_warnings_are_capped_with_a_count(tmp_path):
    for frame in range(60):
        write_openpose(op_name(tmp_path, 2 * frame), [{"nose": (500, 5, 1), "neck": (5, 5, 1)}])
    series = keypoints.load(tmp_path, image_size=(100, 100))
    assert sum("outside" in w and "made missing" in w for w in series.warnings) == 50
    assert any("10 more" in w and "outside" in w for w in series.warnings)
    assert sum("has no keypoints" in w for w in series.warnings) == 50
    assert any("9 more" in w and "gaps" in w for w in series.warnings)


# ====================================================================== COCO
def coco_images(*sizes, names=None):
    names = names or [f"frames/img_{100 + k:04d}.jpg" for k in range(len(sizes))]
    return [{"id": 10 + k, "file_name": n, "width": w, "height": h} for k, (n, (w, h)) in enumerate(zip(names, sizes))]


def test_coco_annotations_visibility_sizes_and_frames(tmp_path):
    images = coco_images((640, 480), (640, 480), (640, 480))
    annotations = [
        {"id": 1, "image_id": 10, "category_id": 1, "num_keypoints": 2, "bbox": [0, 0, 1, 1],
         "keypoints": gt_keypoints({"left_wrist": (33.5, 44.5, 2), "nose": (10, 20, 1), "right_ear": (9, 9, 0)})},
        {"id": 2, "image_id": 12, "category_id": 1, "num_keypoints": 1, "bbox": [0, 0, 1, 1],
         "keypoints": gt_keypoints({"left_wrist": (35, 45, 2)})},
    ]
    path = tmp_path / "person_keypoints.json"
    path.write_text(json.dumps(coco_doc(images, annotations)))
    assert keypoints.detect_format(path) == "coco"
    series = keypoints.load(path)
    assert series.format == "coco" and series.model.name == "coco17" and series.image_size == (640, 480)
    assert series.frames.tolist() == [100, 102]  # from the file names; image 11 has nobody
    assert series.points[0, joint(series, "left_wrist")].tolist() == [33.5, 44.5]
    assert series.confidence[0, joint(series, "nose")] == 1.0  # v = 1: labelled, not visible
    assert np.isnan(series.points[0, joint(series, "right_ear")]).all()  # v = 0
    assert series.sources == (str(path), str(path))
    assert any("img_0101.jpg" in w and "nobody" in w for w in series.warnings)
    assert "frame 101 has no keypoints" in series.warnings
    taylor = keypoints.load(path, model="taylor_human")
    assert taylor.points[1, joint(taylor, "left_hand")].tolist() == [35, 45]


def test_coco_frames_by_image_id_when_names_lack_numbers(tmp_path):
    images = [{"id": 7, "file_name": "b.jpg"}, {"id": 3, "file_name": "a.jpg"}]
    annotations = [{"image_id": i, "keypoints": gt_keypoints({"nose": (i, i, 2)})} for i in (7, 3)]
    path = tmp_path / "gt.json"
    path.write_text(json.dumps(coco_doc(images, annotations)))
    series = keypoints.load(path)
    assert series.frames.tolist() == [0, 1] and series.points[:, 0, 0].tolist() == [3, 7]
    assert any("image id order" in w for w in series.warnings)
    assert series.image_size is None


def test_coco_several_people_per_image_are_tracked(tmp_path):
    images = coco_images((500, 500), (500, 500))
    big = {n: (200 + 10 * (k % 4), 200 + 10 * (k // 4), 2) for k, n in enumerate(COCO17)}
    small = {n: (20 + (k % 4), 20 + (k // 4), 2) for k, n in enumerate(COCO17)}
    moved = {n: (x + 2, y, v) for n, (x, y, v) in big.items()}
    annotations = [{"image_id": image, "keypoints": gt_keypoints(person)}
                   for image, person in ((10, small), (10, big), (11, moved), (11, small))]
    path = tmp_path / "gt.json"
    path.write_text(json.dumps(coco_doc(images, annotations)))
    series = keypoints.load(path)
    assert series.points[:, 0].tolist() == [[200, 200], [202, 200]]


def test_coco_results_list_scores_and_image_id_order(tmp_path):
    results = [{"image_id": 42, "category_id": 1, "score": 0.9,
                "keypoints": flat(COCO17, {"left_knee": (70.5, 80.25, 0.66)})},
               {"image_id": 5, "category_id": 1, "score": 0.8,
                "keypoints": flat(COCO17, {"left_knee": (71, 81, 0.5)})}]
    path = tmp_path / "results.json"
    path.write_text(json.dumps(results))
    assert keypoints.detect_format(path) == "coco"
    series = keypoints.load(path)
    assert series.frames.tolist() == [0, 1]  # image 5, then image 42
    assert series.points[1, joint(series, "left_knee")].tolist() == [70.5, 80.25]
    assert series.confidence[1, joint(series, "left_knee")] == 0.66
    assert np.isnan(series.points[1, joint(series, "nose")]).all()  # (0, 0, 0)
    assert keypoints.load(path, min_confidence=0.6).frames.tolist() == [1]


def test_coco_mixed_image_sizes_name_both_images(tmp_path):
    images = coco_images((640, 480), (1280, 720))
    annotations = [{"image_id": i, "keypoints": gt_keypoints({"nose": (5, 5, 2)})} for i in (10, 11)]
    path = tmp_path / "gt.json"
    path.write_text(json.dumps(coco_doc(images, annotations)))
    with pytest.raises(InputError) as info:
        keypoints.load(path)
    message = str(info.value)
    assert "img_0100.jpg" in message and "img_0101.jpg" in message and "640x480" in message and "1280x720" in message
    series = keypoints.load(path, on_error="skip")
    assert series.frames.tolist() == [100] and any("1280x720" in w for w in series.warnings)
    with pytest.raises(InputError, match="image_size argument"):
        keypoints.load(path, image_size=(1280, 720))


def test_coco_points_outside_the_image_are_made_missing(tmp_path):
    images = coco_images((100, 50))
    annotations = [{"image_id": 10, "keypoints": gt_keypoints({"nose": (120, 10, 2), "left_eye": (100.5, 50.5, 2),
                                                               "right_eye": (3, -2, 2)})}]
    path = tmp_path / "gt.json"
    path.write_text(json.dumps(coco_doc(images, annotations)))
    series = keypoints.load(path)
    assert np.isnan(series.points[0, joint(series, "nose")]).all()
    assert np.isnan(series.points[0, joint(series, "right_eye")]).all()
    assert series.points[0, joint(series, "left_eye")].tolist() == [100.5, 50.5]
    outside = [w for w in series.warnings if "outside the 100x50 image" in w]
    assert len(outside) == 2 and "joint 'nose'" in outside[0] and "frame 100" in outside[0]
    assert str(path) in outside[0] and "img_0100.jpg" in outside[0]


@pytest.mark.parametrize("mutate, match", [
    (lambda d: d["annotations"][0].update(keypoints=[1, 2, 3]), r"annotations\[0\].*has 3 numbers"),
    (lambda d: d["annotations"][0].update(image_id=99), "image_id 99 is not in 'images'"),
    (lambda d: d["images"].append(dict(d["images"][0])), "appears twice"),
    (lambda d: d["images"][0].update(width=-3), "width"),
    (lambda d: d["categories"][0].update(keypoints=["a"] * 17), "not the 17 COCO keypoint names"),
    (lambda d: d.update(annotations={}), "'annotations' must be a list"),
])
def test_coco_bad_files_name_the_offender(tmp_path, mutate, match):
    doc = coco_doc(coco_images((64, 64)), [{"image_id": 10, "keypoints": gt_keypoints({"nose": (5, 5, 2)})}])
    mutate(doc)
    path = tmp_path / "gt.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(InputError, match=match) as info:
        keypoints.load(path)
    assert str(path) in str(info.value)


def test_coco_has_no_map_onto_body25(tmp_path):
    path = tmp_path / "gt.json"
    path.write_text(json.dumps(coco_doc(coco_images((64, 64)), [{"image_id": 10, "keypoints": gt_keypoints({})}])))
    with pytest.raises(InputError) as info:
        keypoints.load(path, model="body25")
    assert "COCO" in str(info.value) and "'body25'" in str(info.value) and "taylor_human" in str(info.value)
    with pytest.raises(InputError, match="'quadruped'"):
        keypoints.load(path, model="quadruped")


# ====================================================================== MediaPipe JSON
def test_mediapipe_list_of_frames_needs_and_uses_the_image_size(tmp_path):
    frames = [landmarks({"left_wrist": (0.25, 0.5)}), landmarks({"left_wrist": (0.5, 0.75)}, visibility=0.4)]
    path = tmp_path / "pose.json"
    path.write_text(json.dumps(frames))
    assert keypoints.detect_format(path) == "mediapipe"
    with pytest.raises(InputError, match="its size is needed") as info:
        keypoints.load(path)
    assert str(path) in str(info.value)
    series = keypoints.load(path, image_size=(640, 480))
    assert series.format == "mediapipe" and series.model.name == "mediapipe_pose"
    assert series.frames.tolist() == [0, 1] and series.image_size == (640, 480)
    assert series.points[0, joint(series, "left_wrist")].tolist() == [160.0, 240.0]
    assert series.points[1, joint(series, "left_wrist")].tolist() == [320.0, 360.0]
    assert series.confidence[1, joint(series, "left_wrist")] == 0.4
    (dropped,) = [w for w in series.warnings if "dropped" in w]
    assert "left_eye_inner" in dropped and "left_wrist" not in dropped
    assert "left_thumb" not in dropped          # the hand points drive the hands
    taylor = keypoints.load(path, image_size=(640, 480), model="taylor_human")
    assert taylor.points[0, joint(taylor, "left_hand")].tolist() == [160.0, 240.0]
    assert taylor.points[0, joint(taylor, "left_foot")].tolist() == [320.0, 240.0]


def test_mediapipe_frames_object_with_size_frame_numbers_and_people(tmp_path):
    doc = {"image_width": 200, "image_height": 100, "frames": [
        {"frame": 7, "landmarks": landmarks({"nose": (0.5, 0.5)})},
        {"frame": 9, "pose_landmarks": [landmarks({"nose": (0.52, 0.5)}), landmarks({"nose": (0.1, 0.1)})]},
        {"frame": 8, "pose_landmarks": []},
        {"frame": 10, "pose_landmarks": [{"landmark": landmarks({"nose": (0.1, 0.1)})},
                                         {"landmark": landmarks({"nose": (0.54, 0.5)})}]},
    ]}
    path = tmp_path / "result.json"
    path.write_text(json.dumps(doc))
    series = keypoints.load(path)
    assert series.frames.tolist() == [7, 9, 10] and series.image_size == (200, 100)
    assert series.points[:, joint(series, "nose")].tolist() == [[100, 50], [104, 50], [108, 50]]
    assert any("frame 8: nobody detected" in w for w in series.warnings)
    with pytest.raises(InputError, match="image_size argument"):
        keypoints.load(path, image_size=(640, 480))


def test_mediapipe_one_frame_per_file_in_a_directory(tmp_path):
    (tmp_path / "pose_0003.json").write_text(json.dumps(landmarks({"nose": (0.1, 0.2)})))
    (tmp_path / "pose_0004.json").write_text(json.dumps({"landmarks": landmarks({"nose": (0.2, 0.2)}),
                                                         "width": 10, "height": 10}))
    (tmp_path / "pose_0005.json").write_text(json.dumps({"frame": 50, "landmarks": landmarks({})}))
    series = keypoints.load(tmp_path, image_size=(10, 10))
    assert series.frames.tolist() == [3, 4, 50]
    assert series.points[:2, joint(series, "nose")].tolist() == [[1, 2], [2, 2]]


@pytest.mark.parametrize("doc, match", [
    ([landmarks({})[:32]], "person 0: expected a list of 33 landmarks"),
    ([[{"x": 0.1}] * 33], "landmark 'nose' y"),
    ({"frames": [{"frame": "one", "landmarks": []}]}, "'frame'"),
    ({"frames": [{"frame": 1}]}, "'landmarks' or 'pose_landmarks'"),
    ({"frames": [], "width": 10, "height": 10}, "no frames"),
    ({"frames": [3]}, r"frames\[0\]"),
    ({"frames": [landmarks({})], "width": 10}, "height"),
])
def test_mediapipe_bad_json_names_the_offender(tmp_path, doc, match):
    path = tmp_path / "pose.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(InputError, match=match) as info:
        keypoints.load(path, format="mediapipe", image_size=(10, 10))
    assert str(path) in str(info.value)


def test_mediapipe_duplicate_frames_in_one_file(tmp_path):
    path = tmp_path / "pose.json"
    path.write_text(json.dumps([{"frame": 2, "landmarks": landmarks({})}, {"frame": 2, "landmarks": landmarks({})}]))
    with pytest.raises(InputError, match=r"frame 2 is given twice.*frames\[0\].*frames\[1\]"):
        keypoints.load(path, image_size=(10, 10))


# ====================================================================== MediaPipe CSV
def test_mediapipe_long_csv(tmp_path):
    rows = ["frame,landmark,x,y,z,visibility"]
    rows += [f"0,{k},0.5,0.5,0,0.9" for k in range(33)]
    rows += ["1,left_wrist,0.25,0.5,0,0.7", "1,16,0.75,0.5,0,", "1,nose,,,,"]
    path = tmp_path / "landmarks.csv"
    path.write_text("\n".join(rows) + "\n")
    assert keypoints.detect_format(path) == "mediapipe"
    series = keypoints.load(path, image_size=(100, 200))
    assert series.frames.tolist() == [0, 1]
    assert series.points[1, joint(series, "left_wrist")].tolist() == [25, 100]
    assert series.confidence[1, joint(series, "left_wrist")] == 0.7
    assert series.points[1, joint(series, "right_wrist")].tolist() == [75, 100]
    assert series.confidence[1, joint(series, "right_wrist")] == 1.0
    assert np.isnan(series.points[1, joint(series, "nose")]).all()
    assert series.sources == (f"{path}:2", f"{path}:35")


def test_mediapipe_wide_csv_with_sizes_and_people(tmp_path):
    header = ["frame", "person", "image_width", "image_height"]
    header += [f"{a}{k}" for k in range(33) for a in ("x", "y", "z", "v")]

    def row(frame, person, x, v=0.9):
        return [str(frame), str(person), "200", "100"] + [f"{x}", "0.5", "0", f"{v}"] * 33

    lines = [header, row(3, 0, 0.1, 0.99), row(3, 1, 0.9, 0.1), row(4, 0, 0.9, 0.1), row(4, 1, 0.12, 0.99)]
    path = tmp_path / "wide.csv"
    path.write_text("\n".join(",".join(r) for r in lines) + "\n")
    series = keypoints.load(path, person="confident")
    assert series.image_size == (200, 100)
    assert series.points[:, joint(series, "nose")].tolist() == [[20, 50], [24, 50]]
    assert series.sources == (f"{path}:2", f"{path}:4")


@pytest.mark.parametrize("rows, line, match", [
    (["0,nose,0.5,abc,0,1"], 2, "'abc', not a number"),
    (["0,elbow,0.5,0.5,0,1"], 2, "landmark 'elbow'"),
    (["0,nose,0.5,0.5,0,1", "0,0,0.5,0.5,0,1"], 3, "already given on line 2"),
    (["x,nose,0.5,0.5,0,1"], 2, "frame"),
    (["0,nose,0.5,inf,0,1"], 2, "not a finite number"),
    (["0,nose,0.5,0.5,0,1,7"], 2, "7 cells"),
])
def test_mediapipe_csv_bad_line_is_named(tmp_path, rows, line, match):
    path = tmp_path / "lm.csv"
    path.write_text("frame,landmark,x,y,z,visibility\n" + "\n".join(rows) + "\n")
    with pytest.raises(InputError, match=match) as info:
        keypoints.load(path, image_size=(10, 10))
    assert f"{path}:{line}" in str(info.value)


# ====================================================================== plain CSV
def test_plain_csv_defaults_to_taylor_human(tmp_path):
    path = tmp_path / "points.csv"
    path.write_text("# exported by hand\nframe,joint,u,v,confidence\n"
                    "5,left_hand,10.5,20.25,0.5\n5,right_foot,30,40,\n7,left_hand,11,21,1\n7,right_foot,,,\n")
    assert keypoints.detect_format(path) == "csv"
    series = keypoints.load(path)
    assert series.format == "csv" and series.model.name == "taylor_human"
    assert series.frames.tolist() == [5, 7] and series.sources == (f"{path}:3", f"{path}:5")
    assert series.points[0, joint(series, "left_hand")].tolist() == [10.5, 20.25]
    assert series.confidence[0, joint(series, "left_hand")] == 0.5
    assert series.confidence[0, joint(series, "right_foot")] == 1.0
    assert np.isnan(series.points[1, joint(series, "right_foot")]).all()
    assert "frame 6 has no keypoints" in series.warnings
    coco = tmp_path / "coco.csv"
    coco.write_text("joint,frame,v,u\nleft_wrist,0,2,1\n")
    other = keypoints.load(coco, model="coco17")
    assert other.model.name == "coco17" and other.points[0, joint(other, "left_wrist")].tolist() == [1, 2]


@pytest.mark.parametrize("rows, line, match", [
    (["0,left_hand,1,2", "0,elbow,1,2"], 3, "no joint 'elbow'"),
    (["0,hip_center,1,2"], 2, "midpoint"),
    (["0,left_hand,1,2", "0,left_hand,3,4"], 3, "already given on line 2"),
    (["0,left_hand,one,2"], 2, "'one', not a number"),
    (["0.5,left_hand,1,2"], 2, "frame"),
    (["0,left_hand,1e400,2"], 2, "not a finite number"),
])
def test_plain_csv_bad_line_is_named(tmp_path, rows, line, match):
    path = tmp_path / "p.csv"
    path.write_text("frame,joint,u,v\n" + "\n".join(rows) + "\n")
    with pytest.raises(InputError, match=match) as info:
        keypoints.load(path)
    assert f"{path}:{line}" in str(info.value)


def test_plain_csv_header_problems(tmp_path):
    path = tmp_path / "p.csv"
    path.write_text("frame,joint,u,v,note\n0,left_hand,1,2,hello\n")
    series = keypoints.load(path)
    assert any("'note' ignored" in w for w in series.warnings)
    path.write_text("frame,joint,u\n0,left_hand,1\n")
    with pytest.raises(InputError, match="'v'"):
        keypoints.load(path, format="csv")
    path.write_text("frame,joint,u,v\n")
    with pytest.raises(InputError, match="no data rows"):
        keypoints.load(path)
    path.write_text("")
    with pytest.raises(InputError):
        keypoints.load(path, format="csv")
    path.write_bytes(b"frame,joint,u,v\n0,left_hand,\xff,2\n")
    with pytest.raises(InputError, match="UTF-8"):
        keypoints.load(path)


def test_skip_leaves_out_a_bad_csv_file(tmp_path):
    (tmp_path / "a_1.csv").write_text("frame,joint,u,v\n1,left_hand,1,2\n")
    (tmp_path / "b_2.csv").write_text("frame,joint,u,v\n2,left_hand,1,2\n2,nothing,1,1\n")
    with pytest.raises(InputError, match="b_2.csv:3"):
        keypoints.load(tmp_path)
    series = keypoints.load(tmp_path, on_error="skip")
    assert series.frames.tolist() == [1]
    assert any("b_2.csv:3" in w and "skipped" in w for w in series.warnings)


# ====================================================================== models and maps
def test_every_layout_maps_onto_taylor_human_and_its_native_preset_with_existing_joints():
    for name in layouts.layout_names():
        layout = layouts.layout(name)
        assert layout.native in preset_names()
        assert {"taylor_human", layout.native} <= set(layout.maps)
        for target, joint_map in layout.maps.items():
            model = load_model(target)
            assert set(joint_map) <= set(model.observed), (name, target)
            assert set(joint_map.values()) <= set(layout.columns), (name, target)
            uncovered = set(model.observed) - set(joint_map)  # every joint covered, but BlazePose has no small toe
            assert not uncovered or ((name, target) == ("mediapipe_pose33", "body25")
                                     and uncovered == {"left_small_toe", "right_small_toe"}), (name, target, uncovered)
        assert layout.maps["taylor_human"]["left_hand"] == "left_wrist"
        assert layout.maps["taylor_human"]["right_foot"] == "right_ankle"


def test_native_layouts_follow_the_presets_order():
    assert BODY25 == load_model("body25").observed
    assert COCO17 == load_model("coco17").observed
    assert set(load_model("mediapipe_pose").observed) <= set(MEDIAPIPE) and len(MEDIAPIPE) == 33


def test_a_custom_model_takes_keypoints_by_identical_name(tmp_path):
    custom = Model.from_dict({"name": "arm", "joints": ["left_shoulder", "left_elbow", "left_wrist"],
                              "root": "left_shoulder",
                              "segments": [{"name": "upper", "joints": ["left_shoulder", "left_elbow"], "length": 3},
                                           {"name": "lower", "joints": ["left_elbow", "left_wrist"], "length": 2}]})
    path = write_openpose(op_name(tmp_path, 0), [{"left_wrist": (4, 5, 1), "nose": (1, 1, 1)}])
    series = keypoints.load(path, model=custom)
    assert series.model is custom and series.points[0, 2].tolist() == [4, 5]
    with pytest.raises(InputError, match="'my_chain' shares no joint name"):
        keypoints.load(path, model=Model.from_dict({**load_model("chain").to_dict(), "name": "my_chain"}))
    with pytest.raises(InputError, match="no map onto model 'chain'"):  # a preset without a map
        keypoints.load(path, model="chain")
    lengths_changed = load_model("taylor_human").with_lengths({"spine": 30})
    assert keypoints.load(path, model=lengths_changed).points[0, 2].tolist() == [4, 5]  # left_hand


# ====================================================================== from_tracks
def test_from_tracks(tmp_path):
    tracks = {"left_hand": {3: (10.0, 20.0), 4: (11.0, 21.0), 8: None},
              "right_knee": {4: (50, 60), 7: (500, 60)},
              "hip_center": {3: (0, 0)}, "Track.001": {3: (1, 1)}}
    series = keypoints.from_tracks("taylor_human", tracks, image_size=(100, 100))
    assert series.format == "tracks" and series.frames.tolist() == [3, 4]
    assert series.points[0, joint(series, "left_hand")].tolist() == [10, 20]
    assert series.points[1, joint(series, "right_knee")].tolist() == [50, 60]
    assert series.confidence[1, joint(series, "right_knee")] == 1.0
    assert np.isnan(series.confidence[0, joint(series, "right_knee")])
    text = "\n".join(series.warnings)
    assert "'hip_center'" in text and "'Track.001'" in text and "outside the 100x100 image" in text
    assert "frames 5-6 have no keypoints" not in text  # frames 7 and 8 were dropped, so no gap after 4
    assert any("frame 7: no joint" in w for w in series.warnings)
    model = load_model("taylor_human")
    assert keypoints.from_tracks(model, {"left_hand": {np.int64(2): (np.float32(1.5), 2)}}).frames.tolist() == [2]


@pytest.mark.parametrize("tracks, match", [
    ({"Track": {1: (1, 1)}}, "no track names a joint"), ({}, "no track names a joint"),
    ({"left_hand": {1: (1, 2, 3)}}, "left_hand"), ({"left_hand": {"one": (1, 2)}}, "frame"),
    ({"left_hand": {1: (math.inf, 2)}}, "finite"), ({"left_hand": [1, 2]}, "left_hand"),
    ({"left_hand": {1: None}}, "no frame has a point"), ({"left_hand": {}}, "hold no frame"),
    ([("left_hand", {})], "tracks must map"),
])
def test_from_tracks_bad_input(tracks, match):
    with pytest.raises(InputError, match=match):
        keypoints.from_tracks("taylor_human", tracks)


# ====================================================================== the series itself
def test_series_arrays_are_read_only_and_feed_parse_points(tmp_path):
    path = write_openpose(op_name(tmp_path, 0), [{"left_wrist": (4, 5, 0.25)}])
    series = keypoints.load(path, model="taylor_human")
    with pytest.raises(ValueError):
        series.points[0, 0, 0] = 1.0
    assert len(series) == 1
    points = series.frame_points(0)
    assert points["left_hand"] == [4.0, 5.0, 0.25] and points["left_shoulder"] is None
    np.testing.assert_array_equal(parse_points(series.model, points), series.points[0])


def test_series_built_directly_copies_and_checks_its_arrays():
    model = load_model("taylor_human")
    points = np.zeros((2, 12, 2))
    series = keypoints.KeypointSeries(model, [4, 9], points, np.ones((2, 12)), None, ["a", "b"], "custom", [])
    assert series.frames.dtype == np.int64 and points.flags.writeable and not series.points.flags.writeable
    with pytest.raises(InputError, match="do not fit"):
        keypoints.KeypointSeries(model, [4], points, np.ones((2, 12)), None, ["a"], "custom", ())
    with pytest.raises(InputError, match="strictly increasing"):
        keypoints.KeypointSeries(model, [4, 4], points, np.ones((2, 12)), None, ["a", "b"], "custom", ())


def test_detect_format_of_directories_and_files(tmp_path):
    write_openpose(op_name(tmp_path, 0), [])
    assert keypoints.detect_format(tmp_path) == "openpose"
    assert keypoints.detect_format(op_name(tmp_path, 0)) == "openpose"
    other = tmp_path / "other"
    other.mkdir()
    (other / "a.txt").write_text("frame,joint,u,v\n")
    with pytest.raises(InputError, match="empty directory"):
        keypoints.detect_format(other)
    assert keypoints.detect_format(other / "a.txt") == "csv"
    (other / "b.dat").write_text("[[" + json.dumps(landmarks({}))[1:] + "]")
    assert keypoints.detect_format(other / "b.dat") == "mediapipe"


def test_the_walk_sample_series_loads():
    folder = ROOT / "samples" / "walk"
    if not (folder / "truth.json").exists():
        pytest.skip("samples/walk is not in this checkout")
    series = keypoints.load(folder, model="taylor_human", image_size=(480, 480))
    count = len(list(folder.glob("walk_*_keypoints.json")))
    assert series.frames.tolist() == list(range(count)) and series.format == "openpose"
    assert any("truth.json" in w and "ignored" in w for w in series.warnings)
    assert not any("outside" in w for w in series.warnings)


# ====================================================================== command line
def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "core", *args], cwd=ROOT, capture_output=True, text=True)


def test_cli_keypoints_summary_and_bad_input(tmp_path):
    for frame in (2, 3, 5):
        write_openpose(op_name(tmp_path, frame), [{"left_wrist": (4, 5, 0.25), "nose": (1, 1, 0.9)}])
    out = run_cli("keypoints", str(tmp_path), "--model", "taylor_human", "--min-confidence", "0.1")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["format"] == "openpose" and doc["model"] == "taylor_human"
    assert (doc["frames"], doc["first_frame"], doc["last_frame"], doc["image_size"]) == (3, 2, 5, None)
    assert doc["joints_seen"]["left_hand"] == 3 and "frame 4 has no keypoints" in doc["warnings"]
    op_name(tmp_path, 4).write_text("{\n")
    bad = run_cli("keypoints", str(tmp_path), "--person", "0")
    assert bad.returncode == 2 and bad.stdout == ""
    assert len(bad.stderr.strip().splitlines()) == 1 and "line 2" in bad.stderr
    skipped = run_cli("keypoints", str(tmp_path), "--on-error", "skip", "--person", "confident")
    assert skipped.returncode == 0 and json.loads(skipped.stdout)["frames"] == 3


# ====================================================================== fuzzing
KINDS = {"openpose": ".json", "coco": ".json", "mediapipe": ".json", "mediapipe_csv": ".csv", "csv": ".csv"}


def valid_text(kind: str) -> str:
    """A small valid file of ``kind`` to mutate."""
    if kind == "openpose":
        return json.dumps({"people": [{"pose_keypoints_2d": flat(BODY25, person_at(10, 10))},
                                      {"pose_keypoints_2d": flat(BODY25, person_at(50, 20))}]}, indent=1)
    if kind == "coco":
        return json.dumps(coco_doc(coco_images((64, 64), (64, 64)),
                                   [{"image_id": 10, "keypoints": gt_keypoints({"nose": (5, 5, 2)})},
                                    {"image_id": 11, "keypoints": gt_keypoints({"nose": (6, 5, 2)})}]), indent=1)
    if kind == "mediapipe":
        return json.dumps({"width": 64, "height": 64, "frames": [{"frame": 1, "landmarks": landmarks({})},
                                                                 {"frame": 2, "pose_landmarks": [landmarks({})]}]})
    if kind == "mediapipe_csv":
        return "frame,landmark,x,y,z,visibility,width,height\n" + "".join(
            f"{f},{k},0.5,0.5,0,0.9,64,64\n" for f in (0, 1) for k in range(33))
    return "frame,joint,u,v,confidence\n0,left_hand,1,2,0.5\n1,left_hand,2,3,\n1,right_foot,4,5,1\n"


def load_only_typed_errors(folder: str, name: str, data: bytes, **kwargs) -> None:
    path = os.path.join(folder, name)
    with open(path, "wb") as handle:
        handle.write(data)
    for fmt in ("auto",) + keypoints.FORMATS:
        try:
            series = keypoints.load(path, format=fmt, **kwargs)
        except PhotoPoseError:
            continue
        assert len(series) > 0 and series.points.shape[1:] == (len(series.model.observed), 2)
        assert bool((np.diff(series.frames) > 0).all())


def mutate(text: str, edits: list[tuple[int, int, str]]) -> bytes:
    """Apply (position, delete count, insert text) edits to ``text``."""
    for position, delete, insert in edits:
        position %= len(text) + 1
        text = text[:position] + insert + text[position + delete:]
    return text.encode("utf-8", "surrogatepass")


json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10 ** 20, 10 ** 20) | st.floats(allow_nan=False) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=6) | st.dictionaries(
        st.sampled_from(["people", "pose_keypoints_2d", "annotations", "images", "image_id", "keypoints", "id",
                         "frames", "landmarks", "pose_landmarks", "landmark", "x", "y", "visibility", "frame",
                         "width", "height", "file_name"]) | st.text(max_size=4), inner, max_size=6),
    max_leaves=30)
edits = st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, 5),
                           st.sampled_from(["", "0", "-", "1e999", "\"", ",", "[", "]", "{", "}", "\n", "nan", "\x00",
                                            "null", "9" * 30, "é"]) | st.text(max_size=3)),
                 min_size=1, max_size=4)


@pytest.mark.parametrize("kind", sorted(KINDS))
@SOME
@given(data=st.binary(max_size=300))
def test_fuzz_random_bytes_raise_only_typed_errors(kind, data):
    with tempfile.TemporaryDirectory() as folder:
        load_only_typed_errors(folder, "frame_0001" + KINDS[kind], data, image_size=(64, 64))


@pytest.mark.parametrize("kind", sorted(KINDS))
@SOME
@given(changes=edits)
def test_fuzz_mutated_valid_files_raise_only_typed_errors(kind, changes):
    with tempfile.TemporaryDirectory() as folder:
        load_only_typed_errors(folder, "frame_0001" + KINDS[kind], mutate(valid_text(kind), changes))


@SOME
@given(doc=json_values)
def test_fuzz_random_json_structures_raise_only_typed_errors(doc):
    with tempfile.TemporaryDirectory() as folder:
        load_only_typed_errors(folder, "frame_0001.json", json.dumps(doc).encode(), image_size=(64, 64))


def _replace_somewhere(doc, path, value):
    """``doc`` with the node at the index path ``path`` (taken modulo each container's size) replaced."""
    if not path or not isinstance(doc, (list, dict)) or not doc:
        return value
    if isinstance(doc, list):
        k = path[0] % len(doc)
        return doc[:k] + [_replace_somewhere(doc[k], path[1:], value)] + doc[k + 1:]
    key = sorted(doc)[path[0] % len(doc)]
    return {**doc, key: _replace_somewhere(doc[key], path[1:], value)}


@pytest.mark.parametrize("kind", ["openpose", "coco", "mediapipe"])
@SOME
@given(path=st.lists(st.integers(0, 100), max_size=6), value=json_values)
def test_fuzz_valid_json_with_a_node_replaced_raises_only_typed_errors(kind, path, value):
    doc = _replace_somewhere(json.loads(valid_text(kind)), path, value)
    with tempfile.TemporaryDirectory() as folder:
        load_only_typed_errors(folder, "frame_0001.json", json.dumps(doc).encode())


csv_cells = st.sampled_from(["", "0", "1", "-3", "0.5", "1e999", "nan", "nose", "left_hand", "12", "x0", "\"",
                             "frame", "joint", "u", "v", "landmark", "x", "y", "visibility", "person", "width"])


@pytest.mark.parametrize("header", ["frame,joint,u,v,confidence", "frame,landmark,x,y,z,visibility,person",
                                    "frame," + ",".join(f"x{k},y{k}" for k in range(33))])
@FEW
@given(rows=st.lists(st.lists(csv_cells, max_size=8), max_size=6))
def test_fuzz_random_csv_rows_raise_only_typed_errors(header, rows):
    text = header + "\n" + "\n".join(",".join(r) for r in rows) + "\n"
    with tempfile.TemporaryDirectory() as folder:
        load_only_typed_errors(folder, "rows.csv", text.encode(), image_size=(64, 64))


@FEW
@given(tracks=st.dictionaries(st.sampled_from(["left_hand", "right_knee", "hip_center", "x"]),
                              st.dictionaries(st.integers(-5, 5) | st.text(max_size=2),
                                              st.none() | st.tuples(st.floats(), st.floats())
                                              | st.lists(st.integers(), max_size=3) | st.text(max_size=2),
                                              max_size=4) | json_values, max_size=4))
def test_fuzz_from_tracks_raises_only_typed_errors(tracks):
    try:
        series = keypoints.from_tracks("taylor_human", tracks, image_size=(64, 64))
    except PhotoPoseError:
        return
    assert len(series) > 0

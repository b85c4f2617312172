"""core.detect: the numpy BlazePose joint detector (network ops, OpenCV-exact crops, detection,
weighted NMS, regions, landmarks, tracking, one-euro smoothing).

Every check compares with something independent of the code under test:

* the network operators with naive loops over TFLite's documented semantics (``SAME`` padding
  with the odd pixel at the end, half-pixel bilinear resizing, depth-to-space);
* ``crop.warp`` with a per-pixel rewrite of OpenCV's 8-bit ``INTER_LINEAR`` fixed-point remap;
* the whole detector with ``tests/core/data/blazepose_reference.json``, what the real MediaPipe
  0.10.21 found on real photos (matplotlib's and scikit-image's sample photos, read by path from
  the test venv) and on the project's renders, in photo and in video (tracking) mode.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import subprocess
import sys
import textwrap
from functools import lru_cache

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from helpers import FEW, ROOT, SOME, seeds
from core.errors import InputError, PhotoPoseError
from core.detect import blazepose, crop, network, tracking
from core.detect.blazepose import Person, Pose
from core.detect.crop import Rect

PIL = pytest.importorskip("PIL.Image")
matplotlib = pytest.importorskip("matplotlib")

REFERENCE = json.loads((ROOT / "tests" / "core" / "data" / "blazepose_reference.json").read_text())
SITE = os.path.dirname(os.path.dirname(matplotlib.__file__))


# ====================================================================== helpers
def photo_path(entry: dict) -> str:
    return os.path.join(SITE if entry["base"] == "site" else str(ROOT), entry["path"])


@lru_cache(maxsize=None)
def _decoded(base: str, relative: str, sha256: str) -> np.ndarray:
    """A fixture photo decoded exactly as tools/mediapipe_reference.py did (Pillow, 8-bit RGB)."""
    path = photo_path({"base": base, "path": relative})
    if not os.path.isfile(path):
        if base == "repo":
            pytest.fail(f"{relative}: a repository sample of the fixture is missing")
        pytest.skip(f"{relative}: not in this venv's site-packages (another package version)")
    with open(path, "rb") as handle:
        digest = hashlib.sha256(handle.read()).hexdigest()
    if digest != sha256:
        if base == "repo":
            pytest.fail(f"{relative}: the repository sample changed (sha256 {digest}); "
                        "remake the fixture with tools/mediapipe_reference.py")
        pytest.skip(f"{relative}: sha256 differs from the fixture's (a different package version)")
    image = np.asarray(PIL.open(path).convert("RGB"))
    image.flags.writeable = False
    return image


def decoded(entry: dict) -> np.ndarray:
    image = _decoded(entry["base"], entry["path"], entry["sha256"])
    assert [image.shape[1], image.shape[0]] == entry["size"]
    return image


def walk(frame: int) -> np.ndarray:
    entry = next(v for v in REFERENCE["video"] if v["path"].endswith(f"walk_{frame:012d}.png"))
    return decoded(entry)


def distances(points: np.ndarray, reference: list) -> np.ndarray:
    ref = np.array(reference, dtype=float)[:, :2]
    return np.hypot(*(np.asarray(points) - ref).T)


def rect_error(rect: Rect, ref: dict) -> float:
    return max(abs(rect.cx - ref["cx"]), abs(rect.cy - ref["cy"]), abs(rect.width - ref["width"]),
               abs(rect.height - ref["height"]))


def angle_error(a: float, b: float) -> float:
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


# ====================================================================== network operators
def ref_same_pads(size: int, kernel: int, stride: int) -> tuple[int, int]:
    """TFLite's SAME padding: ceil(size / stride) outputs, the odd padding pixel after the data."""
    out = math.ceil(size / stride)
    total = max((out - 1) * stride + kernel - size, 0)
    return total // 2, total - total // 2


def ref_activate(x: np.ndarray, code: int) -> np.ndarray:
    return {0: x, 1: np.maximum(x, 0), 3: np.clip(x, 0, 6)}[code]


def ref_conv(x, weights, bias, stride, padding, activation, depthwise=False):
    """TFLite CONV_2D / DEPTHWISE_CONV_2D by explicit loops over output pixels and kernel taps."""
    rows, cols, channels = x.shape
    out_channels, kh, kw, _ = weights.shape
    if padding == "SAME":
        (top, _), (left, _) = ref_same_pads(rows, kh, stride[0]), ref_same_pads(cols, kw, stride[1])
        out_rows, out_cols = math.ceil(rows / stride[0]), math.ceil(cols / stride[1])
    else:
        top = left = 0
        out_rows, out_cols = (rows - kh) // stride[0] + 1, (cols - kw) // stride[1] + 1
    width = channels if depthwise else out_channels
    out = np.zeros((out_rows, out_cols, width))
    x, weights = x.astype(np.float64), weights.astype(np.float64)
    for i in range(out_rows):
        for j in range(out_cols):
            acc = bias.astype(np.float64).copy()
            for a in range(kh):
                for b in range(kw):
                    r, c = i * stride[0] - top + a, j * stride[1] - left + b
                    if 0 <= r < rows and 0 <= c < cols:
                        acc += weights[0, a, b] * x[r, c] if depthwise else weights[:, a, b, :] @ x[r, c]
            out[i, j] = acc
    return ref_activate(out, activation)


def _random(seed, *shape):
    return np.random.default_rng(seed).normal(size=shape).astype(np.float32)


conv_cases = st.sampled_from([((1, 1), (1, 1), "VALID"), ((1, 1), (2, 2), "VALID"), ((1, 1), (2, 2), "SAME"),
                              ((3, 3), (2, 2), "VALID"), ((3, 3), (2, 2), "SAME"), ((3, 3), (1, 1), "SAME"),
                              ((5, 5), (1, 1), "SAME"), ((2, 3), (1, 2), "SAME")])
depthwise_cases = st.sampled_from([((3, 3), (1, 1), "SAME"), ((5, 5), (1, 1), "SAME"), ((3, 3), (2, 2), "VALID"),
                                   ((5, 5), (2, 2), "VALID"), ((3, 3), (2, 2), "SAME"), ((5, 5), (2, 2), "SAME")])


@SOME
@given(seed=seeds, case=conv_cases, rows=st.integers(5, 11), cols=st.integers(5, 11),
       channels=st.integers(1, 5), out_channels=st.integers(1, 4), activation=st.sampled_from([0, 1, 3]))
def test_conv2d_matches_a_loop_over_taps_with_tflite_same_padding(seed, case, rows, cols, channels,
                                                                   out_channels, activation):
    kernel, stride, padding = case
    x = _random(seed, rows, cols, channels) * 3
    w = _random(seed + 1, out_channels, *kernel, channels)
    b = _random(seed + 2, out_channels)
    got = network.conv2d(x.copy(), w, b, stride, padding, activation)
    want = ref_conv(x, w, b, stride, padding, activation)
    assert got.shape == want.shape
    np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-4)


@SOME
@given(seed=seeds, case=depthwise_cases, rows=st.integers(5, 12), cols=st.integers(5, 12),
       channels=st.integers(1, 6), activation=st.sampled_from([0, 1, 3]))
def test_depthwise_matches_a_loop_over_taps(seed, case, rows, cols, channels, activation):
    kernel, stride, padding = case
    x = _random(seed, rows, cols, channels) * 3
    w = _random(seed + 1, 1, *kernel, channels)
    b = _random(seed + 2, channels)
    got = network.depthwise(x.copy(), w, b, stride, padding, activation)
    want = ref_conv(x, w, b, stride, padding, activation, depthwise=True)
    assert got.shape == want.shape
    np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-4)


def test_same_padding_puts_the_odd_pixel_after_the_data():
    # 4x4 input, 3x3 kernel of ones, stride 2: two outputs a side, one padding row/column at the end
    x = (10 * np.arange(4)[:, None] + np.arange(4)[None, :]).astype(np.float32)[:, :, None]
    ones = np.ones((1, 3, 3, 1), np.float32)
    out = network.conv2d(x, ones, np.zeros(1, np.float32), (2, 2), "SAME", 0)[:, :, 0]
    assert out.shape == (2, 2)
    assert out[0, 0] == 99.0          # rows 0..2, columns 0..2 (no padding before)
    assert out[1, 1] == 110.0         # rows 2..3, columns 2..3 and the zero padding after
    dw = network.depthwise(x, ones, np.zeros(1, np.float32), (2, 2), "SAME", 0)[:, :, 0]
    np.testing.assert_array_equal(dw, out)
    # a 5x5 input pads one on each side
    x5 = np.ones((5, 5, 1), np.float32)
    assert network.conv2d(x5, ones, np.zeros(1, np.float32), (2, 2), "SAME", 0)[0, 0, 0] == 4.0


def test_fused_activations():
    x = np.array([[[-3.0, 0.5, 9.0]]], np.float32)
    eye = np.eye(3, dtype=np.float32)[:, None, None, :]
    zero = np.zeros(3, np.float32)
    np.testing.assert_array_equal(network.conv2d(x.copy(), eye, zero, (1, 1), "VALID", 0)[0, 0], [-3, 0.5, 9])
    np.testing.assert_array_equal(network.conv2d(x.copy(), eye, zero, (1, 1), "VALID", 1)[0, 0], [0, 0.5, 9])
    np.testing.assert_array_equal(network.conv2d(x.copy(), eye, zero, (1, 1), "VALID", 3)[0, 0], [0, 0.5, 6])
    with pytest.raises(network.NetworkError):
        network.conv2d(x.copy(), eye, zero, (1, 1), "VALID", 2)


@SOME
@given(seed=seeds, rows=st.integers(2, 12), cols=st.integers(2, 12), channels=st.integers(1, 4),
       size=st.sampled_from([(2, 2), (3, 3), (2, 3)]), stride=st.sampled_from([(1, 1), (2, 2), (2, 1)]))
def test_max_pool_matches_a_loop_over_windows(seed, rows, cols, channels, size, stride):
    if rows < size[0] or cols < size[1]:
        return
    x = _random(seed, rows, cols, channels)
    out_rows, out_cols = (rows - size[0]) // stride[0] + 1, (cols - size[1]) // stride[1] + 1
    want = np.array([[x[i * stride[0]:i * stride[0] + size[0], j * stride[1]:j * stride[1] + size[1]].max(axis=(0, 1))
                      for j in range(out_cols)] for i in range(out_rows)])
    got = network.max_pool(x, size, stride, "VALID")
    np.testing.assert_array_equal(got, want)
    with pytest.raises(network.NetworkError):
        network.max_pool(x, size, stride, "SAME")


def ref_resize(x: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Half-pixel bilinear: sample at (i + 0.5) * in / out - 0.5, clamped to the edge pixels."""
    rows, cols = x.shape[:2]
    out = np.zeros(size + x.shape[2:])
    for i in range(size[0]):
        sy = min(max((i + 0.5) * rows / size[0] - 0.5, 0.0), rows - 1.0)
        y0 = int(math.floor(sy))
        y1, fy = min(y0 + 1, rows - 1), sy - y0
        for j in range(size[1]):
            sx = min(max((j + 0.5) * cols / size[1] - 0.5, 0.0), cols - 1.0)
            x0 = int(math.floor(sx))
            x1, fx = min(x0 + 1, cols - 1), sx - x0
            out[i, j] = ((1 - fy) * ((1 - fx) * x[y0, x0] + fx * x[y0, x1])
                         + fy * ((1 - fx) * x[y1, x0] + fx * x[y1, x1]))
    return out


@SOME
@given(seed=seeds, rows=st.integers(1, 9), cols=st.integers(1, 9), channels=st.integers(1, 3),
       out_rows=st.integers(1, 20), out_cols=st.integers(1, 20))
def test_resize_bilinear_matches_half_pixel_sampling(seed, rows, cols, channels, out_rows, out_cols):
    x = _random(seed, rows, cols, channels)
    got = network.resize_bilinear(x, (out_rows, out_cols))
    assert got.shape == (out_rows, out_cols, channels)
    np.testing.assert_allclose(got, ref_resize(x, (out_rows, out_cols)), rtol=1e-5, atol=1e-5)


def test_resize_bilinear_known_values():
    x = np.array([[0.0, 1.0]], np.float32)[:, :, None]
    np.testing.assert_allclose(network.resize_bilinear(x, (1, 4))[0, :, 0], [0, 0.25, 0.75, 1])
    np.testing.assert_allclose(network.resize_bilinear(x, (2, 2))[:, :, 0], [[0, 1], [0, 1]])


@SOME
@given(seed=seeds, rows=st.integers(1, 5), cols=st.integers(1, 5), block=st.integers(1, 3),
       depth=st.integers(1, 3))
def test_depth_to_space_matches_its_definition(seed, rows, cols, block, depth):
    x = _random(seed, rows, cols, block * block * depth)
    got = network.depth_to_space(x, block)
    want = np.zeros((rows * block, cols * block, depth), np.float32)
    for i in range(rows * block):
        for j in range(cols * block):
            start = ((i % block) * block + j % block) * depth
            want[i, j] = x[i // block, j // block, start:start + depth]
    np.testing.assert_array_equal(got, want)


def test_depth_to_space_tensorflow_example():
    x = np.array([[[1, 2, 3, 4]]], np.float32)  # tf.nn.depth_to_space's documented example
    np.testing.assert_array_equal(network.depth_to_space(x, 2)[:, :, 0], [[1, 2], [3, 4]])


# ====================================================================== networks and their data file
def test_networks_load_and_their_outputs_fit_the_anchors():
    nets = blazepose.networks()
    assert blazepose.networks() is nets          # loaded once per process
    out = nets.detector(np.zeros(nets.detector.input_shape, np.float32))
    assert nets.detector.input_shape == (1, 224, 224, 3) and nets.landmarks.input_shape == (1, 256, 256, 3)
    assert out["Identity"].shape == (len(nets.anchors), 12) and out["Identity_1"].shape == (len(nets.anchors), 1)
    marks = nets.landmarks(np.zeros(nets.landmarks.input_shape, np.float32))
    assert marks["Identity"].shape == (39 * 5,) and marks["Identity_3"].shape == (64, 64, 39)
    with pytest.raises(network.NetworkError, match="input shape"):
        nets.detector(np.zeros((1, 100, 100, 3), np.float32))


def test_each_tensor_is_released_after_its_last_reader_and_outputs_never():
    ops = [{"in": [0, 90], "out": [1]}, {"in": [1], "out": [2]}, {"in": [1, 2], "out": [3]},
           {"in": [3], "out": [4]}]
    assert network._release(ops, keep={2, 4}) == ((0, 90), (), (1,), (3,))
    for graph in (blazepose.networks().detector, blazepose.networks().landmarks):
        dropped = [i for dead in graph.release for i in dead]
        assert len(graph.release) == len(graph.steps) and len(dropped) == len(set(dropped)) > 50
        assert not set(dropped) & set(graph.outputs.values())
        # releasing changes no output: the same input through the graph without releasing
        full = network.Graph(graph.name, graph.input_id, graph.input_shape, graph.outputs, graph.steps,
                             graph.sha256)
        x = np.random.default_rng(7).random(graph.input_shape, dtype=np.float32)
        got, want = graph(x), full(x)
        for name in want:
            np.testing.assert_array_equal(got[name], want[name])

def test_a_missing_or_damaged_data_file_is_a_network_error(tmp_path):
    missing = tmp_path / "none.npz"
    with pytest.raises(network.NetworkError, match="missing") as info:
        blazepose.Networks(str(missing))
    assert str(missing) in str(info.value) and isinstance(info.value, PhotoPoseError)
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a zip archive at all")
    with pytest.raises(network.NetworkError, match="cannot be read"):
        blazepose.Networks(str(garbage))
    other = tmp_path / "other.npz"
    np.savez(other, something=np.zeros(3))
    with pytest.raises(network.NetworkError, match="damaged"):
        blazepose.Networks(str(other))


# ====================================================================== anchors
def ref_ssd_anchors() -> np.ndarray:
    """MediaPipe's SsdAnchorsCalculator for the pose detector: 5 layers, strides 8, 16, 32, 32, 32,
    aspect ratio 1 plus the interpolated one (2 anchors a layer), layers of one stride share cells."""
    strides, centres, layer = [8, 16, 32, 32, 32], [], 0
    while layer < len(strides):
        count, last = 0, layer
        while last < len(strides) and strides[last] == strides[layer]:
            count += 2
            last += 1
        cells = math.ceil(224 / strides[layer])
        for y in range(cells):
            for x in range(cells):
                for _ in range(count):
                    centres.append(((x + 0.5) / cells, (y + 0.5) / cells))
        layer = last
    return np.array(centres)


def test_anchors():
    a = blazepose.anchors()
    assert a.shape == (2254, 2)
    assert ((a > 0) & (a < 1)).all()
    np.testing.assert_array_equal(a[0], [0.5 / 28, 0.5 / 28])
    np.testing.assert_array_equal(a[1], [0.5 / 28, 0.5 / 28])
    np.testing.assert_allclose(a[2], [1.5 / 28, 0.5 / 28])                # x runs fastest
    np.testing.assert_allclose(a[-6:], np.full((6, 2), 6.5 / 7))
    np.testing.assert_allclose(a, ref_ssd_anchors(), atol=1e-12)


# ====================================================================== weighted NMS
def _square(x, y, side=1.0):
    return [x, y, x + side, y + side]


def test_weighted_nms_merges_overlapping_boxes_by_score():
    boxes = np.array([_square(0, 0), _square(10, 10), _square(0.5, 0)])   # IoU(0, 2) = 1/3 > 0.3
    points = np.arange(3 * 4 * 2, dtype=float).reshape(3, 4, 2)
    scores = np.array([0.9, 0.7, 0.6])
    kept = blazepose.weighted_nms(boxes, points, scores)
    assert len(kept) == 2
    (box, kps, score), (box2, kps2, score2) = kept
    np.testing.assert_allclose(box, (0.9 * boxes[0] + 0.6 * boxes[2]) / 1.5)
    np.testing.assert_allclose(kps, (0.9 * points[0] + 0.6 * points[2]) / 1.5)
    assert score == pytest.approx(0.9)                       # the best one's score, not a mean
    np.testing.assert_allclose(box2, boxes[1])                # the disjoint box stays as it was
    np.testing.assert_allclose(kps2, points[1])
    assert score2 == pytest.approx(0.7)


def test_weighted_nms_threshold_and_order():
    # unit squares 0.6 apart: IoU 0.25 <= 0.3, kept apart; given out of order, returned best first
    boxes = np.array([_square(0.6, 0), _square(0, 0), _square(5, 5)])
    points = np.zeros((3, 4, 2))
    scores = np.array([0.55, 0.8, 0.95])
    kept = blazepose.weighted_nms(boxes, points, scores)
    assert [s for _, _, s in kept] == pytest.approx([0.95, 0.8, 0.55])
    np.testing.assert_allclose([b for b, _, _ in kept], boxes[[2, 1, 0]])


@SOME
@given(seed=seeds, count=st.integers(1, 12))
def test_weighted_nms_leaves_disjoint_boxes_alone(seed, count):
    rng = np.random.default_rng(seed)
    cells = rng.permutation(16)[:count]                       # one box per cell of a 4x4 grid
    boxes = np.array([_square(2 * (c % 4) + rng.uniform(0, 0.5), 2 * (c // 4) + rng.uniform(0, 0.5),
                              rng.uniform(0.5, 1.4)) for c in cells])
    points = rng.uniform(size=(count, 4, 2))
    scores = rng.permutation(np.linspace(0.5, 1.0, count))
    kept = blazepose.weighted_nms(boxes, points, scores)
    order = np.argsort(-scores)
    np.testing.assert_allclose([b for b, _, _ in kept], boxes[order])
    np.testing.assert_allclose([p for _, p, _ in kept], points[order])
    np.testing.assert_allclose([s for _, _, s in kept], scores[order])


def test_weighted_nms_ends_on_boxes_without_area():
    # boxes without area are dropped before suppression, as MediaPipe does (it once looped for ever on them)
    code = textwrap.dedent("""
        import numpy as np, warnings
        warnings.simplefilter("ignore")
        from core.detect import blazepose
        boxes = np.array([[0.2, 0.2, 0.1, 0.4], [0.5, 0.5, 0.5, 0.6], [0.6, 0.6, 0.8, 0.8]])
        kept = blazepose.weighted_nms(boxes, np.zeros((3, 4, 2)), np.array([0.9, 0.8, 0.7]))
        print(len(kept))
    """)
    try:
        done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=5)
    except subprocess.TimeoutExpired:
        pytest.fail("weighted_nms did not return within 5 s")
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "1"          # only the box with an area is kept


# ====================================================================== region
@SOME
@given(cx=st.floats(-500, 500), cy=st.floats(-500, 500), distance=st.floats(1.0, 400.0),
       angle=st.floats(-3 * math.pi, 3 * math.pi))
def test_region_points_up_along_centre_to_scale_point(cx, cy, distance, angle):
    # the scale point at `angle` clockwise on screen from straight up (image y points down)
    scale = np.array([cx + distance * math.sin(angle), cy - distance * math.cos(angle)])
    r = blazepose.region(np.array([cx, cy]), scale)
    assert (r.cx, r.cy) == (cx, cy)
    assert r.width == pytest.approx(2 * 1.25 * distance) and r.height == r.width
    assert -math.pi <= r.rotation < math.pi
    assert angle_error(r.rotation, angle) < 1e-9
    # the crop's top edge (OpenCV corners 1 -> 2) is centred on the far side, towards the scale point
    corners = r.corners().astype(float)
    top = (corners[1] + corners[2]) / 2
    want = np.array([cx, cy]) + (scale - [cx, cy]) * 1.25
    assert np.abs(top - want).max() < 1e-3 * max(1.0, abs(cx), abs(cy), distance)


def test_region_known_rotations():
    c = np.array([100.0, 100.0])
    assert blazepose.region(c, c + [0, -10]).rotation == 0.0           # straight above
    assert blazepose.region(c, c + [10, 0]).rotation == pytest.approx(math.pi / 2)
    assert blazepose.region(c, c + [-10, 0]).rotation == pytest.approx(-math.pi / 2)
    assert blazepose.region(c, c + [0, 10]).rotation == pytest.approx(-math.pi)   # [-pi, pi)
    assert blazepose.region(c, c + [0, -10]).width == 25.0


# ====================================================================== crops
def ref_remap(image: np.ndarray, xs: np.ndarray, ys: np.ndarray, replicate: bool) -> np.ndarray:
    """OpenCV's 8-bit INTER_LINEAR remap, one pixel at a time: coordinates rounded (half to even)
    to 1/32 pixel, integer weights (32 - a)(32 - b) * 32 summing to 32768, (sum + 16384) >> 15;
    BORDER_REPLICATE clamps each tap, BORDER_CONSTANT makes a tap outside the image 0."""
    rows, cols, channels = image.shape
    out = np.zeros(xs.shape + (channels,), np.uint8)
    for r in range(xs.shape[0]):
        for c in range(xs.shape[1]):
            fx, fy = round(float(xs[r, c]) * 32), round(float(ys[r, c]) * 32)
            x0, ax, y0, ay = fx // 32, fx % 32, fy // 32, fy % 32
            acc = [0] * channels
            for dy, wy in ((0, 32 - ay), (1, ay)):
                for dx, wx in ((0, 32 - ax), (1, ax)):
                    y, x = y0 + dy, x0 + dx
                    if 0 <= y < rows and 0 <= x < cols:
                        pixel = image[y, x]
                    elif replicate:
                        pixel = image[min(max(y, 0), rows - 1), min(max(x, 0), cols - 1)]
                    else:
                        continue
                    for k in range(channels):
                        acc[k] += wy * wx * 32 * int(pixel[k])
            out[r, c] = [(a + 16384) >> 15 for a in acc]
    return out


rects = st.builds(Rect, cx=st.floats(-10, 30), cy=st.floats(-10, 30), width=st.floats(1, 40),
                  height=st.floats(1, 40), rotation=st.floats(-math.pi, math.pi))


@SOME
@given(seed=seeds, rows=st.integers(1, 12), cols=st.integers(1, 12), rect=rects,
       size=st.tuples(st.integers(1, 10), st.integers(1, 10)), replicate=st.booleans())
def test_warp_is_opencv_fixed_point_bilinear(seed, rows, cols, rect, size, replicate):
    image = np.random.default_rng(seed).integers(0, 256, (rows, cols, 3), dtype=np.uint8)
    got = crop.warp(image, rect, size, replicate)
    assert got.dtype == np.uint8 and got.shape == (size[1], size[0], 3)
    xs, ys = crop.source_coordinates(rect, size)
    np.testing.assert_array_equal(got, ref_remap(image, xs, ys, replicate))


@SOME
@given(rect=rects, size=st.tuples(st.integers(1, 12), st.integers(1, 12)))
def test_source_coordinates_are_the_rotated_rect(rect, size):
    """Output pixel (u, v) samples centre + R(rotation) ((u / W - 1/2) w, (v / H - 1/2) h),
    R turning clockwise on screen (x right, y down)."""
    xs, ys = crop.source_coordinates(rect, size)
    u, v = np.meshgrid(np.arange(size[0]) / size[0] - 0.5, np.arange(size[1]) / size[1] - 0.5)
    du, dv = u * rect.width, v * rect.height
    c, s = math.cos(rect.rotation), math.sin(rect.rotation)
    scale = 1e-5 * (abs(rect.cx) + abs(rect.cy) + rect.width + rect.height)   # float32 corners
    np.testing.assert_allclose(xs, rect.cx + c * du - s * dv, atol=scale)
    np.testing.assert_allclose(ys, rect.cy + s * du + c * dv, atol=scale)


def test_corners_are_opencv_box_points():
    np.testing.assert_array_equal(Rect(10, 20, 4, 6).corners(), [[8, 23], [8, 17], [12, 17], [12, 23]])
    turned = Rect(10, 20, 4, 6, math.pi / 2).corners()   # a quarter turn clockwise: top-left goes top-right
    np.testing.assert_allclose(turned, [[7, 18], [13, 18], [13, 22], [7, 22]], atol=1e-5)


@SOME
@given(seed=seeds, rows=st.integers(2, 30), cols=st.integers(2, 30), data=st.data(), replicate=st.booleans())
def test_an_axis_aligned_integer_crop_is_the_slice(seed, rows, cols, data, replicate):
    image = np.random.default_rng(seed).integers(0, 256, (rows, cols, 3), dtype=np.uint8)
    x0 = data.draw(st.integers(0, cols - 1))
    y0 = data.draw(st.integers(0, rows - 1))
    w = data.draw(st.integers(1, cols - x0))
    h = data.draw(st.integers(1, rows - y0))
    got = crop.warp(image, Rect(x0 + w / 2, y0 + h / 2, w, h), (w, h), replicate)
    np.testing.assert_array_equal(got, image[y0:y0 + h, x0:x0 + w])


def test_warp_borders():
    image = np.full((4, 4, 3), 200, np.uint8)
    image[:, 0] = 10
    outside = Rect(-20, 2, 8, 4)                               # wholly left of the image
    assert (crop.warp(image, outside, (8, 4), replicate=False) == 0).all()
    assert (crop.warp(image, outside, (8, 4), replicate=True) == 10).all()   # the left column repeated


@SOME
@given(rect=rects, size=st.tuples(st.integers(1, 300), st.integers(1, 300)))
def test_letterbox_grows_to_the_crop_aspect_and_gives_its_padding(rect, size):
    grown, (pad_x, pad_y) = crop.letterbox(rect, size)
    assert (grown.cx, grown.cy, grown.rotation) == (rect.cx, rect.cy, rect.rotation)
    assert grown.height / grown.width == pytest.approx(size[1] / size[0])
    assert grown.width >= rect.width * (1 - 1e-9) and grown.height >= rect.height * (1 - 1e-9)
    assert grown.width == pytest.approx(rect.width) or grown.height == pytest.approx(rect.height)
    assert pad_x == 0.0 or pad_y == 0.0
    assert 0.0 <= pad_x < 0.5 and 0.0 <= pad_y < 0.5
    # the original rect fills the crop less the padding on both sides
    assert rect.width == pytest.approx(grown.width * (1 - 2 * pad_x))
    assert rect.height == pytest.approx(grown.height * (1 - 2 * pad_y))


def test_letterbox_known_values():
    grown, pads = crop.letterbox(Rect(50, 30, 100, 60), (224, 224))
    assert (grown.width, grown.height) == (100, 100) and pads == pytest.approx((0.0, 0.2))
    grown, pads = crop.letterbox(Rect(0, 0, 50, 200), (224, 224))
    assert (grown.width, grown.height) == (200, 200) and pads == pytest.approx((0.375, 0.0))


# ====================================================================== check_image
def test_check_image_accepts_rgb8_and_refuses_the_rest():
    good = np.zeros((20, 16, 3), np.uint8)
    assert blazepose.check_image(good).shape == (20, 16, 3)
    strided = np.zeros((40, 32, 3), np.uint8)[::2, ::2]
    assert blazepose.check_image(strided).flags.c_contiguous
    bad = [np.zeros((20, 20, 3), np.float32), np.zeros((20, 20), np.uint8), np.zeros((20, 20, 4), np.uint8),
           np.zeros((20, 20, 3), np.uint16), np.zeros((20, 20, 1), np.uint8), np.zeros((15, 40, 3), np.uint8),
           np.zeros((40, 15, 3), np.uint8)]
    for image in bad:
        with pytest.raises(InputError) as info:
            blazepose.check_image(image)
        assert str(info.value).startswith("the photo:")
        with pytest.raises(PhotoPoseError, match=r"^frame 7:"):
            blazepose.check_image(image, "frame 7")
    with pytest.raises(InputError, match="too small"):
        blazepose.check_image(np.zeros((15, 40, 3), np.uint8))
    with pytest.raises(InputError, match="photo.png"):
        blazepose.detect(np.zeros((20, 20), np.uint8), what="photo.png")


# ====================================================================== against real MediaPipe: photos
PHOTOS = REFERENCE["photos"]


@pytest.fixture(scope="module")
def static_poses():
    """detect() of each fixture photo, computed once (by path)."""
    cache: dict[str, Pose | None] = {}

    def get(entry: dict) -> Pose | None:
        if entry["path"] not in cache:
            cache[entry["path"]] = blazepose.detect(decoded(entry))
        return cache[entry["path"]]
    return get


@pytest.mark.parametrize("entry", [p for p in PHOTOS if p["landmarks"]], ids=lambda p: os.path.basename(p["path"]))
def test_landmarks_match_mediapipe_on_photos(entry, static_poses):
    pose = static_poses(entry)
    assert pose is not None, "MediaPipe found a person here"
    ref = np.array(entry["landmarks"])
    d = distances(pose.points, entry["landmarks"])
    assert pose.points.shape == (33, 2)
    assert d.mean() < 0.15 and np.percentile(d, 95) < 0.6, (d.mean(), np.percentile(d, 95), d.max())
    assert np.abs(pose.visibility - ref[:, 3]).max() < 0.01
    assert np.abs(pose.presence - ref[:, 4]).max() < 0.01
    assert np.abs(pose.depth - ref[:, 2]).max() < 0.003 * entry["region"]["width"]
    assert pose.score >= blazepose.MIN_PRESENCE


@pytest.mark.parametrize("entry", [p for p in PHOTOS if p["detection"]], ids=lambda p: os.path.basename(p["path"]))
def test_detection_and_region_match_mediapipe(entry, static_poses):
    pose = static_poses(entry)
    det = entry["detection"]
    assert pose.person is not None
    assert pose.person.score == pytest.approx(det["score"], abs=1e-3)
    np.testing.assert_allclose(pose.person.box, det["box"], atol=0.5)
    # the person's box is the extent of the landmarks seen (the detector's own box is around the face)
    seen = np.array(entry["landmarks"])[pose.visibility >= 0.5, :2]    # (a visibility near 0.5 may flip)
    np.testing.assert_allclose(pose.box, [*seen.min(axis=0), *seen.max(axis=0)], atol=0.5)
    np.testing.assert_allclose(pose.person.keypoints, det["keypoints"], atol=0.5)
    assert rect_error(pose.region, entry["region"]) < 0.5
    assert angle_error(pose.region.rotation, entry["region"]["rotation"]) < 1e-3
    # the region MediaPipe would track the next frame with comes from the two auxiliary points
    following = blazepose.region(pose.aux[0], pose.aux[1])
    assert rect_error(following, entry["next_region"]) < 0.5
    assert angle_error(following.rotation, entry["next_region"]["rotation"]) < 1e-3


def test_detect_people_lists_the_same_person():
    entry = next(p for p in PHOTOS if p["path"].endswith("astronaut.png"))
    people = blazepose.detect_people(decoded(entry))
    assert len(people) >= 1 and all(isinstance(p, Person) for p in people)
    assert [p.score for p in people] == sorted((p.score for p in people), reverse=True)
    np.testing.assert_allclose(people[0].box, entry["detection"]["box"], atol=0.5)
    assert people[0].keypoints.shape == (4, 2)


@pytest.mark.parametrize("entry", [p for p in PHOTOS if not p["detection"]], ids=lambda p: os.path.basename(p["path"]))
def test_no_person_where_mediapipe_found_none(entry, static_poses):
    assert static_poses(entry) is None


def test_a_blank_photo_has_nobody():
    assert blazepose.detect(np.zeros((64, 80, 3), np.uint8)) is None
    assert blazepose.detect_people(np.full((64, 80, 3), 128, np.uint8)) == []


# ====================================================================== the box to look in
def test_a_box_on_a_larger_canvas_finds_the_same_person_shifted():
    image = walk(0)
    base = blazepose.detect(image)
    canvas = np.zeros((700, 800, 3), np.uint8)
    canvas[100:580, 200:680] = image
    pose = blazepose.detect(canvas, within=(200, 100, 680, 580))
    assert pose is not None
    np.testing.assert_allclose(pose.person.box, np.array(base.person.box) + [200, 100, 200, 100], atol=1e-3)
    d = np.hypot(*(pose.points - base.points - [200, 100]).T)
    assert d.mean() < 0.1 and d.max() < 0.5


def test_a_photo_larger_than_the_work_size_is_averaged_down_first():
    # a 1600 x 1200 photo: the walker scaled up 2x, on its own background colour (the mannequin is
    # found only while it fills enough of the frame, so the reduction is what can be checked exactly)
    image = walk(3)
    canvas = np.empty((600, 800, 3), np.uint8)
    canvas[:] = image[0, 0]
    canvas[60:540, 160:640] = image
    big = np.repeat(np.repeat(canvas, 2, axis=0), 2, axis=1)
    small, k = blazepose.reduced(big)
    assert k == 2 and np.array_equal(small, canvas)          # a box filter by a whole factor
    assert blazepose.reduced(np.zeros((3000, 4000, 3), np.uint8))[0].shape == (750, 1000, 3)  # a phone's 12 MP
    pose, direct = blazepose.detect(big), blazepose.find(canvas)
    assert pose is not None and direct is not None
    # the pose of the reduction, in the big photo's pixels (pixel centres: x_big = 2 x_small + 0.5)
    np.testing.assert_allclose(pose.points, direct.points * 2 + 0.5, atol=1e-9)
    np.testing.assert_allclose(pose.person.box, np.array(direct.person.box) * 2 + 0.5, atol=1e-9)
    np.testing.assert_allclose(pose.box, np.array(direct.box) * 2 + 0.5, atol=1e-9)
    assert pose.region.width == pytest.approx(direct.region.width * 2)
    # a box given in the big photo's pixels picks the person the same way
    inside = blazepose.detect(big, within=(250, 60, 1350, 1140))
    assert inside is not None and np.median(np.hypot(*(inside.points - pose.points).T)) < 20
    # photos up to WORK_SIDE are given to the networks as they are (MediaPipe's exact input)
    assert blazepose.reduced(canvas)[1] == 1 and blazepose.reduced(canvas)[0] is canvas
    tracker = tracking.Tracker()
    first, second = tracker.step(big), tracker.step(big)
    assert tracker.detections == 1
    np.testing.assert_allclose(first.points, pose.points, atol=1e-9)
    assert np.median(np.hypot(*(second.points - pose.points).T)) < 8


@pytest.fixture(scope="module")
def two_people():
    """The walker and its mirror image side by side (960 x 480)."""
    image = walk(0)
    return np.ascontiguousarray(np.concatenate([image, image[:, ::-1]], axis=1))


def test_the_box_picks_the_person(two_people):
    left = blazepose.detect(two_people, within=(0, 0, 480, 480))
    right = blazepose.detect(two_people, within=(480, 0, 960, 480))
    assert left is not None and right is not None
    assert left.points[:, 0].max() < 480 < right.points[:, 0].min()
    # the mirror image: the right person's box is the left one's reflected about x = 480
    x0, y0, x1, y1 = left.person.box
    np.testing.assert_allclose(right.person.box, [960 - x1, y0, 960 - x0, y1], atol=4.0)


def test_the_tracker_keeps_the_person_in_its_box(two_people):
    tracker = tracking.Tracker(within=(480, 0, 960, 480))
    poses = [tracker.step(two_people) for _ in range(3)]
    assert all(p is not None and p.points[:, 0].min() > 480 for p in poses)
    assert tracker.detections == 1


# ====================================================================== against real MediaPipe: video
@pytest.fixture(scope="module")
def tracked():
    tracker = tracking.Tracker()
    counts, poses = [], []
    for entry in REFERENCE["video"]:
        poses.append(tracker.step(decoded(entry)))
        counts.append(tracker.detections)
    return poses, counts


def test_tracking_matches_mediapipe_video_mode(tracked):
    poses, counts = tracked
    assert counts == [1] * len(REFERENCE["video"])                  # one detection for all 12 frames
    for k, (pose, entry) in enumerate(zip(poses, REFERENCE["video"])):
        assert pose is not None, k
        d = distances(pose.points, entry["landmarks"])
        assert d.mean() < 0.5 and d.max() < 5.0, (k, d.mean(), d.max())
        ref = np.array(entry["landmarks"])
        assert np.abs(pose.visibility - ref[:, 3]).max() < 0.02, k


def test_tracked_regions_are_mediapipes(tracked):
    """Frame k's crop is the region MediaPipe computed after frame k - 1 from its one-euro
    filtered auxiliary points (and frame 0's is the detection's)."""
    poses, _ = tracked
    video = REFERENCE["video"]
    assert poses[0].person is not None and rect_error(poses[0].region, video[0]["region"]) < 0.5
    for k in range(1, len(video)):
        assert poses[k].person is None                            # tracked, not detected
        assert video[k]["detection"] is None
        assert rect_error(poses[k].region, video[k - 1]["next_region"]) < 0.5, k
        assert angle_error(poses[k].region.rotation, video[k - 1]["next_region"]["rotation"]) < 1e-3, k


def test_track_is_the_tracker(tracked):
    poses, _ = tracked
    frames = [decoded(e) for e in REFERENCE["video"][:3]]
    for mine, theirs in zip(tracking.track(frames), poses):
        np.testing.assert_array_equal(mine.points, theirs.points)
    with pytest.raises(InputError, match="frame 1"):
        list(tracking.track([frames[0], np.zeros((8, 8, 3), np.uint8)]))


def test_the_tracker_detects_again_when_the_person_is_lost():
    frames = [walk(0), walk(1), np.zeros((480, 480, 3), np.uint8), walk(2), walk(3)]
    tracker = tracking.Tracker()
    poses, counts = [], []
    for image in frames:
        poses.append(tracker.step(image))
        counts.append(tracker.detections)
    assert [p is not None for p in poses] == [True, True, False, True, True]
    assert counts[:2] == [1, 1]                                      # frame 1 tracked
    assert counts[3] > counts[1] and counts[4] == counts[3]          # detected again after the black frame
    assert poses[3].person is not None and poses[4].person is None
    np.testing.assert_array_equal(poses[3].points, blazepose.detect(frames[3]).points)


# ====================================================================== one-euro filter, smoothing
class RefLowPass:
    def __init__(self):
        self.stored = None

    def apply(self, value, alpha):
        self.stored = value if self.stored is None else alpha * value + (1 - alpha) * self.stored
        return self.stored


class RefOneEuro:
    """MediaPipe's OneEuroFilter (one scalar), from its C++: the derivative filtered first, then the
    cutoff min_cutoff + beta |derivative|; alpha = 1 / (1 + tau / te), tau = 1 / (2 pi cutoff)."""

    def __init__(self, frequency, min_cutoff, beta, derivative_cutoff):
        self.te = 1.0 / frequency
        self.min_cutoff, self.beta, self.derivative_cutoff = min_cutoff, beta, derivative_cutoff
        self.x, self.dx, self.last = RefLowPass(), RefLowPass(), None

    def alpha(self, cutoff):
        return 1.0 / (1.0 + (1.0 / (2 * math.pi * cutoff)) / self.te)

    def __call__(self, value, value_scale):
        dvalue = 0.0 if self.last is None else (value - self.last) * value_scale / self.te
        self.last = value
        edvalue = self.dx.apply(dvalue, self.alpha(self.derivative_cutoff))
        return self.x.apply(value, self.alpha(self.min_cutoff + self.beta * abs(edvalue)))


@SOME
@given(seed=seeds, frames=st.integers(1, 15), fps=st.floats(5, 120), min_cutoff=st.floats(0.005, 2),
       beta=st.floats(0, 100), scale=st.floats(0.001, 1.0))
def test_one_euro_is_mediapipes_filter(seed, frames, fps, min_cutoff, beta, scale):
    values = np.cumsum(np.random.default_rng(seed).normal(0, 20, (frames, 3)), axis=0)
    flt = tracking.OneEuro(min_cutoff, beta)
    refs = [RefOneEuro(fps, min_cutoff, beta, 1.0) for _ in range(3)]
    for f in range(frames):
        got = flt(values[f], scale, fps)
        want = [r(v, scale) for r, v in zip(refs, values[f])]
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)


def test_one_euro_behaviour():
    flt = tracking.OneEuro(0.05, 0.0)
    np.testing.assert_array_equal(flt(np.array([5.0]), 1.0, 30.0), [5.0])   # the first value passes
    np.testing.assert_allclose(flt(np.array([5.0]), 1.0, 30.0), [5.0])      # a still value stays
    out = [float(flt(np.array([15.0]), 1.0, 30.0)[0]) for _ in range(20)]    # a step is followed slowly
    assert all(5.0 < a < b < 15.0 for a, b in zip(out, out[1:]))


def _pose(points: np.ndarray, box=None) -> Pose:
    n = len(points)
    person = None if box is None else Person(box, 0.9, np.zeros((4, 2)))
    return Pose(points=points, depth=np.zeros(n), visibility=np.ones(n), presence=np.ones(n), score=0.9,
                region=Rect(0, 0, 1, 1), aux=np.zeros((2, 2)), person=person)


def test_one_euro_of_points_uses_the_person_size():
    rng = np.random.default_rng(4)
    points = 100 + np.cumsum(rng.normal(0, 3, (10, 5, 2)), axis=0)
    scale = np.full(10, 80.0)
    out = tracking.one_euro(points, scale, 24.0)
    refs = [[RefOneEuro(24.0, tracking.MIN_CUTOFF, tracking.BETA, 1.0) for _ in range(2)] for _ in range(5)]
    want = np.array([[[refs[j][c](points[f, j, c], 1 / 80.0) for c in range(2)] for j in range(5)]
                     for f in range(10)])
    np.testing.assert_allclose(out, want, rtol=1e-9)
    # the same motion at twice the resolution is filtered the same, in proportion
    np.testing.assert_allclose(tracking.one_euro(2 * points, 2 * scale, 24.0), 2 * out, rtol=1e-9)


def test_smooth_filters_each_run_and_keeps_the_gaps():
    rng = np.random.default_rng(7)
    tracks = 200 + np.cumsum(rng.normal(0, 5, (6, 33, 2)), axis=0)
    box = (100.0, 100.0, 300.0, 300.0)
    poses = [_pose(tracks[0], box), _pose(tracks[1], box), None, _pose(tracks[3], box), _pose(tracks[4], box),
             _pose(tracks[5], box)]
    out = tracking.smooth(poses, 30.0)
    assert out[2] is None and len(out) == 6
    np.testing.assert_array_equal(out[0].points, tracks[0])          # each run starts unfiltered
    np.testing.assert_array_equal(out[3].points, tracks[3])
    extent = tracks[3:6].max(axis=1) - tracks[3:6].min(axis=1)       # the person's size: the landmarks' extent
    want = tracking.one_euro(tracks[3:6], extent.mean(axis=1), 30.0)
    np.testing.assert_allclose(np.stack([p.points for p in out[3:]]), want)
    assert not np.allclose(out[4].points, tracks[4])                  # later frames are filtered
    np.testing.assert_array_equal(out[4].visibility, poses[4].visibility)
    np.testing.assert_array_equal(poses[4].points, tracks[4])         # the input poses are untouched


def test_pose_box_is_the_visible_landmarks_extent():
    points = np.array([[10.0, 20.0], [30.0, 5.0], [500.0, 500.0]])
    pose = Pose(points=points, depth=np.zeros(3), visibility=np.array([0.9, 0.6, 0.1]), presence=np.ones(3),
                score=0.9, region=Rect(0, 0, 1, 1), aux=np.zeros((2, 2)))
    assert pose.box == (10.0, 5.0, 30.0, 20.0)
    hidden = Pose(points=points, depth=np.zeros(3), visibility=np.zeros(3), presence=np.ones(3), score=0.9,
                  region=Rect(0, 0, 1, 1), aux=np.zeros((2, 2)))
    assert hidden.box == (10.0, 5.0, 500.0, 500.0)
    assert _pose(points, (1.0, 2.0, 3.0, 4.0)).box == (10.0, 5.0, 500.0, 500.0)   # not the detector's (face) box

"""A small TFLite-graph interpreter in plain numpy, for the two BlazePose networks.

The graphs come from ``data/blazepose.npz`` (made by ``tools/convert_blazepose.py`` from the
MediaPipe wheel): a list of operators, each with its input and output tensor ids and options, and
the constant tensors (float16, widened to float32 here). Only the operators those graphs use are
implemented, with TFLite's semantics: NHWC, batch 1, ``SAME`` padding as TFLite computes it,
bilinear resizing with half-pixel centres, ReLU/ReLU6 fused activations.

Weights are rearranged once at load so that every convolution is one matrix product and every
depthwise convolution is a sum of shifted multiply-adds over whole feature maps.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import PhotoPoseError

Tensor = np.ndarray
Step = Callable[[dict[int, Tensor]], None]


class NetworkError(PhotoPoseError):
    """The network data file is missing, damaged or not the one this code reads."""


def _activate(x: Tensor, code: int) -> Tensor:
    if code == 0:
        return x
    if code == 1:
        return np.maximum(x, 0.0, out=x)
    if code == 3:
        return np.clip(x, 0.0, 6.0, out=x)
    raise NetworkError(f"fused activation {code} is not supported")


def _same_pads(size: int, kernel: int, stride: int) -> tuple[int, int]:
    out = -(-size // stride)
    total = max((out - 1) * stride + kernel - size, 0)
    return total // 2, total - total // 2


def _padded(x: Tensor, kernel: tuple[int, int], stride: tuple[int, int], padding: str) -> Tensor:
    """``x`` (H, W, C) padded with zeros as TFLite's ``SAME`` does; unchanged for ``VALID``."""
    if padding != "SAME":
        return x
    top, bottom = _same_pads(x.shape[0], kernel[0], stride[0])
    left, right = _same_pads(x.shape[1], kernel[1], stride[1])
    return _pad(x, top, bottom, left, right)


def _pad(x: Tensor, top: int, bottom: int, left: int, right: int) -> Tensor:
    """``x`` (H, W, C) with zero rows and columns around it (``np.pad`` is several times slower)."""
    if top == bottom == left == right == 0:
        return x
    rows, cols, channels = x.shape
    out = np.zeros((rows + top + bottom, cols + left + right, channels), dtype=x.dtype)
    out[top:top + rows, left:left + cols] = x
    return out


def _out_size(size: int, kernel: int, stride: int) -> int:
    return (size - kernel) // stride + 1


def conv2d(x: Tensor, weights: Tensor, bias: Tensor, stride: tuple[int, int], padding: str,
           activation: int) -> Tensor:
    """TFLite CONV_2D: ``x`` (H, W, I), ``weights`` (O, KH, KW, I), ``bias`` (O,)."""
    out_channels, kh, kw, channels = weights.shape
    x = _padded(x, (kh, kw), stride, padding)
    if kh == kw == 1:
        x = x[::stride[0], ::stride[1]]
        rows, cols = x.shape[:2]
        y = x.reshape(-1, channels) @ weights.reshape(out_channels, channels).T
    else:
        rows = _out_size(x.shape[0], kh, stride[0])
        cols = _out_size(x.shape[1], kw, stride[1])
        s0, s1, s2 = x.strides
        patches = np.lib.stride_tricks.as_strided(
            x, (rows, cols, kh, kw, channels), (s0 * stride[0], s1 * stride[1], s0, s1, s2), writeable=False)
        y = patches.reshape(rows * cols, kh * kw * channels) @ weights.reshape(out_channels, -1).T
    y += bias
    return _activate(y.reshape(rows, cols, out_channels), activation)


def depthwise(x: Tensor, weights: Tensor, bias: Tensor, stride: tuple[int, int], padding: str,
              activation: int) -> Tensor:
    """TFLite DEPTHWISE_CONV_2D with depth multiplier 1: ``weights`` (1, KH, KW, C).

    One ``einsum`` over a strided view of every kernel window: numpy's summation loop runs over the
    contiguous channel axis, several times faster than a sum of shifted whole-map products.
    """
    _, kh, kw, channels = weights.shape
    x = _padded(x, (kh, kw), stride, padding)
    rows = _out_size(x.shape[0], kh, stride[0])
    cols = _out_size(x.shape[1], kw, stride[1])
    s0, s1, s2 = x.strides
    windows = np.lib.stride_tricks.as_strided(
        x, (rows, cols, kh, kw, channels), (s0 * stride[0], s1 * stride[1], s0, s1, s2), writeable=False)
    out = np.einsum("hwijc,ijc->hwc", windows, weights[0])
    out += bias
    return _activate(out, activation)


def max_pool(x: Tensor, size: tuple[int, int], stride: tuple[int, int], padding: str) -> Tensor:
    if padding != "VALID":
        raise NetworkError("MAX_POOL_2D with SAME padding is not supported")
    rows = _out_size(x.shape[0], size[0], stride[0])
    cols = _out_size(x.shape[1], size[1], stride[1])
    out = None
    for i in range(size[0]):
        for j in range(size[1]):
            window = x[i:i + (rows - 1) * stride[0] + 1:stride[0], j:j + (cols - 1) * stride[1] + 1:stride[1]]
            out = window.copy() if out is None else np.maximum(out, window, out=out)
    return out


def _resize_axis(size_in: int, size_out: int) -> tuple[Tensor, Tensor, Tensor]:
    """TFLite's half-pixel bilinear sampling along one axis: lower, upper index and weight of upper."""
    scale = size_in / size_out
    value = (np.arange(size_out) + 0.5) * scale - 0.5
    lower = np.maximum(np.floor(value), 0).astype(np.intp)
    upper = np.minimum(np.ceil(value), size_in - 1).astype(np.intp)
    return lower, upper, (value - lower).astype(np.float32)


def resize_bilinear(x: Tensor, size: tuple[int, int]) -> Tensor:
    y0, y1, wy = _resize_axis(x.shape[0], size[0])
    x0, x1, wx = _resize_axis(x.shape[1], size[1])
    top = x[y0] * (1 - wy)[:, None, None] + x[y1] * wy[:, None, None]
    return top[:, x0] * (1 - wx)[None, :, None] + top[:, x1] * wx[None, :, None]


def depth_to_space(x: Tensor, block: int) -> Tensor:
    rows, cols, channels = x.shape
    depth = channels // (block * block)
    y = x.reshape(rows, cols, block, block, depth).transpose(0, 2, 1, 3, 4)
    return y.reshape(rows * block, cols * block, depth)


def _logistic(x: Tensor) -> Tensor:
    return 1.0 / (1.0 + np.exp(-np.clip(x, -80.0, 80.0)))


@dataclass(frozen=True)
class Graph:
    """One network: call it with an input (1, H, W, 3) float32 and get its named outputs."""

    name: str
    input_id: int
    input_shape: tuple[int, ...]
    outputs: dict[str, int]
    steps: tuple[Step, ...]
    sha256: str
    #: per step, the tensors no later step reads (dropped then: less memory held, less to allocate)
    release: tuple[tuple[int, ...], ...] = ()

    def __call__(self, image: Tensor) -> dict[str, Tensor]:
        if tuple(image.shape) != self.input_shape:
            raise NetworkError(f"{self.name}: input shape {tuple(image.shape)}, expected {self.input_shape}")
        values: dict[int, Tensor] = {self.input_id: np.ascontiguousarray(image[0], dtype=np.float32)}
        for step, dead in zip(self.steps, self.release or ((),) * len(self.steps)):
            step(values)
            for index in dead:
                values.pop(index, None)
        return {name: values[index] for name, index in self.outputs.items()}


def _step(op: dict, constants: dict[int, Tensor], name: str) -> Step:
    kind, inputs, (out,) = op["op"], op["in"], op["out"]
    opt = op["opt"]
    source = inputs[0]
    if kind in ("CONV_2D", "DEPTHWISE_CONV_2D"):
        weights, bias = constants[inputs[1]], constants[inputs[2]]
        function = conv2d if kind == "CONV_2D" else depthwise
        if kind == "DEPTHWISE_CONV_2D" and weights.shape[0] != 1:
            raise NetworkError(f"{name}: depthwise weights {weights.shape} (depth multiplier 1 only)")
        stride, padding, activation = tuple(opt["stride"]), opt["padding"], opt["activation"]
        return lambda v: v.__setitem__(out, function(v[source], weights, bias, stride, padding, activation))
    if kind == "ADD":
        other, activation = inputs[1], opt["activation"]
        return lambda v: v.__setitem__(out, _activate(v[source] + v[other], activation))
    if kind == "PAD":
        (_, _), (top, bottom), (left, right), channel_pads = opt["paddings"]
        if any(channel_pads):
            raise NetworkError(f"{name}: PAD of the channel axis is not supported")
        return lambda v: v.__setitem__(out, _pad(v[source], top, bottom, left, right))
    if kind == "MAX_POOL_2D":
        size, stride, padding = tuple(opt["size"]), tuple(opt["stride"]), opt["padding"]
        return lambda v: v.__setitem__(out, max_pool(v[source], size, stride, padding))
    if kind == "RESIZE_BILINEAR":
        if opt["align_corners"] or not opt["half_pixel_centers"]:
            raise NetworkError(f"{name}: only half-pixel bilinear resizing is supported")
        size = tuple(opt["size"])
        return lambda v: v.__setitem__(out, resize_bilinear(v[source], size))
    if kind == "DEPTH_TO_SPACE":
        block = opt["block"]
        return lambda v: v.__setitem__(out, depth_to_space(v[source], block))
    if kind == "CONCATENATION":
        axis = opt["axis"] - 1 if opt["axis"] > 0 else opt["axis"]  # the batch axis is dropped here
        return lambda v: v.__setitem__(out, np.concatenate([v[i] for i in inputs], axis=axis))
    if kind == "RESHAPE":
        shape = tuple(opt["shape"][1:])
        return lambda v: v.__setitem__(out, np.ascontiguousarray(v[source]).reshape(shape))
    if kind == "LOGISTIC":
        return lambda v: v.__setitem__(out, _logistic(v[source]))
    raise NetworkError(f"{name}: operator {kind} is not supported")


def _release(ops: list[dict], keep: set[int]) -> tuple[tuple[int, ...], ...]:
    """For each operator, the tensors it is the last to read (the graph's outputs are kept)."""
    last: dict[int, int] = {}
    for k, op in enumerate(ops):
        for index in op["in"]:
            last[index] = k
    dead: list[list[int]] = [[] for _ in ops]
    for index, k in last.items():
        if index not in keep:
            dead[k].append(index)
    return tuple(tuple(d) for d in dead)


def load_graph(archive: "np.lib.npyio.NpzFile", name: str) -> Graph:
    """Network ``name`` ("detector" or "landmarks") of an opened ``blazepose.npz``."""
    try:
        spec = json.loads(archive[f"{name}.graph"].tobytes().decode())
        prefix = f"{name}.t"
        constants = {int(key[len(prefix):]): archive[key].astype(np.float32)
                     for key in archive.files if key.startswith(prefix)}
        steps = tuple(_step(op, constants, name) for op in spec["ops"])
        outputs = {k: int(v) for k, v in spec["outputs"].items()}
        return Graph(name, int(spec["input"]), tuple(spec["input_shape"]), outputs, steps, spec["sha256"],
                     _release(spec["ops"], set(outputs.values())))
    except (KeyError, ValueError, TypeError) as error:
        raise NetworkError(f"the {name} network in the detector's data file is damaged ({error})") from None

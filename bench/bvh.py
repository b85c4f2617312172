"""A small BVH (Biovision Hierarchy) motion-capture reader with vectorized forward kinematics.

Format
------
``HIERARCHY`` then one or more ``ROOT name { ... }`` blocks.  Each joint block
holds ``OFFSET x y z``, ``CHANNELS n c1 ... cn`` and child ``JOINT`` or
``End Site { OFFSET x y z }`` blocks.  Then ``MOTION``, ``Frames: F``,
``Frame Time: t`` and ``F`` lines of numbers, one value per channel in the
order the channels were declared (depth-first through the hierarchy).

Kinematics (the usual BVH convention, the one Blender's importer uses)
----------------------------------------------------------------------
Rotation channels are degrees and compose in the order they are listed: for
``Zrotation Xrotation Yrotation`` the joint's local rotation is
``R = Rz @ Rx @ Ry`` (right-handed rotations about the parent-space axes
acting on column vectors).  Position channels add to the joint's ``OFFSET``.
For a joint ``j`` with parent ``p``::

    world_rot[j] = world_rot[p] @ R_j
    world_pos[j] = world_pos[p] + world_rot[p] @ (offset_j + translation_j)

with ``world_rot = I`` and ``world_pos = 0`` above a root.  End sites are
returned as joints named ``<parent>_End`` (``_End2``... if a joint has several).

Every malformed input raises :class:`~core.errors.InputError` naming the file
and line.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from core.errors import InputError

AXES = {"X": 0, "Y": 1, "Z": 2}
CHANNEL_NAMES = tuple(f"{a}{kind}" for kind in ("position", "rotation") for a in "XYZ")


@dataclass(frozen=True)
class Motion:
    """A parsed BVH clip.

    ``names`` and ``parents`` (``-1`` for roots) list joints parents-first;
    ``positions`` ``(F, J, 3)`` are world joint positions in the file's units;
    ``channels[j]`` is joint ``j``'s channel names and ``values`` ``(F, C)``
    the raw motion numbers.
    """

    names: tuple[str, ...]
    parents: tuple[int, ...]
    offsets: np.ndarray
    channels: tuple[tuple[str, ...], ...]
    values: np.ndarray
    frame_time: float
    positions: np.ndarray

    @property
    def frames(self) -> int:
        return int(self.positions.shape[0])

    def index(self, name: str) -> int:
        """Index of joint ``name`` (an :class:`InputError` listing the joints if absent)."""
        try:
            return self.names.index(name)
        except ValueError:
            raise InputError(f"BVH has no joint '{name}' (joints: {', '.join(self.names)})") from None


class _Tokens:
    """Whitespace-separated words with their 1-based line numbers."""

    def __init__(self, lines: list[str], source: str, stop: int, end_line: int):
        self.words = [(w, n) for n, line in enumerate(lines[:stop], start=1) for w in line.split()]
        self.pos = 0
        self.source = source
        self.last_line = max(1, end_line)

    def error(self, message: str, line: int | None = None) -> InputError:
        return InputError(f"{self.source}, line {line or self.last_line}: {message}")

    def next(self, what: str) -> tuple[str, int]:
        if self.pos >= len(self.words):
            raise self.error(f"unexpected end of HIERARCHY, expected {what}")
        word = self.words[self.pos]
        self.pos += 1
        return word

    def expect(self, literal: str) -> int:
        word, line = self.next(f"'{literal}'")
        if word != literal:
            raise self.error(f"expected '{literal}', got '{word}'", line)
        return line

    def number(self, what: str) -> float:
        word, line = self.next(what)
        try:
            value = float(word)
        except ValueError:
            raise self.error(f"{what} must be a number, got '{word}'", line) from None
        if not np.isfinite(value):
            raise self.error(f"{what} must be finite, got '{word}'", line)
        return value

    def peek(self) -> str | None:
        return self.words[self.pos][0] if self.pos < len(self.words) else None


def _parse_joint(tok: _Tokens, name: str, name_line: int, parent: int, names: list[str],
                 parents: list[int], offsets: list[list[float]], channels: list[tuple[str, ...]]) -> None:
    """Parse one ``{ ... }`` joint body (the keyword and name are already read)."""
    if name in names:
        raise tok.error(f"duplicate joint name '{name}'", name_line)
    index = len(names)
    names.append(name)
    parents.append(parent)
    offsets.append([0.0, 0.0, 0.0])
    channels.append(())
    tok.expect("{")
    tok.expect("OFFSET")
    offsets[index] = [tok.number(f"OFFSET {a} of '{name}'") for a in "xyz"]
    if tok.peek() == "CHANNELS":
        _, line = tok.next("CHANNELS")
        count = tok.number(f"channel count of '{name}'")
        if count != int(count) or not 0 <= count <= 6:
            raise tok.error(f"joint '{name}' channel count must be 0 to 6, got {count:g}", line)
        found = []
        for _ in range(int(count)):
            word, wline = tok.next(f"a channel name of '{name}'")
            if word not in CHANNEL_NAMES:
                raise tok.error(f"joint '{name}' has unknown channel '{word}' "
                                f"(expected one of {', '.join(CHANNEL_NAMES)}; "
                                f"CHANNELS {int(count)} announced more names than given?)", wline)
            if word in found:
                raise tok.error(f"joint '{name}' lists channel '{word}' twice", wline)
            found.append(word)
        channels[index] = tuple(found)
    ends = 0
    while True:
        word, line = tok.next(f"'JOINT', 'End Site' or '}}' in '{name}'")
        if word == "}":
            return
        if word == "JOINT":
            child, cline = tok.next("a joint name")
            _parse_joint(tok, child, cline, index, names, parents, offsets, channels)
        elif word == "End":
            site, sline = tok.next("'Site'")
            if site != "Site":
                raise tok.error(f"expected 'End Site', got 'End {site}'", sline)
            ends += 1
            end_name = f"{name}_End" + ("" if ends == 1 else str(ends))
            names.append(end_name)
            parents.append(index)
            channels.append(())
            tok.expect("{")
            tok.expect("OFFSET")
            offsets.append([tok.number(f"End Site OFFSET {a} of '{name}'") for a in "xyz"])
            tok.expect("}")
        else:
            raise tok.error(f"expected 'JOINT', 'End Site' or '}}' in joint '{name}', got '{word}'", line)


def _rotation(axis: int, degrees: np.ndarray) -> np.ndarray:
    """Right-handed rotations ``(F, 3, 3)`` about one coordinate axis."""
    r = np.radians(degrees)
    c, s = np.cos(r), np.sin(r)
    out = np.zeros(degrees.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    out[:, axis, axis] = 1.0
    out[:, i, i] = c
    out[:, j, j] = c
    out[:, i, j] = -s
    out[:, j, i] = s
    return out


def forward_kinematics(parents: tuple[int, ...] | list[int], offsets: np.ndarray,
                       channels: tuple[tuple[str, ...], ...] | list[tuple[str, ...]],
                       values: np.ndarray) -> np.ndarray:
    """World joint positions ``(F, J, 3)`` from raw motion ``values`` ``(F, C)``.

    Joints must be listed parents-first; vectorized over frames.
    """
    frames = values.shape[0]
    count = len(parents)
    rot = np.empty((count, frames, 3, 3))
    pos = np.empty((count, frames, 3))
    column = 0
    for j in range(count):
        local = np.broadcast_to(np.eye(3), (frames, 3, 3))
        shift = np.broadcast_to(offsets[j], (frames, 3)).copy()
        for name in channels[j]:
            v = values[:, column]
            column += 1
            if name.endswith("position"):
                shift[:, AXES[name[0]]] += v
            else:
                local = local @ _rotation(AXES[name[0]], v)
        p = parents[j]
        if p < 0:
            rot[j], pos[j] = local, shift
        else:
            rot[j] = rot[p] @ local
            pos[j] = pos[p] + np.einsum("fij,fj->fi", rot[p], shift)
    return np.ascontiguousarray(pos.transpose(1, 0, 2))


def parse_bvh(text: str, source: str = "<bvh>") -> Motion:
    """Parse BVH ``text`` (``source`` names it in error messages) and run forward kinematics."""
    lines = text.splitlines()
    motion_line = next((n for n, line in enumerate(lines) if line.strip() == "MOTION"), None)
    if motion_line is None:
        tok = _Tokens(lines, source, len(lines), len(lines))
    else:  # running out of HIERARCHY words is reported at the MOTION line
        tok = _Tokens(lines, source, motion_line, motion_line + 1)
    if tok.peek() != "HIERARCHY":
        word = tok.peek()
        raise tok.error("a BVH file must start with 'HIERARCHY'"
                        + (f", got '{word}'" if word else ""), tok.words[0][1] if tok.words else 1)
    tok.next("HIERARCHY")
    names: list[str] = []
    parents: list[int] = []
    offsets: list[list[float]] = []
    channels: list[tuple[str, ...]] = []
    while tok.peek() is not None:
        word, line = tok.next("'ROOT'")
        if word != "ROOT":
            raise tok.error(f"expected 'ROOT' or 'MOTION', got '{word}'", line)
        name, nline = tok.next("a root name")
        _parse_joint(tok, name, nline, -1, names, parents, offsets, channels)
    if not names:
        raise tok.error("HIERARCHY has no ROOT joint")
    if motion_line is None:
        raise InputError(f"{source}, line {len(lines)}: missing 'MOTION' section after the HIERARCHY")

    def header(n: int, key: str) -> tuple[str, int]:
        while n < len(lines) and not lines[n].strip():
            n += 1
        if n >= len(lines):
            raise InputError(f"{source}, line {n}: file ends before '{key}'")
        line = lines[n].strip()
        if not line.startswith(key):
            raise InputError(f"{source}, line {n + 1}: expected '{key} ...', got '{line[:40]}'")
        return line[len(key):].strip(), n + 1

    frames_text, n = header(motion_line + 1, "Frames:")
    try:
        frames = int(frames_text)
    except ValueError:
        raise InputError(f"{source}, line {n}: 'Frames:' must be a whole number, got '{frames_text}'") from None
    if frames < 0:
        raise InputError(f"{source}, line {n}: 'Frames:' must not be negative, got {frames}")
    time_text, n = header(n, "Frame Time:")
    try:
        frame_time = float(time_text)
    except ValueError:
        raise InputError(f"{source}, line {n}: 'Frame Time:' must be a number, got '{time_text}'") from None
    if not np.isfinite(frame_time) or frame_time <= 0:
        raise InputError(f"{source}, line {n}: 'Frame Time:' must be positive, got {time_text}")

    width = sum(len(c) for c in channels)
    rows = [(k + 1, lines[k]) for k in range(n, len(lines)) if lines[k].strip()]
    if len(rows) < frames:
        last = rows[-1][0] if rows else n
        raise InputError(f"{source}, line {last + 1}: motion is truncated: 'Frames: {frames}' "
                         f"announced but only {len(rows)} frame line(s) follow")
    if len(rows) > frames:
        raise InputError(f"{source}, line {rows[frames][0]}: {len(rows) - frames} line(s) after "
                         f"the {frames} frames announced by 'Frames:'")
    values = np.empty((frames, width))
    for f, (number, line) in enumerate(rows):
        words = line.split()
        if len(words) != width:
            raise InputError(f"{source}, line {number}: frame {f} has {len(words)} values, "
                             f"the HIERARCHY declares {width} channels")
        try:
            values[f] = [float(w) for w in words]
        except ValueError:
            bad = next(w for w in words if not _is_float(w))
            raise InputError(f"{source}, line {number}: frame {f} value '{bad}' is not a number") from None
        if not np.isfinite(values[f]).all():
            raise InputError(f"{source}, line {number}: frame {f} has a non-finite value")
    offset_array = np.array(offsets, dtype=float)
    positions = forward_kinematics(parents, offset_array, channels, values)
    return Motion(tuple(names), tuple(parents), offset_array, tuple(channels), values,
                  frame_time, positions)


def _is_float(word: str) -> bool:
    try:
        float(word)
    except ValueError:
        return False
    return True


def read_bvh(path: str | os.PathLike[str]) -> Motion:
    """Read and parse a BVH file (errors name the file and line)."""
    name = os.fspath(path)
    try:
        with open(name, encoding="utf-8", errors="replace") as handle:
            text = handle.read()
    except OSError as error:
        raise InputError(f"cannot read BVH file '{name}': {error.strerror or error}") from None
    return parse_bvh(text, name)


__all__ = ["Motion", "parse_bvh", "read_bvh", "forward_kinematics"]

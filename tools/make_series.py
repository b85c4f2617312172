"""Generate the bundled demo photo series ``samples/walk/``: a walking mannequin, rendered.

A capsule mannequin with the segment lengths of ``core/presets/taylor_human.json`` (Table 2 of
Taylor's paper, height 70 units, scaled so that 70 units = 1.75 m) walks in place for 48 frames
(2 gait cycles at 24 fps) with arm swing, knee bend, pelvis/thorax counter-rotation (torso twist),
pelvic list and sway, while the whole body turns 30 degrees toward the camera.  Every joint is
computed here analytically (forward kinematics in numpy); that is the ground truth, and the meshes
are rigid parts placed from the very same positions, so the pictures match the truth exactly.

Outputs (into ``--out``, default ``samples/walk``):

* ``walk_000000000000.png`` ... one Workbench render per frame (480 x 480);
* ``walk_000000000000_keypoints.json`` ... OpenPose BODY_25 keypoints per frame: the exact
  projection through the render camera plus seeded uniform noise in [-1, 1] px, confidence
  0.6-0.95; in exactly one frame one keypoint is 0, 0, 0 (undetected);
* ``truth.json``: camera, fps, frames, and per frame the world and camera-frame joints (taylor_human
  names, plus all 25 BODY_25 points), the near end of every taylor_human segment and the true s;
* ``README.md``.

Run from the repository root with Blender-as-a-module (never EEVEE; Workbench only):
``.venv-bpy-5.0.1/bin/python tools/make_series.py``.  ``--no-render`` writes the JSON files only
(plain numpy Python suffices for that), ``--blend FILE`` also saves the animated scene.
The output is deterministic: the same command gives the same bytes.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PRESET = ROOT / "core" / "model" / "presets" / "taylor_human.json"

NAME = "walk"
FPS = 24
FRAMES = 48
GAIT_PERIOD = 24            # frames per gait cycle (1 s: cadence 120 steps/min)
HEIGHT_M = 1.75             # the model's height (70 units) in metres
ANKLE_HEIGHT = 0.065        # ankle joint above the sole (the feet are extra, below the skeleton)
HEAD_RADIUS = 0.105
FACING_START, FACING_END = 70.0, 40.0   # degrees between the figure's forward and the camera

# Camera: a phone's main camera (26 mm equivalent) 3 m away, slightly elevated, looking at the
# figure's middle.  35 mm equivalence is over the diagonal (43.27 mm for a 36 x 24 mm frame), so a
# square frame is 43.27 / sqrt(2) = 30.59 mm wide: focal = 26 / 30.59 * 480 = 408 px.
RESOLUTION = (480, 480)
LENS_35MM = 26
LENS_MM, SENSOR_MM = float(LENS_35MM), math.hypot(36.0, 24.0) / math.sqrt(2.0)
DISTANCE_M = 3.0
ELEVATION_DEG = 8.0
TARGET = np.array([0.0, 0.0, 0.9])

SEED = 2000
UNDETECTED = {"frame": 20, "index": 6}    # LElbow, the far-side elbow, mid-clip

BODY25 = ["Nose", "Neck", "RShoulder", "RElbow", "RWrist", "LShoulder", "LElbow", "LWrist",
          "MidHip", "RHip", "RKnee", "RAnkle", "LHip", "LKnee", "LAnkle", "REye", "LEye",
          "REar", "LEar", "LBigToe", "LSmallToe", "LHeel", "RBigToe", "RSmallToe", "RHeel"]
#: taylor_human joint -> BODY_25 keypoint (hand = wrist, foot = ankle)
TAYLOR_TO_BODY25 = {
    "left_shoulder": "LShoulder", "left_elbow": "LElbow", "left_hand": "LWrist",
    "right_shoulder": "RShoulder", "right_elbow": "RElbow", "right_hand": "RWrist",
    "left_hip": "LHip", "left_knee": "LKnee", "left_foot": "LAnkle",
    "right_hip": "RHip", "right_knee": "RKnee", "right_foot": "RAnkle",
}

UP = np.array([0.0, 0.0, 1.0])


# ---------------------------------------------------------------- maths helpers
def rot(axis, deg: float) -> np.ndarray:
    """Rotation matrix about ``axis`` by ``deg`` degrees (right hand)."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    t = math.radians(deg)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(t) * k + (1 - math.cos(t)) * (k @ k)


def unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def periodic_curve(keys: list[tuple[float, float]]):
    """A smooth periodic function of the gait phase through ``(phase, value)`` keys (Hermite,
    tangents by central differences)."""
    ph = np.array([k[0] for k in keys])
    val = np.array([k[1] for k in keys])
    n = len(ph)

    def at(i):
        return ph[i % n] + (i // n), val[i % n]

    def f(p: float) -> float:
        p = p % 1.0
        i = int(np.searchsorted(ph, p, side="right")) - 1
        (p0, v0), (p1, v1) = at(i), at(i + 1)
        (pm, vm), (p2, v2) = at(i - 1), at(i + 2)
        m0 = (v1 - vm) / (p1 - pm) * (p1 - p0)
        m1 = (v2 - v0) / (p2 - p0) * (p1 - p0)
        t = (p - p0) / (p1 - p0)
        h00, h10 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t
        h01, h11 = -2 * t**3 + 3 * t**2, t**3 - t**2
        return float(h00 * v0 + h10 * m0 + h01 * v1 + h11 * m1)

    return f


# Gait curves, degrees, phase 0 = heel strike of that leg (after Perry's normal gait curves).
HIP_FLEX = periodic_curve([(0.0, 28), (0.15, 22), (0.3, 8), (0.5, -10), (0.62, 0),
                           (0.75, 22), (0.87, 31), (0.95, 30)])
KNEE_FLEX = periodic_curve([(0.0, 5), (0.15, 18), (0.3, 8), (0.42, 5), (0.55, 20), (0.62, 38),
                            (0.72, 60), (0.82, 45), (0.9, 18), (0.97, 5)])
FOOT_PITCH = periodic_curve([(0.0, 15), (0.06, 5), (0.12, 0), (0.4, 0), (0.5, -12), (0.6, -35),
                             (0.67, -30), (0.75, -10), (0.85, 5), (0.95, 15)])   # toes up +


# ---------------------------------------------------------------- the mannequin
def load_taylor() -> dict:
    return json.loads(PRESET.read_text())


def segment_lengths_m(model: dict) -> dict[str, float]:
    unit_m = HEIGHT_M / float(model["height"])
    return {s["name"]: float(s["length"]) * unit_m for s in model["segments"]}


def facing_deg(frame: int, frames: int) -> float:
    t = frame / max(frames - 1, 1)
    t = t * t * (3 - 2 * t)                       # smoothstep: ease in and out of the turn
    return FACING_START + (FACING_END - FACING_START) * t


def pose(frame: int, frames: int, L: dict[str, float]) -> dict:
    """World positions (metres, Blender world: Z up, camera on -Y) of every point and the frames
    (3x3 rotation, columns = local x, y, z) of every rigid part at ``frame``."""
    p = frame / GAIT_PERIOD                       # right leg phase
    alpha = facing_deg(frame, frames)
    Fh = rot(UP, alpha) @ np.array([0.0, -1.0, 0.0])   # forward; alpha = 0 faces the camera
    Lh = np.cross(UP, Fh)                               # the figure's left
    c = math.cos(2 * math.pi * p)
    s = math.sin(2 * math.pi * p)

    # pelvis: rotation (right hip forward at right heel strike), list (swing side drops), sway
    pelvis_yaw, pelvis_list = 5.0 * c, -3.0 * s
    Ry = rot(UP, pelvis_yaw)
    Fp0, Lp0 = Ry @ Fh, Ry @ Lh
    Rl = rot(Fp0, pelvis_list)
    Fp, Lp, Up = Fp0, Rl @ Lp0, Rl @ UP
    # thorax: counter-rotation (the torso twist) and a slight forward lean
    thorax_yaw, lean = -7.0 * c, 4.0
    Rt = rot(UP, thorax_yaw)
    Lt = Rt @ Lh
    Rlean = rot(Lt, lean)
    Ft, Ut = Rlean @ (Rt @ Fh), Rlean @ UP
    # head: mostly stabilised, facing the walking direction, level
    Rh = rot(UP, 0.3 * thorax_yaw)
    Fhd, Lhd = Rh @ Fh, Rh @ Lh

    P: dict[str, np.ndarray] = {}
    frames_: dict[str, np.ndarray] = {}
    H = -0.025 * s * Lh                            # hip centre (height fixed below)
    P["hip_center"] = H
    P["left_hip"] = H + 0.5 * L["pelvic_girdle"] * Lp
    P["right_hip"] = H - 0.5 * L["pelvic_girdle"] * Lp
    S = H + L["spine"] * Ut
    P["shoulder_center"] = S
    P["left_shoulder"] = S + 0.5 * L["shoulder_girdle"] * Lt
    P["right_shoulder"] = S - 0.5 * L["shoulder_girdle"] * Lt

    feet = {}
    for side, sign, phase in (("right", -1.0, p), ("left", 1.0, p + 0.5)):
        hip, knee = HIP_FLEX(phase), KNEE_FLEX(phase)
        add = math.radians(5.5)                    # legs slightly inward: feet under the body

        def leg_dir(flex_deg):
            f = math.radians(flex_deg)
            return unit(-math.cos(f) * math.cos(add) * Up + math.sin(f) * math.cos(add) * Fp
                        - sign * math.sin(add) * Lp)

        P[f"{side}_knee"] = P[f"{side}_hip"] + L[f"{side}_thigh"] * leg_dir(hip)
        P[f"{side}_foot"] = P[f"{side}_knee"] + L[f"{side}_foreleg"] * leg_dir(hip - knee)
        # foot: toe-out 7 degrees, pitch from the gait curve
        Ff0 = rot(UP, pelvis_yaw + sign * 7.0) @ Fh
        Lf0 = np.cross(UP, Ff0)
        Rp = rot(Lf0, -FOOT_PITCH(phase))
        ff, fu = Rp @ Ff0, Rp @ UP
        fl = np.cross(fu, ff)                      # the foot's left
        feet[side] = (ff, fl, fu, sign)
        frames_[f"{side}_foot_box"] = np.column_stack([ff, fl, fu])

        # arm: shoulder flexion opposite to the same-side leg, elbow bends more when forward
        arm_phase = phase + 0.5
        flex = 3.0 - 20.0 * math.cos(2 * math.pi * (arm_phase + 0.5))
        elbow = 20.0 + 15.0 * (1 - math.cos(2 * math.pi * (arm_phase + 0.5))) / 2

        def arm_dir(flex_deg, abd_deg):
            f, b = math.radians(flex_deg), math.radians(abd_deg)
            return unit(-math.cos(f) * math.cos(b) * Ut + math.sin(f) * math.cos(b) * Ft
                        + sign * math.sin(b) * Lt)

        P[f"{side}_elbow"] = P[f"{side}_shoulder"] + L[f"{side}_upper_arm"] * arm_dir(flex, 7.0)
        P[f"{side}_hand"] = P[f"{side}_elbow"] + L[f"{side}_forearm"] * arm_dir(flex + elbow, 4.0)

    # head (sphere on a short neck), face points on its surface
    C = S + (0.175 - HEAD_RADIUS) * Ut
    r = HEAD_RADIUS
    P["head"] = C
    extra = {
        "Nose": C + r * unit(Fhd - 0.1 * UP),
        "REye": C + r * unit(0.9 * Fhd - 0.33 * Lhd + 0.25 * UP),
        "LEye": C + r * unit(0.9 * Fhd + 0.33 * Lhd + 0.25 * UP),
        "REar": C + r * unit(-Lhd - 0.1 * Fhd),
        "LEar": C + r * unit(Lhd - 0.1 * Fhd),
    }
    frames_["head"] = np.column_stack([Fhd, Lhd, UP])
    for side, (ff, fl, fu, sign) in feet.items():
        A = P[f"{side}_foot"]
        out = sign * fl                            # lateral, away from the body
        X = "L" if side == "left" else "R"
        extra[f"{X}Heel"] = A - 0.06 * ff - 0.045 * fu
        extra[f"{X}BigToe"] = A + 0.19 * ff - 0.02 * out - 0.045 * fu
        extra[f"{X}SmallToe"] = A + 0.15 * ff + 0.04 * out - 0.05 * fu

    # put the lowest sole corner on the floor (z = 0): in-place walking with a natural bob
    lowest = min(float((P[f"{side}_foot"] + corner)[2])
                 for side, (ff, fl, fu, _) in feet.items()
                 for corner in _sole_corners(ff, fl, fu))
    shift = np.array([0.0, 0.0, -lowest])
    P = {k: v + shift for k, v in P.items()}
    extra = {k: v + shift for k, v in extra.items()}

    body25 = {}
    for i, name in enumerate(BODY25):
        if name in extra:
            body25[name] = extra[name]
    for taylor, b in TAYLOR_TO_BODY25.items():
        body25[b] = P[taylor]
    body25["Neck"] = P["shoulder_center"]
    body25["MidHip"] = P["hip_center"]
    frames_["torso_left"] = Lt
    frames_["pelvis_left"] = Lp
    frames_["thorax_up"] = Ut
    return {"joints": P, "body25": body25, "frames": frames_, "facing_deg": alpha}


FOOT_BOX = (-0.075, 0.21, 0.045, -ANKLE_HEIGHT, 0.02)   # back, front, half width, sole, top


def _sole_corners(ff, fl, fu):
    back, front, half, sole, _ = FOOT_BOX
    return [x * ff + y * fl + sole * fu for x in (back, front) for y in (-half, half)]


# ---------------------------------------------------------------- EXIF: the lens, as a phone writes it
def add_exif(path: Path, focal_35mm: int) -> None:
    """Put the one ``eXIf`` chunk after the PNG's IHDR: a little-endian TIFF block whose IFD0 points to an
    Exif IFD with FocalLengthIn35mmFilm (0xA405, SHORT) = ``focal_35mm`` (TIFF 6.0, EXIF 2.32)."""
    import struct
    import zlib

    ifd0 = struct.pack("<H", 1) + struct.pack("<HHII", 0x8769, 4, 1, 26) + struct.pack("<I", 0)
    exif_ifd = struct.pack("<H", 1) + struct.pack("<HHIHH", 0xA405, 3, 1, focal_35mm, 0) + struct.pack("<I", 0)
    block = b"II*\x00" + struct.pack("<I", 8) + ifd0 + exif_ifd
    data = path.read_bytes()
    assert data[12:16] == b"IHDR"
    chunks, at = [], 8
    while at < len(data):                                 # Blender writes its own eXIf (no lens): replaced
        size = struct.unpack(">I", data[at:at + 4])[0]
        if data[at + 4:at + 8] != b"eXIf":
            chunks.append(data[at:at + 12 + size])
        at += 12 + size
    chunk = struct.pack(">I", len(block)) + b"eXIf" + block + struct.pack(">I", zlib.crc32(b"eXIf" + block))
    path.write_bytes(data[:8] + chunks[0] + chunk + b"".join(chunks[1:]))


# ---------------------------------------------------------------- camera
def camera() -> dict:
    e = math.radians(ELEVATION_DEG)
    loc = TARGET + DISTANCE_M * np.array([0.0, -math.cos(e), math.sin(e)])
    forward = unit(TARGET - loc)
    right = unit(np.cross(forward, UP))
    up = np.cross(right, forward)
    world = np.eye(4)
    world[:3, :3] = np.column_stack([right, up, -forward])   # Blender camera: looks down -Z
    world[:3, 3] = loc
    world = np.round(world, 12) + 0.0              # stored as used (and no -0.0)
    W, H = RESOLUTION
    focal_px = LENS_MM * W / SENSOR_MM
    return {"type": "perspective", "lens_mm": LENS_MM, "sensor_width_mm": SENSOR_MM,
            "sensor_fit": "HORIZONTAL", "focal_px": focal_px,
            "principal_point": [W / 2, H / 2], "resolution": [W, H],
            "distance_m": DISTANCE_M, "elevation_deg": ELEVATION_DEG,
            "target": TARGET.tolist(), "location": world[:3, 3].tolist(), "world_matrix": world.tolist()}


def to_camera(cam: dict, points: np.ndarray) -> np.ndarray:
    """World points (..., 3) -> camera frame (x right, y up, z toward the viewer)."""
    M = np.asarray(cam["world_matrix"])
    return (np.asarray(points) - M[:3, 3]) @ M[:3, :3]


def project(cam: dict, points: np.ndarray) -> np.ndarray:
    """World points (..., 3) -> pixels (..., 2), top-left origin, v down."""
    pc = to_camera(cam, points)
    depth = -pc[..., 2]
    f = cam["focal_px"]
    cx, cy = cam["principal_point"]
    return np.stack([cx + f * pc[..., 0] / depth, cy - f * pc[..., 1] / depth], axis=-1)


# ---------------------------------------------------------------- series data
def build_series(frames: int, seed: int):
    model = load_taylor()
    L = segment_lengths_m(model)
    cam = camera()
    poses = [pose(f, frames, L) for f in range(frames)]
    rng = np.random.default_rng(seed)
    noise = rng.uniform(-1.0, 1.0, size=(frames, len(BODY25), 2))
    conf = rng.uniform(0.6, 0.95, size=(frames, len(BODY25)))
    return model, L, cam, poses, noise, conf


def keypoint_file(frame: int) -> str:
    return f"{NAME}_{frame:012d}_keypoints.json"


def image_file(frame: int) -> str:
    return f"{NAME}_{frame:012d}.png"


def _r(v, nd=6):
    return [round(float(x), nd) for x in v]


def write_json(out: Path, frames: int, seed: int, model, L, cam, poses, noise, conf) -> None:
    W, H = cam["resolution"]
    observed = list(model["joints"])
    per_frame = []
    worst_margin = float("inf")
    for f, ps in enumerate(poses):
        b25 = np.array([ps["body25"][n] for n in BODY25])
        px = project(cam, b25)
        worst_margin = min(worst_margin, float(px.min()), float(W - px[:, 0].max()),
                           float(H - px[:, 1].max()))
        flat = []
        for i in range(len(BODY25)):
            u, v = px[i] + noise[f, i]
            c = conf[f, i]
            if f == UNDETECTED["frame"] and i == UNDETECTED["index"]:
                u = v = c = 0.0
            flat += [round(float(u), 3), round(float(v), 3), round(float(c), 6)]
        doc = {"version": 1.3, "people": [{
            "person_id": [-1], "pose_keypoints_2d": flat,
            "face_keypoints_2d": [], "hand_left_keypoints_2d": [], "hand_right_keypoints_2d": [],
            "pose_keypoints_3d": [], "face_keypoints_3d": [], "hand_left_keypoints_3d": [],
            "hand_right_keypoints_3d": []}]}
        (out / keypoint_file(f)).write_text(json.dumps(doc, separators=(",", ":")) + "\n")

        J = ps["joints"]
        names = observed + list(model["midpoints"])
        depth = {n: -float(to_camera(cam, J[n])[2]) for n in names}
        near = {s["name"]: (s["joints"][1] if depth[s["joints"][1]] < depth[s["joints"][0]]
                            else s["joints"][0]) for s in model["segments"]}
        unit_m = HEIGHT_M / float(model["height"])
        per_frame.append({
            "frame": f,
            "image": image_file(f),
            "keypoints": keypoint_file(f),
            "facing_deg": round(ps["facing_deg"], 4),
            "s": round(cam["focal_px"] * unit_m / depth["hip_center"], 6),
            "joints": {n: _r(J[n]) for n in names},
            "joints_camera": {n: _r(to_camera(cam, J[n])) for n in names},
            "near": near,
            "body25": [_r(p) for p in b25],
        })
    if worst_margin < 5:
        raise SystemExit(f"a keypoint is within {worst_margin:.1f} px of the image border")
    und = UNDETECTED
    name = BODY25[und["index"]]
    taylor = {v: k for k, v in TAYLOR_TO_BODY25.items()}.get(name)
    truth = {
        "description": "Ground truth of the walk demo series (tools/make_series.py).",
        "generator": "tools/make_series.py",
        "model": "taylor_human",
        "units": "metres, Blender world frame: Z up, the camera on the -Y side looking toward +Y",
        "height_m": HEIGHT_M,
        "metres_per_model_unit": HEIGHT_M / float(model["height"]),
        "segment_lengths_m": {k: round(v, 6) for k, v in L.items()},
        "segments": {s["name"]: s["joints"] for s in model["segments"]},
        "fps": FPS,
        "frames": list(range(frames)),
        "image_size": cam["resolution"],
        "camera": cam,
        "projection": ("pixel = principal_point + focal_px * (x_c, -y_c) / depth, with the camera "
                       "frame x_c right, y_c up, z_c toward the viewer (depth = -z_c), i.e. "
                       "Blender's world_to_camera_view (x, y) -> (x * W, (1 - y) * H); pixels "
                       "are continuous with (0, 0) the top-left corner of the image"),
        "keypoints": {
            "format": "OpenPose BODY_25 JSON, one file per frame",
            "order": BODY25,
            "taylor_to_body25": TAYLOR_TO_BODY25,
            "midpoints": {"shoulder_center": "Neck", "hip_center": "MidHip"},
            "noise": "uniform in [-1, 1] px on u and v, independently; coordinates rounded to 0.001 px",
            "confidence": [0.6, 0.95],
            "seed": seed,
            "undetected": [{"frame": und["frame"], "body25_index": und["index"],
                            "body25_name": name, "joint": taylor}],
        },
        "near_rule": "the end with the smaller depth along the camera's optical axis",
        "s_rule": "focal_px * metres_per_model_unit / depth(hip_center): pixels per model unit",
        "per_frame": per_frame,
    }
    text = json.dumps(truth, indent=1)
    # one line per innermost list of numbers or names (a point, a segment's two joints)
    text = re.sub(r"\[\s+([^\[\]{}]*?)\s+\]", lambda m: "[" + " ".join(m.group(1).split()) + "]", text)
    (out / "truth.json").write_text(text + "\n")


def write_readme(out: Path, frames: int, seed: int, cam: dict, poses: list) -> None:
    und = BODY25[UNDETECTED["index"]]
    depths = np.array([-to_camera(cam, np.array(list(ps["body25"].values())))[:, 2] for ps in poses])
    spread = float(depths.max() - depths.min())
    hip = -float(to_camera(cam, poses[0]["joints"]["hip_center"])[2])
    s_true = cam["focal_px"] * HEIGHT_M / 70.0 / hip
    W, H = cam["resolution"]
    text = f"""# `walk`: the demo photo series

{frames} frames ({frames / FPS:g} s at {FPS} fps) of a capsule mannequin walking in place, rendered
with Blender's Workbench engine, with OpenPose BODY_25 keypoints for every frame and the exact 3D
ground truth: a demo input for photo series and batch reconstruction.

Made by (from the repository root, Blender 5.0.1 as a Python module; deterministic):

```bash
.venv-bpy-5.0.1/bin/python tools/make_series.py --out samples/walk --seed {seed}
```

## Files

| file | what it holds |
|---|---|
| `walk_000000000000.png` ... | the renders, {W} x {H}, one per frame |
| `walk_000000000000_keypoints.json` ... | OpenPose BODY_25 JSON (`version` 1.3, one person, `pose_keypoints_2d` = 25 x `[u, v, c]`) |
| `truth.json` | camera, fps, frame numbers, and per frame the 3D joints (taylor_human names, world and camera frame), all 25 BODY_25 points in 3D, the near end of every taylor_human segment, the true `s` |

Frame `n` is `walk_<n as 12 digits>.png` / `..._keypoints.json`, n = 0 ... {frames - 1}.

## The mannequin

- Segment lengths from `core/presets/taylor_human.json` (Taylor's Table 2), 70 units = {HEIGHT_M} m
  (ankles to crown); the foot boxes add {ANKLE_HEIGHT * 100:g} cm below the ankles.
- Capsules along every taylor_human segment (the spine, both girdles and the limbs), a sphere head
  with a nose, boxes for feet. Left limbs are blue, right limbs orange.
- Two gait cycles ({GAIT_PERIOD} frames each): hip and knee flexion and foot pitch follow normal gait
  curves; arms swing opposite to the legs with the elbows bending; the pelvis rotates +-5 deg and the
  thorax -+7 deg (up to 12 deg of torso twist), with pelvic list, lateral sway and the vertical bob
  of a foot on the floor. Walking in place, the whole body turns toward the camera: the angle
  between its forward direction and the camera goes from {FACING_START:g} to {FACING_END:g} deg. It
  walks toward the image's right, its left side away from the camera.
- Every joint is computed analytically (forward kinematics in numpy); the meshes are rigid parts
  placed from those same positions, so the renders match the truth exactly.

## The camera

A perspective camera with a long lens far away: {LENS_MM:g} mm on a {SENSOR_MM:g} mm sensor
(horizontal fit), so the focal length is {cam["focal_px"]:g} px, with the principal point at the
image centre. It is {DISTANCE_M:g} m from a point {TARGET[2]:g} m above the floor under the figure,
elevated by {ELEVATION_DEG:g} deg. Its world matrix is in `truth.json` (Blender's convention: the
camera looks down its local -Z, world Z is up). Pixels have the origin at the top-left corner of the
image, v down: `(x * W, (1 - y) * H)` of Blender's `world_to_camera_view`.

## The keypoints

The exact projection of the 3D points plus seeded uniform noise in [-1, 1] px, confidence uniform in
[0.6, 0.95]. Joints hidden behind the body are reported like the others. One keypoint is undetected
(`0, 0, 0`): {und} (BODY_25 index {UNDETECTED["index"]}) in frame {UNDETECTED["frame"]}.
For taylor_human: hand = wrist, foot = ankle; `shoulder_center` / `hip_center` are the midpoints of
the shoulders / hips, which are exactly BODY_25's Neck / MidHip here.

Scaled orthography is an approximation here: the joints span {spread:.2f} m in depth at
{DISTANCE_M:g} m, so the image scale varies by {100 * spread / DISTANCE_M:.0f}% across them. The
exact perspective solver takes `--focal {cam["focal_px"]:g}`. The true `s` (pixels per model unit at the hip centre) is
{s_true:.4f} in every frame: the figure walks in place.

## Rendering

Workbench, studio light, object colours, 8x anti-aliasing, no dither, an outline; the PNGs
carry no date or render time, so the same command gives the same bytes. About 0.3 s per frame on the
project's 2-core development machine (15-20 s for the 48 renders).
"""
    (out / "README.md").write_text(text)


# ---------------------------------------------------------------- Blender
def _revolve(rings: list[tuple[float, float]], rx: float = 1.0, n: int = 16):
    """Vertices and faces of a closed surface of revolution about local Z: ``rings`` are
    (z, radius) from the bottom pole to the top pole (radius 0 at both); x is scaled by ``rx``."""
    verts, faces = [], []
    verts.append((0.0, 0.0, rings[0][0]))
    ring_start = []
    for z, rad in rings[1:-1]:
        ring_start.append(len(verts))
        for k in range(n):
            a = 2 * math.pi * k / n
            verts.append((rx * rad * math.cos(a), rad * math.sin(a), z))
    top = len(verts)
    verts.append((0.0, 0.0, rings[-1][0]))
    first, last = ring_start[0], ring_start[-1]
    for k in range(n):
        faces.append((0, first + (k + 1) % n, first + k))
        faces.append((top, last + k, last + (k + 1) % n))
    for r0, r1 in zip(ring_start, ring_start[1:]):
        for k in range(n):
            faces.append((r0 + k, r0 + (k + 1) % n, r1 + (k + 1) % n, r1 + k))
    return verts, faces


def capsule(length: float, radius: float, rx: float = 1.0, lat: int = 4, n: int = 16):
    rings = [(-radius, 0.0)]
    for i in range(1, lat + 1):                     # bottom hemisphere up to the equator
        a = -math.pi / 2 + math.pi / 2 * i / lat
        rings.append((radius * math.sin(a), radius * math.cos(a)))
    start = 0 if length > 0 else 1
    for i in range(start, lat):                     # top hemisphere
        a = math.pi / 2 * i / lat
        rings.append((length + radius * math.sin(a), radius * math.cos(a)))
    rings.append((length + radius, 0.0))
    return _revolve(rings, rx, n)


def box(x0, x1, y0, y1, z0, z1):
    verts = [(x, y, z) for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)]
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    return verts, faces


GREY, SKIN = (0.50, 0.50, 0.53, 1.0), (0.80, 0.66, 0.55, 1.0)
BLUE, ORANGE = (0.16, 0.36, 0.72, 1.0), (0.90, 0.45, 0.15, 1.0)
BACKGROUND = (0.78, 0.78, 0.76)
LIGHT, AA, OUTLINE = "STUDIO", "8", True     # Workbench lighting, anti-aliasing, object outline


def parts(L: dict[str, float]) -> list[dict]:
    """The rigid parts: name, mesh (in the part's frame), colour, and how to place it."""
    out = []
    radii = {"upper_arm": 0.045, "forearm": 0.038, "thigh": 0.068, "foreleg": 0.05}
    for side, colour in (("left", BLUE), ("right", ORANGE)):
        for limb, (a, b) in {"upper_arm": ("shoulder", "elbow"), "forearm": ("elbow", "hand"),
                             "thigh": ("hip", "knee"), "foreleg": ("knee", "foot")}.items():
            out.append({"name": f"{side}_{limb}", "mesh": capsule(L[f"{side}_{limb}"], radii[limb]),
                        "colour": colour, "segment": (f"{side}_{a}", f"{side}_{b}"), "ref": "torso_left"})
        back, front, half, sole, top = FOOT_BOX
        out.append({"name": f"{side}_foot_box", "mesh": box(back, front, -half, half, sole, top),
                    "colour": colour, "at": f"{side}_foot", "frame": f"{side}_foot_box"})
    out.append({"name": "spine", "mesh": capsule(L["spine"], 0.095, rx=1.45), "colour": GREY,
                "segment": ("hip_center", "shoulder_center"), "ref": "torso_left"})
    out.append({"name": "shoulder_girdle", "mesh": capsule(L["shoulder_girdle"], 0.05),
                "colour": GREY, "segment": ("right_shoulder", "left_shoulder"), "ref": "thorax_up"})
    out.append({"name": "pelvic_girdle", "mesh": capsule(L["pelvic_girdle"], 0.085),
                "colour": GREY, "segment": ("right_hip", "left_hip"), "ref": "thorax_up"})
    out.append({"name": "neck", "mesh": capsule(0.175 - HEAD_RADIUS, 0.045), "colour": SKIN,
                "segment": ("shoulder_center", "head"), "ref": "torso_left"})
    out.append({"name": "head", "mesh": capsule(0.0, HEAD_RADIUS), "colour": SKIN,
                "at": "head", "frame": "head"})
    nose_v, nose_f = capsule(0.0, 0.022, n=10, lat=3)
    nose_v = [(x + HEAD_RADIUS - 0.005, y, z - 0.01) for x, y, z in nose_v]
    out.append({"name": "nose", "mesh": (nose_v, nose_f), "colour": SKIN, "at": "head", "frame": "head"})
    return out


def part_matrix(part: dict, ps: dict) -> np.ndarray:
    J = ps["joints"]
    M = np.eye(4)
    if "segment" in part:
        a, b = (J[n] for n in part["segment"])
        z = unit(b - a)
        ref = ps["frames"][part["ref"]]
        x = unit(ref - np.dot(ref, z) * z)
        M[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        M[:3, 3] = a
    else:
        M[:3, :3] = ps["frames"][part["frame"]]
        M[:3, 3] = J[part["at"]]
    return M


def render(out: Path, frames: int, L, cam, poses, blend: str | None) -> list[float]:
    import bpy
    from bpy_extras.object_utils import world_to_camera_view
    from mathutils import Matrix, Vector

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "BLENDER_WORKBENCH"
    assert scene.render.engine == "BLENDER_WORKBENCH"
    scene.render.resolution_x, scene.render.resolution_y = cam["resolution"]
    scene.render.resolution_percentage = 100
    scene.render.fps = FPS
    scene.frame_start, scene.frame_end = 0, frames - 1
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGB"
    scene.render.image_settings.color_depth = "8"
    scene.render.image_settings.compression = 100
    scene.render.use_stamp = False
    for prop in scene.render.bl_rna.properties:          # no date / render time in the PNGs
        if prop.identifier.startswith("use_stamp") and not prop.is_readonly:
            setattr(scene.render, prop.identifier, False)
    scene.render.film_transparent = False
    scene.render.dither_intensity = 0.0          # no noise: flat areas compress well
    scene.view_settings.view_transform = "Standard"
    shading = scene.display.shading
    shading.light = LIGHT
    shading.color_type = "OBJECT"
    shading.show_specular_highlight = False
    shading.show_shadows = False
    shading.show_cavity = False
    shading.show_object_outline = OUTLINE
    shading.object_outline_color = (0.1, 0.1, 0.1)
    scene.display.render_aa = AA
    world = bpy.data.worlds.new("background")
    world.color = BACKGROUND
    scene.world = world

    cam_data = bpy.data.cameras.new("camera")
    cam_data.type = "PERSP"
    cam_data.lens = cam["lens_mm"]
    cam_data.sensor_fit = "HORIZONTAL"
    cam_data.sensor_width = cam["sensor_width_mm"]
    cam_data.clip_start, cam_data.clip_end = 1.0, 100.0
    cam_obj = bpy.data.objects.new("camera", cam_data)
    scene.collection.objects.link(cam_obj)
    cam_obj.matrix_world = Matrix(cam["world_matrix"])
    scene.camera = cam_obj

    objects = []
    for part in parts(L):
        mesh = bpy.data.meshes.new(part["name"])
        verts, faces = part["mesh"]
        mesh.from_pydata(verts, [], faces)
        mesh.update()
        obj = bpy.data.objects.new(part["name"], mesh)
        obj.color = part["colour"]
        obj.rotation_mode = "QUATERNION"
        scene.collection.objects.link(obj)
        objects.append((part, obj))
    for f, ps in enumerate(poses):
        for part, obj in objects:
            M = Matrix(part_matrix(part, ps).tolist())
            obj.location = M.to_translation()
            obj.rotation_quaternion = M.to_quaternion()
            obj.keyframe_insert("location", frame=f)
            obj.keyframe_insert("rotation_quaternion", frame=f)

    times = []
    worst = 0.0
    W, H = cam["resolution"]
    for f, ps in enumerate(poses):
        scene.frame_set(f)
        for part, obj in objects:                    # the animated scene is where FK put it
            err = np.abs(np.array(obj.matrix_world) - part_matrix(part, ps)).max()
            assert err < 1e-5, (part["name"], f, err)
        b25 = np.array([ps["body25"][n] for n in BODY25])
        mine = project(cam, b25)
        for p, q in zip(b25, mine):                   # our projection is Blender's camera
            v = world_to_camera_view(scene, cam_obj, Vector(p.tolist()))
            worst = max(worst, abs(v.x * W - q[0]), abs((1 - v.y) * H - q[1]))
        scene.render.filepath = str(out / image_file(f))
        t0 = time.perf_counter()
        bpy.ops.render.render(write_still=True)
        times.append(time.perf_counter() - t0)
        add_exif(out / image_file(f), LENS_35MM)
    assert worst < 5e-3, f"projection differs from world_to_camera_view by {worst} px"
    print(f"projection vs world_to_camera_view: max {worst:.2e} px")
    if blend:
        bpy.ops.wm.save_as_mainfile(filepath=str(Path(blend).resolve()))
    return times


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(ROOT / "samples" / NAME))
    ap.add_argument("--frames", type=int, default=FRAMES)
    ap.add_argument("--seed", type=int, default=SEED)
    ap.add_argument("--no-render", action="store_true", help="write the JSON files only")
    ap.add_argument("--blend", help="also save the animated scene to this .blend file")
    args = ap.parse_args(argv)
    if args.frames <= UNDETECTED["frame"]:
        ap.error(f"--frames must exceed {UNDETECTED['frame']} (the frame with an undetected joint)")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for old in list(out.glob(f"{NAME}_*_keypoints.json")) + list(out.glob(f"{NAME}_*.png")):
        old.unlink()
    model, L, cam, poses, noise, conf = build_series(args.frames, args.seed)
    write_json(out, args.frames, args.seed, model, L, cam, poses, noise, conf)
    write_readme(out, args.frames, args.seed, cam, poses)
    if not args.no_render:
        t0 = time.perf_counter()
        times = render(out, args.frames, L, cam, poses, args.blend)
        total = time.perf_counter() - t0
        rest = times[1:] or times
        print(f"rendered {len(times)} frames in {total:.1f} s: first {times[0]:.2f} s, "
              f"then median {float(np.median(rest)):.3f} s, max {max(rest):.3f} s per frame")
    size = sum(p.stat().st_size for p in out.iterdir() if p.is_file())
    print(f"wrote {out} ({size / 1e6:.2f} MB)")


if __name__ == "__main__":
    sys.exit(main())

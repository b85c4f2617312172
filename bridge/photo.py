# SPDX-License-Identifier: GPL-3.0-or-later
"""The reference photo as an image empty, its matching camera (orthographic, or perspective with
the photo's lens), and markers.

Photo-local coordinates: the empty has ``empty_display_size = 1`` and the default
offset (-0.5, -0.5), so the image's longer side spans one local unit, centred on
the origin.  A pixel ``(u, v)`` (top-left origin, v down) of a ``w x h`` photo is
at local ``((u - w/2) / M, (h/2 - v) / M, 0)`` with ``M = max(w, h)``.  The empty
stands upright facing -Y (rotated 90 degrees about X), so local +Z points at the
camera: the core's camera frame (x right, y up, z toward the viewer) maps onto
photo-local axes directly.  The empty's uniform scale is the photo's size in
metres, which the scale ``s`` and the rig's real height set.
"""

from __future__ import annotations

import math
from typing import Any

import bpy
import numpy as np
from mathutils import Matrix, Vector

from ..core.camera import lens

MARKER_KEY = "photo_pose_joint"
#: A marker's custom property: the detector's confidence in it (Detect Joints; removed when placed otherwise).
CONFIDENCE_KEY = "photo_pose_confidence"
PHOTO_KEY = "photo_pose_photo"
#: The camera sits this many photo sizes in front of the photo.
CAMERA_DISTANCE = 10.0


def image_size(photo: bpy.types.Object) -> tuple[int, int]:
    width, height = photo.data.size
    return int(width), int(height)


def pixel_to_local(photo: bpy.types.Object, u: float, v: float) -> Vector:
    width, height = image_size(photo)
    longer = float(max(width, height))
    return Vector(((u - width / 2) / longer, (height / 2 - v) / longer, 0.0))


def local_to_pixel(photo: bpy.types.Object, local: Vector) -> tuple[float, float]:
    width, height = image_size(photo)
    longer = float(max(width, height))
    return local.x * longer + width / 2, height / 2 - local.y * longer


#: How far (metres) beside the scene's content a new photo stands: room for the photo (a few
#: metres once scaled to the figure's height) and for its camera's view of it.
CLEARANCE_M = 6.0
#: Object types whose surfaces could stand between a photo's camera and the photo.
SOLID_TYPES = frozenset({"MESH", "CURVE", "SURFACE", "META", "FONT", "VOLUME", "GPENCIL", "GREASEPENCIL",
                         "POINTCLOUD", "CURVES", "ARMATURE"})


def clear_spot(scene: bpy.types.Scene) -> Vector:
    """Where a new photo stands so that nothing of the scene is between it and its camera (which
    looks along +Y at it): the origin in an empty scene, else beside everything solid, along +X
    (the default cube, the user's set, an earlier figure's photo and rig)."""
    right = None
    for obj in scene.objects:
        if not obj.visible_get():
            continue
        if obj.type in SOLID_TYPES:
            corners = [obj.matrix_world @ Vector(c) for c in obj.bound_box]
        elif obj.get(PHOTO_KEY):
            half = 0.5 * max(obj.scale)
            corners = [obj.matrix_world.translation + Vector((half, 0, 0))]
        else:
            continue
        edge = max(c.x for c in corners)
        right = edge if right is None else max(right, edge)
    return Vector((0.0, 0.0, 0.0)) if right is None else Vector((right + CLEARANCE_M, 0.0, 0.0))


def create_photo(context: bpy.types.Context, image: bpy.types.Image, size_m: float) -> bpy.types.Object:
    """An upright image empty showing ``image``, ``size_m`` metres along its longer side, standing
    clear of the scene's content (:func:`clear_spot`)."""
    photo = bpy.data.objects.new(f"Photo Pose {image.name}", None)
    photo.empty_display_type = "IMAGE"
    photo.data = image
    photo.empty_display_size = 1.0
    photo.empty_image_offset = (-0.5, -0.5)
    photo.rotation_euler = (math.pi / 2, 0.0, 0.0)
    photo.scale = (size_m, size_m, size_m)
    photo.location = clear_spot(context.scene)
    photo[PHOTO_KEY] = True
    context.scene.collection.objects.link(photo)
    return photo


def look_through_camera(context: bpy.types.Context, camera: bpy.types.Object | None) -> bool:
    """Make the 3D viewport the user works in look through ``camera`` (the scene camera), framed
    to fit; False when there is no such viewport (a script, ``blender -b``)."""
    area = context.area
    if camera is None or area is None or area.type != "VIEW_3D":
        return False
    space = area.spaces.active
    region = next((r for r in area.regions if r.type == "WINDOW"), None)
    if region is None:
        return False
    context.scene.camera = camera
    space.region_3d.view_perspective = "CAMERA"
    with context.temp_override(area=area, region=region, space_data=space):
        bpy.ops.view3d.view_center_camera()
    _clear_of_overlap(context.scene, area, region, space.region_3d, camera)
    return True


def visible_part(area: bpy.types.Area, region: bpy.types.Region) -> tuple[float, float, float, float]:
    """The part of the 3D view's ``region`` no overlapping sidebar or toolbar covers:
    ``(x0, y0, x1, y1)`` region pixels."""
    x0, x1 = 0.0, float(region.width)
    if bpy.context.preferences.system.use_region_overlap:
        for other in area.regions:
            if other.width <= 1 or other.height <= 1:
                continue
            if other.type == "UI" and other.x > region.x + region.width / 2:
                x1 = min(x1, float(other.x - region.x))
            elif other.type == "TOOLS" and other.x <= region.x + 1:
                x0 = max(x0, float(other.x + other.width - region.x))
    return x0, 0.0, x1, float(region.height)


def camera_frame_px(scene: bpy.types.Scene, region: bpy.types.Region, view: Any, camera: bpy.types.Object):
    """The camera frame's rectangle in the camera view, ``(x0, y0, x1, y1)`` region pixels."""
    from bpy_extras import view3d_utils

    corners = [camera.matrix_world @ corner for corner in camera.data.view_frame(scene=scene)]
    points = [view3d_utils.location_3d_to_region_2d(region, view, corner) for corner in corners]
    if any(p is None for p in points):
        return None
    xs, ys = [p.x for p in points], [p.y for p in points]
    return min(xs), min(ys), max(xs), max(ys)


#: Pixels the framed photo keeps from the visible part's edges.
FRAME_MARGIN = 12


def _clear_of_overlap(scene: bpy.types.Scene, area: bpy.types.Area, region: bpy.types.Region, view: Any,
                      camera: bpy.types.Object) -> None:
    """After Blender framed the camera in the whole region: zoom out and shift so that the frame
    sits in the part an overlapping sidebar or toolbar does not cover (View > Frame Camera
    Bounds fills the region, under the sidebar).  Blender's camera zoom: factor
    ``(sqrt 2 + zoom / 50)^2 / 4`` of the frame's size; the offset moves the frame linearly."""
    view.update()
    frame = camera_frame_px(scene, region, view, camera)
    if frame is None:
        return
    x0, y0, x1, y1 = visible_part(area, region)
    width, height = frame[2] - frame[0], frame[3] - frame[1]
    if width <= 0 or height <= 0:
        return
    shrink = min(1.0, (x1 - x0 - 2 * FRAME_MARGIN) / width, (y1 - y0 - 2 * FRAME_MARGIN) / height)
    if shrink <= 0:
        return
    if shrink < 1.0:
        factor = (math.sqrt(2.0) + view.view_camera_zoom / 50.0) ** 2 / 4.0 * shrink
        view.view_camera_zoom = max(-30.0, min(600.0, 50.0 * (2.0 * math.sqrt(factor) - math.sqrt(2.0))))
        view.update()
    for _ in range(2):                  # the offset is linear in pixels: measure it, then place the frame
        frame = camera_frame_px(scene, region, view, camera)
        if frame is None:
            return
        want = ((x0 + x1) / 2 - (frame[0] + frame[2]) / 2, (y0 + y1) / 2 - (frame[1] + frame[3]) / 2)
        if abs(want[0]) < 0.5 and abs(want[1]) < 0.5:
            return
        before = tuple(view.view_camera_offset)
        view.view_camera_offset = (before[0] + 0.01, before[1] + 0.01)
        view.update()
        moved = camera_frame_px(scene, region, view, camera)
        if moved is None:
            return
        per = ((moved[0] - frame[0]) / 0.01, (moved[1] - frame[1]) / 0.01)
        view.view_camera_offset = (before[0] + (want[0] / per[0] if abs(per[0]) > 1e-6 else 0.0),
                                   before[1] + (want[1] / per[1] if abs(per[1]) > 1e-6 else 0.0))
        view.update()


def create_camera(context: bpy.types.Context, photo: bpy.types.Object) -> bpy.types.Object:
    data = bpy.data.cameras.new(f"{photo.name} Camera")
    data.type = "ORTHO"
    data.sensor_fit = "AUTO"
    camera = bpy.data.objects.new(data.name, data)
    context.scene.collection.objects.link(camera)
    fit_camera(context.scene, photo, camera)
    return camera


def fit_camera(scene: bpy.types.Scene, photo: bpy.types.Object, camera: bpy.types.Object,
               focal: float | None = None) -> None:
    """Look straight at the photo so that it fills the frame: render size = photo pixels.

    Orthographic without ``focal``; with it (pixels) a perspective camera with that lens
    (:func:`core.camera.lens.blender_lens_mm`, the sensor over the longer side), ``focal / M``
    photo sizes in front of the photo (``M`` its longer side in pixels), where the photo fills
    the frame exactly, principal point at its centre."""
    width, height = image_size(photo)
    size = photo.scale[0]
    data = camera.data
    if focal is None:
        data.type = "ORTHO"
        data.ortho_scale = size
        distance = CAMERA_DISTANCE * size
    else:
        data.type = "PERSP"
        data.sensor_fit = "AUTO"
        data.sensor_width = lens.BLENDER_SENSOR_MM
        data.lens = lens.blender_lens_mm(focal, width, height)
        data.shift_x = data.shift_y = 0.0
        distance = focal / max(width, height) * size
    data.clip_end = max(100.0, 4 * distance)
    data.clip_start = min(0.1, 0.01 * distance)
    rotation = photo.matrix_basis.to_quaternion().to_matrix().to_4x4()
    offset = rotation @ Vector((0.0, 0.0, distance))
    camera.matrix_world = Matrix.Translation(photo.matrix_basis.translation + offset) @ rotation
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    scene.render.pixel_aspect_x = scene.render.pixel_aspect_y = 1.0


def perspective_local(photo: bpy.types.Object, camera: np.ndarray, focal: float, distance: float) -> np.ndarray:
    """Photo-local positions ``(..., 3)`` of pinhole camera-frame points ``(..., 3)`` (model
    units, principal point at the photo's centre) for a photo ``distance`` model units from its
    camera: the camera sits at local ``(0, 0, focal / M)`` and one local unit is ``M distance /
    focal`` model units there, so every point lies on the ray through its pixel."""
    width, height = image_size(photo)
    longer = float(max(width, height))
    out = np.asarray(camera, dtype=float) * (focal / (longer * distance))
    out[..., 2] += focal / longer
    return out


def marker_spots(photo: bpy.types.Object) -> dict[str, list[float]]:
    """Where each joint's marker is on ``photo`` (local x, y, rounded: a value to compare)."""
    return {joint: [round(m.location.x, 7), round(m.location.y, 7)] for joint, m in markers(photo).items()}


def markers(photo: bpy.types.Object) -> dict[str, bpy.types.Object]:
    """The joint markers on ``photo``, by joint name."""
    return {child[MARKER_KEY]: child for child in photo.children if MARKER_KEY in child}


def set_marker(context: bpy.types.Context, photo: bpy.types.Object, joint: str, u: float, v: float,
               confidence: float | None = None) -> bpy.types.Object:
    """Place (creating if needed) the marker of ``joint`` at pixel ``(u, v)``; it stays on the photo.

    ``confidence``: the detector's, kept as the marker's custom property (none when placed otherwise)."""
    marker = markers(photo).get(joint)
    if marker is None:
        marker = bpy.data.objects.new(f"{photo.name} {joint}", None)
        marker.empty_display_type = "SPHERE"
        marker.empty_display_size = 0.01
        marker[MARKER_KEY] = joint
        marker.parent = photo
        marker.lock_location[2] = True  # G moves it in the photo plane only
        for collection in photo.users_collection:
            collection.objects.link(marker)
    marker.location = pixel_to_local(photo, u, v)
    if confidence is None:
        marker.pop(CONFIDENCE_KEY, None)
    else:
        marker[CONFIDENCE_KEY] = float(confidence)
    return marker


def remove_marker(photo: bpy.types.Object, joint: str) -> None:
    marker = markers(photo).get(joint)
    if marker is not None:
        bpy.data.objects.remove(marker)

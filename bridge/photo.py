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
    return True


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

# SPDX-License-Identifier: GPL-3.0-or-later
"""Adding the reference photo and importing joint markers."""

from __future__ import annotations

import os

import bpy
from bpy.props import CollectionProperty, EnumProperty, FloatProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ImportHelper

from ..bridge import camera as camera_io
from ..bridge import figure, folders, series, single
from ..bridge import photo as photo_io
from ..core import jsonio
from ..core.errors import InputError, PhotoPoseError
from ..core.model import Model, load_model, preset_names
from ..core.solve import solver
from ..core.solve.reconstruct import parse_points
from ..core.solve.solver import as_near
from .common import NeedsFigure, reports_errors

#: The photo's longer side when it is added, before a scale is known.
INITIAL_SIZE_M = 2.0


class PHOTOPOSE_OT_add_photo(bpy.types.Operator, ImportHelper):
    """Show a reference photo in the viewport with a camera that it fills (perspective with the
    lens in the photo's EXIF, else orthographic); several images (one size) or a movie make a
    photo series that follows the timeline"""

    bl_idname = "photo_pose.add_photo"
    bl_label = "Add Photo"
    bl_options = {"REGISTER", "UNDO"}

    filter_glob: StringProperty(default="*.png;*.jpg;*.jpeg;*.tif;*.tiff;*.bmp;*.exr;*.webp;*.mp4;*.mov;*.avi;*.mkv;*.webm",
                                options={"HIDDEN"})
    filter_image: bpy.props.BoolProperty(default=True, options={"HIDDEN"})
    filter_movie: bpy.props.BoolProperty(default=True, options={"HIDDEN"})
    files: CollectionProperty(type=bpy.types.OperatorFileListElement, options={"HIDDEN", "SKIP_SAVE"})
    directory: StringProperty(subtype="DIR_PATH", options={"HIDDEN", "SKIP_SAVE"})

    def _paths(self) -> list[str]:
        """The file picked, or every image picked (a photo series, in natural order)."""
        folder = bpy.path.abspath(self.directory) if self.directory else ""
        names = [f.name for f in self.files if f.name]
        if folder and len(names) > 1:
            from ..core.keypoints import files as natural

            return [os.path.abspath(os.path.join(folder, n)) for n in sorted(names, key=natural.natural_key)]
        return [os.path.abspath(bpy.path.abspath(self.filepath))]

    def invoke(self, context, event):
        folders.start_in(self, "photos")         # the folder photos came from last time
        return ImportHelper.invoke(self, context, event)

    @reports_errors
    def execute(self, context):
        paths = self._paths()
        images = []
        try:
            for path in paths:  # every image readable, or nothing changes
                images.append(_load_image(path))
                if tuple(images[-1].size) != tuple(images[0].size):
                    raise InputError(f"{path}: {images[-1].size[0]} x {images[-1].size[1]} px, but "
                                     f"{os.path.basename(paths[0])} is {images[0].size[0]} x {images[0].size[1]} px; "
                                     "a photo series needs one image size")
        except PhotoPoseError:
            for image in images:
                if image.users == 0:
                    bpy.data.images.remove(image)
            raise
        image = images[0]
        photo = photo_io.create_photo(context, image, INITIAL_SIZE_M)
        camera = photo_io.create_camera(context, photo)
        settings = context.scene.photo_pose
        previous = figure.active_or_none(context.scene)
        fig = settings.figures.add()  # a new photo is a new figure; the others stay as they are
        fig.name = photo.name
        if previous is not None:
            fig.custom_model, fig.height = previous.custom_model, previous.height
            fig.model = previous.model
        settings.figure_index = len(settings.figures) - 1
        fig.photo, fig.camera = photo, camera
        if len(images) > 1:
            for each in images:
                fig.photos.add().image = each
        if image.source == "MOVIE":  # a movie: its frames follow the series (see bridge.series)
            user = photo.image_user
            user.frame_duration, user.frame_start, user.frame_offset = image.frame_duration, context.scene.frame_start, 0
            user.use_auto_refresh = True
        context.scene.camera = camera
        figure.sync_segments(fig)
        camera_io.read_photo(fig, image)
        single.lens_changed(fig)
        photo_io.look_through_camera(context, camera)     # the user sees the whole photo at once
        what = (f", the first of {len(images)} photos" if len(images) > 1 else
                f", a movie of {image.frame_duration} frames" if image.source == "MOVIE" else "")
        self.report({"INFO"}, f"added photo {image.name} ({image.size[0]} x {image.size[1]} px{what}); "
                              f"lens: {camera_io.describe(fig)}")
        folders.remember("photos", paths[0])
        return {"FINISHED"}


def _load_image(path: str) -> bpy.types.Image:
    if not os.path.isfile(path):
        raise InputError(f"{path}: no such file")
    try:
        image = bpy.data.images.load(path, check_existing=True)
    except RuntimeError:
        raise InputError(f"{path}: not an image Blender can read") from None
    if tuple(image.size) == (0, 0):
        if image.users == 0:
            bpy.data.images.remove(image)
        raise InputError(f"{path}: not an image Blender can read")
    return image


_FORMATS = [("auto", "Auto", "Detect the format from the files"),
            ("reconstruct", "Photo Pose JSON", "One frame in the core's reconstruct format ('points')"),
            ("openpose", "OpenPose", "OpenPose JSON, one file per frame (BODY_25 or COCO-18)"),
            ("coco", "COCO", "COCO keypoint annotations or detector results"),
            ("mediapipe", "MediaPipe", "MediaPipe Pose landmarks (JSON or CSV)"),
            ("csv", "CSV", "Plain CSV: frame, joint, u, v[, confidence]")]


class PHOTOPOSE_OT_import_keypoints(NeedsFigure, bpy.types.Operator, ImportHelper):
    """Set the joint markers from keypoint files: one frame (Photo Pose JSON) or a series
    (OpenPose, COCO, MediaPipe, CSV; a file, several files or a folder)"""

    bl_idname = "photo_pose.import_keypoints"
    bl_label = "Import Keypoints"
    bl_options = {"REGISTER", "UNDO"}

    filter_glob: StringProperty(default="*.json;*.csv", options={"HIDDEN"})
    files: CollectionProperty(type=bpy.types.OperatorFileListElement, options={"HIDDEN", "SKIP_SAVE"})
    directory: StringProperty(subtype="DIR_PATH", options={"HIDDEN", "SKIP_SAVE"})
    format: EnumProperty(name="Format", items=_FORMATS, default="auto")
    min_confidence: FloatProperty(name="Minimum Confidence", default=0.1, min=0.0, max=1.0,
                                  description="Points less confident than this count as missing (inferred)")
    person: EnumProperty(name="Person", default="largest",
                         items=[("largest", "Largest", "The person with the largest bounding box, then the "
                                 "same person in later frames"),
                                ("confident", "Most Confident", "The most confident person, then the same person"),
                                ("index", "By Index", "The person at a fixed index in every frame")])
    person_index: IntProperty(name="Index", default=0, min=0)
    on_error: EnumProperty(name="Bad Files", default="stop",
                           items=[("stop", "Stop", "Refuse the import at the first bad file"),
                                  ("skip", "Skip", "Leave bad files out and say which")])
    frame_start: IntProperty(name="Start Frame", default=1, description="Scene frame of the first keypoint frame")
    frame_step: IntProperty(name="Frame Step", default=1, min=1, description="Scene frames per keypoint frame")

    def _paths(self) -> list[str] | str:
        folder = bpy.path.abspath(self.directory) if self.directory else ""
        names = [f.name for f in self.files if f.name]
        if folder and len(names) > 1:
            return [os.path.join(folder, n) for n in names]
        if folder and not names:
            return folder
        return bpy.path.abspath(self.filepath)

    def invoke(self, context, event):
        folders.start_in(self, "keypoints")
        return ImportHelper.invoke(self, context, event)

    @reports_errors
    def execute(self, context):
        fig = figure.active(context.scene)
        photo = figure.photo_of(fig)
        path = self._paths()
        one_file = isinstance(path, str) and os.path.isfile(path)
        if self.format == "reconstruct" or (self.format == "auto" and one_file and path.lower().endswith(".json")
                                            and _is_reconstruct_json(path)):
            done = self._single(context, fig, photo, path)
        else:
            done = self._series(context, fig, photo, path)
        folders.remember("keypoints", path if isinstance(path, str) else path[0])
        return done

    def _series(self, context, fig, photo, path):
        from ..core import keypoints

        model = figure.model_of(fig)
        person = self.person_index if self.person == "index" else self.person
        loaded = keypoints.load(path, self.format, model=model, min_confidence=self.min_confidence or None,
                                person=person, on_error=self.on_error)
        series.install(context, fig, photo, model, loaded, self.frame_start, self.frame_step)
        scene = context.scene
        for warning in loaded.warnings[:3]:
            self.report({"WARNING"}, warning)
        more = f" ({len(loaded.warnings)} warnings)" if loaded.warnings else ""
        self.report({"INFO"}, f"{len(loaded)} frames of {loaded.format} keypoints for model '{model.name}', "
                              f"scene frames {scene.frame_start}-{scene.frame_end}{more}")
        return {"FINISHED"}

    def _single(self, context, fig, photo, path):
        doc = jsonio.load(path)
        if not isinstance(doc, dict) or "points" not in doc:
            raise InputError(f"{path}: expected an object with 'points' (and optionally 'model', 'near')")
        model_name = doc.get("model", fig.model)
        if model_name in preset_names():
            model = load_model(model_name)
        elif fig.model == figure.CUSTOM and model_name in (figure.CUSTOM, figure.base_model(fig).name):
            model_name, model = figure.CUSTOM, figure.base_model(fig)
        else:
            raise InputError(f"{path}: model {model_name!r} is neither a preset ({', '.join(preset_names())}) "
                             "nor the loaded JSON model")
        # Validate everything before touching the scene: points, the photo's bounds, near ends, s_min.
        pixels = parse_points(model, doc["points"], f"{path}: points")
        single.check_on_photo(photo, model, pixels, f"{os.path.basename(path)}: point")
        near = doc.get("near")
        if near is not None and not isinstance(near, dict):
            raise InputError(f"{path}: 'near' must map segment names to the nearer joint")
        near = as_near(model, near, 1)[0] if near else None
        solver.s_min(model, solver.image_plane(model, pixels[None]))
        # Only now change the scene: markers, model, near ends.
        fig.model = model_name
        for j, joint in enumerate(model.observed):
            u, v = pixels[j]
            if u != u:  # NaN: no marker (an occluded joint)
                photo_io.remove_marker(photo, joint)
            else:
                photo_io.set_marker(context, photo, joint, float(u), float(v))
        figure.sync_segments(fig)
        if near is not None:
            figure.write_near(fig, model, near)
        single.set_scale(fig)  # start at Taylor's default, s = s_min
        seen = int((pixels[:, 0] == pixels[:, 0]).sum())
        self.report({"INFO"}, f"{seen} of {len(model.observed)} joints placed from {os.path.basename(path)}")
        return {"FINISHED"}


def _is_reconstruct_json(path: str) -> bool:
    try:
        doc = jsonio.load(path)
    except PhotoPoseError:
        return False
    return isinstance(doc, dict) and "points" in doc


class PHOTOPOSE_OT_load_model(NeedsFigure, bpy.types.Operator, ImportHelper):
    """Use a skeleton model from a JSON file (kept in the .blend)"""

    bl_idname = "photo_pose.load_model"
    bl_label = "Load Model"
    bl_options = {"REGISTER", "UNDO"}

    filter_glob: StringProperty(default="*.json", options={"HIDDEN"})

    def invoke(self, context, event):
        folders.start_in(self, "models")
        return ImportHelper.invoke(self, context, event)

    @reports_errors
    def execute(self, context):
        fig = figure.active(context.scene)
        path = bpy.path.abspath(self.filepath)
        model = Model.from_dict(jsonio.load(path), source=os.path.basename(path))  # validated first
        fig.custom_model = jsonio.dumps(model.to_dict())
        fig.model = figure.CUSTOM
        figure.sync_segments(fig, reset_lengths=True)
        self.report({"INFO"}, f"model '{model.name}': {len(model.joints)} joints, {len(model.segments)} segments")
        folders.remember("models", path)
        return {"FINISHED"}


classes = (PHOTOPOSE_OT_add_photo, PHOTOPOSE_OT_import_keypoints, PHOTOPOSE_OT_load_model)

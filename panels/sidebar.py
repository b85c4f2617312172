# SPDX-License-Identifier: GPL-3.0-or-later
"""The 3D viewport sidebar tab "Photo Pose": a parent panel (the photo) and one sub-panel per
numbered step of the workflow, top to bottom, each folding on its own (``bl_parent_id``)."""

from __future__ import annotations

import bpy

from ..bridge import bonemap as bonemap_io
from ..bridge import camera as camera_io
from ..bridge import figure, single
from ..bridge import rig as rig_io


#: The segment list's columns as fractions of its width: segment, nearer end, sure, flip.
COLUMNS = (0.42, 0.28, 0.18, 0.12)


def segment_columns(layout) -> list:
    """The segment list's four columns (:data:`COLUMNS`) as fixed fractions of the width, for its
    header and every row alike, so that the short names (:func:`short_name`) and the percentages
    fit at the default sidebar width (the selected segment's length is edited below the list)."""
    columns = []
    rest, left = layout, 1.0
    for fraction in COLUMNS[:-1]:
        split = rest.split(factor=fraction / left, align=True)
        columns.append(split.row(align=True))
        rest, left = split, left - fraction
    columns.append(rest.row(align=True))
    return columns


def short_name(name: str, side_of: str = "") -> str:
    """A joint or segment name as the list shows it: spaces for underscores, the subject's side
    as L / R ("L forearm"), and no side at all when it is ``side_of``'s own (the nearer end of
    "left_forearm" is "elbow")."""
    words = name.split("_")
    own = side_of.split("_")[0] if side_of else ""
    if words[0] in ("left", "right") and len(words) > 1:
        words = words[1:] if words[0] == own else [words[0][0].upper()] + words[1:]
    return " ".join(words)


def wrapped(layout, text: str, icon: str = "NONE", width: int = 38) -> None:
    """``text`` on as many label lines as it needs at the default sidebar width (a label never wraps)."""
    line, first = "", True
    for word in text.split():
        if line and len(line) + 1 + len(word) > width:
            layout.label(text=line, icon=icon if first else "BLANK1")
            line, first = word, False
        else:
            line = f"{line} {word}" if line else word
    if line:
        layout.label(text=line, icon=icon if first else "BLANK1")


class PHOTOPOSE_UL_segments(bpy.types.UIList):
    """Segments with their nearer end and a one-click flip"""

    bl_idname = "PHOTOPOSE_UL_segments"

    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0, flt_flag=0):
        name, near, sure_column, flip_column = segment_columns(layout)
        check = item.name in figure.check_first(data)
        name.label(text=short_name(item.name), icon="ERROR" if check else "NONE")
        near.label(text=short_name(item.b if item.near_b else item.a, item.name))
        sure = figure.near_confidence(data).get(item.name)
        sure_column.label(text=f"{sure:.0%}" if sure is not None else "")    # under its header
        flip = flip_column.operator("photo_pose.flip_near_end", text="", icon="ARROW_LEFTRIGHT")
        flip.segment = item.name


class PHOTOPOSE_UL_figures(bpy.types.UIList):
    """The scene's figures, one per photo"""

    bl_idname = "PHOTOPOSE_UL_figures"

    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0, flt_flag=0):
        layout.label(text=item.name, icon="IMAGE_DATA")


class PHOTOPOSE_UL_constraints(bpy.types.UIList):
    """Constraints that pin s"""

    bl_idname = "PHOTOPOSE_UL_constraints"

    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0, flt_flag=0):
        row = layout.row(align=True)
        row.prop(item, "kind", text="")
        if item.kind in ("perpendicular", "angle"):
            row.prop(item, "segments", text="")
        else:
            row.prop(item, "joints", text="")
        if item.kind in ("closure", "angle"):
            row.prop(item, "value", text="")


class PHOTOPOSE_UL_flags(bpy.types.UIList):
    """Series frames worth a look"""

    bl_idname = "PHOTOPOSE_UL_flags"
    _ICONS = {"flip": "ARROW_LEFTRIGHT", "inferred": "GHOST_ENABLED", "confidence": "ERROR",
              "uncertain": "QUESTION", "swap": "MOD_MIRROR", "override": "HAND", "skipped": "CANCEL",
              "camera": "VIEW_CAMERA"}

    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0, flt_flag=0):
        row = layout.row(align=True)
        row.label(text=str(item.frame), icon=self._ICONS.get(item.kind, "DOT"))
        row.label(text=item.detail)


class _Sidebar:
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Photo Pose"


class PHOTOPOSE_PT_main(_Sidebar, bpy.types.Panel):
    """Step 1, the photo; the steps below are its sub-panels."""

    bl_idname = "PHOTOPOSE_PT_main"
    bl_label = "Photo Pose"

    def draw(self, context):
        layout = self.layout
        settings = context.scene.photo_pose
        box = layout.box()
        box.label(text="1. Photo", icon="IMAGE_DATA")
        box.operator("photo_pose.add_photo", icon="FILEBROWSER")
        if len(settings.figures) > 1:
            box.template_list("PHOTOPOSE_UL_figures", "", settings, "figures", settings, "figure_index", rows=2)
        fig = figure.active_or_none(context.scene)
        if fig is None:
            return
        box.prop(fig, "photo", text="")
        box.prop(fig, "lens_mode")
        if fig.lens_mode == "EQUIVALENT":
            box.prop(fig, "lens_35mm")
        elif fig.lens_mode == "SENSOR":
            row = box.row(align=True)
            row.prop(fig, "lens_mm")
            row.prop(fig, "sensor_mm")
        wrapped(box, camera_io.describe(fig), icon="VIEW_CAMERA")
        if fig.status:
            wrapped(layout, fig.status, icon="ERROR")


class _Step(_Sidebar):
    """A numbered step: a sub-panel of the main one, shown once there is a figure."""

    bl_parent_id = "PHOTOPOSE_PT_main"
    icon = "NONE"

    @classmethod
    def poll(cls, context):
        return figure.active_or_none(context.scene) is not None

    def draw_header(self, context):
        self.layout.label(icon=self.icon)

    def draw(self, context):
        self.draw_step(self.layout, context.scene.photo_pose, figure.active(context.scene))


class PHOTOPOSE_PT_model(_Step, bpy.types.Panel):
    bl_idname = "PHOTOPOSE_PT_model"
    bl_label = "2. Model"
    icon = "ARMATURE_DATA"

    def draw_step(self, layout, settings, fig):
        row = layout.row(align=True)
        row.prop(fig, "model", text="")
        row.operator("photo_pose.load_model", text="", icon="FILE_FOLDER")


class PHOTOPOSE_PT_joints(_Step, bpy.types.Panel):
    bl_idname = "PHOTOPOSE_PT_joints"
    bl_label = "3. Joints"
    icon = "EMPTY_DATA"

    def draw_step(self, layout, settings, fig):
        row = layout.row(align=True)
        row.operator("photo_pose.detect_joints", icon="SHADERFX").scope = "PHOTO"
        several = fig.photo is not None and fig.photo.data is not None and (
            fig.photo.data.source == "MOVIE" or len(fig.photos) > 1)
        if several:
            row.operator("photo_pose.detect_joints", text="Whole Series", icon="SEQUENCE").scope = "SERIES"
        row = layout.row(align=True)
        box = figure.detect_box(fig)
        row.operator("photo_pose.pick_person", icon="SELECT_SET",
                     text="Person Box Set" if box else "Pick Person").clear = False
        if box:
            row.operator("photo_pose.pick_person", text="", icon="X").clear = True
        found = figure.person_box(fig)
        if found:
            layout.label(text=f"Detected person: score {found[4]:.2f}", icon="CHECKMARK")
        layout.operator("photo_pose.place_joints", icon="RESTRICT_SELECT_OFF")
        row = layout.row(align=True)        # one button a row: readable at the default sidebar width
        row.operator("photo_pose.import_keypoints", icon="IMPORT")
        row.operator("photo_pose.import_tracks", text="", icon="TRACKER")
        wrapped(layout, "Left and right: the subject's own (left blue, right red)", icon="INFO")
        row = layout.row(align=True)
        row.prop(settings, "show_joints", toggle=True, icon="OUTLINER_DATA_ARMATURE")
        row.prop(settings, "show_names", toggle=True, icon="SMALL_CAPS")


class PHOTOPOSE_PT_near_ends(_Step, bpy.types.Panel):
    bl_idname = "PHOTOPOSE_PT_near_ends"
    bl_label = "4. Near ends and lengths"
    icon = "VIEW_PERSPECTIVE"

    def draw_step(self, layout, settings, fig):
        for column, text in zip(segment_columns(layout.row()), ("Segment", "Nearer", "Sure", "")):
            column.label(text=text)         # the list's columns, as PHOTOPOSE_UL_segments draws them
        layout.template_list("PHOTOPOSE_UL_segments", "", fig, "segments", fig, "segment_index", rows=4)
        if 0 <= fig.segment_index < len(fig.segments):   # the selected segment's relative length
            item = fig.segments[fig.segment_index]
            layout.prop(item, "length", text=f"{item.name.replace('_', ' ').title()} Length")
        check = figure.check_first(fig)
        if check:
            wrapped(layout, "Check first: " + ", ".join(n.replace("_", " ") for n in check), icon="ERROR")
        elif figure.near_confidence(fig):
            layout.label(text="Every clearly foreshortened near end is likely right", icon="CHECKMARK")
        row = layout.row(align=True)
        row.operator("photo_pose.auto_near_ends", icon="AUTO")
        row.operator("photo_pose.ranked_near_ends", text="", icon="TRIA_LEFT").step = -1
        row.operator("photo_pose.ranked_near_ends", text="", icon="TRIA_RIGHT").step = 1
        row = layout.row(align=True)
        row.prop(settings, "show_ghost", toggle=True, icon="GHOST_ENABLED")
        row.prop(settings, "show_inset", toggle=True, icon="VIEW_ORTHO")
        if figure.rank(fig):
            layout.label(text=f"Ranked choice {figure.rank(fig)}")


class PHOTOPOSE_PT_scale(_Step, bpy.types.Panel):
    bl_idname = "PHOTOPOSE_PT_scale"
    bl_label = "5. Scale"
    icon = "FULLSCREEN_ENTER"

    def draw_step(self, layout, settings, fig):
        low = figure.s_min(fig)
        # the control to hold: s / s_min on a slider from 1 (s_min, the left end) to 3, a finger's
        # drag a small change; the exact s typed below
        layout.prop(fig, "s_factor", slider=True)
        layout.prop(fig, "s", slider=False)
        if low:
            layout.label(text=f"s_min {low:.4g}, set by {figure.limiting(fig).replace('_', ' ')}")
        layout.operator("photo_pose.reset_scale", icon="LOOP_BACK")
        row = layout.row(align=True)        # one button a row and the ruler: readable at the default width
        row.operator("photo_pose.scale_from_height", icon="EMPTY_SINGLE_ARROW")
        row.operator("photo_pose.measure_height", text="", icon="DRIVER_DISTANCE")   # the ruler: click head, feet
        row = layout.row()
        row.template_list("PHOTOPOSE_UL_constraints", "", fig, "constraints", fig, "constraint_index", rows=2)
        col = row.column(align=True)
        col.operator("photo_pose.add_constraint", text="", icon="ADD")
        col.operator("photo_pose.remove_constraint", text="", icon="REMOVE")
        layout.operator("photo_pose.solve_scale", icon="VIEWZOOM")
        for index, minimum in enumerate(fig.minima):
            use = layout.operator("photo_pose.use_minimum", text=f"s = {minimum.s:.5g}  (residual {minimum.residual:.2g})",
                                  depress=abs(minimum.s - fig.s) < 1e-6 * minimum.s)
            use.index = index


class PHOTOPOSE_PT_rig(_Step, bpy.types.Panel):
    bl_idname = "PHOTOPOSE_PT_rig"
    bl_label = "6. Rig"
    icon = "OUTLINER_OB_ARMATURE"

    def draw_step(self, layout, settings, fig):
        layout.prop(fig, "height")
        layout.operator("photo_pose.create_rig", icon="ADD")
        layout.prop(fig, "rig", text="")
        unused = rig_io.unused_generated(fig.id_data)
        if unused:                          # left behind by Auto-Map onto a character or a new rig
            row = layout.row(align=True)
            row.label(text=f"{len(unused)} generated rig{'s' if len(unused) > 1 else ''} unused", icon="INFO")
            row.operator("photo_pose.remove_unused_rigs", text="Remove", icon="TRASH")
        if fig.rig is not None and fig.rig.type == "ARMATURE":
            self.draw_map(layout, fig)

    @staticmethod
    def draw_map(layout, fig):
        """Bone map of the chosen armature: a searchable bone per segment, the root, the lengths."""
        row = layout.row(align=True)
        row.operator("photo_pose.auto_map", icon="AUTO")
        row.operator("photo_pose.load_map", text="", icon="FILE_FOLDER")
        row.operator("photo_pose.save_map", text="", icon="FILE_TICK")
        row.operator("photo_pose.clear_map", text="", icon="X")
        if not len(fig.bone_map):
            generated = fig.rig.get("photo_pose_model")
            layout.label(text="Generated rig: no bone map needed" if generated
                         else "Press Auto-Map to drive this armature", icon="INFO")
            note = bonemap_io.resting_note(fig) if generated else ""
            if note:
                wrapped(layout, note)
            return
        if fig.map_family:
            layout.label(text=f"Bone map: {fig.map_family.replace('_', ' ')}")
        col = layout.column(align=True)
        col.prop_search(fig, "map_root", fig.rig.data, "bones", text="root")
        for item in fig.bone_map:
            col.prop_search(item, "bone", fig.rig.data, "bones", text=item.segment.replace("_", " "))
            if item.chain or (item.bone and item.segment in bonemap_io.CHAIN_PARTS):
                col.prop(item, "chain", text="   then")
        wrapped(layout, f"Lengths: {single.lengths_in_use(fig)} (human proportions; the character is posed "
                "by direction, its bone lengths never enter the solve)", icon="DRIVER_DISTANCE")
        size = figure.rig_size(fig)
        if size:
            wrapped(layout, size, icon="ARMATURE_DATA")
        for line in figure.rig_warnings(fig):
            wrapped(layout, line, icon="ERROR")
        if figure.series_length(fig):
            layout.operator("photo_pose.estimate_proportions", icon="DRIVER_DISTANCE")
        estimate = figure.estimated_lengths(fig)
        if estimate:
            row = layout.row(align=True)
            for text in ("Segment", "Preset", "Subject"):
                row.label(text=text)
            for item in fig.segments:
                row = layout.row(align=True)
                row.label(text=item.name.replace("_", " "))
                row.label(text=f"{item.length:.3g}")
                row.label(text=f"{estimate[item.name]:.3g}" if item.name in estimate else "-")


class PHOTOPOSE_PT_series(_Step, bpy.types.Panel):
    bl_idname = "PHOTOPOSE_PT_series"
    bl_label = "7. Series"
    icon = "RENDER_ANIMATION"

    @classmethod
    def poll(cls, context):
        fig = figure.active_or_none(context.scene)
        return fig is not None and figure.series_length(fig) > 0

    def draw_step(self, layout, settings, fig):
        layout.label(text=f"{figure.series_length(fig)} frames ({fig.series_format})")
        row = layout.row(align=True)
        row.prop(fig, "series_start")
        row.prop(fig, "series_step")
        layout.prop(fig, "series_lengths")
        layout.prop(fig, "scale_policy")
        if fig.scale_policy == "height":
            layout.prop(fig, "height_px")
        row = layout.row(align=True)
        row.prop(fig, "continuity")
        row.prop(fig, "smooth")
        row = layout.row(align=True)
        row.prop(fig, "root_motion")
        row.prop(fig, "ground")
        layout.operator("photo_pose.bake_series", icon="KEYINGSET")
        if len(fig.flags):
            layout.label(text=f"{len(fig.flags)} flagged", icon="INFO")
            layout.template_list("PHOTOPOSE_UL_flags", "", fig, "flags", fig, "flag_index", rows=3)
            if 0 <= fig.flag_index < len(fig.flags):   # the selected flag in full (a row cuts it)
                flag = fig.flags[fig.flag_index]
                wrapped(layout, f"Frame {flag.frame}: {flag.detail}", icon=PHOTOPOSE_UL_flags._ICONS.get(flag.kind, "DOT"))
            layout.operator("photo_pose.jump_to_flag", icon="TIME")
        if len(fig.overrides):
            row = layout.row()
            row.label(text=f"{len(fig.overrides)} set by hand", icon="HAND")
            row.operator("photo_pose.clear_overrides", text="", icon="X")
        row = layout.row(align=True)
        row.operator("photo_pose.export_animation", text="BVH", icon="EXPORT").kind = "BVH"
        row.operator("photo_pose.export_animation", text="FBX", icon="EXPORT").kind = "FBX"


# Parents before their sub-panels (registration order).
classes = (PHOTOPOSE_UL_figures, PHOTOPOSE_UL_segments, PHOTOPOSE_UL_constraints, PHOTOPOSE_UL_flags,
           PHOTOPOSE_PT_main, PHOTOPOSE_PT_model, PHOTOPOSE_PT_joints, PHOTOPOSE_PT_near_ends, PHOTOPOSE_PT_scale,
           PHOTOPOSE_PT_rig, PHOTOPOSE_PT_series)

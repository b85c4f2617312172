# SPDX-License-Identifier: GPL-3.0-or-later
"""The 3D viewport sidebar tab "Photo Pose", top to bottom in workflow order."""

from __future__ import annotations

import bpy


class PHOTOPOSE_UL_segments(bpy.types.UIList):
    """Segments with their nearer end and a one-click flip"""

    bl_idname = "PHOTOPOSE_UL_segments"

    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0, flt_flag=0):
        row = layout.row(align=True)
        row.label(text=item.name.replace("_", " "))
        row.prop(item, "length", text="")
        row.label(text=(item.b if item.near_b else item.a).replace("_", " "), icon="HIDE_OFF")
        flip = row.operator("photo_pose.flip_near_end", text="", icon="ARROW_LEFTRIGHT")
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
              "override": "HAND", "skipped": "CANCEL"}

    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0, flt_flag=0):
        row = layout.row(align=True)
        row.label(text=str(item.frame), icon=self._ICONS.get(item.kind, "DOT"))
        row.label(text=item.detail)


class PHOTOPOSE_PT_main(bpy.types.Panel):
    bl_idname = "PHOTOPOSE_PT_main"
    bl_label = "Photo Pose"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Photo Pose"

    def draw(self, context):
        layout = self.layout
        settings = context.scene.photo_pose

        box = layout.box()
        box.label(text="1. Photo", icon="IMAGE_DATA")
        box.operator("photo_pose.add_photo", icon="FILEBROWSER")
        if len(settings.figures) > 1:
            box.template_list("PHOTOPOSE_UL_figures", "", settings, "figures", settings, "figure_index", rows=2)
        if not len(settings.figures):
            return
        conf = settings.figures[min(max(settings.figure_index, 0), len(settings.figures) - 1)]
        box.prop(conf, "photo", text="")

        box = layout.box()
        box.label(text="2. Model", icon="ARMATURE_DATA")
        row = box.row(align=True)
        row.prop(conf, "model", text="")
        row.operator("photo_pose.load_model", text="", icon="FILE_FOLDER")

        box = layout.box()
        box.label(text="3. Joints", icon="EMPTY_DATA")
        row = box.row(align=True)
        row.operator("photo_pose.place_joints", icon="RESTRICT_SELECT_OFF")
        row.operator("photo_pose.import_keypoints", icon="IMPORT")
        row.operator("photo_pose.import_tracks", text="", icon="TRACKER")

        box = layout.box()
        box.label(text="4. Near ends and lengths", icon="VIEW_PERSPECTIVE")
        box.template_list("PHOTOPOSE_UL_segments", "", conf, "segments", conf, "segment_index", rows=4)
        row = box.row(align=True)
        row.operator("photo_pose.auto_near_ends", icon="AUTO")
        prev = row.operator("photo_pose.ranked_near_ends", text="", icon="TRIA_LEFT")
        prev.step = -1
        nxt = row.operator("photo_pose.ranked_near_ends", text="", icon="TRIA_RIGHT")
        nxt.step = 1
        box.prop(settings, "show_ghost")
        if conf.get("rank"):
            box.label(text=f"Ranked choice {conf['rank']}")

        box = layout.box()
        box.label(text="5. Scale", icon="FULLSCREEN_ENTER")
        box.prop(conf, "s", slider=False)
        low = conf.get("s_min_value", 0.0)
        if low:
            box.label(text=f"s / s_min = {conf.s / low:.3f}   (s_min {low:.4g}, {conf.get('limiting', '')})")
        row = box.row(align=True)
        row.operator("photo_pose.reset_scale", icon="LOOP_BACK")
        row.operator("photo_pose.scale_from_height", icon="EMPTY_SINGLE_ARROW")
        row = box.row()
        row.template_list("PHOTOPOSE_UL_constraints", "", conf, "constraints", conf, "constraint_index", rows=2)
        col = row.column(align=True)
        col.operator("photo_pose.add_constraint", text="", icon="ADD")
        col.operator("photo_pose.remove_constraint", text="", icon="REMOVE")
        box.operator("photo_pose.solve_scale", icon="VIEWZOOM")
        for index, minimum in enumerate(conf.minima):
            use = box.operator("photo_pose.use_minimum", text=f"s = {minimum.s:.5g}  (residual {minimum.residual:.2g})",
                               depress=abs(minimum.s - conf.s) < 1e-6 * minimum.s)
            use.index = index

        box = layout.box()
        box.label(text="6. Rig", icon="OUTLINER_OB_ARMATURE")
        box.prop(conf, "height")
        box.operator("photo_pose.create_rig", icon="ADD")
        box.prop(conf, "rig", text="")
        if conf.rig is not None and conf.rig.type == "ARMATURE":
            PHOTOPOSE_PT_main.draw_map(box, conf)

        if conf.get("series_frames"):
            box = layout.box()
            frames = len(conf["series_frames"])
            box.label(text=f"7. Series: {frames} frames ({conf.series_format})", icon="RENDER_ANIMATION")
            row = box.row(align=True)
            row.prop(conf, "series_start")
            row.prop(conf, "series_step")
            box.prop(conf, "scale_policy")
            if conf.scale_policy == "height":
                box.prop(conf, "height_px")
            row = box.row(align=True)
            row.prop(conf, "continuity")
            row.prop(conf, "smooth")
            row = box.row(align=True)
            row.prop(conf, "root_motion")
            row.prop(conf, "ground")
            box.operator("photo_pose.bake_series", icon="KEYINGSET")
            if len(conf.flags):
                box.label(text=f"{len(conf.flags)} flagged", icon="INFO")
                box.template_list("PHOTOPOSE_UL_flags", "", conf, "flags", conf, "flag_index", rows=3)
                box.operator("photo_pose.jump_to_flag", icon="TIME")
            if len(conf.overrides):
                row = box.row()
                row.label(text=f"{len(conf.overrides)} set by hand", icon="HAND")
                row.operator("photo_pose.clear_overrides", text="", icon="X")
            row = box.row(align=True)
            row.operator("photo_pose.export_animation", text="BVH", icon="EXPORT").kind = "BVH"
            row.operator("photo_pose.export_animation", text="FBX", icon="EXPORT").kind = "FBX"
        if conf.status:
            layout.label(text=conf.status, icon="ERROR")

    @staticmethod
    def draw_map(box, conf):
        """Bone map of the chosen armature: a searchable bone per segment, the root, the lengths."""
        row = box.row(align=True)
        row.operator("photo_pose.auto_map", icon="AUTO")
        row.operator("photo_pose.load_map", text="", icon="FILE_FOLDER")
        row.operator("photo_pose.save_map", text="", icon="FILE_TICK")
        row.operator("photo_pose.clear_map", text="", icon="X")
        if not len(conf.bone_map):
            box.label(text="Generated rig: no bone map needed" if conf.rig.get("photo_pose_model")
                      else "Press Auto-Map to drive this armature", icon="INFO")
            return
        if conf.map_family:
            box.label(text=f"Bone map: {conf.map_family.replace('_', ' ')}")
        col = box.column(align=True)
        col.prop_search(conf, "map_root", conf.rig.data, "bones", text="root")
        for item in conf.bone_map:
            col.prop_search(item, "bone", conf.rig.data, "bones", text=item.segment.replace("_", " "))
        box.prop(conf, "lengths_from_rig")
        box.label(text=f"Lengths: {conf.get('lengths_source', 'preset table')}", icon="DRIVER_DISTANCE")
        for line in conf.get("rig_warnings", []):
            box.label(text=line, icon="ERROR")
        if conf.get("series_frames"):
            box.operator("photo_pose.estimate_proportions", icon="DRIVER_DISTANCE")
        estimate = conf.get("estimated_lengths")
        if estimate:
            row = box.row(align=True)
            for text in ("Segment", "In use", "Subject"):
                row.label(text=text)
            for item in conf.segments:
                row = box.row(align=True)
                row.label(text=item.name.replace("_", " "))
                row.label(text=f"{item.length:.3g}")
                row.label(text=f"{estimate[item.name]:.3g}" if item.name in estimate else "-")


classes = (PHOTOPOSE_UL_figures, PHOTOPOSE_UL_segments, PHOTOPOSE_UL_constraints, PHOTOPOSE_UL_flags,
           PHOTOPOSE_PT_main)

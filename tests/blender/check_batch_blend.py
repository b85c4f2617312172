"""What ``photo_pose batch`` saved, read back by a second real Blender from the .blend itself.

``blender -b OUT.blend --python-exit-code 1 --python check_batch_blend.py -- REPO``

Run with the same user folders (``BLENDER_USER_*``) as the install, so the extension is enabled
from the saved preferences.  Reads Blender's own state, not the extension's helpers: the rig
object, its action's F-Curves (on 4.4+ / 5.x through the object's slot: ``anim_data.action_slot``
and ``action.layers[0].strips[0].channelbag(slot)``; on 4.3 ``action.fcurves``), their keys and
the scene's frame rate.  Prints ``RESULT {json}``.
"""

from __future__ import annotations

import json
import sys

import addon_utils
import bpy

repo = sys.argv[sys.argv.index("--") + 1] if "--" in sys.argv else "user_default"
module = f"bl_ext.{repo}.photo_pose"
scene = bpy.context.scene
report: dict = {
    "blender": bpy.app.version_string,
    "file": bpy.data.filepath,
    "module": module,
    "enabled": module in bpy.context.preferences.addons,
    "loaded": bool(addon_utils.check(module)[1]),
    "fps": scene.render.fps,
    "fps_base": scene.render.fps_base,
    "scene_range": [scene.frame_start, scene.frame_end],
    "armatures": sorted(o.name for o in bpy.data.objects if o.type == "ARMATURE"),
}

rig = bpy.data.objects.get("PhotoPoseRig")
report["rig_type"] = rig.type if rig is not None else None
report["rig_in_scene"] = rig is not None and rig.name in scene.objects
anim = rig.animation_data if rig is not None else None
action = anim.action if anim is not None else None
report["action"] = action.name if action is not None else None
slotted = hasattr(bpy.types, "ActionSlot")
report["slotted"] = slotted
curves = []
if action is not None:
    if slotted:
        slot = anim.action_slot
        report["slot"] = slot.identifier if slot is not None else None
        report["layers"] = len(action.layers)
        report["strips"] = len(action.layers[0].strips) if len(action.layers) else 0
        if slot is not None and report["strips"]:
            bag = action.layers[0].strips[0].channelbag(slot)
            curves = list(bag.fcurves) if bag is not None else []
    else:
        curves = list(action.fcurves)
report["curves"] = len(curves)
report["keys_per_curve"] = sorted({len(fc.keyframe_points) for fc in curves})
frames = sorted({round(k.co[0], 3) for fc in curves for k in fc.keyframe_points})
report["key_frames"] = [frames[0], frames[-1]] if frames else []
report["distinct_key_frames"] = len(frames)
report["integer_frames"] = frames == [float(f) for f in range(1, len(frames) + 1)]
report["paths"] = sorted({fc.data_path for fc in curves})
print("RESULT " + json.dumps(report), flush=True)

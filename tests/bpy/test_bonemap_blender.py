"""Bone maps inside real Blender builds (bpy 4.2 LTS and 5.0): auto-map, posing, presets, series.

Runs ``tests/blender/e2e_bonemap.py`` in each bpy venv of ``tools/setup.sh``.  Rigs: Rigify's
human metarig and a rig Rigify generates from it headless, a Mixamo-named armature built in the
test, and the extension's own rig.  Undo needs a window: bpy as a module has none.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from helpers import BPY_PYTHONS as PYTHONS, ROOT

LIMBS = {"left_forearm", "left_upper_arm", "right_forearm", "right_upper_arm", "left_thigh", "left_foreleg",
         "right_thigh", "right_foreleg", "spine"}
EXPECTED = {
    "generated": ({s: s for s in LIMBS | {"shoulder_girdle", "pelvic_girdle"}}, ""),
    "rigify_metarig": ({"left_forearm": "forearm.L", "left_upper_arm": "upper_arm.L", "right_forearm": "forearm.R",
                        "right_upper_arm": "upper_arm.R", "left_thigh": "thigh.L", "left_foreleg": "shin.L",
                        "right_thigh": "thigh.R", "right_foreleg": "shin.R", "spine": "spine.001"}, "spine"),
    "rigify_generated": ({"left_forearm": "forearm_fk.L", "left_upper_arm": "upper_arm_fk.L",
                          "right_forearm": "forearm_fk.R", "right_upper_arm": "upper_arm_fk.R",
                          "left_thigh": "thigh_fk.L", "left_foreleg": "shin_fk.L", "right_thigh": "thigh_fk.R",
                          "right_foreleg": "shin_fk.R", "spine": "spine_fk.002"}, "torso"),
    "mixamo": ({"left_forearm": "mixamorig:LeftForeArm", "left_upper_arm": "mixamorig:LeftArm",
                "right_forearm": "mixamorig:RightForeArm", "right_upper_arm": "mixamorig:RightArm",
                "left_thigh": "mixamorig:LeftUpLeg", "left_foreleg": "mixamorig:LeftLeg",
                "right_thigh": "mixamorig:RightUpLeg", "right_foreleg": "mixamorig:RightLeg",
                "spine": "mixamorig:Spine"}, "mixamorig:Hips"),
}
#: rigs built with the model's proportions: joints land on the reconstruction
MATCHING = {"generated", "mixamo"}


@pytest.mark.parametrize("python", PYTHONS or [None], ids=lambda p: Path(p).parent.parent.name if p else "none")
def test_bone_maps_end_to_end(python, extension_zip, tmp_path):
    if python is None:
        pytest.skip("no bpy venv configured (PHOTOPOSE_BPY_PYTHONS): run the suite with tools/test.sh")
    out = subprocess.run([python, str(ROOT / "tests" / "blender" / "e2e_bonemap.py"), str(extension_zip),
                          str(tmp_path), str(ROOT / "samples" / "taylor_pose.json"), str(ROOT / "samples" / "walk")],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "Traceback" not in out.stderr, out.stderr[-3000:]
    r = json.loads(next(l for l in out.stdout.splitlines() if l.startswith("RESULT "))[len("RESULT "):])
    assert r["rigify_enabled"] and r["rigify_generate"] == ["FINISHED"]   # Rigify generates headless
    assert r["add_photo"][0] == r["import"][0] == r["create_rig"][0] == ["FINISHED"]
    assert set(r["rigs"]) == set(EXPECTED)
    for key, (bones, root) in EXPECTED.items():
        rig = r["rigs"][key]
        assert rig["auto_map"][0] == ["FINISHED"], (key, rig["auto_map"])
        assert rig["family"] == key and rig["bones"] == bones and rig["root"] == root, key
        assert rig["warnings"] == [] and rig["status"] == "", (key, rig["warnings"], rig["status"])
        assert rig["lengths_source"].startswith("from rig") and rig["preset_lengths_source"].startswith("preset")
        for what in ("direction_deg", "slider_direction_deg", "preset_direction_deg"):
            assert rig[what] <= 0.01, (key, what, rig[what])
        if key in MATCHING:
            assert rig["position"] < 1e-3 and rig["slider_position"] < 1e-3, (key, rig["position"])
    # Rigify's deform bones (what moves the character's mesh) follow the keyed FK controls
    assert r["rigs"]["rigify_generated"]["deform_follows_fk_deg"] < 0.01
    assert r["save_map"][0] == ["FINISHED"] and r["preset_in_user_folder"]
    assert r["bad_name"][0] == ["ERROR"] and "plain file name" in r["bad_name"][1]
    assert r["clear_map"][0] == ["FINISHED"] and r["cleared"]
    assert r["load_map"][0] == ["FINISHED"] and r["round_trip"]
    assert r["missing_bones"][0] == ["ERROR"]
    assert "'mixamorig:LeftElbow', 'mixamorig:RightThigh'" in r["missing_bones"][1] and r["missing_unchanged"]
    warnings = " | ".join(r["warnings"])
    assert "non-uniform scale" in warnings and "'mixamorig:LeftForeArm' has constraints (COPY_ROTATION)" in warnings
    assert "'mixamorig:LeftForeArm' (left_forearm) is" in warnings and "fight the pose" in warnings
    assert r["panel"]["ok"], r["panel"]
    assert r["panel"]["searches"] == 12   # the root and one per segment
    assert {"photo_pose.auto_map", "photo_pose.load_map", "photo_pose.save_map"} <= set(r["panel"]["operators"])
    for key, expected_root in (("mixamo", "mixamorig:Hips"), ("rigify_generated", "torso")):
        series = r["series"][key]
        assert series["code"] == 0, series["stderr"]
        assert series["keys_per_curve"] == [48]
        assert set(series["keyed"]) == set(EXPECTED[key][0].values()) | {expected_root}
        assert series["direction_deg"] <= 0.01, (key, series["direction_deg"])
    assert r["series"]["mixamo"]["position"] < 1e-3
    assert r["series"]["constraint_code"] == 0
    assert "'mixamorig:LeftForeArm' has constraints (COPY_ROTATION)" in r["series"]["constraint_stderr"]

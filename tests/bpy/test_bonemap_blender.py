"""Driving characters inside real Blender builds (bpy 4.2 LTS, 4.5 LTS and 5.0): every layout onto
every rig family, characters of other sizes and proportions, presets, warnings, series.

Runs ``tests/blender/e2e_bonemap.py`` in each bpy venv of ``tools/setup.sh``.  Rigs: the extension's
generated humanoid, Rigify's human metarig and a rig Rigify generates from it headless, and
Mixamo-named armatures built in the test (0.5x, 1x and 3x human size, one with 0.6x legs).  Undo
needs a window: bpy as a module has none.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from helpers import BPY_PYTHONS as PYTHONS, ROOT

LIMBS = {"left_forearm", "left_upper_arm", "right_forearm", "right_upper_arm", "left_thigh", "left_foreleg",
         "right_thigh", "right_foreleg", "spine"}
LIMB_BONES = {
    "rigify_metarig": {"left_forearm": "forearm.L", "left_upper_arm": "upper_arm.L", "right_forearm": "forearm.R",
                       "right_upper_arm": "upper_arm.R", "left_thigh": "thigh.L", "left_foreleg": "shin.L",
                       "right_thigh": "thigh.R", "right_foreleg": "shin.R", "spine": "spine.001"},
    "rigify_generated": {"left_forearm": "forearm_fk.L", "left_upper_arm": "upper_arm_fk.L",
                         "right_forearm": "forearm_fk.R", "right_upper_arm": "upper_arm_fk.R",
                         "left_thigh": "thigh_fk.L", "left_foreleg": "shin_fk.L", "right_thigh": "thigh_fk.R",
                         "right_foreleg": "shin_fk.R", "spine": "spine_fk.002"},
    "mixamo": {"left_forearm": "mixamorig:LeftForeArm", "left_upper_arm": "mixamorig:LeftArm",
               "right_forearm": "mixamorig:RightForeArm", "right_upper_arm": "mixamorig:RightArm",
               "left_thigh": "mixamorig:LeftUpLeg", "left_foreleg": "mixamorig:LeftLeg",
               "right_thigh": "mixamorig:RightUpLeg", "right_foreleg": "mixamorig:RightLeg",
               "spine": "mixamorig:Spine"},
    "generated": {s: s for s in LIMBS},
}
ROOTS = {"rigify_metarig": "spine", "rigify_generated": "torso", "mixamo": "mixamorig:Hips", "generated": "hips"}
CHAINS = {"rigify_metarig": {"spine": "spine.002, spine.003", "head": "spine.005, spine.006"},
          "mixamo": {"spine": "mixamorig:Spine1, mixamorig:Spine2", "head": "mixamorig:Head"},
          "rigify_generated": {}, "generated": {"head": "head"}}
#: Which human parts each layout has keypoints for (driven), the others are kept at rest.
FACE = {"taylor_human": False, "body25": True, "coco17": True, "mediapipe_pose": True}
TOES = {"taylor_human": False, "body25": True, "coco17": False, "mediapipe_pose": True}
#: Rigs with the layout's proportions land every joint on its marker: the generated humanoid (made
#: from the layout) and the Mixamo rig (built with taylor_human's); the metarig and Rigify's rig
#: have their own proportions, so they are posed by direction and sized to the photo, not in register.
IN_REGISTER = {("generated", layout) for layout in FACE} | {("mixamo", "taylor_human")}


@pytest.mark.parametrize("python", PYTHONS or [None], ids=lambda p: Path(p).parent.parent.name if p else "none")
def test_bone_maps_end_to_end(python, extension_zip, tmp_path):
    if python is None:
        pytest.skip("no bpy venv configured (PHOTOPOSE_BPY_PYTHONS): run the suite with tools/test.sh")
    out = subprocess.run([python, str(ROOT / "tests" / "blender" / "e2e_bonemap.py"), str(extension_zip),
                          str(tmp_path), str(ROOT / "samples" / "taylor_pose.json"), str(ROOT / "samples" / "walk")],
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "Traceback" not in out.stderr, out.stderr[-3000:]
    r = json.loads(next(l for l in out.stdout.splitlines() if l.startswith("RESULT "))[len("RESULT "):])
    assert r["rigify_enabled"] and r["rigify_generate"] == ["FINISHED"]   # Rigify generates headless
    assert set(r["layouts"]) == set(FACE)
    for layout, entry in r["layouts"].items():
        assert entry["add_photo"][0] == entry["import"][0] == entry["create_rig"][0] == ["FINISHED"], layout
        for key in LIMB_BONES:
            rig = entry[key]
            where = (layout, key)
            assert rig["auto_map"][0] == ["FINISHED"], (where, rig["auto_map"])
            assert rig["family"] == key and rig["root"] == ROOTS[key], where
            assert {p: b for p, b in rig["bones"].items() if p in LIMBS} == LIMB_BONES[key], where
            assert rig["chains"] == CHAINS[key], (where, rig["chains"])
            assert rig["warnings"] == [] and rig["status"] == "", (where, rig["warnings"], rig["status"])
            # every driven bone points (or turns) exactly as reconstructed, also after a slider move
            assert max(rig["point_deg"], rig["frame_deg"], rig["slider_deg"]) <= 0.01, (where, rig)
            assert rig["rest_ok"], where                          # parts without keypoints stay at rest
            assert ("head" in rig["driven"]) == FACE[layout] and ("left_foot" in rig["driven"]) == TOES[layout], where
            assert {"left_hand", "right_hand", "left_toes", "right_toes"} <= set(rig["at_rest"]), where
            clavicles = key != "rigify_generated"                  # Rigify's arms follow its chest
            assert ("left_clavicle" in rig["driven"]) == clavicles, where
            if (key, layout) in IN_REGISTER:
                assert rig["reprojection_px"] < 1.0, (where, rig["reprojection_px"])
    # characters of other sizes stand in register; one with short legs keeps its torso and arms there
    for key in ("0.5x", "1x", "3x", "0.6x legs"):
        sized = r["sizes"][key]
        assert sized["auto_map"][0] == ["FINISHED"] and max(sized["point_deg"], sized["frame_deg"]) <= 0.01, key
        assert sized["upper_body_px"] < 1.0, (key, sized)
        if key != "0.6x legs":
            assert sized["reprojection_px"] < 1.0, (key, sized)
    assert [round(r["sizes"][k]["height"], 3) for k in ("0.5x", "1x", "3x")] == [0.9, 1.8, 5.4]
    assert r["sizes"]["0.6x legs"]["legs_px"] > 10      # the legs are shorter: posed by direction, not stretched
    assert "is 5.4 m tall for this model: the photo is scaled to it" in r["sizes"]["3x"]["rig_size"]
    assert r["save_map"][0] == ["FINISHED"] and r["preset_in_user_folder"]
    assert r["preset_spine"] == ["mixamorig:Spine", "mixamorig:Spine1", "mixamorig:Spine2"]   # a chain in JSON
    assert r["bad_name"][0] == ["ERROR"] and "plain file name" in r["bad_name"][1]
    assert r["clear_map"][0] == ["FINISHED"] and r["cleared"]
    assert r["load_map"][0] == ["FINISHED"] and r["round_trip"]
    assert r["missing_bones"][0] == ["ERROR"]
    assert "'mixamorig:LeftElbow', 'mixamorig:RightThigh'" in r["missing_bones"][1] and r["missing_unchanged"]
    assert "'mixamorig:Spine2' is not a child of 'mixamorig:Spine'" in r["bad_chain_status"]
    assert r["good_chain_status"] == ""
    warnings = " | ".join(r["warnings"])
    assert "non-uniform scale" in warnings and "'mixamorig:LeftForeArm' has constraints (COPY_ROTATION)" in warnings
    assert "'mixamorig:LeftForeArm' (left_forearm) is" in warnings and "fight the pose" in warnings
    assert r["panel"]["ok"], r["panel"]
    assert r["panel"]["searches"] == 1 + 11 + 9    # the root, taylor_human's 11 segments and 9 human parts
    labels = " ".join(r["panel"]["labels"])
    assert "Lengths: preset table of 'taylor_human'" in labels and "bone lengths never enter the solve" in labels
    assert {"photo_pose.auto_map", "photo_pose.load_map", "photo_pose.save_map"} <= set(r["panel"]["operators"])
    series = r["series"]
    for key, root in (("mixamo", "mixamorig:Hips"), ("rigify_generated", "torso"), ("metarig_body25", "spine"),
                      ("mixamo_body25", "mixamorig:Hips")):
        entry = series[key]
        assert entry["code"] == 0, entry["stderr"]
        assert entry["keys_per_curve"] == [48] and root in entry["keyed"], key
        assert max(entry["point_deg"], entry["frame_deg"]) <= 0.01 and entry["rest_ok"], (key, entry)
    assert {"spine.004", "spine.005", "spine.006", "foot.L", "shoulder.L"} <= set(series["metarig_body25"]["keyed"])
    assert series["constraint_code"] == 0
    assert "'mixamorig:LeftForeArm' has constraints (COPY_ROTATION)" in series["constraint_stderr"]
    # --map auto goes on when the limbs map (warning about the rest) and refuses a rig without a forearm
    assert series["headless"]["code"] == 0 and "no bone found for head; those bones stay at rest" in series["headless"]["stderr"]
    assert series["armless"]["code"] == 2 and "no bone found for right_forearm" in series["armless"]["stderr"]
    assert "the limbs must map" in series["armless"]["stderr"]

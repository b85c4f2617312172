"""The assertions on the reports (``RESULT {...}`` lines) of the in-Blender scripts in ``tests/blender``,
shared by the bpy tier (``tests/bpy``: Blender as a Python module) and the real-Blender tier
(``tests/real_blender``: Debian Blender binaries): the same checks for any Blender build."""

from __future__ import annotations

import numpy as np
import pytest

import core


#: The generated humanoid keyed from taylor_human: a quaternion for each driven bone (hips, spine,
#: two clavicles, four arm and four leg bones) and a location for the unconnected hips and thighs;
#: the head, neck, hands, feet and toes have no keypoints and stay at rest, unkeyed.
HUMANOID_CURVES = 12 * 4 + 3 * 3
#: Its bones: hips, spine, neck, head, and per side clavicle, upper arm, forearm, hand, thigh,
#: foreleg, foot, toes.
HUMANOID_BONES = 4 + 2 * 8


def check_single_photo(r: dict) -> None:
    """The assertions on ``tests/blender/e2e_single_photo.py``'s report (any Blender build)."""
    model = core.load_model("taylor_human")

    assert r["bad_photo"][0] == ["ERROR"] and "not an image" in r["bad_photo"][1]
    assert r["bad_photo_objects_unchanged"]
    assert r["add_photo"] == (["FINISHED"], "") or r["add_photo"] == [["FINISHED"], ""]
    assert r["photo_is_image_empty"] and r["scene_camera"]
    assert r["import"][0] == ["FINISHED"]
    assert r["markers"] == sorted(model.observed)
    assert r["marker_pixel_error"] < 1e-3   # object locations are float32 in Blender
    tool = r["tool"]
    assert tool["steps"] == ["RUNNING", "RUNNING", "RUNNING", "PASS", "RUNNING"]
    assert tool["index_after_back"] == 1                      # Ctrl+Z stepped back over the skip
    assert tool["first_moved"] == pytest.approx([10.0, 20.0], abs=1e-3)
    assert tool["second_restored"]                            # the skipped joint's marker is back
    assert "left elbow" in tool["header"] and "(2/12)" in tool["header"]
    assert tool["esc"] == "CANCELLED" and tool["esc_restored"]
    assert tool["enter"] == "FINISHED" and tool["skipped_has_no_marker"] and tool["click_error_px"] < 1e-3
    assert r["bad_import"][0] == ["ERROR"] and "left_tail" in r["bad_import"][1]
    assert r["bad_import_unchanged"]
    assert r["bad_near_import"][0] == ["ERROR"] and "left_forearm" in r["bad_near_import"][1]
    assert r["bad_near_unchanged"]
    assert r["off_photo_import"][0] == ["ERROR"] and "'left_hand' is off the photo" in r["off_photo_import"][1]
    assert r["off_photo_unchanged"]
    assert r["off_photo_marker"][0] == ["ERROR"] and "'left_hand' is off the photo" in r["off_photo_marker"][1]
    assert r["auto_near"][0] == ["FINISHED"] and r["create_rig"][0] == ["FINISHED"]
    for key in ("at_s_min", "at_1.3", "after_flip", "after_reload"):
        shape_error, reprojection_px = r[key]
        assert shape_error < 1e-4, key        # rig joints = core reconstruction, to 1e-4 of the height
        assert reprojection_px < 0.5, key     # through the matched camera onto the markers
    assert r["slider_moved_rig"] > 1e-3
    assert r["clamped_s"] == pytest.approx(r["s_min"]) and "s_min" in r["clamp_status"]
    assert r["ranked_next"][0] == ["FINISHED"] and r["flip"][0] == ["FINISHED"]
    assert r["from_height"][0] == ["FINISHED"] and r["s_from_height"] == pytest.approx(900.0 / 70, rel=1e-6)
    assert r["too_short"][0] == ["ERROR"] and "below s_min" in r["too_short"][1]
    assert r["s_after_too_short"] == pytest.approx(r["s_from_height"])      # left as it was
    # an edited length changes the reconstruction, not the rig: it is posed by direction
    assert r["edited_status"] == "" and r["edited_solve_matches"] and r["edited_direction_deg"] < 0.01
    assert r["restored_status"] == ""
    assert r["solve_scale"][0] == ["FINISHED"]
    assert r["solved_s"] == pytest.approx(6.0, rel=1e-3)           # the sample's true scale
    assert r["minima"][0][1] <= min(res for _, res in r["minima"])  # best first
    assert r["use_last"][0] == ["FINISHED"] and r["s_after_use_last"] == pytest.approx(r["minima"][-1][0], rel=1e-6)
    assert r["remove_constraint"][0] == ["FINISHED"] and r["constraints_left"] == 1
    assert r["bad_constraint"][0] == ["ERROR"] and "left_tail" in r["bad_constraint"][1]
    assert r["bad_model"][0] == ["ERROR"] and "'c'" in r["bad_model"][1] and r["bad_model_unchanged"]
    assert r["load_model"][0] == ["FINISHED"] and r["custom_lengths"] == [17.0, 15.0, 17.0]
    assert r["import_custom"][0] == ["FINISHED"]
    assert r["custom_rig_status"] == "" and r["custom_direction_deg"] < 0.01, r["custom_rig_status"]
    assert r["panel"]["ok"], r["panel"]
    # the near-end list shows each segment's confidence (as the core computes it) and what to check first
    conf = r["confidence"]
    assert set(conf["shown"]) == {seg.name for seg in model.tree}
    for name, value in conf["core"].items():   # the markers are float32: the photo's pixels to ~1e-4 px
        assert abs(conf["shown"][name] - value) < 1e-3, (name, conf["shown"][name], value)
    assert conf["check_first"] == conf["core_check_first"]
    percents = [label for label in r["panel"]["labels"] if label.endswith("%")]
    assert len(percents) == len(model.tree)
    assert any(label.startswith("Check first: ") or label.startswith("Every clearly foreshortened")
               for label in r["panel"]["labels"])
    assert set(r["panel"]["operators"]) >= {
        "photo_pose.add_photo", "photo_pose.place_joints", "photo_pose.import_keypoints",
        "photo_pose.auto_near_ends", "photo_pose.ranked_near_ends", "photo_pose.flip_near_end",
        "photo_pose.reset_scale", "photo_pose.scale_from_height", "photo_pose.solve_scale",
        "photo_pose.use_minimum", "photo_pose.create_rig", "photo_pose.load_model"}
    assert r["panel"]["lists"] == ["PHOTOPOSE_UL_constraints", "PHOTOPOSE_UL_segments"]
    assert r["ghost"] == {"lines": 1, "hand_moves": True, "elbow_stays": True}
    assert r["ghost_spine_lines"] >= 5          # the spine carries the shoulders, both arms
    inset = r["inset"]                         # the side-view inset (#14)
    joints = r["joint_overlay"]                # markers ringed by side, names, the hidden elbow (#14)
    assert "left elbow (hidden)" in joints["labels"] and "left hand" in joints["labels"]
    assert len(joints["labels"]) == 12 and joints["rings"] == 11 * 20     # 11 markers, 20 lines a ring
    assert joints["left"] != joints["right"] != joints["middle"] != joints["left"]
    for side in ("left", "right"):
        assert joints[side] + [] in [list(c) for c in joints["colours"]]
    # the hidden elbow lies on the photo between the marked shoulder and hand (inferred, not invented)
    lo = [min(a, b) - 80 for a, b in zip(joints["shoulder_px"], joints["hand_px"])]
    hi = [max(a, b) + 80 for a, b in zip(joints["shoulder_px"], joints["hand_px"])]
    assert all(l <= e <= h for l, e, h in zip(lo, joints["elbow_px"], hi)), joints
    assert inset["flipped"] == ["left_forearm"] and r["flip_selected"][0] == ["FINISHED"]
    for drawn in (inset["before"], inset["after"]):
        assert drawn["inside"] and inset["ghost_colour"] in drawn["colours"]
        assert inset["selected_colour"] in drawn["colours"]
        assert drawn["texts"][1] == "F flips left forearm"
    assert inset["before"]["points"] != inset["after"]["points"]   # the flip changes the side view
    assert r["inset_back"]                                         # flipping back restores it
    assert r["flip_nothing_selected"][0] == ["ERROR"] and "no segment selected" in r["flip_nothing_selected"][1]
    assert r["inset_nothing_selected"]
    moved = r["marker_moved"]                    # a marker moved by hand re-poses live (#14)
    assert max(abs(a - b) for a, b in zip(moved["hand_px"], moved["want"])) < 0.5, moved
    assert moved["status"] == "left hand moved: posed again", moved
    assert moved["unselected_ignored"] == moved["hand_px"]          # not the user's move: left alone
    assert max(abs(a - b) for a, b in zip(moved["back_px"], moved["want"])) > 10, moved
    assert r["ruler_refused"][0] == ["ERROR"] and "0.2 px apart" in r["ruler_refused"][1]
    assert r["ruler_refused_kept_s"]
    assert r["ruler"][0] == ["FINISHED"] and not r["ruler_left_behind"]
    assert r["ruler_s"][0] == pytest.approx(r["ruler_s"][1], rel=1e-5)        # s from the measured height
    assert r["ruler_height_px"] == pytest.approx(r["ruler_want_px"], rel=1e-6)   # kept for the series
    assert r["hidden_elbow_solve"][0] == ["FINISHED"]
    assert r["rig_deleted"] == {"pointer_cleared": True, "solve": ["FINISHED"]}
    assert r["missing_photo"][0] == ["ERROR"] and "photo.png" in r["missing_photo"][1]
    assert r["missing_photo_unchanged"]
    assert r["second_photo"][0] == ["FINISHED"] and r["second_import"][0] == ["FINISHED"]
    assert r["figures"] == {"count": 2, "active": 1, "second_has_own_photo": True, "first_untouched": True}
    assert r["reload"] == {"photo": True, "markers": sorted(model.observed), "near": True, "s": True, "rig": True}
    # a model without body roles: one bone per segment, on its markers
    animal = r["animal"]
    assert animal["add_photo"] == animal["import"] == animal["auto_near"] == ["FINISHED"], animal
    assert animal["create_rig"][0] == ["FINISHED"] and animal["bones"] and not animal["humanoid"], animal
    assert animal["reprojection_px"] < 0.5, animal


#: The walk sample's accuracy through the batch's pipeline, measured (tests/blender/e2e_series.py)
WALK_RMS_CM = 11.871
WALK_NEAR_ACCURACY = 406 / 528


def check_series(r: dict) -> None:
    """The assertions on ``tests/blender/e2e_series.py``'s report (any Blender build)."""
    assert r["batch_code"] == 0 and r["batch_files"] == [True, True, True]
    # the batch says what the humanoid keeps at rest for want of keypoints (taylor_human has none of them)
    assert "photo_pose: rig 'PhotoPoseRig' keeps at rest: head, left hand, right hand, left foot" in r["batch_stdout"]
    # the summary counts the flagged frames and those with near ends to check, as the core flags them
    assert f"{r['flagged_frames']} frames flagged ({r['uncertain_frames']} with near ends to check)" \
        in r["batch_summary"], r["batch_summary"]
    assert 0 < r["uncertain_frames"] <= r["flagged_frames"]
    assert r["curves"] == HUMANOID_CURVES
    assert r["keys_per_curve"] == [48] and r["key_frames"] == [1.0, 48.0] and r["fps"] == 24
    assert r["direction_error_deg"] < 0.05          # float32 keys; the solve itself is exact
    # sign-continuous and smooth: a walk turns no bone by more than ~55 degrees between frames
    # (measured worst dot 0.889); a sign fix that flips every other key gives about -0.9
    assert r["worst_quaternion_dot"] > 0.85, r["worst_quaternion_dot"]
    # a whole turn on the spot, 10 degrees a frame: consecutive keys 5 degrees apart in quaternion
    # space (dot cos 5 deg = 0.996), never the sign flip raw quaternions have past 180 degrees
    assert r["spin_worst_quaternion_dot"] > 0.99, r["spin_worst_quaternion_dot"]
    # no NaN reaches a key: a solved series with one is refused before the rig, naming its frame
    assert r["nan_refused"].startswith("frame 7: the solve gave a non-finite joint") and r["nan_scene_unchanged"], r
    # (the posing refuses non-finite targets itself, before a key is written)
    assert "targets contain NaN or infinite coordinates" in r["nan_targets_refused"] and r["nan_targets_unkeyed"], r
    assert r["bvh_frames"] == 48 and r["bvh_vs_rig_deg"] < 0.05   # the BVH carries the rig's motion
    # a conventional hierarchy for retargeting: one root at the hips, position channels there only
    assert r["bvh_root"] == "hips" and r["bvh_roots"] == 1 and r["bvh_position_channels"] == ["hips"]
    # and read back by Blender's own importers, BVH and FBX, the motion is the keyed rig's
    assert r["bvh_imported_vs_rig_deg"] < 0.05 and r["fbx_imported_vs_rig_deg"] < 0.05, r
    parents = r["bvh_parents"]
    for child, parent in (("spine", "hips"), ("neck", "spine"), ("head", "neck"), ("left_clavicle", "spine"),
                          ("left_upper_arm", "left_clavicle"), ("left_hand", "left_forearm"),
                          ("left_thigh", "hips"), ("left_foreleg", "left_thigh"), ("left_foot", "left_foreleg"),
                          ("left_toes", "left_foot"), ("right_toes", "right_foot")):
        assert parents[child] == parent, (child, parents.get(child))
    assert r["inferred"] == ["left_elbow"]          # the sample's one undetected keypoint
    # the walk's accuracy against its truth, as measured (bpy 4.2/4.5/5.0.1, numpy 1.26.4: 11.87 cm,
    # 76.9% of 528 segment-frames): a change of the solve, the prior or the pipeline moves them; if
    # it is an improvement, measure again and update these figures
    assert r["rms_cm"] == pytest.approx(WALK_RMS_CM, abs=0.05), r["rms_cm"]
    assert r["near_accuracy"] == pytest.approx(WALK_NEAR_ACCURACY, abs=1.5 / 528), r["near_accuracy"]
    v = r["variants"]
    assert all(x["code"] == 0 for x in v.values())
    free, ground, fixed, smooth = (np.array(v[k]["root"]) for k in ("free", "ground", "fixed", "smooth"))
    assert np.ptp(free, axis=0).max() > 0.01                  # the root follows the pelvis across the photo
    assert np.ptp(fixed, axis=0).max() < 1e-4                 # --no-root-motion keeps it in place
    np.testing.assert_allclose(v["ground"]["low"], 0.0, atol=1e-4)   # --ground: lowest joint on z = 0
    assert np.ptp(v["free"]["low"]) > 1e-3                    # (without it the lowest joint moves)
    assert 0 < np.abs(smooth - free).max() < 0.2              # smoothing changes the motion, a little
    assert r["rebake_code"] == 0 and r["rebake_keys_per_curve"] == [48] and r["rebake_rigs"] == ["PhotoPoseRig"]
    bad = r["bad"]
    assert all(code == 2 for code, _ in bad.values()), bad
    assert "walk_000000000001_keypoints.json: line 1, column 58" in bad["truncated"][1]
    assert "nowhere" in bad["missing"][1] and "'octopus'" in bad["bad_model"][1]
    assert "--rig Nope" in bad["bad_rig"][1] and "--out" in bad["bad_out"][1]
    assert "--frobnicate" in bad["bad_option"][1] and "below s_min" in bad["bad_scale"][1]
    # refused options with --out, --bvh and --fbx all given, over existing files: exit 2 with one
    # error line naming the option, every output byte-identical, nothing new, the scene as it was
    # 22 bad options; 10 outputs that are inputs, each other, no file or claimed, and a size missing
    assert len(r["refused"]) == 32, sorted(r["refused"])
    for name, case in r["refused"].items():
        assert case["code"] == 2, (name, case)
        assert len(case["lines"]) == 1 and case["lines"][0].startswith("photo_pose: error:"), (name, case)
        assert case["names"] in case["lines"][0], (name, case)
        assert case["files_unchanged"] and case["scene_unchanged"], (name, case)
    assert r["skip_code"] == 0 and "skipped" in r["skip_stderr"] and "walk_000000000001" in r["skip_stderr"]
    assert r["rebaked_range"] == [1.0, 3.0] and r["keys_kept_outside_range"]
    assert r["cancel_code"] == 130 and "nothing was written" in r["cancel_message"]
    assert not r["cancel_wrote"] and r["cancel_scene_unchanged"]
    assert r["help_code"] == 0
    ui = r["ui"]
    assert ui["scrub_confidence"] and ui["scrub_confidence_differs"]
    for key in ("add_photo", "import", "bake", "flip", "rebake", "export_bvh", "export_fbx", "jump"):
        assert ui[key][0] == ["FINISHED"], (key, ui[key])
    assert ui["frame_range"] == [1, 48] and ui["photos"] == 48 and ui["photo_at_11"] == "walk_000000000010.png"
    # a flip on a baked frame (#14): keyed at once on that frame only (no smoothing), the status
    # says so, scrubbing keeps it there and plays those keys; flipping back restores the old keys
    assert ui["flip_hint"] == "keyed again at once: scene frame 11 (1 set by hand on keypoint frame 10)"
    assert ui["flip_keyed_frames"] == [11]
    assert ui["flip_kept_on_scrub"] and ui["flip_pose_is_the_keys"] < 1e-4
    assert ui["flip_back_overrides"] == 0 and ui["flip_back_keys"] == []
    assert ui["flip_back_hint"] == "keyed again at once: scene frame 11 (the series' own choice)"
    # a scale change on a baked frame: keyed at once, the photo unchanged, every frame in register
    edit = ui["s_edit"]
    assert edit["photo_kept"] and edit["photo_kept_after_scrub"], edit
    assert edit["overrides"] == [[10, "near"], [10, "s"]] and edit["hint"].startswith("keyed again at once")
    assert edit["frame_31_px"] < 0.5, edit                # another frame: still on its markers
    assert ui["s_back_overrides"] == [[10, "near"]]
    assert ui["reset_on_baked"][0] == ["FINISHED"] and ui["reset_override_ok"]   # and the rebake below works
    assert ui["sign_jumps_after_edits"] == 0
    assert ui["override_flag_frames"] == [11]            # the flag stays on the frame flipped
    smooth = ui["smooth_edit"]                           # smoothing 2 frames: 3 sigma either side
    assert smooth["frames"] == list(range(15, 28)), smooth
    assert smooth["hint"] == "keyed again at once: scene frames 15-27 (1 set by hand on keypoint frame 20)", smooth
    assert smooth["sign_jumps"] == 0 and ui["rebake_after_smooth"][0] == ["FINISHED"]
    move = ui["marker_move"]                            # a marker corrected by hand on a baked frame
    assert max(abs(a - b) for a, b in zip(move["stored_px"], move["want_px"])) < 1e-3, move
    assert max(abs(a - b) for a, b in zip(move["kept_px"], move["want_px"])) < 1e-3, move
    assert move["keyed"] == [31] and move["status"].startswith("left hand moved: posed again; keyed again at once")
    assert ui["scrub_marker_error_px"] < 1e-3
    # the photos' EXIF lens: a perspective camera, and the baked rig on the keypoints through it
    assert ui["lens"].startswith("26 mm (35 mm equiv.), from the photo's EXIF") and ui["camera_type"] == "PERSP"
    assert ui["baked_through_lens_px"] < 0.5, ui["baked_through_lens_px"]
    assert ui["hidden_marker_hidden"] and ui["shown_again"] and ui["hidden_marker_inferred"]
    assert ui["rig_keys"] == [48] and ui["rebake_keys"] == [48] and ui["flags"] >= 1
    assert ui["overrides"] == [[10, "near", ui["flipped_segment"], ui["overrides"][0][3]]]
    assert ui["override_kept"]
    assert ui["exported"] == [True, True]
    assert ui["bad_import"][0] == ["ERROR"] and "line 1, column 58" in ui["bad_import"][1]
    assert ui["bad_import_unchanged"]
    assert ui["gap_import"][0] == ["FINISHED"] and ui["gap_bake"][0] == ["FINISHED"]
    assert ui["gap_shown"] == {"3": 12, "5": 0, "9": 12}      # frames 4-8 have no keypoints
    assert ui["gap_keys"] == [1.0, 2.0, 3.0, 9.0, 10.0]       # keyed where there is data only
    assert ui["count_mismatch"][0] == ["ERROR"] and "48 photos" in ui["count_mismatch"][1]
    assert "3 frames" in ui["count_mismatch"][1] and ui["count_mismatch_unchanged"]
    assert ui["tracks"][0] == ["FINISHED"]    # the "tail_tip" track (no such joint) is only a warning
    assert ui["tracks_frames"] == [1, 2, 3, 4, 5] and ui["tracks_pixel_error"] < 1e-3
    assert ui["no_clip"][0] == ["ERROR"] and "'Nope'" in ui["no_clip"][1]
    assert ui["movie_photo"][0] == ["FINISHED"] and ui["movie_source"] == ["MOVIE", 48]
    assert ui["movie_import"][0] == ["FINISHED"]
    assert ui["movie_user"] == [11, 10, True]       # scene frame 11 shows keypoint frame 10's movie frame
    assert ui["movie_too_long"][0] == ["ERROR"] and "keypoint frame 60" in ui["movie_too_long"][1]
    assert "48 frames" in ui["movie_too_long"][1]
    assert ui["reload"]["frames"] == 48 and ui["reload"]["marker_error_px"] < 1e-3
    assert ui["reload"]["overrides"] == 2 and ui["reload"]["keys"] == [48]   # frames 10 and 20


# ------------------------------------------------------------------ tests/blender/e2e_bonemap.py
LIMBS = {"left_forearm", "left_upper_arm", "right_forearm", "right_upper_arm", "left_thigh", "left_foreleg",
         "right_thigh", "right_foreleg", "spine"}
def _sided(template: dict[str, str], left: str, right: str) -> dict[str, str]:
    """``{part: bone}`` for both sides from ``{part without side: bone with {side}}``."""
    return {f"{name}_{part}": bone.format(side=side) for part, bone in template.items()
            for name, side in (("left", left), ("right", right))}


#: Every part's bone on each rig family, written out from the family's own naming (independent of
#: the detector): limbs, clavicles, hands, feet, toes, the spine's and the head's first bone.
FULL_BONES = {
    "rigify_metarig": {"spine": "spine.001", "head": "spine.004", **_sided(
        {"clavicle": "shoulder.{side}", "upper_arm": "upper_arm.{side}", "forearm": "forearm.{side}",
         "hand": "hand.{side}", "thigh": "thigh.{side}", "foreleg": "shin.{side}", "foot": "foot.{side}",
         "toes": "toe.{side}"}, "L", "R")},
    # Rigify's generated rig: the FK controls; no clavicles (its arms follow the chest)
    "rigify_generated": {"spine": "spine_fk.002", "head": "head", **_sided(
        {"upper_arm": "upper_arm_fk.{side}", "forearm": "forearm_fk.{side}", "hand": "hand_fk.{side}",
         "thigh": "thigh_fk.{side}", "foreleg": "shin_fk.{side}", "foot": "foot_fk.{side}",
         "toes": "toe_fk.{side}"}, "L", "R")},
    "mixamo": {"spine": "mixamorig:Spine", "head": "mixamorig:Neck", **_sided(
        {"clavicle": "mixamorig:{side}Shoulder", "upper_arm": "mixamorig:{side}Arm",
         "forearm": "mixamorig:{side}ForeArm", "hand": "mixamorig:{side}Hand", "thigh": "mixamorig:{side}UpLeg",
         "foreleg": "mixamorig:{side}Leg", "foot": "mixamorig:{side}Foot", "toes": "mixamorig:{side}ToeBase"},
        "Left", "Right")},
    "generated": {"spine": "spine", "head": "neck", **{f"{side}_{part}": f"{side}_{part}" for side in ("left", "right")
                                                      for part in ("clavicle", "upper_arm", "forearm", "hand", "thigh",
                                                                   "foreleg", "foot", "toes")}},
}

ROOTS = {"rigify_metarig": "spine", "rigify_generated": "torso", "mixamo": "mixamorig:Hips", "generated": "hips"}
CHAINS = {"rigify_metarig": {"spine": "spine.002, spine.003", "head": "spine.005, spine.006"},
          "mixamo": {"spine": "mixamorig:Spine1, mixamorig:Spine2", "head": "mixamorig:Head"},
          "rigify_generated": {}, "generated": {"head": "head"}}
#: Which human parts each layout has keypoints for (driven), the others are kept at rest.
FACE = {"taylor_human": False, "body25": True, "coco17": True, "mediapipe_pose": True}
TOES = {"taylor_human": False, "body25": True, "coco17": False, "mediapipe_pose": True}
HANDS = {"taylor_human": False, "body25": False, "coco17": False, "mediapipe_pose": True}
#: Rigs with the layout's proportions land every joint on its marker: the generated humanoid (made
#: from the layout) and the Mixamo rig (built with taylor_human's); the metarig and Rigify's rig
#: have their own proportions, so they are posed by direction and sized to the photo, not in register.
IN_REGISTER = {("generated", layout) for layout in FACE} | {("mixamo", "taylor_human")}



def check_bone_maps(r: dict) -> None:
    """The assertions on ``tests/blender/e2e_bonemap.py``'s report (any Blender build)."""
    assert r["rigify_enabled"] and r["rigify_generate"] == ["FINISHED"]   # Rigify generates headless
    assert set(r["layouts"]) == set(FACE)
    for layout, entry in r["layouts"].items():
        assert entry["add_photo"][0] == entry["import"][0] == entry["create_rig"][0] == ["FINISHED"], layout
        for key in FULL_BONES:
            rig = entry[key]
            where = (layout, key)
            assert rig["auto_map"][0] == ["FINISHED"], (where, rig["auto_map"])
            assert rig["family"] == key and rig["root"] == ROOTS[key], where
            assert rig["bones"] == FULL_BONES[key], (where, rig["bones"])     # every part, not only limbs
            assert rig["chains"] == CHAINS[key], (where, rig["chains"])
            assert rig["warnings"] == [] and rig["status"] == "", (where, rig["warnings"], rig["status"])
            # every driven bone points (or turns) exactly as reconstructed, also after a slider move
            assert max(rig["point_deg"], rig["frame_deg"], rig["slider_deg"]) <= 0.01, (where, rig)
            assert rig["rest_ok"], where                          # parts without keypoints stay at rest
            assert ("head" in rig["driven"]) == FACE[layout] and ("left_foot" in rig["driven"]) == TOES[layout], where
            assert {"left_toes", "right_toes"} <= set(rig["at_rest"]), where
            assert ("left_hand" in rig["driven"]) == HANDS[layout], where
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
    # Auto-Map says when it changes Height (#14: it changed silently)
    assert r["sizes"]["3x"]["rig_size"].startswith("Height ") and " m -> 5.4 m: " in r["sizes"]["3x"]["rig_size"]
    assert r["save_map"][0] == ["FINISHED"] and r["preset_in_user_folder"]
    assert r["preset_spine"] == ["mixamorig:Spine", "mixamorig:Spine1", "mixamorig:Spine2"]   # a chain in JSON
    assert r["bad_name"][0] == ["ERROR"] and "plain file name" in r["bad_name"][1]
    assert r["clear_map"][0] == ["FINISHED"] and r["cleared"]
    assert r["load_map"][0] == ["FINISHED"] and r["round_trip"]
    assert r["missing_bones"][0] == ["ERROR"]
    assert "'mixamorig:LeftElbow', 'mixamorig:RightThigh'" in r["missing_bones"][1] and r["missing_unchanged"]
    assert "'mixamorig:Spine2' is not a child of 'mixamorig:Spine'" in r["bad_chain_status"]
    assert r["good_chain_status"] == ""
    assert r["recreate"][0] == ["FINISHED"] and "kept" not in r["recreate"][1]
    assert r["recreated"]["map_cleared"] and r["recreated"]["humanoid"] and r["recreated"]["status"] == ""
    assert r["recreated"]["in_register"] < 1.0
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
                      ("mixamo_body25", "mixamorig:Hips"), ("rigify_generated_coco17", "torso"),
                      ("metarig_mediapipe", "spine")):
        entry = series[key]
        assert entry["code"] == 0, entry["stderr"]
        assert entry["keys_per_curve"] == [48] and root in entry["keyed"], key
        assert max(entry["point_deg"], entry["frame_deg"]) <= 0.01 and entry["rest_ok"], (key, entry)
    assert {"spine.004", "spine.005", "spine.006", "foot.L", "shoulder.L"} <= set(series["metarig_body25"]["keyed"])
    assert {"hand.L", "hand.R", "foot.L"} <= set(series["metarig_mediapipe"]["keyed"])     # MediaPipe's hands
    assert series["constraint_code"] == 0
    assert "'mixamorig:LeftForeArm' has constraints (COPY_ROTATION)" in series["constraint_stderr"]
    # --map auto goes on when the limbs map (warning about the rest) and refuses a rig without a forearm
    assert series["headless"]["code"] == 0 and "no bone found for head; those bones stay at rest" in series["headless"]["stderr"]
    assert series["armless"]["code"] == 2 and "no bone found for right_forearm" in series["armless"]["stderr"]
    assert "the limbs must map" in series["armless"]["stderr"]


def check_camera(r: dict) -> None:
    """tests/blender/e2e_camera.py: the photo's EXIF lens, the perspective camera, the rig through it."""
    assert r["install"] == ["FINISHED"]
    assert r["add_photo"] == [["FINISHED"], ""]
    assert r["lens_read"].startswith("26 mm (35 mm equiv.), from the photo's EXIF")
    assert r["camera_type"] == "PERSP"
    assert r["camera_lens_mm"] == pytest.approx(r["expected_lens_mm"], rel=1e-6)
    for key in ("import", "auto_near", "create_rig", "flip", "hidden_hand", "broken_photo", "plain_photo"):
        assert r[key] == [["FINISHED"], ""], key
    assert r["reconstruction_focal"] == pytest.approx(26 / np.hypot(36, 24) * np.hypot(720, 1280), rel=1e-9)
    # the rig meets every marker through Blender's own perspective camera (the issue asks <= 0.5 px)
    for key in ("perspective_px", "after_flip_px", "slider_px", "typed_px", "hidden_px"):
        assert r[key] < 0.05, (key, r[key])
    assert r["ortho_camera"] == "ORTHO" and r["ortho_px"] < 0.05
    assert r["ortho_describe"].startswith("unknown: orthographic")
    assert r["typed_lens_mm"] == pytest.approx(50 / np.hypot(36, 24) * np.hypot(720, 1280) * 36 / 1280, rel=1e-6)
    assert r["back_to_photo_lens_mm"] == pytest.approx(r["expected_lens_mm"], rel=1e-6)
    # a damaged EXIF: the photo is added (image empty and camera), said, orthographic
    assert r["broken_objects_added"] == 2 and r["broken_camera"] == "ORTHO"
    assert "EXIF not read" in r["broken_describe"] and "CRC" in r["broken_describe"]
    assert "gives no focal length in its EXIF" in r["plain_describe"]
    # the batch: the lens from --photo's EXIF, perspective, root motion in depth (4.5 m -> 2.5 m)
    code, text = r["batch_photo"]
    assert code == 0, text
    assert "camera: 26 mm (35 mm equiv.), from the photo's EXIF: focal length 883 px on 720 x 1280" in text
    assert "lengths: the subject's, estimated from 30 frames" in text
    first, last = np.array(r["batch_root_first_last"])
    assert last[1] - first[1] == pytest.approx(-2.0, abs=0.05)        # toward the camera: -Y
    assert abs(last[0] - first[0]) < 0.05
    code, text = r["batch_ortho"]
    assert code == 0 and "camera: no lens given: scaled orthography" in text
    for key, words in (("batch_lens_no_size", "--lens 26: the image size is needed"),
                       ("batch_bad_lens", "--lens 26:abc: lens must be MM"),
                       ("batch_bad_focal", "--focal -5.0: must be a focal length in pixels"),
                       ("batch_both", "argument --lens: not allowed with argument --focal")):
        code, text = r[key]
        assert code == 2 and words in text and "Traceback" not in text, (key, text)


def detect_inputs(folder) -> dict:
    """The photos ``tests/blender/e2e_detect.py`` reads, by path: real photos from the test venv's packages
    (never copied into the repository), the repository's renders, and broken ones made here."""
    import os

    import matplotlib
    import skimage
    from PIL import Image

    hopper = os.path.join(os.path.dirname(matplotlib.__file__), "mpl-data", "sample_data", "grace_hopper.jpg")
    Image.new("RGB", (12, 12), (200, 100, 50)).save(os.path.join(folder, "tiny.png"))
    data = open(hopper, "rb").read()
    open(os.path.join(folder, "truncated.jpg"), "wb").write(data[: len(data) // 3])
    Image.open(hopper).convert("CMYK").save(os.path.join(folder, "cmyk.jpg"))
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    return {"hopper": hopper, "camera": os.path.join(os.path.dirname(skimage.__file__), "data", "camera.png"),
            "nobody": os.path.join(root, "samples", "taylor_pose.png"),
            "tiny": os.path.join(folder, "tiny.png"), "truncated": os.path.join(folder, "truncated.jpg"),
            "cmyk": os.path.join(folder, "cmyk.jpg"),
            "walk": [os.path.join(root, "samples", "walk", f"walk_{i:012d}.png") for i in range(12)]}


def _landmarks(entry: dict) -> dict[str, np.ndarray]:
    names = core.keypoints.layouts.layout("mediapipe_pose33").keypoints
    return {n: np.array(p[:2]) for n, p in zip(names, entry["landmarks"])}


def _distances(markers: dict, reference: dict) -> np.ndarray:
    return np.array([np.hypot(*(np.array(p) - reference[j])) for j, p in markers.items()])


def check_detect(r: dict, fixture: dict) -> None:
    """tests/blender/e2e_detect.py: Detect Joints against the real MediaPipe's landmarks, refusals, series, movie, batch."""
    import core.keypoints.layouts  # noqa: F401

    assert r["install"] == ["FINISHED"]
    photos = {e["path"].split("/")[-1]: e for e in fixture["photos"]}
    # a JPEG decoded by Blender: the markers where MediaPipe put the landmarks (Blender and Pillow decode alike)
    assert r["hopper_detect"] == [["FINISHED"], ""]
    hopper = _landmarks(photos["grace_hopper.jpg"])
    assert len(r["hopper_markers"]) >= 7          # head and shoulders; the rest is out of the photo (hidden)
    assert _distances(r["hopper_markers"], hopper).max() < 0.5
    visibility = dict(zip(core.keypoints.layouts.layout("mediapipe_pose33").keypoints,
                          np.array(photos["grace_hopper.jpg"]["landmarks"])[:, 3]))
    for joint, confidence in r["hopper_confidence"].items():   # each marker keeps the detector's confidence
        assert confidence == pytest.approx(visibility[joint], abs=0.01) and confidence >= 0.5, joint
    landmarks = np.array(photos["grace_hopper.jpg"]["landmarks"])
    seen = landmarks[landmarks[:, 3] >= 0.5, :2]            # the person's box: the landmarks seen
    assert np.allclose(r["hopper_box"][:4], [*seen.min(axis=0), *seen.max(axis=0)], atol=0.5)
    assert r["hopper_box"][4] > 0.5
    assert r["detect_undo_flag"]
    # refused: the scene is exactly as it was, and the message says why
    assert r["box_small"][0] == ["ERROR"] and "too small" in r["box_small"][1] and r["box_small_unchanged"]
    assert r["box_far"] == [["FINISHED"], ""]
    assert r["detect_in_far_box"][0] == ["ERROR"] and "inside the person box" in r["detect_in_far_box"][1]
    assert r["detect_in_far_box_unchanged"]
    assert r["box_around"] == [["FINISHED"], ""] and r["detect_in_box"] == [["FINISHED"], ""]
    assert _distances(r["box_markers"], hopper).mean() < 15      # the same person, from a box-cropped detection
    assert r["box_clear"] == [["FINISHED"], ""] and r["box_after_clear"] is None
    # the overlay draws both boxes on the photo: the drawn one (white) and the detected person's (green)
    (pick_colour, pick), (person_colour, person) = r["box_lines"]
    assert pick_colour[:3] == [1.0, 1.0, 1.0] and person_colour[1] > person_colour[0]
    assert np.allclose(pick, [[40, 60], [480, 60], [480, 600], [40, 600]], atol=1e-3)
    x0, y0, x1, y1 = r["box_person"][:4]
    assert np.allclose(person, [[x0, y0], [x1, y0], [x1, y1], [x0, y1]], atol=1e-3)
    for key, words in (("nobody", "no person found in 'taylor_pose.png'"), ("tiny", "too small to find a person"),
                       ("truncated", "no person found")):
        assert r[f"{key}_add"] == [["FINISHED"], ""], key
        assert r[f"{key}_detect"][0] == ["ERROR"] and words in r[f"{key}_detect"][1], (key, r[f"{key}_detect"])
        assert r[f"{key}_unchanged"], key
    # a CMYK JPEG (Blender converts it) still finds her, some pixels off the RGB original
    assert r["cmyk_detect"] == [["FINISHED"], ""]
    assert _distances(r["cmyk_markers"], hopper).mean() < 12     # (measured 5.6 px: CMYK shifts the colours)
    # a grey PNG: the cameraman, where MediaPipe found him
    assert r["grey_detect"] == [["FINISHED"], ""]
    assert np.median(_distances(r["grey_markers"], _landmarks(photos["camera.png"]))) < 0.5
    # alpha is dropped; a 16-bit PNG (Blender's linear float pixels) gives the 8-bit result
    assert not r["rgb8_float"] and not r["rgba8_float"] and r["rgb16_float"]
    walk3 = _landmarks(photos["walk_000000000003.png"])
    assert _distances(r["rgb8_markers"], walk3).max() < 0.5
    assert r["rgba8_markers"] == r["rgb8_markers"]
    assert _distances(r["rgb16_markers"], {j: np.array(p) for j, p in r["rgb8_markers"].items()}).max() < 0.5
    # a photo series, tracked: MediaPipe's own video mode, frame by frame
    assert r["series_detect"] == [["FINISHED"], ""] and r["series_frames"] == list(range(12))
    pixels = np.array(r["series_pixels"])
    for f, entry in enumerate(fixture["video"]):
        reference = _landmarks(entry)
        seen = {j: pixels[f, k] for k, j in enumerate(r["series_joints"]) if pixels[f, k, 0] >= 0}
        assert len(seen) >= 20, f
        assert np.mean(_distances(seen, reference)) < 0.5, f
    assert r["series_bake"] == [["FINISHED"], ""]
    # nobody in the second photo: a gap there (markers hidden), every other frame shows its own photo
    assert r["gap_detect"] == [["FINISHED"], ""] and r["gap_frames"] == [0, 2, 3]
    assert r["gap_scene_range"] == [1, 4]
    assert r["gap_detect_again"] == [["FINISHED"], ""] and r["gap_scene_range_again"] == [1, 4]   # idempotent
    assert r["gap_shown"] == {"1": ["shot_0.png", False], "2": ["shot_1.png", True], "3": ["shot_2.png", False],
                              "4": ["shot_3.png", False]}
    # a movie made by Blender (H.264: chroma is subsampled, so pixels differ a little from the PNGs)
    assert r["movie_written"] and r["movie_source"] == "MOVIE" and r["movie_detect"] == [["FINISHED"], ""]
    assert r["movie_scenes_before"] == r["movie_scenes_after"] == 1      # the decoding scene is removed
    assert r["movie_frames"] == list(range(12))
    movie = np.array(r["movie_pixels"])
    both = (movie[..., 0] >= 0) & (pixels[..., 0] >= 0)
    assert both.sum() > 200
    assert np.median(np.hypot(*(movie - pixels)[both].T)) < 2.0
    assert r["movie_frame_detect"] == [["FINISHED"], ""]       # the current frame (4 -> movie frame 3)
    assert np.median(_distances(r["movie_frame_markers"], walk3)) < 2.0
    # the batch: photos or a movie -> a keyed rig in one command; refusals exit 2 with one line
    code, text = r["batch_dir"]
    assert code == 0, text
    assert "detected: 6 frames with a person, person detector run 1x" in text and r["batch_dir_written"]
    assert "model body25" in text
    code, text = r["batch_movie"]
    assert code == 0, text
    assert "detected: 12 frames with a person" in text and "detected.bvh" in text
    for key, words in (("batch_single_image", "a single image"), ("batch_box_with_keypoints", "use it with --photos"),
                       ("batch_bad_box", "give X0,Y0,X1,Y1"),
                       ("batch_format_with_photos", "--photos detects the joints itself")):
        code, text = r[key]
        assert code == 2 and words in text and "Traceback" not in text, (key, text)


#: tests/blender/e2e_refusals.py's cases that are operator calls (an ERROR report or a failed
#: poll); the others assign a property (the value refused, the assignment itself no error)
REFUSED_CALLS = ("export_", "_near_ends_", "flip_near_end_", "use_minimum_", "scale_from_height_")


def check_refusals(r: dict) -> None:
    """tests/blender/e2e_refusals.py: every refused call or assignment on a posed figure leaves the
    objects, pose bones, keys, Photo Pose properties (but the status line) and files as they were."""
    assert all(v == ["FINISHED"] for v in r["setup"].values()), r["setup"]
    cases = r["cases"]
    assert len(cases) == 25, sorted(cases)
    for name, case in cases.items():
        assert case["changed"] == [], (name, case)
        if name.startswith(REFUSED_CALLS) or "_near_end" in name:
            assert case["outcome"] in (["ERROR"], ["poll"]), (name, case)
        else:
            assert case["outcome"] == ["assigned"], (name, case)
    assert cases["s_nan"]["status"].startswith("s must be a finite number")
    assert "'Mesh' is not an armature" in cases["rig_is_a_mesh"]["status"]
    # a good export still works, into place, nothing left beside it
    assert r["export_ok"] == ["FINISHED"] and r["export_ok_files"] == ["walk.bvh"] and r["export_ok_replaced"]


def check_first_hour(r: dict) -> None:
    """tests/blender/e2e_first_hour.py (#14): what the first hour in the sidebar needs, as state."""
    assert r["factory_objects"] == ["Camera", "Cube", "Light"]
    assert r["add_photo"] == r["import"] == r["auto"] == r["rig"] == ["FINISHED"], r
    # the photo stands where nothing solid is between it and its camera (at the origin the cube was)
    assert r["scene_camera_is_the_photos"] and r["rays_hit"] == [None] * 5, r["rays_hit"]
    assert r["cube_in_the_way_at_origin"][0] == "Cube"
    assert r["rig_name"] == "Photo Pose photo Rig"
    # the scale as a factor of s_min: 1 at s_min, s follows it, never below 1
    assert r["factor_at_min"] == 1.0 and r["factor_after_0_2"] == 1.0
    assert abs(r["s_at_factor_1_5"][0] - r["s_at_factor_1_5"][1]) < 1e-5 * r["s_at_factor_1_5"][1]
    # every flip says what it did, or why nothing visible changed
    assert "lies in the photo plane" in r["flip_effect_limiting"] and "changes nothing" in r["flip_effect_limiting"]
    assert "is now the nearer end" in r["flip_effect_foreshortened"]
    assert r["solve_scale_typed_names"] == ["FINISHED"]           # "left shoulder", "Right Shoulder"
    assert r["ranked_hidden"] == ["FINISHED"] and r["auto_hidden"] == ["FINISHED"]
    # a model switch clears what no longer fits and says so; the same model again says nothing
    status = r["switch_status"]
    assert status.startswith("model is now chain; cleared 1 hand-set series choice, 1 series flag, 1 constraint")
    assert "was made for taylor_human: Create Rig again" in status
    assert r["after_switch"] == {"overrides": 0, "flags": 0, "constraints": 0, "segments": ["link_0", "link_1"]}
    assert r["same_model_status"] == ""
    assert r["tool_numpad"] == ["PASS", "PASS", "PASS"]
    assert "the subject's own left" in r["tool_header_left"] and "subject" not in r["tool_header_nose"]
    for kind, folder in r["expected_folders"].items():
        assert r["last_folders"][kind] == folder, (kind, r["last_folders"])
    assert r["last_folders"]["models"] is None and r["last_folders"]["exports"] is None
    assert r["remove_unused_before"][0].startswith("ERROR") and "in use" in r["remove_unused_before"][0]
    assert r["unused"] == [r["rig_name"]] and r["remove_unused"] == ["FINISHED"]
    assert not r["generated_left"] and r["character_kept"]

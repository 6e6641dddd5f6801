"""The Blender add-on against the command line, headless:

    blender -b --factory-startup --python tests/blender/test_addon.py -- DECOUPLE_BIN DATA_DIR WORK_DIR [ADDON_ZIP]

Imports CMU and Bandai clips as armatures with Blender's BVH importer, splits them with the add-on
and compares Blender's evaluated pose (world-space bone rotations and heads at sampled frames)
with the original action and with what `decouple split`, `modulate`, `mix` and `calibrate` write,
imported the same way. A bad action must report one line and leave the scene as it was. With
ADDON_ZIP, the zip installs from Blender's preferences and brings its own module and model.
Exits non-zero on the first failure (Blender's --python-exit-code).
"""

import builtins
import ctypes
import math
import os
import re
import subprocess
import sys
import tempfile

import bpy
import numpy as np
import io_anim_bvh.import_bvh as bvh_importer

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "blender"))
args = sys.argv[sys.argv.index("--") + 1:]
DECOUPLE, DATA, WORK = args[:3]
ZIP = args[3] if len(args) > 3 else ""
MODEL = os.path.join(ROOT, "models", "cmu-neutral-300.dcm")
# Blender blends quaternions in float32: Combine raises each key to its influence through
# acosf(w), which cannot tell a rotation under 0.04 degrees from none (w = cos(angle / 2) rounds to
# 1 in float32). Bones a layer turns that little come out up to 0.02 degrees off per strip, and a
# chain of them adds up (0.06 degrees at a thumb at influence 1, 0.09 with the second strip of
# 1.5). So Blender's evaluated pose is held to that limit, and the keys themselves, composed in
# float64, to 1e-4 degrees of the command line (expect_keys).
ANGLE_TOLERANCE_DEG = 0.12
# On a rig mapped to the model, the strips raise each rig bone's expression to the gain, while
# modulate raises each model joint's and maps the result back. The two agree wherever the mapping
# is a change of frame; they differ where it is not: a rig joint that plays two model joints
# (Bandai's Head: the model's Neck1 and Head, 0.05 degrees at 1.5) or that ends a chain the model
# continues (Mixamo's index fingers, up to 5 degrees). Bake gives modulate's; the other mapped
# bones agree to 0.01 degrees.
MAPPED_TOLERANCE_DEG = 0.01
POSITION_TOLERANCE = 0.1  # file units (cm on CMU): those rotations along a leg

# Debian's Blender 3.4 BVH importer opens files with mode 'rU', which Python 3.11 refuses: the
# importer's module gets an open() that drops the 'U' (Blender itself is not changed).
bvh_importer.open = lambda path, mode="r", *a, **k: builtins.open(path, mode.replace("U", ""), *a, **k)


def check(condition, message):
    if not condition:
        raise AssertionError(message)
    print("ok:", message)


def import_bvh(path, name):
    bpy.ops.import_anim.bvh(filepath=path, update_scene_fps=True, update_scene_duration=True)
    ob = bpy.context.object
    ob.name = name
    return ob


def run(*command):
    subprocess.run([DECOUPLE, *command], check=True, stdout=subprocess.DEVNULL)


def select(ob):
    for other in bpy.context.view_layer.objects:
        other.select_set(other == ob)
    bpy.context.view_layer.objects.active = ob


def poses(ob, frames):
    """{frame: [(bone, world rotation quaternion, world head)]} as Blender evaluates them."""
    out = {}
    for f in frames:
        bpy.context.scene.frame_set(f)
        m = ob.matrix_world
        out[f] = [(pb.name, (m @ pb.matrix).to_quaternion(), m @ pb.head) for pb in ob.pose.bones]
    return out


def angle_between(qa, qb):
    """Degrees between two rotations, in float64 (mathutils' own angle is float32: 0.04 degrees
    is its smallest step near the identity)."""
    a, b = np.array(tuple(qa), dtype=float), np.array(tuple(qb), dtype=float)
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    if np.dot(a, b) < 0:
        b = -b
    return math.degrees(4.0 * math.asin(min(1.0, np.linalg.norm(a - b) / 2.0)))


def largest_difference(a, b):
    """The largest and the median bone rotation difference (degrees), the largest head distance
    between two pose dicts, and where the largest rotation difference is."""
    angles, distance, worst = [], 0.0, ""
    for f in a:
        for (name, qa, pa), (_, qb, pb) in zip(a[f], b[f]):
            angles.append(angle_between(qa, qb))
            if angles[-1] == max(angles):
                worst = f"{name} at frame {f}"
            distance = max(distance, (pa - pb).length)
    return max(angles), float(np.median(angles)), distance, worst


def expect_same(a, b, what, angle_tolerance=ANGLE_TOLERANCE_DEG):
    angle, median, distance, worst = largest_difference(a, b)
    print(f"  {what}: largest {angle:.4f} degrees ({worst}), median {median:.5f}, heads within {distance:.4f} units")
    check(angle <= angle_tolerance and median <= angle_tolerance / 3 and distance <= POSITION_TOLERANCE, what)
    return angle


def composed_layers(ob, gain):
    """The layers' keys composed in float64 at `gain` (X^g B', the root's location g dx + B'), as
    the clip's local rotations [F, J, 4] and root positions [F, 3]: what the add-on wrote, apart
    from Blender's float32 blending."""
    from decouple_layers import layers, quats, rig

    expression, mechanics = layers.layered(ob)
    space = rig.RigSpace(ob)
    frames = rig.action_frames(mechanics)
    x, dx = rig.read_basis(space, expression, frames)
    b, location = rig.read_basis(space, mechanics, frames)
    basis = quats.multiply(quats.power(x, gain), b)
    return space.clip_rotations(basis), space.root_positions(location + gain * dx)


def clip_difference(rotations, positions, clip, joints=None, names=None):
    """The largest local rotation difference (degrees; over `joints`, default all) and root
    distance from a decouple.Clip; `names` (the joints of `rotations`) match the clip's joints by
    name, as the armature's bone order need not be the file's."""
    theirs = clip.rotations
    if names is not None:
        theirs = theirs[:, [clip.joint_names.index(n) for n in names]]
    if joints is not None:
        rotations, theirs = rotations[:, joints], theirs[:, joints]
    theirs = np.where(np.sum(rotations * theirs, axis=-1, keepdims=True) < 0, -theirs, theirs)
    angles = np.degrees(4 * np.arcsin(np.clip(np.linalg.norm(rotations - theirs, axis=-1) / 2, 0.0, 1.0)))
    angle = angles.max()
    if angle > 1e-3:
        where = np.array(names or clip.joint_names)[joints if joints is not None else slice(None)]
        print(f"  (largest at {where[np.unravel_index(angles.argmax(), angles.shape)[1]]})")
    return angle, np.abs(positions - clip.root_positions).max()


def expect_keys(ob, gain, clip, what, joints=None, tolerance=1e-4):
    """The add-on's layers at `gain`, composed in float64, equal `clip` (a decouple.Clip: the
    module's result, the command line's bit for bit, tests/python) within the float32 of
    Blender's keys: 1e-4 degrees, and 1e-6 of the clip's extent for the root."""
    angle, distance = clip_difference(*composed_layers(ob, gain), clip, joints)
    print(f"  {what}: keys composed in float64 within {angle:.2e} degrees, {distance:.2e} units")
    check(angle < tolerance and distance <= 1e-6 * max(1.0, np.abs(clip.root_positions).max()), what)


def expect_baked(ob, baked, clip, what):
    """The keys of `baked` (a whole pose) equal `clip` within the float32 of the keys."""
    from decouple_layers import rig

    space = rig.RigSpace(ob)
    basis, location = rig.read_basis(space, baked, rig.action_frames(baked))
    angle, distance = clip_difference(space.clip_rotations(basis), space.root_positions(location), clip)
    print(f"  {what}: keys within {angle:.2e} degrees, {distance:.2e} units")
    check(angle < 1e-4 and distance <= 1e-6 * max(1.0, np.abs(clip.root_positions).max()), what)


def set_gain(ob, gain):
    ob.decouple.gain = gain


def sampled(ob, count=12):
    start, end = ob.animation_data.action.frame_range
    return sorted({int(start + (end - start) * i / (count - 1)) for i in range(count)})


def split_and_compare(clip, name, foot_fix, not_frame_changes=()):
    """Split `clip` in Blender; compare gains 1, 0 and 1.5 with the input, split and modulate."""
    ob = import_bvh(clip, name)
    frames = sampled(ob)
    original = poses(ob, frames)
    select(ob)
    ob.decouple.foot_fix = foot_fix
    extra = () if foot_fix else ("--no-foot-fix",)
    action = ob.animation_data.action.name
    check(bpy.ops.decouple.split() == {"FINISHED"}, f"{name}: Split runs")
    ad = ob.animation_data
    check(ad.action.name == action + ".mechanics" and ad.action_blend_type == "COMBINE", f"{name}: <action>.mechanics is the action")
    strips = [t.strips[0] for t in ad.nla_tracks if t.strips]
    check(strips and strips[0].action.name == action + ".expression" and strips[0].blend_type == "COMBINE",
          f"{name}: <action>.expression is an NLA strip in Combine mode")
    expect_same(poses(ob, frames), original, f"{name}: influence 1 is the imported action")
    folder = os.path.join(WORK, name)
    run("split", MODEL, clip, "--out", folder, *extra)
    run("modulate", MODEL, clip, "--gain", "1.5", "-o", os.path.join(WORK, name + ".1.5.bvh"), *extra)
    import decouple

    from decouple_layers import pipeline

    model = decouple.load_model(MODEL)
    # The clip the add-on reads from the armature is the file's, to Blender's float32 keys; the
    # layers are then checked against the module's results on that clip (the network turns the
    # float32 rounding of its input into up to 1e-3 degrees).
    clip_in = pipeline.read_take(ob, pipeline.source_action(ob), pipeline.scene_fps(bpy.context.scene))[1]
    angle, distance = clip_difference(clip_in.rotations, clip_in.root_positions, decouple.read_clip(clip), names=clip_in.joint_names)
    print(f"  {name}: the armature's clip is the file's within {angle:.2e} degrees, {distance:.2e} units")
    check(angle < 1e-4 and distance <= 1e-6 * max(1.0, np.abs(clip_in.root_positions).max()), f"{name}: the armature reads as the file")
    expect_keys(ob, 1.0, clip_in, f"{name}: the layers at 1 are the input clip")
    expect_keys(ob, 0.0, model.split(clip_in, foot_fix=foot_fix).mechanics, f"{name}: the layers at 0 are the split's mechanics")
    modulated = model.modulate(clip_in, 1.5, foot_fix=foot_fix)
    if foot_fix:
        # The strips fix the feet at gains 0 and 1 only (the foot fix is not a rotation to raise
        # to a power); the legs at 1.5 are measured, the rest compared; Bake solves it again.
        legs = [j for j, n in enumerate(clip_in.joint_names) if n in model.body_parts(clip_in)["legs"]]
        merged = [j for j, n in enumerate(clip_in.joint_names) if n in not_frame_changes]
        others = [j for j in range(len(clip_in.joint_names)) if j not in legs + merged]
        for joints, what in ((legs, "legs (the foot fix)"), (merged, "joints the mapping does not just turn")):
            if joints:
                angle = clip_difference(*composed_layers(ob, 1.5), modulated, joints)[0]
                print(f"  {name}: {what} at 1.5 before Bake differ from modulate's by up to {angle:.2f} degrees")
        expect_keys(ob, 1.5, modulated, f"{name}: the layers at 1.5 are modulate --gain 1.5 on the other bones", others,
                    MAPPED_TOLERANCE_DEG)
        set_gain(ob, 1.5)
        check(bpy.ops.decouple.bake() == {"FINISHED"}, f"{name}: Bake runs")
        baked = ob.animation_data.action
        check(baked.name == action + ".baked" and baked.get("decouple_layer") == "baked", f"{name}: <action>.baked is the action")
        expect_baked(ob, baked, modulated, f"{name}: the bake at 1.5 is decouple modulate --gain 1.5")
        expect_same(poses(ob, frames), poses(import_bvh(os.path.join(WORK, name + ".1.5.bvh"), name + "-1.5"), frames),
                    f"{name}: the bake at 1.5 plays as decouple modulate --gain 1.5")
        select(ob)
        check(bpy.ops.decouple.show_layers() == {"FINISHED"} and ob.animation_data.action.name == action + ".mechanics",
              f"{name}: back to the layers")
    else:
        expect_keys(ob, 1.5, modulated, f"{name}: the layers at 1.5 are modulate --gain 1.5")
    set_gain(ob, 0.0)
    expect_same(poses(ob, frames), poses(import_bvh(os.path.join(folder, "mechanics.bvh"), name + "-B"), frames),
                f"{name}: influence 0 is decouple split's mechanics")
    if not foot_fix:
        set_gain(ob, 1.5)
        expect_same(poses(ob, frames), poses(import_bvh(os.path.join(WORK, name + ".1.5.bvh"), name + "-1.5"), frames),
                    f"{name}: influence 1.5 is decouple modulate --gain 1.5")
    set_gain(ob, 1.0)
    return ob, frames, original


def test_split():
    cmu = split_and_compare(os.path.join(DATA, "neutral", "02_01.bvh"), "02_01", False)
    test_parts_and_restore(*cmu)  # before another import sets the scene's frame rate to its own
    split_and_compare(os.path.join(DATA, "bandai", "expressive", "dataset-1_walk_angry_001.bvh"), "bandai-angry", True, {"Head"})
    split_and_compare(os.path.join(DATA, "other-rigs", "mixamo", "Walk-In-Circle.bvh"), "mixamo-walk", True,
                      {"mixamorig7:RightHandIndex1", "mixamorig7:LeftHandIndex1"})


def test_finger_posture_from_the_take():
    """"Hands' posture from the take" (on by default) gives decouple split's layers; off, those of
    split --finger-posture model."""
    import decouple

    from decouple_layers import pipeline

    ob = import_bvh(os.path.join(DATA, "neutral", "06_01.bvh"), "06_01-hands")
    select(ob)
    ob.decouple.foot_fix = False
    check(ob.decouple.finger_posture_take, "06_01: the hands' posture is the take's by default")
    ob.decouple.finger_posture_take = False
    check(bpy.ops.decouple.split() == {"FINISHED"}, "06_01: Split runs with the hands' posture from the model")
    model = decouple.load_model(MODEL)
    clip_in = pipeline.read_take(ob, pipeline.source_action(ob), pipeline.scene_fps(bpy.context.scene))[1]
    predicted = model.split(clip_in, foot_fix=False, finger_posture="model").mechanics
    expect_keys(ob, 0.0, predicted, "06_01: the layers at 0 are the mechanics of split --finger-posture model")
    take = model.split(clip_in, foot_fix=False).mechanics
    angle, _ = clip_difference(predicted.rotations, predicted.root_positions, take)
    check(angle > 5.0, f"06_01: which differ from the default split's ({angle:.1f} degrees on the fingers)")


def scene_state():
    """What an operator could change: actions and their curves, each armature's action, blend
    type, NLA tracks, rotation modes and Decouple settings."""
    state = {"actions": sorted((a.name, len(a.fcurves)) for a in bpy.data.actions)}
    for ob in bpy.data.objects:
        if ob.type != "ARMATURE":
            continue
        ad = ob.animation_data
        state[ob.name] = (ad.action.name if ad and ad.action else None, ad.action_blend_type if ad else None,
                          [(t.name, t.mute, [st.action.name for st in t.strips]) for t in ad.nla_tracks] if ad else [],
                          [pb.rotation_mode for pb in ob.pose.bones], ob.decouple.actor_yaml, ob.get("decouple_rotation_modes"))
    return state


def expect_refused(operator, message, what):
    """`operator` raises Blender's one-line report containing `message` and changes nothing."""
    before = scene_state()
    try:
        operator()
    except RuntimeError as e:
        text = str(e).strip()
        print(f"  {what}: {text}")
        check(message in text and "\n" not in text, f"{what}: reports one line")
    else:
        raise AssertionError(f"{what}: the operator did not fail")
    check(scene_state() == before, f"{what}: the scene is as it was")


def test_same_motion_any_units_and_place():
    """The same clip imported in metres (global scale 0.01), moved and turned about the vertical by
    its object, or with its armature lying in its own space (Y up, as FBX imports are) and stood
    up by its object: the same layers, in the bones' own frames."""
    from decouple_layers import layers, rig

    clip = os.path.join(DATA, "neutral", "02_03.bvh")
    a = import_bvh(clip, "centimetres")
    select(a)
    bpy.ops.decouple.split()
    frames = rig.action_frames(layers.layered(a)[1])
    cases = (("metres, moved, turned 70 degrees", dict(global_scale=0.01), (3.0, -2.0, 0.5), (0.0, 0.0, 70.0)),
             ("Y up in the armature, stood up by its object", dict(axis_forward="Y", axis_up="Z"), (0.0, 0.0, 0.0), (90.0, 0.0, 30.0)))
    for what, options, location, rotation in cases:
        bpy.ops.import_anim.bvh(filepath=clip, **options)
        b = bpy.context.object
        b.location = location
        b.rotation_euler = tuple(math.radians(r) for r in rotation)
        bpy.context.view_layer.update()
        select(b)
        bpy.ops.decouple.split()
        worst = 0.0
        for layer_a, layer_b in zip(layers.layered(a), layers.layered(b)):
            qa = rig.read_basis(rig.RigSpace(a), layer_a, frames)[0]
            qb = rig.read_basis(rig.RigSpace(b), layer_b, frames)[0]
            dot = np.abs(np.sum(qa * qb, axis=-1))
            worst = max(worst, float(np.degrees(2 * np.arccos(np.clip(dot, 0.0, 1.0))).max()))
        print(f"  {what}: layers within {worst:.4f} degrees of the clip's in centimetres at the origin")
        check(worst < 0.01, f"the same layers whatever the units and place: {what}")


def test_bad_input():
    ob = import_bvh(os.path.join(DATA, "neutral", "02_02.bvh"), "bad")
    arm_only = bpy.data.actions.new("arm only")
    for i, v in enumerate((1.0, 0.0, 0.0)):
        fc = arm_only.fcurves.new(rig_path("LeftArm", "rotation_euler"), index=i)
        fc.keyframe_points.insert(1, v)
        fc.keyframe_points.insert(20, -v)
    ob.animation_data.action = arm_only
    select(ob)
    expect_refused(bpy.ops.decouple.split, "no keys on 'Hips'", "an action without the hips")
    expect_refused(bpy.ops.decouple.restore, "no Decouple layers", "Restore before a split")
    expect_refused(bpy.ops.decouple.mix, "choose another armature", "Mix without a source")
    # A rig with no hips to map: a chain of three bones with no names a body's joints have.
    data = bpy.data.armatures.new("chain")
    chain = bpy.data.objects.new("chain", data)
    bpy.context.scene.collection.objects.link(chain)
    select(chain)
    bpy.ops.object.mode_set(mode="EDIT")
    parent = None
    for i in range(3):
        bone = data.edit_bones.new(f"segment{i}")
        bone.head, bone.tail = (0, 0, i), (0, 0, i + 1)
        bone.parent = parent
        parent = bone
    bpy.ops.object.mode_set(mode="OBJECT")
    chain.animation_data_create()
    swing = bpy.data.actions.new("swing")
    for f in (1, 30):
        for i in range(3):
            fc = swing.fcurves.find(rig_path("segment0", "location"), index=i) or swing.fcurves.new(rig_path("segment0", "location"), index=i)
            fc.keyframe_points.insert(f, f * 0.01 * (i == 0))
    chain.animation_data.action = swing
    expect_refused(bpy.ops.decouple.split, "chain/swing: error: cannot map this rig onto the model: no joint found for hips",
                   "a rig without hips")
    # A failure half way through writing the layers (made here by breaking the last step) leaves
    # the earlier split as it was: its actions, tracks and rotation modes.
    from decouple_layers import layers

    again = import_bvh(os.path.join(DATA, "neutral", "02_02.bvh"), "resplit")
    select(again)
    check(bpy.ops.decouple.split() == {"FINISHED"}, "a first split")
    keep = layers._remove_tracks

    def broken(ob):
        raise RuntimeError("made to fail")

    layers._remove_tracks = broken
    try:
        expect_refused(bpy.ops.decouple.split, "Split failed (RuntimeError: made to fail); the scene is as it was",
                       "a split failing half way")
    finally:
        layers._remove_tracks = keep


def rig_path(bone, prop):
    from decouple_layers import rig

    return rig.bone_path(bone, prop)


def test_parts_and_restore(ob, frames, original):
    """Arms at 0 by part gain: the arms are the mechanics', the rest the original's; Restore
    brings back the original action and rotation modes."""
    import decouple
    from decouple_layers import pipeline

    select(ob)
    ob.decouple.gain_arms = 0.0
    check(bpy.ops.decouple.apply_parts() == {"FINISHED"}, "part gains apply")
    clip_in = pipeline.read_take(ob, pipeline.source_action(ob), pipeline.scene_fps(bpy.context.scene))[1]
    model = decouple.load_model(MODEL)
    # Each slider is its part's gain: hands keep theirs (1) inside arms at 0, as modulate's most specific entry.
    expect_keys(ob, 1.0, model.modulate(clip_in, "arms=0,hands=1", foot_fix=ob.decouple.foot_fix), "arms at 0 are modulate --gain arms=0,hands=1")
    ob.decouple.gain_arms = 1.0
    modes = {pb.rotation_mode for pb in ob.pose.bones}
    check(modes == {"QUATERNION"}, "split bones rotate by quaternion (Combine composes them)")
    check(bpy.ops.decouple.restore() == {"FINISHED"}, "Restore runs")
    check(ob.animation_data.action.name == "02_01" and not [t for t in ob.animation_data.nla_tracks if t.name.startswith("Decouple")],
          "Restore: the original action, no Decouple tracks")
    check({pb.rotation_mode for pb in ob.pose.bones} == {"ZYX"}, "Restore: the importer's Euler ZYX again")
    expect_same(poses(ob, frames), original, "Restore: the original pose")


def test_mix_and_calibrate():
    """Mix the expression of an expressive clip onto a neutral walk; calibrate on one walk of a
    subject and split another; both against the module (the CLI's bit for bit) and the CLI's files."""
    import decouple
    from decouple_layers import pipeline

    model = decouple.load_model(MODEL)
    walk = import_bvh(os.path.join(DATA, "neutral", "02_02.bvh"), "walk")
    other = import_bvh(os.path.join(DATA, "expressive", "05_02.bvh"), "dance")
    frames = sampled(walk)
    select(walk)
    walk.decouple.mix_source = other
    walk.decouple.mix_weight = 1.0
    check(bpy.ops.decouple.mix() == {"FINISHED"}, "Mix runs")
    fps = pipeline.scene_fps(bpy.context.scene)
    clip_walk = pipeline.read_take(walk, pipeline.source_action(walk), fps)[1]
    clip_other = pipeline.read_take(other, pipeline.source_action(other), fps)[1]
    expect_keys(walk, 1.0, model.mix(clip_walk, clip_other), "the mixed layers at 1 are decouple mix")
    out = os.path.join(WORK, "mix.bvh")
    run("mix", MODEL, "--mechanics", os.path.join(DATA, "neutral", "02_02.bvh"), "--expression", os.path.join(DATA, "expressive", "05_02.bvh"),
        "-o", out)
    expect_same(poses(walk, frames), poses(import_bvh(out, "mix-cli"), frames), "the mix plays as decouple mix")

    # Calibrate on 02_03's action (the same subject, on this armature), split 02_02 with it.
    calibration = import_bvh(os.path.join(DATA, "neutral", "02_03.bvh"), "calibration")
    select(walk)
    walk.decouple.calibration_action = calibration.animation_data.action
    check(bpy.ops.decouple.calibrate() == {"FINISHED"} and walk.decouple.use_actor, "Calibrate runs")
    actor = os.path.join(WORK, "actor.yaml")
    run("calibrate", MODEL, os.path.join(DATA, "neutral", "02_03.bvh"), "-o", actor)
    check(bpy.ops.decouple.split() == {"FINISHED"}, "Split with the calibration runs")
    with open(actor) as f:
        cli_yaml = f.read()
    path = os.path.join(WORK, "blender-actor.yaml")
    with open(path, "w") as f:
        f.write(walk.decouple.actor_yaml)
    expect_keys(walk, 0.0, model.split(clip_walk, actor=path).mechanics, "calibrated layers at 0 are split --actor's mechanics")
    folder = os.path.join(WORK, "calibrated")
    run("split", MODEL, os.path.join(DATA, "neutral", "02_02.bvh"), "--actor", actor, "--out", folder)
    walk.decouple.gain = 0.0
    expect_same(poses(walk, frames), poses(import_bvh(os.path.join(folder, "mechanics.bvh"), "calibrated-cli"), frames),
                "calibrated influence 0 plays as decouple split --actor's mechanics")
    def fields(text):  # the model, the rig and each joint's offset (degrees, three decimals)
        return [line.split("quaternion")[0] if "offset_deg" in line else line for line in text.splitlines()
                if line.startswith(("model:", "rig:")) or "offset_deg" in line]

    check(fields(cli_yaml) == fields(walk.decouple.actor_yaml) and len(fields(cli_yaml)) > 20,
          "the stored calibration is decouple calibrate's: model, rig and offsets")

    # Calibrate on 02_01, a walk, and, added before it, 02_03, a run: two kinds of motion, so the
    # calibration follows the motion, as decouple calibrate's on the same two takes.
    walking = import_bvh(os.path.join(DATA, "neutral", "02_01.bvh"), "walk-calibration")
    select(walk)
    walk.decouple.calibration_action = calibration.animation_data.action
    check(bpy.ops.decouple.calibration_add() == {"FINISHED"} and len(walk.decouple.calibration_more) == 1
          and walk.decouple.calibration_action is None, "Add keeps the run for the calibration")
    walk.decouple.calibration_action = walking.animation_data.action
    check(bpy.ops.decouple.calibrate() == {"FINISHED"}, "Calibrate on two actions runs")
    both = os.path.join(WORK, "actor-both.yaml")
    run("calibrate", MODEL, os.path.join(DATA, "neutral", "02_01.bvh"), os.path.join(DATA, "neutral", "02_03.bvh"), "-o", both)
    with open(both) as f:
        cli_both = f.read()
    check("motion_features:" in walk.decouple.actor_yaml and fields(cli_both) == fields(walk.decouple.actor_yaml),
          "the calibration on two actions follows the motion and is decouple calibrate's on both takes")
    check(bpy.ops.decouple.calibration_clear() == {"FINISHED"} and len(walk.decouple.calibration_more) == 0,
          "Clear forgets the added actions")

    # Adapt the model too, on 02_03 alone: the performer's model is decouple adapt's on the same
    # take, the calibration is made with it, and the layers at 0 are decouple split's with both.
    walk.decouple.calibration_action = calibration.animation_data.action
    walk.decouple.adapt = True
    check(bpy.ops.decouple.calibrate() == {"FINISHED"} and walk.decouple.person_model, "Calibrate with Adapt the model runs")
    person = os.path.join(WORK, "person.dcm")
    run("adapt", MODEL, os.path.join(DATA, "neutral", "02_03.bvh"), "-o", person)
    person_actor = os.path.join(WORK, "person-actor.yaml")
    run("calibrate", person, os.path.join(DATA, "neutral", "02_03.bvh"), "-o", person_actor)
    with open(person_actor) as f:
        cli_person = f.read()
    def offsets(text):  # joint -> offset in degrees
        found = re.findall(r'"([^"]+)": \{offset_deg: ([-0-9.e]+),', text)
        return {joint: float(deg) for joint, deg in found}

    # The adapted file's description names the takes (here the actions), so its checksum is not the
    # CLI's; the offsets agree to the rounding of Blender's float32 keys (0.001 degrees).
    blender_offsets, cli_offsets = offsets(walk.decouple.actor_yaml), offsets(cli_person)
    check(blender_offsets.keys() == cli_offsets.keys() and len(cli_offsets) > 20
          and all(abs(blender_offsets[j] - cli_offsets[j]) < 0.005 for j in cli_offsets)
          and [l for l in fields(walk.decouple.actor_yaml) if l.startswith("rig:")] == [l for l in fields(cli_person) if l.startswith("rig:")]
          and max(cli_offsets.values()) < 0.5 * max(offsets(cli_yaml).values()),
          "the calibration is made with the adapted model, as decouple calibrate's with decouple adapt's model")
    walk.decouple.gain = 1.0
    check(bpy.ops.decouple.split() == {"FINISHED"}, "Split with the adapted model runs")
    folder = os.path.join(WORK, "adapted")
    run("split", person, os.path.join(DATA, "neutral", "02_02.bvh"), "--actor", person_actor, "--out", folder)
    walk.decouple.gain = 0.0
    expect_same(poses(walk, frames), poses(import_bvh(os.path.join(folder, "mechanics.bvh"), "adapted-cli"), frames),
                "adapted influence 0 plays as decouple split's mechanics with the adapted model")
    select(walk)
    walk.decouple.adapt = False
    walk.decouple.calibration_action = calibration.animation_data.action
    check(bpy.ops.decouple.calibrate() == {"FINISHED"} and not walk.decouple.person_model
          and fields(walk.decouple.actor_yaml) == fields(cli_yaml), "Calibrate without it goes back to the add-on's model")

    check_mix_of_two_performers(model, walk, other, clip_walk, clip_other, path)


def check_mix_of_two_performers(model, walk, other, clip_walk, clip_other, walk_actor):
    """A mix of two calibrated armatures splits each action as its own split would: the dance
    (`other`) with its performer's calibration and adapted model (subject 05's neutral 05_01), the
    walk with its own calibration (the file `walk_actor`)."""
    import decouple
    from decouple_layers import pipeline

    dance_calibration = import_bvh(os.path.join(DATA, "neutral", "05_01.bvh"), "calibration-05")
    select(other)
    other.decouple.calibration_action = dance_calibration.animation_data.action
    other.decouple.adapt = True
    check(bpy.ops.decouple.calibrate() == {"FINISHED"} and other.decouple.person_model, "the dance's performer calibrated and adapted")
    dance_actor = os.path.join(WORK, "blender-actor-05.yaml")
    with open(dance_actor, "w") as f:
        f.write(other.decouple.actor_yaml)
    dance_model = pipeline.object_model(other, MODEL)
    select(walk)
    walk.decouple.gain = 1.0
    for w in (1.0, 0.5):
        walk.decouple.mix_weight = w
        check(bpy.ops.decouple.mix() == {"FINISHED"}, f"Mix of two calibrated armatures runs at {w}")
        theirs = decouple.Source(clip_other, w, actor=dance_actor, model=dance_model)
        sources = theirs if w == 1.0 else [decouple.Source(clip_walk, 1.0 - w, actor=walk_actor), theirs]
        expect_keys(walk, 1.0, model.mix(clip_walk, sources, actor=walk_actor),
                    f"the mix at {w} takes each action's expression with its own performer's calibration and model")
    plain = model.mix(clip_walk, clip_other, actor=walk_actor)
    check(clip_difference(*composed_layers(walk, 1.0), plain)[0] > 0.1, "the dance's performer changes the mix")


def reported(call):
    """call()'s result and what Blender printed meanwhile: a background Blender prints each
    operator report ("Warning: ...") from C, so the process's own stdout and stderr are caught."""
    libc = ctypes.CDLL(None)
    with tempfile.TemporaryFile() as caught:
        libc.fflush(None)
        saved = [os.dup(1), os.dup(2)]
        os.dup2(caught.fileno(), 1)
        os.dup2(caught.fileno(), 2)
        try:
            result = call()
        finally:
            libc.fflush(None)
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)
        caught.seek(0)
        return result, caught.read().decode(errors="replace")


def test_warns_unlike_every_calibration_take():
    """Calibrated on subject 16's walk, a split of its run says in the status bar that the run moves
    unlike every calibration take, as decouple split warns, and with Adapt the model unlike every
    take of the performer's model too; its other walk splits without a word."""
    calibration = import_bvh(os.path.join(DATA, "neutral", "16_15.bvh"), "walk-16")
    adapted = []
    for name, warns in (("16_45", True), ("16_21", False)):
        ob = import_bvh(os.path.join(DATA, "neutral", name + ".bvh"), name)
        select(ob)
        ob.decouple.calibration_action = calibration.animation_data.action
        check(bpy.ops.decouple.calibrate() == {"FINISHED"}, f"Calibrate on 16_15 runs for {name}")
        result, text = reported(lambda: bpy.ops.decouple.split())
        check(result == {"FINISHED"}, f"Split of {name} runs")
        said = re.search(r"Warning: .*moves at [0-9.]+ actor heights a second, unlike every take", text) is not None
        check(said == warns, f"{name}: {'a warning' if warns else 'no warning'} that it moves unlike the calibration ({text.strip()!r})")
        # With Adapt the model, the performer's model says so too.
        ob.decouple.adapt = True
        check(bpy.ops.decouple.calibrate() == {"FINISHED"} and ob.decouple.person_model, f"Calibrate with Adapt on 16_15 runs for {name}")
        result, text = reported(lambda: bpy.ops.decouple.split())
        said = re.search(r"Warning: .*unlike every take the model was adapted to", text) is not None
        check(result == {"FINISHED"} and said == warns,
              f"{name}: {'a warning' if warns else 'no warning'} that it moves unlike the adapted model's takes ({text.strip()!r})")
        adapted.append(ob)

    # The session keeps the performers' models it loaded up to a bound, the least recently used going
    # first; one asked for again comes back from the .blend file, the same model.
    from decouple_layers import pipeline

    kept = pipeline.PERSON_MODELS_KEPT
    select(adapted[1])  # another performer's model: 16_21 adapted to itself
    adapted[1].decouple.calibration_action = pipeline.source_action(adapted[1])
    check(bpy.ops.decouple.calibrate() == {"FINISHED"} and adapted[1].decouple.person_model != adapted[0].decouple.person_model,
          "16_21 adapted to itself")
    first = pipeline.object_model(adapted[0], "")
    clip = pipeline.read_take(adapted[0], pipeline.source_action(adapted[0]), pipeline.scene_fps(bpy.context.scene))[1]
    try:
        pipeline.PERSON_MODELS_KEPT = 1
        pipeline.object_model(adapted[1], "")  # in, and the others out
        again = pipeline.object_model(adapted[0], "")
        check(len(pipeline._person_models) == 1 and again is not first
              and np.array_equal(again.split(clip).expression.rotations, first.split(clip).expression.rotations),
              "a performer's model evicted and asked for again is loaded again from the .blend file, the same model")
    finally:
        pipeline.PERSON_MODELS_KEPT = kept


if __name__ == "__main__":
    from decouple_layers import register

    register()
    os.makedirs(WORK, exist_ok=True)
    test_split()
    test_finger_posture_from_the_take()
    test_same_motion_any_units_and_place()
    test_bad_input()
    test_mix_and_calibrate()
    test_warns_unlike_every_calibration_take()
    print("blender add-on: all checks passed")

"""Decouple reads what Blender exports, and Blender reads what Decouple writes (issue 28).

Run by ctest (blender.exports):
    blender -b --factory-startup --python tests/blender/test_exports.py -- DECOUPLE DATA_DIR WORK_DIR

1. A CMU clip and a Mixamo-rig capture are imported with Blender's BVH importer and exported with
   Blender's own glTF and FBX exporters (the Mixamo one also as FBX with Z up, in metres, and in
   FBX's own unit scale); `decouple convert` reads each back, and every joint's position in every
   frame must be within 0.01 cm of the BVH's.
   The exporters' conventions, which the readers undo: Blender takes one BVH unit as one Blender
   unit (a metre to glTF, 100 FBX centimetres with UnitScaleFactor 1), turns Y up into Z up on
   import and back into Y up on export (glTF by its axes, FBX by GlobalSettings' UpAxis). So the
   clips Decouple reads are in the BVH's own numbers: CMU's actors stand 150-180 units tall, about
   centimetres, so 0.01 cm is taken as 0.01 units. The CMU clip's .glb, which has no End Sites,
   also splits as the BVH does (mean angle under 0.02 degrees, joints within 0.5 units).
   An FBX without a mesh holds the pose it was saved in where its rest should be: read as it is
   it warns, and with --rest-frame 0 (a rest keyframe put before the clip) it reads and splits as
   the glTF of the same scene.
2. A skinned character: a mesh bound to the CMU clip's armature (automatic weights), exported as
   glTF and split by `decouple split --format glb`. layers.glb must hold the same mesh, skin and
   vertex count, and its "mechanics" animation imported back into Blender must put every bone's
   head within 0.01 cm of where `decouple split`'s mechanics.bvh, imported the same way, puts it.
"""

import builtins
import json
import os
import struct
import subprocess
import sys

import bpy
import io_anim_bvh.import_bvh as bvh_importer
import numpy

# Debian's Blender 3.4 BVH importer opens files with mode 'rU', which Python 3.11 refuses: the
# importer's module gets an open() that drops the 'U' (Blender itself is not changed).
bvh_importer.open = lambda path, mode="r", *a, **k: builtins.open(path, mode.replace("U", ""), *a, **k)
# Its glTF importer still uses numpy.bool, which Debian's numpy 1.24 removed: the alias is put
# back for this process (the builtin bool, what it always meant).
if "bool" not in numpy.__dict__:
    numpy.bool = bool

DECOUPLE, DATA, WORK = sys.argv[sys.argv.index("--") + 1:]
MODEL = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "models", "cmu-neutral-300.dcm")
TOLERANCE = 0.01  # the clip's units (about centimetres)
os.makedirs(WORK, exist_ok=True)


def check(condition, message):
    if not condition:
        raise AssertionError(message)
    print("ok:", message)


def run(*command):
    return subprocess.run([DECOUPLE, *command], check=True, capture_output=True, text=True).stdout


def compared(a, b):
    """decouple compare's "all joints" row: the mean and largest angle (degrees, local rotations)
    and the largest distance (positions) between the same joint of two clips."""
    rows = run("compare", a, b).splitlines()
    cells = [r for r in rows if r.startswith("| all joints")][0].split("|")
    return float(cells[2]), float(cells[3]), float(cells[4])


def differences(a, b):
    """The largest angle and distance between the same joint of two clips in any frame."""
    return compared(a, b)[1:]


def largest_distance(a, b):
    return differences(a, b)[1]


def fresh_scene():
    bpy.ops.wm.read_factory_settings(use_empty=True)


def import_bvh(path):
    bpy.ops.import_anim.bvh(filepath=path, update_scene_fps=True, update_scene_duration=True)
    return bpy.context.object


# FBX files as Blender writes them with other axis and unit settings: the readers must undo each
# file's GlobalSettings (Z up instead of Y, metres instead of centimetres, FBX's own unit scale).
FBX_VARIANTS = {"": {}, "_zup": {"axis_up": "Z", "axis_forward": "Y"}, "_metres": {"apply_unit_scale": False},
                "_fbx_units": {"apply_scale_options": "FBX_SCALE_UNITS"}}


def splits_alike(bvh, exported, *options):
    """The same motion splits alike from the BVH and from Blender's .glb of it, though the .glb
    has no End Sites (the head's is estimated, so the actor measures as tall). `options` are
    given to the split of `exported`."""
    layers = {}
    for source, extra in ((bvh, ()), (exported, options)):
        layers[source] = os.path.join(WORK, os.path.basename(source) + "-split")
        run("split", MODEL, source, "--out", layers[source], *extra)
    for layer in ("mechanics", "expression"):
        mean, _, distance = compared(os.path.join(layers[bvh], layer + ".bvh"), os.path.join(layers[exported], layer + ".bvh"))
        check(mean < 0.02 and distance < 0.5,
              f"{os.path.basename(exported)} splits as {os.path.basename(bvh)} does: {layer} {mean:.2g} degrees mean, {distance:.2g} units")


def exported_clips_read_back(name, bvh, variants=("",), split=False):
    fresh_scene()
    import_bvh(bvh)
    glb = os.path.join(WORK, name + ".glb")
    bpy.ops.export_scene.gltf(filepath=glb, export_format="GLB", export_animations=True)
    exports = [glb]
    for v in variants:
        exports.append(os.path.join(WORK, name + v + ".fbx"))
        # Baked without simplification: Blender's default (factor 1) thins the keys lossily.
        bpy.ops.export_scene.fbx(filepath=exports[-1], bake_anim=True, add_leaf_bones=False, bake_anim_simplify_factor=0.0,
                                 **FBX_VARIANTS[v])
    for exported in exports:
        back = exported + ".bvh"
        run("convert", exported, "-o", back)
        d = largest_distance(bvh, back)
        check(d < TOLERANCE, f"{os.path.basename(exported)}: every joint within {TOLERANCE} of {os.path.basename(bvh)} ({d:.2g})")
    if split:
        splits_alike(bvh, glb)


def saved_pose_fbx(bvh):
    """An FBX without a mesh holds the pose it was saved in (Blender: the current frame's) where
    its rest should be. A rest keyframe is put before the clip's first, the FBX saved at a walking
    frame: read as it is, it is off by the walking pose (and decouple says so); with --rest-frame 0
    it reads as the glTF of the same scene, whose nodes hold the armature's real rest."""
    fresh_scene()
    rig = import_bvh(bvh)
    scene = bpy.context.scene
    scene.frame_start = 0
    for pb in rig.pose.bones:
        pb.location = (0.0, 0.0, 0.0)
        pb.rotation_euler = (0.0, 0.0, 0.0)
        pb.rotation_quaternion = (1.0, 0.0, 0.0, 0.0)
        pb.keyframe_insert("location", frame=0)
        pb.keyframe_insert("rotation_quaternion" if pb.rotation_mode == "QUATERNION" else "rotation_euler", frame=0)
    scene.frame_set(40)
    fbx, glb = os.path.join(WORK, "saved_pose.fbx"), os.path.join(WORK, "saved_pose.glb")
    bpy.ops.export_scene.fbx(filepath=fbx, bake_anim=True, add_leaf_bones=False, bake_anim_simplify_factor=0.0)
    bpy.ops.export_scene.gltf(filepath=glb, export_format="GLB", export_animations=True)
    run("convert", glb, "-o", glb + ".bvh")
    plain = subprocess.run([DECOUPLE, "convert", fbx, "-o", fbx + ".plain.bvh"], check=True, capture_output=True, text=True)
    check("no bind pose" in plain.stderr and "--rest-frame" in plain.stderr, "an FBX without a mesh is read with a warning: " + plain.stderr.strip())
    angle, _ = differences(glb + ".bvh", fbx + ".plain.bvh")
    check(angle > 5.0, f"read as it is, its rotations are off by the saved pose ({angle:.3g} degrees)")
    run("convert", fbx, "--rest-frame", "0", "-o", fbx + ".bvh")
    angle, distance = differences(glb + ".bvh", fbx + ".bvh")
    check(angle < 1e-3 and distance < TOLERANCE,
          f"with --rest-frame 0 its rotations are the glTF's ({angle:.2g} degrees, {distance:.2g} units)")
    splits_alike(glb, fbx, "--rest-frame", "0")


def gltf_json(path):
    """The JSON chunk of a .glb file."""
    with open(path, "rb") as f:
        data = f.read()
    length = struct.unpack_from("<I", data, 12)[0]
    return json.loads(data[20:20 + length])


def mesh_facts(doc):
    """Vertex counts of every primitive, the skins' joint names, the materials' names."""
    names = [n.get("name") for n in doc["nodes"]]
    return ([doc["accessors"][p["attributes"]["POSITION"]]["count"] for m in doc.get("meshes", []) for p in m["primitives"]],
            [[names[j] for j in s["joints"]] for s in doc.get("skins", [])],
            [m.get("name") for m in doc.get("materials", [])])


def import_gltf(path, fps):
    """Blender's glTF importer keys its actions at the scene's rate, time 0 at frame 0."""
    bpy.context.scene.render.fps = fps
    bpy.context.scene.render.fps_base = 1.0
    bpy.ops.import_scene.gltf(filepath=path)


def imported_vertices(path):
    fresh_scene()
    import_gltf(path, 24)
    return sum(len(o.data.vertices) for o in bpy.context.scene.objects if o.type == "MESH")


def heads(ob, frames, first=1):
    """{frame: {bone: world head}}, frame counted from `first` (the BVH importer's 1, glTF's 0)."""
    out = {}
    for f in frames:
        bpy.context.scene.frame_set(f - 1 + first)
        out[f] = {pb.name: ob.matrix_world @ pb.head for pb in ob.pose.bones}
    return out


def skinned_character(bvh):
    fresh_scene()
    rig = import_bvh(bvh)
    # A body-sized mesh around the skeleton, bound with Blender's automatic weights.
    bpy.ops.mesh.primitive_cylinder_add(vertices=24, radius=0.15 * rig.dimensions.z, depth=rig.dimensions.z,
                                        location=rig.matrix_world @ rig.data.bones[0].head_local)
    body = bpy.context.object
    bpy.ops.object.modifier_add(type="SUBSURF")
    bpy.ops.object.modifier_apply(modifier=body.modifiers[0].name)
    body.select_set(True)
    rig.select_set(True)
    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.parent_set(type="ARMATURE_AUTO")
    character = os.path.join(WORK, "character.glb")
    bpy.ops.export_scene.gltf(filepath=character, export_format="GLB", export_animations=True, export_skins=True)
    character_fbx = os.path.join(WORK, "character.fbx")
    bpy.ops.export_scene.fbx(filepath=character_fbx, bake_anim=True, add_leaf_bones=False, bake_anim_simplify_factor=0.0)
    # A skinned character's zero pose is the pose its mesh was bound in (the skin's inverse bind
    # matrices; an FBX's nodes hold the pose it was saved in), so its rotations are the BVH's own.
    for exported in (character, character_fbx):
        run("convert", exported, "-o", exported + ".bvh")
        angle, distance = differences(bvh, exported + ".bvh")
        check(angle < 1e-3 and distance < TOLERANCE,
              f"{os.path.basename(exported)}: rotations from the bind pose are the BVH's ({angle:.2g} degrees, {distance:.2g} units)")
    out = os.path.join(WORK, "character-split")
    run("split", MODEL, character, "--format", "glb", "--out", out)
    run("split", MODEL, character, "--out", out + "-bvh")
    layers = os.path.join(out, "layers.glb")
    before, after = mesh_facts(gltf_json(character)), mesh_facts(gltf_json(layers))
    check(before == after and len(before[0]) == 1 and len(before[1]) == 1,
          f"layers.glb keeps the character's mesh ({before[0][0]} vertices), skin ({len(before[1][0])} joints) and materials")
    vertices = imported_vertices(character)

    fresh_scene()
    fps = round(json.loads(run("info", character, "--json"))["frame_rate_hz"])
    import_gltf(layers, fps)
    meshes = [o for o in bpy.context.scene.objects if o.type == "MESH"]
    rigs = [o for o in bpy.context.scene.objects if o.type == "ARMATURE"]
    check(len(meshes) == 1 and len(rigs) == 1, "layers.glb imports into Blender as the character: one mesh, one armature")
    check(len(meshes[0].data.vertices) == vertices, f"with the {vertices} vertices the character imports with")
    check(any(m.type == "ARMATURE" for m in meshes[0].modifiers), "the mesh is skinned to the armature")
    actions = sorted(a.name for a in bpy.data.actions)
    check(all(any(a.startswith(n) for a in actions) for n in ("original", "mechanics", "expression", "network")),
          f"an action per layer ({', '.join(actions)})")
    glb_rig = rigs[0]
    glb_rig.animation_data.action = next(a for a in bpy.data.actions if a.name.startswith("mechanics"))
    bvh_rig = import_bvh(os.path.join(out + "-bvh", "mechanics.bvh"))
    frames = list(range(1, bpy.context.scene.frame_end + 1, 37))
    a, b = heads(glb_rig, frames, first=0), heads(bvh_rig, frames)
    worst = max((a[f][name] - b[f][name]).length for f in frames for name in a[f] if name in b[f])
    check(len(a[frames[0]]) == len(b[frames[0]]), f"the same {len(a[frames[0]])} bones")
    check(worst < TOLERANCE, f"layers.glb's mechanics within {TOLERANCE} of mechanics.bvh in Blender ({worst:.2g}, {len(frames)} frames)")


exported_clips_read_back("cmu_02_01", os.path.join(DATA, "neutral", "02_01.bvh"), split=True)
exported_clips_read_back("mixamo_walk", os.path.join(DATA, "other-rigs", "mixamo", "Walk-In-Circle.bvh"), tuple(FBX_VARIANTS))
saved_pose_fbx(os.path.join(DATA, "neutral", "02_01.bvh"))
skinned_character(os.path.join(DATA, "neutral", "02_01.bvh"))
print("blender exports: all checks passed")

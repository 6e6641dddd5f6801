"""The split as Blender layers: `<action>.mechanics` is the armature's action and
`<action>.expression` an NLA strip under it, both blended in Combine mode, so

    pose = X^g * B'    (quaternions; root location: g * dx + B')

with B' the body mechanics, X = O B'^-1 the expression in each bone's rest frame and g the strip's
influence: 0 gives B', 1 the original O, 1.5 what `decouple modulate --gain 1.5` makes (Blender
raises X to the influence the short way round, as Decouple's modulate does). A strip's influence
stops at 1, so gains above 1 put a second strip of the same action at influence g - 1 above the
first: X * X^(g-1) = X^g.

Combine composes quaternions only (Euler angles it adds), so a split turns the bones of the tree to
quaternion rotation and remembers their modes; Restore puts them and the original action back.
"""

import json

import numpy as np

from . import quats, rig

TRACK = "Decouple expression"
BOOST = "Decouple expression above 1"
NEW = " (new)"  # a track's name while an install makes it
MAX_GAIN = 3.0


def expression_tracks(ob):
    """The expression's NLA tracks on `ob` (the strip up to gain 1, and the one above), a list."""
    ad = ob.animation_data
    return [t for t in ad.nla_tracks if t.name in (TRACK, BOOST)] if ad else []


def set_expression_action(ob, action):
    """`action` as the expression strips' action (the gain stays as it is)."""
    for track in expression_tracks(ob):
        if track.strips:
            track.strips[0].action = action


def _remove_tracks(ob):
    for track in expression_tracks(ob):
        ob.animation_data.nla_tracks.remove(track)


REPLACED = "decouple_replaced"  # marks an earlier layer a new one replaces, until the operation succeeds


def _replace_action(name, make):
    """A new action called `name` from make(). An earlier one of that name made by Decouple steps
    aside (renamed, marked): finish_replacing() drops it once the operation succeeded, and
    undo_replacing() brings it back when it failed."""
    old = bpy_data().actions.get(name)
    if old is not None and old.get("decouple_layer"):
        old.name = name + ".replaced"
        old[REPLACED] = name
    action = make()
    action.name = name
    return action


def _replaced():
    return [a for a in bpy_data().actions if a.get(REPLACED)]


def finish_replacing():
    """Drops the layers that new ones replaced."""
    for a in _replaced():
        bpy_data().actions.remove(a)


def undo_replacing():
    """Brings back, under their names, the layers that new ones were to replace."""
    for a in _replaced():
        a.name = a[REPLACED]
        del a[REPLACED]


def bpy_data():
    import bpy

    return bpy.data


def mechanics_action(space, source, frames, basis, location, name=None):
    """`<source>.mechanics` (or `name`): a copy of the source (every channel a split does not
    rewrite stays, so scale keys, other bones and custom properties play as before) with the
    pose `basis`, `location` keyed."""
    def make():
        a = source.copy()
        for fc in [fc for fc in a.fcurves if fc.data_path in rig.replaced_paths(space)]:
            a.fcurves.remove(fc)
        return a

    action = _replace_action(name or source.name + ".mechanics", make)
    rig.write_pose(space, action, frames, basis, location)
    action["decouple_layer"] = "mechanics"
    action["decouple_source"] = source.name
    return action


def expression_action(space, name, frames, target_basis, target_location, mechanics_basis, mechanics_location, part_gain=None):
    """The expression X = T B'^-1 per bone (T: the pose the strip at influence 1 gives, the
    original or a mix) and the root's location T - B'; part_gain [J] raises each bone's X to it."""
    x = quats.positive(quats.multiply(target_basis, quats.conjugate(mechanics_basis)))
    dx = target_location - mechanics_location
    if part_gain is not None:
        x = quats.power(x, np.asarray(part_gain)[None, :])
        dx = dx * part_gain[0]
    action = _replace_action(name, lambda: bpy_data().actions.new(name))
    rig.write_pose(space, action, frames, x, dx)
    action["decouple_layer"] = "expression"
    return action


def _strip(ob, track_name, action, frame, influence):
    track = ob.animation_data.nla_tracks.new()
    track.name = track_name
    strip = track.strips.new(action.name, int(frame), action)
    strip.blend_type = "COMBINE"
    strip.extrapolation = "HOLD"
    strip.use_animated_influence = True  # the only way a strip's influence is read; one flat key
    fc = strip.fcurves.find("influence")
    if fc is None:
        strip.keyframe_insert("influence")
        fc = strip.fcurves.find("influence")
    fc.keyframe_points[0].co[1] = influence
    strip.influence = influence
    return strip


def install(ob, space, source, mechanics, expression, gain):
    """Hangs the layers on `ob`: mechanics as its action (Combine), expression strips under it."""
    modes = {name: ob.pose.bones[name].rotation_mode for name in space.names}
    if "decouple_rotation_modes" not in ob:  # the rig's own modes, from before any split
        ob["decouple_rotation_modes"] = json.dumps(modes)
    for name in space.names:
        ob.pose.bones[name].rotation_mode = "QUATERNION"
    source.use_fake_user = True  # no longer the active action: kept in the file for Restore
    ad = ob.animation_data
    start = mechanics.frame_range[0]
    # The new tracks first, under names of their own: the old ones go only once these are made.
    _strip(ob, TRACK + NEW, expression, start, min(gain, 1.0))
    _strip(ob, BOOST + NEW, expression, start, max(gain - 1.0, 0.0)).mute = gain <= 1.0
    ad.action = mechanics
    ad.action_blend_type = "COMBINE"
    ad.action_influence = 1.0
    ad.action_extrapolation = "HOLD"
    _remove_tracks(ob)
    for track in ad.nla_tracks:
        if track.name.endswith(NEW):
            track.name = track.name[: -len(NEW)]


def remove_new_tracks(ob):
    """The tracks an install that failed half way had made."""
    ad = ob.animation_data
    for track in [t for t in ad.nla_tracks if t.name.endswith(NEW)] if ad else []:
        ad.nla_tracks.remove(track)


def set_gain(ob, gain):
    """The expression gain g (0 to MAX_GAIN) as the strips' influences."""
    gain = min(max(gain, 0.0), MAX_GAIN)
    for track in expression_tracks(ob):
        if not track.strips:
            continue
        value = min(gain, 1.0) if track.name == TRACK else max(gain - 1.0, 0.0)
        strip = track.strips[0]
        fc = strip.fcurves.find("influence")
        if fc is not None and len(fc.keyframe_points) == 1:  # keys the user set are theirs
            fc.keyframe_points[0].co[1] = value
            fc.update()
        strip.influence = value
        if track.name == BOOST:
            strip.mute = gain <= 1.0


def layered(ob, baked_too=False):
    """The expression strip's action and the mechanics action on `ob`, or (None, None); with
    baked_too also while a bake (the layers muted under it) is the armature's action."""
    ad = ob.animation_data
    if ad is None or ad.action is None:
        return None, None
    track = ad.nla_tracks.get(TRACK)
    expression = track.strips[0].action if track and track.strips else None
    if ad.action.get("decouple_layer") == "mechanics":
        return expression, ad.action
    if baked_too and ad.action.get("decouple_layer") == "baked" and expression is not None:
        return expression, bpy_data().actions.get(ad.action.get("decouple_mechanics", ""))
    return None, None


def _play(ob, action, baked):
    """`action` as the armature's action: a bake alone (Replace, the strips muted), or the
    mechanics over the strips (Combine)."""
    for track in expression_tracks(ob):
        track.mute = baked
    ob.animation_data.action = action
    ob.animation_data.action_blend_type = "REPLACE" if baked else "COMBINE"


def show_baked(ob, baked):
    """`baked` as the armature's action, the layers kept under it, muted."""
    ad = ob.animation_data
    baked["decouple_mechanics"] = ad.action.name if ad.action.get("decouple_layer") == "mechanics" else ad.action.get(
        "decouple_mechanics", "")
    _play(ob, baked, True)


def show_layers(ob):
    """Back from a bake to the live layers."""
    ad = ob.animation_data
    mechanics = bpy_data().actions.get(ad.action.get("decouple_mechanics", "")) if ad.action else None
    if mechanics is None:
        raise rig.RigError(f"'{ob.name}' shows no bake of its layers")
    _play(ob, mechanics, False)


def restore(ob):
    """Undoes a split: the source action back as the armature's action, the strips gone, the
    bones' rotation modes as they were. The layer actions stay in the file (with no user)."""
    _, mechanics = layered(ob, baked_too=True)
    if mechanics is None:
        raise rig.RigError(f"'{ob.name}' has no Decouple layers to take off")
    source = bpy_data().actions.get(mechanics.get("decouple_source", ""))
    if source is None:
        raise rig.RigError(f"the action '{mechanics.get('decouple_source', '')}' the layers were made from is gone")
    _remove_tracks(ob)
    ad = ob.animation_data
    ad.action = source
    ad.action_blend_type = "REPLACE"
    for name, mode in json.loads(ob.get("decouple_rotation_modes", "{}")).items():
        if name in ob.pose.bones:
            ob.pose.bones[name].rotation_mode = mode
    if "decouple_rotation_modes" in ob:
        del ob["decouple_rotation_modes"]
    return source

"""What the panel's buttons do, without the UI: read the armature's action, run Decouple's runtime
(the `decouple` module, the same functions as the command line), hang the layers in the NLA.

Every function computes everything before it changes the scene, and undoes what it made if writing
fails, so an error leaves the file as it was.
"""

import base64
import collections
import hashlib
import json
import os
import tempfile
import time
from contextlib import contextmanager

import numpy as np

from . import layers, rig

PARTS = ("legs", "spine", "head", "arms", "hands")  # the panel's sliders, the coarse to the fine


def module():
    """The `decouple` module: the add-on's own copy (the zip holds it), else the installed one."""
    try:
        from . import decouple
    except ImportError:
        try:
            import decouple
        except ImportError:
            raise rig.RigError("the decouple Python module is missing: install the add-on's zip, or run cmake --install") from None
    return decouple


_models = {}
_person_models = collections.OrderedDict()  # sha256 of ob.decouple.person_model -> Model, least recently used first
PERSON_MODELS_KEPT = 8


def bundled_model():
    """The model when the preferences name none: $DECOUPLE_MODEL, else the one the zip ships in
    the add-on's folder, else a source checkout's models/cmu-neutral-300.dcm; '' without any."""
    if os.environ.get("DECOUPLE_MODEL"):
        return os.environ["DECOUPLE_MODEL"]
    here = os.path.dirname(os.path.abspath(__file__))
    for name in sorted(os.listdir(here)):
        if name.endswith(".dcm"):
            return os.path.join(here, name)
    checkout = os.path.join(os.path.dirname(os.path.dirname(here)), "models", "cmu-neutral-300.dcm")
    return checkout if os.path.exists(checkout) else ""


def load_model(path):
    """The model at `path` (loaded and verified once per session)."""
    if not path:
        raise rig.RigError("no model file: set one in the add-on's preferences")
    key = os.path.realpath(path)
    if key not in _models:
        try:
            _models[key] = module().load_model(path)
        except (ValueError, OSError) as e:
            raise rig.RigError(str(e)) from None
    return _models[key]


def object_model(ob, model_path):
    """The model that splits `ob`'s actions: the one adapted to its performer when its calibration
    is in use and was made with Adapt the model (ob.decouple.person_model), else the model at
    `model_path`."""
    settings = ob.decouple
    if not (settings.use_actor and settings.person_model):
        return load_model(model_path)
    key = hashlib.sha256(settings.person_model.encode()).hexdigest()
    if key in _person_models:
        _person_models.move_to_end(key)  # the most recently used
    else:
        with tempfile.TemporaryDirectory(prefix="decouple-") as folder:
            path = os.path.join(folder, "person.dcm")
            with open(path, "wb") as f:
                f.write(base64.b64decode(settings.person_model))
            _person_models[key] = call(module().load_model, path)
    # Each Calibrate with Adapt the model makes a new one (about 1 MB loaded): the least recently
    # used go, and come back from the .blend file if asked for again.
    while len(_person_models) > max(1, PERSON_MODELS_KEPT):
        _person_models.popitem(last=False)
    return _person_models[key]


def scene_fps(scene):
    """The scene's frame rate, frames per second: the rate the action plays at."""
    return scene.render.fps / scene.render.fps_base


def source_action(ob):
    """The action a split works on: the armature's action, or the one its layers were made from."""
    ad = ob.animation_data
    if ad is None or ad.action is None:
        raise rig.RigError(f"'{ob.name}' has no action to split")
    if ad.action.get("decouple_layer"):  # a layer, a bake or a mix Decouple made
        import bpy

        source = bpy.data.actions.get(ad.action.get("decouple_source", ""))
        if source is None:
            raise rig.RigError(f"the action '{ad.action.get('decouple_source', '')}' the layers were made from is gone")
        return source
    return ad.action


def source_modes(ob):
    """The rotation modes the source action was keyed in ({bone: mode}; empty before a split)."""
    return json.loads(ob.get("decouple_rotation_modes", "{}"))


def read_take(ob, action, fps, progress=None):
    """The take `action` plays on armature `ob` as a clip: (space, clip, frames, basis, location)."""
    space = rig.RigSpace(ob)
    rig.check_moves_body(space, action)
    frames = rig.action_frames(action)
    basis, location = rig.read_basis(space, action, frames, source_modes(ob), progress)
    return space, clip_of(space, action, frames, basis, location, fps), frames, basis, location


def clip_of(space, action, frames, basis, location, fps):
    """A decouple.Clip of the pose `basis`, `location` (and the action's other bone locations)."""
    locations = rig.read_locations(space, action, frames)
    positions = None if locations is None else space.joint_positions(locations)
    return call(module().Clip.from_arrays, space.names, space.parents, space.offsets(), space.clip_rotations(basis),
                space.root_positions(location), fps, end_sites=space.end_sites(), joint_positions=positions,
                name=f"{space.object.name}/{action.name}")


def call(function, *args, **kwargs):
    """A `decouple` function with its errors (ValueError, OSError: one line) as RigError."""
    try:
        return function(*args, **kwargs)
    except (ValueError, OSError) as e:
        # The runtime's messages name the command line's option; here it is the panel's field.
        raise rig.RigError(str(e).replace("--joint-map map.yaml", "the panel's Joint map (a YAML file)")) from None


@contextmanager
def actor_file(text):
    """A calibration (YAML text, '' for none) as the file path the runtime reads."""
    if not text:
        yield ""
        return
    with tempfile.TemporaryDirectory(prefix="decouple-") as folder:
        path = os.path.join(folder, "actor.yaml")
        with open(path, "w") as f:
            f.write(text)
        yield path


@contextmanager
def all_or_nothing(ob):
    """Actions and tracks made inside go again if the block fails, the layers they were to replace
    come back, and the object's action, blend setting, strips' actions and rotation modes are put
    back."""
    import bpy

    actions = set(bpy.data.actions)
    ad = ob.animation_data
    strips = [(t, t.strips[0].action) for t in ad.nla_tracks if t.strips] if ad else []
    before = (ad.action, ad.action_blend_type) if ad else None
    modes = {pb.name: pb.rotation_mode for pb in ob.pose.bones}
    had_modes = ob.get("decouple_rotation_modes")
    try:
        yield
        layers.finish_replacing()
    except Exception:
        for a in set(bpy.data.actions) - actions:
            bpy.data.actions.remove(a)
        layers.undo_replacing()
        layers.remove_new_tracks(ob)
        if ad and before:
            ad.action, ad.action_blend_type = before
            for track, action in strips:
                try:
                    if track.strips and action is not None:
                        track.strips[0].action = action
                except ReferenceError:  # a track the block removed
                    pass
        for name, mode in modes.items():
            ob.pose.bones[name].rotation_mode = mode
        if had_modes is None and "decouple_rotation_modes" in ob:
            del ob["decouple_rotation_modes"]
        raise


def joint_map(ob):
    """The armature's joint map file (decouple map --save-map, or joints by hand), '' for none."""
    import bpy

    return bpy.path.abspath(ob.decouple.joint_map) if ob.decouple.joint_map else ""


def part_gains(ob, space, parts):
    """Per bone of `space`, the gain of the finest body part it is in ({part: gain}, 1 elsewhere)."""
    settings = ob.decouple
    gain = np.ones(len(space.names))
    index = {n: i for i, n in enumerate(space.names)}
    for part in PARTS:  # coarse to fine: a hand's own gain wins over its arm's
        for name in parts.get(part, []):
            gain[index[name]] = getattr(settings, "gain_" + part)
    return gain


def finger_posture(settings):
    """The module's finger_posture for an armature's settings: 'take' or 'model'."""
    return "take" if settings.finger_posture_take else "model"


def split(ob, scene, model_path, progress=None):
    """Splits the armature's action into mechanics and expression layers (the NLA above).
    Returns a one-line report."""
    settings = ob.decouple
    start = time.perf_counter()
    source = source_action(ob)
    model = object_model(ob, model_path)
    space, clip, frames, basis, location = read_take(ob, source, scene_fps(scene), progress)
    with actor_file(settings.actor_yaml if settings.use_actor else "") as actor:
        result = call(model.split, clip, actor=actor, foot_fix=settings.foot_fix, joint_map=joint_map(ob),
                      finger_posture=finger_posture(settings))
    mech_basis = space.basis_rotations(result.mechanics.rotations)
    mech_location = space.root_location(result.mechanics.root_positions)
    gains = part_gains(ob, space, result.body_parts)
    with all_or_nothing(ob):
        mechanics = layers.mechanics_action(space, source, frames, mech_basis, mech_location)
        expression = layers.expression_action(space, source.name + ".expression", frames, basis, location, mech_basis, mech_location,
                                              gains)
        expression["decouple_target"] = source.name
        layers.install(ob, space, source, mechanics, expression, settings.gain)
    mean = float(np.degrees(2 * np.arccos(np.clip(np.abs(result.expression.rotations[..., 0]), 0, 1))).mean())
    return (f"split '{source.name}': {len(frames)} frames, {len(space.names)} bones, mean expression {mean:.1f} degrees "
            f"({time.perf_counter() - start:.1f} s)")


def _layers_of(ob):
    expression, mechanics = layers.layered(ob, baked_too=True)
    if mechanics is None or expression is None:
        raise rig.RigError(f"split '{ob.name}' first")
    return expression, mechanics


def rekey_parts(ob, scene, model_path):
    """The expression strip's keys again with the body-part gains (the strip's influence, the
    overall gain, stays live). Returns a one-line report."""
    import bpy

    expression, mechanics = _layers_of(ob)
    target = bpy.data.actions.get(expression.get("decouple_target", ""))
    if target is None:
        raise rig.RigError(f"the action '{expression.get('decouple_target', '')}' the expression was made from is gone")
    model = object_model(ob, model_path)
    modes = source_modes(ob) if target.get("decouple_layer") is None else {}
    space = rig.RigSpace(ob)
    frames = rig.action_frames(mechanics)
    basis, location = rig.read_basis(space, target, frames, modes)
    mech_basis, mech_location = rig.read_basis(space, mechanics, frames)
    clip = clip_of(space, target, frames, basis, location, scene_fps(scene))
    gains = part_gains(ob, space, call(model.body_parts, clip, joint_map=joint_map(ob)))
    with all_or_nothing(ob):
        name = expression.name
        keyed = layers.expression_action(space, name + ".new", frames, basis, location, mech_basis, mech_location, gains)
        keyed["decouple_target"] = target.name
        layers.set_expression_action(ob, keyed)
        bpy.data.actions.remove(expression)
        keyed.name = name
    parts = ", ".join(f"{p} {getattr(ob.decouple, 'gain_' + p):g}" for p in PARTS)
    return f"expression of '{target.name}' keyed with part gains {parts}"


def mix(ob, other, scene, model_path, progress=None):
    """The expression of `other`'s action (weight ob.decouple.mix_weight, the rest this action's
    own) on this armature's body mechanics, as `decouple mix` makes it: an action
    `<action>.mix` (the whole result) and the expression strip re-keyed to give it at influence 1.
    Each armature's action is split as its own split would: with its performer's calibration and
    model (object_model) and its own joint map."""
    import bpy

    settings = ob.decouple
    if other is None or other.type != "ARMATURE" or other == ob:
        raise rig.RigError("choose another armature to take the expression from")
    model = object_model(ob, model_path)
    other_model = object_model(other, model_path)
    fps = scene_fps(scene)
    source = source_action(ob)
    space, clip, frames, basis, location = read_take(ob, source, fps, progress)
    other_source = source_action(other)
    other_clip = read_take(other, other_source, fps)[1]
    w = settings.mix_weight
    own_actor = settings.actor_yaml if settings.use_actor else ""
    other_actor = other.decouple.actor_yaml if other.decouple.use_actor else ""
    with actor_file(own_actor) as actor, actor_file(other_actor) as theirs:
        theirs_source = module().Source(other_clip, 1.0 if w >= 1.0 else w, actor=theirs, model=other_model,
                                        joint_map=joint_map(other))
        sources = theirs_source if w >= 1.0 else [module().Source(clip, 1.0 - w, actor=actor), theirs_source]
        mixed = call(model.mix, clip, sources, actor=actor, foot_fix=settings.foot_fix, joint_map=joint_map(ob),
                     finger_posture=finger_posture(settings))
    if not layers.layered(ob)[1]:
        split(ob, scene, model_path)
    expression, mechanics = _layers_of(ob)
    mech_basis, mech_location = rig.read_basis(space, mechanics, frames)
    target_basis = space.basis_rotations(mixed.rotations)
    target_location = space.root_location(mixed.root_positions)
    with all_or_nothing(ob):
        result = layers.mechanics_action(space, source, frames, target_basis, target_location, name=source.name + ".mix")
        result["decouple_layer"] = "mix"
        keyed = layers.expression_action(space, source.name + ".expression.mix", frames, target_basis, target_location, mech_basis,
                                         mech_location, part_gains(ob, space, call(model.body_parts, clip, joint_map=joint_map(ob))))
        keyed["decouple_target"] = result.name
        layers.set_expression_action(ob, keyed)
    return f"mixed {w:g} of the expression of '{other_source.name}' onto '{source.name}'"


def calibrate(ob, actions, scene, model_path):
    """A calibration of the performer from neutral `actions` of this armature (None entries and
    repeats skipped; of several kinds, it follows the motion as `decouple calibrate` on several
    takes does), stored on the object (ob.decouple.actor_yaml) for later splits. With Adapt the
    model (ob.decouple.adapt) the model is first adapted to the same actions (`decouple adapt`,
    stored as ob.decouple.person_model) and the calibration made with it, so later splits use
    both. Returns a one-line report."""
    chosen = []
    for action in actions:
        if action is not None and action not in chosen:
            chosen.append(action)
    if not chosen:
        raise rig.RigError("choose a neutral action of this performer to calibrate from")
    model = load_model(model_path)
    clips = [read_take(ob, action, scene_fps(scene))[1] for action in chosen]
    person = ""
    with tempfile.TemporaryDirectory(prefix="decouple-") as folder:
        if ob.decouple.adapt:
            # The performer's model first: the calibration is then made with it, as a split uses it.
            model_file = os.path.join(folder, "person.dcm")
            model = call(model.adapt, clips, output=model_file, joint_map=joint_map(ob))
            with open(model_file, "rb") as f:
                person = base64.b64encode(f.read()).decode()
        path = os.path.join(folder, "actor.yaml")
        summary = call(model.calibrate, clips, output=path, joint_map=joint_map(ob))
        with open(path) as f:
            text = f.read()
    names = ", ".join(f"'{action.name}'" for action in chosen)
    ob.decouple.person_model = person
    ob.decouple.actor_yaml = text
    ob.decouple.actor_action = ", ".join(action.name for action in chosen)
    ob.decouple.use_actor = True
    largest = sorted(summary["joints"].items(), key=lambda kv: -kv[1]["offset_deg"])[:3]
    joints = ", ".join(f"{name} {v['offset_deg']:.1f}" for name, v in largest)
    warning = "; it does not look neutral" if summary["not_neutral"] and len(chosen) == 1 else ""
    if summary["not_neutral"] and len(chosen) > 1:
        warning = "; not neutral: " + ", ".join(summary["not_neutral"])
    left_out = [joint for take in summary["takes"] for joint in take["left_out"]]
    if left_out:  # more than any posture off for the whole action: a flipped segment
        warning += f"; {', '.join(left_out)} left out (turned more than 90 degrees throughout)"
    follows = "; each frame takes the constants of the actions it moves like" if summary["follows_motion"] else ""
    adapted = "; the model adapted to them" if person else ""
    return f"calibrated on {names}{adapted}: largest offsets {joints} degrees{follows}{warning}"


def gain_text(ob, parts, overall):
    """The layers' gains as `decouple modulate --gain` takes them: the overall gain for every joint
    (`*`), times each body part's own (the most specific part wins, as in the panel)."""
    settings = ob.decouple
    entries = [f"*={overall:.6g}"]
    for part in PARTS:
        if parts.get(part):
            entries.append(f"{part}={overall * getattr(settings, 'gain_' + part):.6g}")
    return ",".join(entries)


def bake(ob, scene, model_path, progress=None):
    """The layers at their current gains as one action, `<action>.baked`, made by
    `decouple modulate` with the foot fix re-solved for these gains (the strips alone fix the feet
    only at gains 0 and 1). It becomes the armature's action; the layers stay, muted."""
    _, mechanics = _layers_of(ob)
    settings = ob.decouple
    model = object_model(ob, model_path)
    source = source_action(ob)
    space, clip, frames, _, _ = read_take(ob, source, scene_fps(scene), progress)
    gains = gain_text(ob, call(model.body_parts, clip, joint_map=joint_map(ob)), settings.gain)
    with actor_file(settings.actor_yaml if settings.use_actor else "") as actor:
        edited = call(model.modulate, clip, gains, actor=actor, foot_fix=settings.foot_fix, joint_map=joint_map(ob),
                      finger_posture=finger_posture(settings))
    basis = space.basis_rotations(edited.rotations)
    location = space.root_location(edited.root_positions)
    with all_or_nothing(ob):
        baked = layers.mechanics_action(space, source, frames, basis, location, name=source.name + ".baked")
        baked["decouple_layer"] = "baked"
        layers.show_baked(ob, baked)
    return f"baked '{source.name}' at gains {gains} into '{baked.name}'"

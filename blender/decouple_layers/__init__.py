"""Decouple for Blender: split an armature's action into body mechanics and expressiveness, as
NLA layers whose influence is the expression gain; mix another armature's expression in; calibrate
to a performer. The work is done by the `decouple` Python module (Decouple's C++ runtime), which
the add-on's zip carries beside this file with the shipped model."""

bl_info = {
    "name": "Decouple: mechanics and expression layers",
    "author": "Decouple",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "3D Viewport > Sidebar > Decouple",
    "description": "Split motion capture into body mechanics and expressiveness layers and edit them",
    "category": "Animation",
}

if "bpy" in locals():  # Blender's script reload: pick up edited submodules
    import importlib

    from . import layers, pipeline, quats, rig

    for _m in (quats, rig, layers, pipeline):
        importlib.reload(_m)

import warnings

import bpy

from . import layers, pipeline, rig


def _gain_changed(settings, context):
    ob = settings.id_data
    if ob.animation_data:
        layers.set_gain(ob, settings.gain)


def _is_armature(_settings, ob):
    return ob.type == "ARMATURE"


class DecoupleAction(bpy.types.PropertyGroup):
    """One more neutral action to calibrate on."""

    action: bpy.props.PointerProperty(name="Action", type=bpy.types.Action)


class DecoupleSettings(bpy.types.PropertyGroup):
    """Per armature: the split's options and the layers' controls."""

    gain: bpy.props.FloatProperty(name="Expression", description="Expression gain: 0 the body mechanics alone, 1 the original, "
                                  "above 1 exaggerated (the strips' influence)", default=1.0, min=0.0, max=layers.MAX_GAIN,
                                  update=_gain_changed)
    foot_fix: bpy.props.BoolProperty(name="Foot fix", description="Keep planted feet planted in the body mechanics", default=True)
    use_actor: bpy.props.BoolProperty(name="Use calibration", description="Remove the performer's constant posture (Calibrate) "
                                      "before splitting", default=False)
    finger_posture_take: bpy.props.BoolProperty(name="Hands' posture from the take",
                                                description="The fingers' and thumbs' constant posture is this take's own and stays "
                                                "in the body mechanics (decouple split --finger-posture take): on a capture it is "
                                                "the performer's hand posture, not motion", default=True)
    actor_yaml: bpy.props.StringProperty(name="Calibration", description="The performer's calibration (decouple calibrate's YAML)")
    adapt: bpy.props.BoolProperty(name="Adapt the model", description="Calibrate also refits the model's output layer to the "
                                  "neutral actions (decouple adapt): a model of this performer, which follows their arm swing "
                                  "and gait where a constant cannot; it serves the kinds of motion of those actions",
                                  default=False)
    person_model: bpy.props.StringProperty(name="Performer's model", description="The model adapted to the performer (base64 "
                                           "of decouple adapt's .dcm file), used with the calibration; empty: the add-on's model")
    actor_action: bpy.props.StringProperty(name="Calibrated on")
    calibration_action: bpy.props.PointerProperty(name="Neutral action", type=bpy.types.Action,
                                                  description="A neutral take of this performer on this armature")
    calibration_more: bpy.props.CollectionProperty(type=DecoupleAction, name="Also calibrate on",
                                                   description="More neutral actions of this performer, of other kinds (a run, a "
                                                   "turn): each frame of a split then removes the constants of the takes it moves like")
    mix_source: bpy.props.PointerProperty(name="From", type=bpy.types.Object, poll=_is_armature,
                                          description="The armature whose action's expression to mix in")
    mix_weight: bpy.props.FloatProperty(name="Weight", description="How much of the other action's expression (the rest is "
                                        "this action's own)", default=1.0, min=0.0, max=1.0)
    joint_map: bpy.props.StringProperty(name="Joint map", subtype="FILE_PATH", description="For a rig whose joints Decouple cannot "
                                        "name by itself: a YAML joint map (decouple map --save-map, or joints by hand)")
    gain_legs: bpy.props.FloatProperty(name="Legs", default=1.0, min=0.0, max=3.0)
    gain_spine: bpy.props.FloatProperty(name="Spine", default=1.0, min=0.0, max=3.0)
    gain_head: bpy.props.FloatProperty(name="Head", default=1.0, min=0.0, max=3.0)
    gain_arms: bpy.props.FloatProperty(name="Arms", default=1.0, min=0.0, max=3.0)
    gain_hands: bpy.props.FloatProperty(name="Hands", default=1.0, min=0.0, max=3.0)


class DecouplePreferences(bpy.types.AddonPreferences):
    bl_idname = __name__

    model_path: bpy.props.StringProperty(name="Model", subtype="FILE_PATH",
                                         description="A Decouple model file (.dcm); empty: the model shipped with the add-on")

    def draw(self, context):
        self.layout.prop(self, "model_path")


def model_path(context):
    prefs = context.preferences.addons.get(__name__)
    path = prefs.preferences.model_path if prefs else ""
    return bpy.path.abspath(path) if path else pipeline.bundled_model()


class _DecoupleOperator(bpy.types.Operator):
    """Runs one pipeline step on the active armature: a one-line report either way, the scene as it
    was on an error, the cursor's progress indicator while it works."""

    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.object is not None and context.object.type == "ARMATURE"

    def run(self, context, progress):
        raise NotImplementedError

    def execute(self, context):
        wm = context.window_manager
        wm.progress_begin(0, 100)
        try:
            # The module's warnings (a clip unlike every calibration take) go to the status bar too.
            with warnings.catch_warnings(record=True) as said:
                warnings.simplefilter("always", UserWarning)
                message = self.run(context, lambda fraction: wm.progress_update(int(100 * fraction)))
        except rig.RigError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        except Exception as e:  # a defect, not the user's input: one line here, the trace on the console
            import traceback

            traceback.print_exc()
            self.report({"ERROR"}, f"{self.bl_label} failed ({type(e).__name__}: {e}); the scene is as it was")
            return {"CANCELLED"}
        finally:
            wm.progress_end()
        for w in said:
            self.report({"WARNING"}, str(w.message))
        self.report({"INFO"}, message)
        return {"FINISHED"}


class DECOUPLE_OT_split(_DecoupleOperator):
    """Split the active action into body mechanics (the armature's action) and expression (an NLA
    strip in Combine mode whose influence is the expression gain)"""

    bl_idname = "decouple.split"
    bl_label = "Split"

    def run(self, context, progress):
        return pipeline.split(context.object, context.scene, model_path(context), progress)


class DECOUPLE_OT_apply_parts(_DecoupleOperator):
    """Key the expression again with the body-part gains"""

    bl_idname = "decouple.apply_parts"
    bl_label = "Apply part gains"

    def run(self, context, progress):
        return pipeline.rekey_parts(context.object, context.scene, model_path(context))


class DECOUPLE_OT_bake(_DecoupleOperator):
    """Bake the layers at their gains into one action, the foot fix solved again for them (what
    decouple modulate makes)"""

    bl_idname = "decouple.bake"
    bl_label = "Bake"

    def run(self, context, progress):
        return pipeline.bake(context.object, context.scene, model_path(context), progress)


class DECOUPLE_OT_show_layers(_DecoupleOperator):
    """Back from the baked action to the live layers"""

    bl_idname = "decouple.show_layers"
    bl_label = "Back to layers"

    def run(self, context, progress):
        layers.show_layers(context.object)
        return "the layers play again"


class DECOUPLE_OT_mix(_DecoupleOperator):
    """Put the expression of another armature's action onto this one's body mechanics"""

    bl_idname = "decouple.mix"
    bl_label = "Mix"

    def run(self, context, progress):
        ob = context.object
        return pipeline.mix(ob, ob.decouple.mix_source, context.scene, model_path(context), progress)


class DECOUPLE_OT_calibrate(_DecoupleOperator):
    """Calibrate to this performer from their neutral action, and the ones added to it"""

    bl_idname = "decouple.calibrate"
    bl_label = "Calibrate"

    def run(self, context, progress):
        ob = context.object
        more = [item.action for item in ob.decouple.calibration_more]
        return pipeline.calibrate(ob, [ob.decouple.calibration_action] + more, context.scene, model_path(context))


class _CalibrationActionsOperator(bpy.types.Operator):
    """Edits the active armature's list of neutral actions to calibrate on (instant, undoable)."""

    bl_options = {"REGISTER", "UNDO"}

    @staticmethod
    def applies(settings):
        raise NotImplementedError

    @staticmethod
    def edit(settings):
        raise NotImplementedError

    @classmethod
    def poll(cls, context):
        ob = context.object
        return ob is not None and ob.type == "ARMATURE" and cls.applies(ob.decouple)

    def execute(self, context):
        self.edit(context.object.decouple)
        return {"FINISHED"}


class DECOUPLE_OT_calibration_add(_CalibrationActionsOperator):
    """Keep the chosen neutral action for the calibration and choose another (of another kind: a run, a turn)"""

    bl_idname = "decouple.calibration_add"
    bl_label = "Add"

    @staticmethod
    def applies(settings):
        return settings.calibration_action is not None

    @staticmethod
    def edit(settings):
        if all(item.action != settings.calibration_action for item in settings.calibration_more):
            settings.calibration_more.add().action = settings.calibration_action
        settings.calibration_action = None


class DECOUPLE_OT_calibration_clear(_CalibrationActionsOperator):
    """Forget the actions added to the calibration"""

    bl_idname = "decouple.calibration_clear"
    bl_label = "Clear"

    @staticmethod
    def applies(settings):
        return len(settings.calibration_more) > 0

    @staticmethod
    def edit(settings):
        settings.calibration_more.clear()


class DECOUPLE_OT_restore(_DecoupleOperator):
    """Take the layers off: the original action back, the bones' rotation modes as they were"""

    bl_idname = "decouple.restore"
    bl_label = "Restore original"

    def run(self, context, progress):
        return f"'{layers.restore(context.object).name}' is the action again"


class DECOUPLE_PT_panel(bpy.types.Panel):
    bl_label = "Decouple"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Decouple"

    @classmethod
    def poll(cls, context):
        return context.object is not None and context.object.type == "ARMATURE"

    def draw(self, context):
        ob = context.object
        s = ob.decouple
        expression, mechanics = layers.layered(ob, baked_too=True)
        baked = mechanics is not None and ob.animation_data.action.get("decouple_layer") == "baked"
        col = self.layout.column()
        status = f"Layers of '{mechanics['decouple_source']}'" if mechanics else "Not split"
        col.label(text=status + (" (baked)" if baked else ""), icon="NLA")
        row = col.row(align=True)
        row.operator("decouple.split", icon="MOD_ARRAY")
        row.prop(s, "foot_fix", toggle=True)
        col.label(text="Joint map (other rigs, optional):")
        col.prop(s, "joint_map", text="")
        if mechanics:
            col.prop(s, "gain", slider=True)
            box = col.box()
            box.label(text="Body parts")
            for part in pipeline.PARTS:
                box.prop(s, "gain_" + part, slider=True)
            box.operator("decouple.apply_parts")
            row = col.row(align=True)
            row.operator("decouple.bake", icon="ACTION")
            if baked:
                row.operator("decouple.show_layers")
        box = col.box()
        box.label(text="Mix expression")
        box.prop(s, "mix_source")
        box.prop(s, "mix_weight", slider=True)
        box.operator("decouple.mix")
        box = col.box()
        box.label(text="Performer")
        box.label(text="Neutral action:")
        row = box.row(align=True)
        row.prop(s, "calibration_action", text="")
        row.operator("decouple.calibration_add", text="", icon="ADD")
        if len(s.calibration_more):
            row = box.row(align=True)
            row.label(text="Also: " + ", ".join(item.action.name for item in s.calibration_more if item.action))
            row.operator("decouple.calibration_clear", text="", icon="X")
        box.prop(s, "adapt")
        box.operator("decouple.calibrate")
        sub = box.row()
        sub.enabled = bool(s.actor_yaml)
        used = f"Use calibration ({s.actor_action}{', adapted model' if s.person_model else ''})"
        sub.prop(s, "use_actor", text=used if s.actor_yaml else "Use calibration")
        box.prop(s, "finger_posture_take")
        if mechanics:
            col.operator("decouple.restore", icon="LOOP_BACK")


classes = (DecoupleAction, DecoupleSettings, DecouplePreferences, DECOUPLE_OT_split, DECOUPLE_OT_apply_parts, DECOUPLE_OT_bake,
           DECOUPLE_OT_show_layers, DECOUPLE_OT_mix, DECOUPLE_OT_calibrate, DECOUPLE_OT_calibration_add, DECOUPLE_OT_calibration_clear,
           DECOUPLE_OT_restore, DECOUPLE_PT_panel)


def register():
    for c in classes:
        bpy.utils.register_class(c)
    bpy.types.Object.decouple = bpy.props.PointerProperty(type=DecoupleSettings)


def unregister():
    del bpy.types.Object.decouple
    for c in reversed(classes):
        bpy.utils.unregister_class(c)

"""The add-on's zip installs as a user installs it, and works on its own:

    BLENDER_USER_SCRIPTS=EMPTY_DIR blender -b --factory-startup --python tests/blender/test_install.py -- ZIP CLIP

Installs ZIP from Blender's preferences (into BLENDER_USER_SCRIPTS, not the user's own add-ons),
enables it, checks that it uses the decouple module and the model it carries (no PYTHONPATH, no
installed module), imports CLIP and splits it.
"""

import builtins
import os
import sys

import bpy
import io_anim_bvh.import_bvh as bvh_importer

ZIP, CLIP = sys.argv[sys.argv.index("--") + 1:][:2]
bvh_importer.open = lambda path, mode="r", *a, **k: builtins.open(path, mode.replace("U", ""), *a, **k)  # Blender 3.4 + Python 3.11


def check(condition, message):
    if not condition:
        raise AssertionError(message)
    print("ok:", message)


scripts = os.environ.get("BLENDER_USER_SCRIPTS", "")
check(scripts and not os.listdir(scripts), "installing into an empty BLENDER_USER_SCRIPTS")
bpy.ops.preferences.addon_install(filepath=ZIP, overwrite=True)
bpy.ops.preferences.addon_enable(module="decouple_layers")
import decouple_layers
from decouple_layers import pipeline

home = os.path.dirname(os.path.realpath(decouple_layers.__file__))
check(home.startswith(os.path.realpath(scripts)), f"the add-on is installed under {scripts}")
check(os.path.dirname(os.path.realpath(pipeline.module().__file__)) == home, "it uses the decouple module it carries")
check(os.path.dirname(pipeline.bundled_model()) == home, "and the model it carries")
bpy.ops.import_anim.bvh(filepath=CLIP, update_scene_fps=True)
check(bpy.ops.decouple.split() == {"FINISHED"}, "Split runs from the installed add-on")
check(bpy.context.object.animation_data.action.name.endswith(".mechanics"), "the mechanics are the armature's action")
print("blender add-on zip: all checks passed")

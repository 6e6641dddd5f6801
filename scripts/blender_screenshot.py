"""Makes the README's picture of the Blender add-on: a real Blender window (run under Xvfb by
scripts/blender_screenshot.sh) with a CMU clip split, the Decouple panel in the sidebar and the
layers in the NLA editor, saved by Blender's own screenshot operator.

    blender --factory-startup --python scripts/blender_screenshot.py -- CLIP OUT.png
"""

import builtins
import os
import sys

import bpy
import io_anim_bvh.import_bvh as bvh_importer

CLIP, OUT = sys.argv[sys.argv.index("--") + 1:][:2]
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "blender"))
bvh_importer.open = lambda path, mode="r", *a, **k: builtins.open(path, mode.replace("U", ""), *a, **k)  # Blender 3.4 + Python 3.11

import decouple_layers  # noqa: E402

bpy.context.preferences.view.show_splash = False
decouple_layers.register()
for ob in list(bpy.data.objects):
    bpy.data.objects.remove(ob)
bpy.ops.import_anim.bvh(filepath=CLIP, update_scene_fps=True, update_scene_duration=True, global_scale=0.01)
ob = bpy.context.object
bpy.ops.decouple.split()
ob.decouple.gain = 1.5
ob.decouple.gain_arms = 1.2
bpy.context.scene.frame_set(120)


def shoot():
    window = bpy.context.window_manager.windows[0]
    screen = window.screen
    for area in screen.areas:
        if area.type == "VIEW_3D":
            space = area.spaces.active
            space.show_region_ui = True
            space.shading.type = "SOLID"
            region = next(r for r in area.regions if r.type == "WINDOW")
            with bpy.context.temp_override(window=window, area=area, region=region):
                bpy.ops.view3d.view_axis(type="RIGHT")
                bpy.ops.view3d.view_selected()
            sidebar = next(r for r in area.regions if r.type == "UI")
        elif area.type == "DOPESHEET_EDITOR":  # the timeline: the NLA shows the layers
            area.ui_type = "NLA_EDITOR"
    bpy.app.timers.register(lambda: open_tab(window, sidebar), first_interval=1.0)


def open_tab(window, sidebar):
    # Blender 3.4 has no API for the sidebar's tab: a click on the Decouple tab, the fourth of the
    # tabs down the sidebar's right edge (Item, Tool, View, Decouple), as a user would.
    x = sidebar.x + sidebar.width - 10
    y = sidebar.y + sidebar.height - TAB_FROM_TOP
    window.event_simulate(type="MOUSEMOVE", value="NOTHING", x=x, y=y)
    window.event_simulate(type="LEFTMOUSE", value="PRESS", x=x, y=y)
    window.event_simulate(type="LEFTMOUSE", value="RELEASE", x=x, y=y)
    window.event_simulate(type="MOUSEMOVE", value="NOTHING", x=window.width // 3, y=window.height // 2)
    bpy.app.timers.register(lambda: save(window), first_interval=1.5)


TAB_FROM_TOP = 190  # pixels: the Decouple tab's middle at the default interface scale


def save(window):
    area = max(window.screen.areas, key=lambda a: a.width * a.height)
    with bpy.context.temp_override(window=window, area=area):
        bpy.ops.screen.screenshot(filepath=OUT)
    print("wrote", OUT)
    bpy.ops.wm.quit_blender()


bpy.app.timers.register(shoot, first_interval=2.0)

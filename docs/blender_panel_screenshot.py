"""Take docs/blender_panel.png: the add-on's sidebar panel over a recorded scene.

    bash docs/blender_panel_screenshot.sh SCENE.blend ADDON_SCRIPTS_DIR OUT.png

SCENE.blend is one tests/blender/capture_scene.py recorded (ADDON_SCRIPTS_DIR is the
BLENDER_USER_SCRIPTS it installed the add-on into). The 3D view looks through the scene camera
with the sidebar on the sketchimo tab (the other tabs' Python panels are unregistered for the
picture).
"""

import sys

import addon_utils
import bpy

OUT = sys.argv[sys.argv.index("--") + 1]


def setup():
    addon_utils.enable("sketchimo_blender", default_set=True)
    for cls in list(bpy.types.Panel.__subclasses__()):
        if (getattr(cls, "bl_space_type", "") == "VIEW_3D"
                and getattr(cls, "bl_region_type", "") == "UI"
                and getattr(cls, "bl_category", "") != "sketchimo"):
            try:
                bpy.utils.unregister_class(cls)
            except RuntimeError:
                pass
    scene = bpy.context.scene
    scene.frame_set(346)
    scene.camera = bpy.data.objects["Persp"]
    arm = scene.sketchimo.armature
    for bone in arm.data.bones:
        bone.select = bone.name in ("LeftShoulder", "LeftWrist")
    st = scene.sketchimo
    st.range_first, st.range_last = 331, 361
    gp = bpy.data.objects["Sketch"]
    red = bpy.data.materials.new("stroke")
    bpy.data.materials.create_gpencil_data(red)
    red.grease_pencil.color = (0.9, 0.1, 0.1, 1.0)
    gp.data.materials.append(red)
    for frame in gp.data.layers.active.frames:
        for stroke in frame.strokes:
            stroke.line_width = 8
    window = bpy.context.window_manager.windows[0]
    # With no active object the Item tab (Blender's C panels) is empty and goes away, so the
    # sidebar opens on the sketchimo tab (Blender 3.4 cannot pick a tab from Python).
    bpy.context.view_layer.objects.active = None
    for obj in bpy.context.view_layer.objects:
        obj.select_set(False)
    for area in window.screen.areas:
        if area.type == "VIEW_3D":
            space = area.spaces.active
            space.show_region_ui = True
            space.region_3d.view_perspective = "CAMERA"
            region = next(r for r in area.regions if r.type == "WINDOW")
            with bpy.context.temp_override(window=window, area=area, region=region):
                bpy.ops.view3d.view_center_camera()
    return window


def shoot():
    window = bpy.context.window_manager.windows[0]
    area = next(a for a in window.screen.areas if a.type == "VIEW_3D")
    with bpy.context.temp_override(window=window, screen=window.screen, area=area):
        bpy.ops.screen.screenshot_area(filepath=OUT)
    bpy.ops.wm.quit_blender()


def first():
    setup()
    bpy.app.timers.register(shoot, first_interval=3.0)


bpy.app.timers.register(first, first_interval=1.0)

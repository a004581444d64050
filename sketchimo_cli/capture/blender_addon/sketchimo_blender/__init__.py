"""sketchimo capture: record sketch edits on a BVH armature in Blender, export a stroke spec,
bring the edited clip back (pure bpy; Blender 3.4 to 5.0, legacy Grease Pencil and the v3
of 4.3+; tested on 3.4.1, 4.2.23, 4.3.0, 4.4.0, 4.5.17 and 5.0.1).

Sidebar (N) > sketchimo in the 3D view. The scene camera, the current frame (t_c), the
selected pose bones and the last stroke drawn (Grease Pencil or annotation) make one edit.
"""

bl_info = {
    "name": "sketchimo capture",
    "author": "sketchimo",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > sketchimo",
    "description": "Record sketch edits for sketchimo, export the spec, apply edited clips",
    "category": "Animation",
}

import bpy  # noqa: E402
from bpy.props import (  # noqa: E402
    EnumProperty,
    FloatProperty,
    IntProperty,
    PointerProperty,
    StringProperty,
)
from bpy_extras.io_utils import ExportHelper, ImportHelper  # noqa: E402

from . import brushes, core, yamlout  # noqa: E402

_AXES = [(a, a, f"{a} axis") for a in core.AXES]


def _is_armature(_self, obj) -> bool:
    return obj.type == "ARMATURE"


class SketchimoImport(bpy.types.PropertyGroup):
    """How an armature's BVH was imported (Blender's importer options, kept on the object)."""

    filepath: StringProperty(name="BVH file", subtype="FILE_PATH",
                             description="The BVH the armature was imported from")
    axis_forward: EnumProperty(name="Forward", items=_AXES, default="-Z")
    axis_up: EnumProperty(name="Up", items=_AXES, default="Y")
    global_scale: FloatProperty(name="Scale", default=1.0, min=1e-6, precision=6,
                                description="The importer's scale (Blender units per file unit)")
    frame_start: IntProperty(name="Start frame", default=1, min=1,
                             description="Scene frame of the clip's first (0-based 0) frame")


class SketchimoSettings(bpy.types.PropertyGroup):
    """The panel's choices for the next recorded edit."""

    armature: PointerProperty(name="Armature", type=bpy.types.Object, poll=_is_armature)
    selection: EnumProperty(name="Selection", items=[
        ("CHAIN", "Chain", "1 bone (its joint path) or 2 (the chain between them)"),
        ("AVERAGE", "Average", "The average path of the selected bones"),
        ("RELATIONAL", "Relational", "The relational line through the selected bones")])
    space: EnumProperty(name="Space", items=[
        ("GLOBAL", "Global", "The world"), ("LOCAL", "Local", "Relative to a bone's parent")])
    local_joint: StringProperty(name="Frame bone", description="The local space's bone")
    dynamic: FloatProperty(name="Dynamic", default=0.0, min=0.0,
                           description="Warp alpha (0: none), Eq. 7-8")
    target: EnumProperty(name="Target", items=[
        ("AUTO", "Auto", "The target whose projection matches the stroke best"),
        ("BODY_LINE", "Body line", ""), ("JOINT_PATH", "Joint path", ""),
        ("AVERAGE_PATH", "Average path", ""), ("RELATIONAL_LINE", "Relational line", "")])
    target_joint: StringProperty(name="Path bone",
                                 description="Joint path of this bone (empty: the last selected)")
    range_mode: EnumProperty(name="Range", items=[
        ("AUTO", "Auto", "View-dependent (Eq. 9-10) or speed-based range"),
        ("FRAMES", "Frames", "Scene frames first-last")])
    range_first: IntProperty(name="First", default=1)
    range_last: IntProperty(name="Last", default=2)
    brush: EnumProperty(name="Brush", items=[
        (name.upper(), label, "") for name, label, _ in brushes.BRUSHES])
    level: IntProperty(name="Level", default=3, min=1, max=6)
    weight: FloatProperty(name="Weight", default=2.0, min=1e-3)
    radius_px: FloatProperty(name="Radius px", default=0.0, min=0.0,
                             description="Brush radius in pixels (0: the default)")
    sigma_s: FloatProperty(name="Sigma s", default=0.25, min=1e-3,
                           description="Seconds of the low-pass the exaggeration scales from")
    stroke_source: EnumProperty(name="Stroke", items=[
        ("GPENCIL", "Grease Pencil", "The last stroke of the active Grease Pencil layer"),
        ("ANNOTATION", "Annotation", "The last stroke of the scene's active annotation layer")])


def _report(op, exc) -> set:
    op.report({"ERROR"}, str(exc))
    return {"CANCELLED"}


class SKETCHIMO_OT_import_bvh(bpy.types.Operator, ImportHelper):
    """Import a BVH with the import settings below and keep them on the armature"""

    bl_idname = "sketchimo.import_bvh"
    bl_label = "Import BVH"
    bl_options = {"REGISTER", "UNDO"}
    filename_ext = ".bvh"
    filter_glob: StringProperty(default="*.bvh", options={"HIDDEN"})
    axis_forward: EnumProperty(name="Forward", items=_AXES, default="-Z")
    axis_up: EnumProperty(name="Up", items=_AXES, default="Y")
    global_scale: FloatProperty(name="Scale", default=1.0, min=1e-6, precision=6)
    frame_start: IntProperty(name="Start frame", default=1, min=1)

    def execute(self, context):
        before = set(bpy.data.objects)
        try:
            result = bpy.ops.import_anim.bvh(
                filepath=self.filepath, target="ARMATURE", global_scale=self.global_scale,
                frame_start=self.frame_start, axis_forward=self.axis_forward,
                axis_up=self.axis_up, rotate_mode="NATIVE", use_fps_scale=False,
                update_scene_duration=True)
        except (RuntimeError, ValueError) as exc:
            return _report(self, f"BVH import failed: {exc}")
        arm = next((o for o in bpy.data.objects if o not in before and o.type == "ARMATURE"),
                   None)
        if result != {"FINISHED"} or arm is None:
            return _report(self, "BVH import failed")
        imp = arm.sketchimo_import
        imp.filepath, imp.axis_forward, imp.axis_up = self.filepath, self.axis_forward, \
            self.axis_up
        imp.global_scale, imp.frame_start = self.global_scale, self.frame_start
        context.scene.sketchimo.armature = arm
        return {"FINISHED"}


class SKETCHIMO_OT_record_edit(bpy.types.Operator):
    """Record an edit: scene camera, current frame, selected bones, options, last stroke"""

    bl_idname = "sketchimo.record_edit"
    bl_label = "Record edit"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        try:
            record = core.record_edit(context)
        except core.CaptureError as exc:
            return _report(self, exc)
        n = len(core.read_records())
        self.report({"INFO"}, f"edit {n - 1} recorded: {len(record['edit']['stroke'])} stroke "
                    f"points, frame {record['edit']['frame']}")
        return {"FINISHED"}


class SKETCHIMO_OT_remove_last_edit(bpy.types.Operator):
    """Forget the last recorded edit"""

    bl_idname = "sketchimo.remove_last_edit"
    bl_label = "Remove last"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        try:
            records = core.read_records()
        except core.CaptureError as exc:
            return _report(self, exc)
        if records:
            records.pop()
            core.write_records(records)
        return {"FINISHED"}


class SKETCHIMO_OT_export_spec(bpy.types.Operator, ExportHelper):
    """Write the recorded edits as a sketchimo stroke spec (YAML)"""

    bl_idname = "sketchimo.export_spec"
    bl_label = "Export spec"
    filename_ext = ".yaml"
    filter_glob: StringProperty(default="*.yaml;*.yml", options={"HIDDEN"})
    armature: StringProperty(name="Armature", default="",
                             description="Only this armature's edits (empty: the only one)")

    def execute(self, context):
        try:
            doc = core.spec_document(core.read_records(), self.armature)
        except core.CaptureError as exc:
            return _report(self, exc)
        except (KeyError, TypeError, AttributeError) as exc:
            return _report(self, f"text '{core.RECORDS_TEXT}' holds a damaged edit record "
                           f"({exc!r})")
        text = yamlout.dump(doc, "Recorded in Blender by the sketchimo add-on.")
        tmp = self.filepath + ".tmp"
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
        import os
        os.replace(tmp, self.filepath)
        self.report({"INFO"}, f"wrote {self.filepath}: {len(doc['edits'])} edits")
        return {"FINISHED"}


class SKETCHIMO_OT_apply_edited_clip(bpy.types.Operator, ImportHelper):
    """Import an edited BVH onto the armature as a new action (its import axes and scale)"""

    bl_idname = "sketchimo.apply_edited_clip"
    bl_label = "Apply edited clip"
    bl_options = {"REGISTER", "UNDO"}
    filename_ext = ".bvh"
    filter_glob: StringProperty(default="*.bvh", options={"HIDDEN"})

    def execute(self, context):
        try:
            arm = core.armature_of(context)
            action = core.apply_edited_clip(context, arm, self.filepath)
        except core.CaptureError as exc:
            return _report(self, exc)
        except (RuntimeError, ValueError) as exc:
            return _report(self, f"BVH import failed: {exc}")
        self.report({"INFO"}, f"armature '{arm.name}' plays action '{action.name}'")
        return {"FINISHED"}


class SKETCHIMO_OT_toggle_action(bpy.types.Operator):
    """Show the original or the edited action on the armature"""

    bl_idname = "sketchimo.toggle_action"
    bl_label = "Original / edited"

    def execute(self, context):
        try:
            name = core.toggle_action(core.armature_of(context))
        except core.CaptureError as exc:
            return _report(self, exc)
        self.report({"INFO"}, f"showing '{name}'")
        return {"FINISHED"}


class SKETCHIMO_PT_panel(bpy.types.Panel):
    bl_label = "sketchimo"
    bl_idname = "SKETCHIMO_PT_panel"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "sketchimo"

    def draw(self, context):
        layout = self.layout
        st = context.scene.sketchimo
        layout.operator(SKETCHIMO_OT_import_bvh.bl_idname, icon="IMPORT")
        layout.prop(st, "armature", text="")
        arm = st.armature
        if arm is not None:
            box = layout.box()
            box.label(text="Imported with", icon="ARMATURE_DATA")
            imp = arm.sketchimo_import
            box.prop(imp, "filepath", text="")
            row = box.row(align=True)
            row.prop(imp, "axis_forward", text="Fwd")
            row.prop(imp, "axis_up", text="Up")
            row = box.row(align=True)
            row.prop(imp, "global_scale", text="Scale")
            row.prop(imp, "frame_start", text="Start")
        cam = context.scene.camera
        col = layout.column(align=True)
        col.label(text=f"Camera: {cam.name if cam else 'none'}", icon="CAMERA_DATA")
        col.label(text=f"t_c: scene frame {context.scene.frame_current}", icon="TIME")
        if arm is not None:
            chosen = [b.name for b in arm.data.bones if core.bone_selected(arm, b)]
            col.label(text=f"Selected: {', '.join(chosen) or 'none'}", icon="BONE_DATA")
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(st, "selection")
        layout.prop(st, "space")
        if st.space == "LOCAL" and arm is not None:
            layout.prop_search(st, "local_joint", arm.data, "bones")
        layout.prop(st, "dynamic")
        layout.prop(st, "target")
        if st.target == "JOINT_PATH" and arm is not None:
            layout.prop_search(st, "target_joint", arm.data, "bones")
        layout.prop(st, "range_mode")
        if st.range_mode == "FRAMES":
            row = layout.row()
            row.prop(st, "range_first")
            row.prop(st, "range_last")
        layout.prop(st, "brush")
        for option in core.brush_options(st.brush):
            layout.prop(st, option)
        layout.prop(st, "stroke_source")
        layout.use_property_split = False
        try:
            count = len(core.read_records())
        except core.CaptureError:
            count = "?"
        row = layout.row(align=True)
        row.operator(SKETCHIMO_OT_record_edit.bl_idname, icon="REC")
        row.operator(SKETCHIMO_OT_remove_last_edit.bl_idname, icon="X", text="")
        layout.label(text=f"Recorded edits: {count}")
        layout.operator(SKETCHIMO_OT_export_spec.bl_idname, icon="EXPORT")
        row = layout.row(align=True)
        row.operator(SKETCHIMO_OT_apply_edited_clip.bl_idname, icon="IMPORT")
        row.operator(SKETCHIMO_OT_toggle_action.bl_idname, icon="ARROW_LEFTRIGHT", text="")


CLASSES = (SketchimoImport, SketchimoSettings, SKETCHIMO_OT_import_bvh,
           SKETCHIMO_OT_record_edit, SKETCHIMO_OT_remove_last_edit, SKETCHIMO_OT_export_spec,
           SKETCHIMO_OT_apply_edited_clip, SKETCHIMO_OT_toggle_action, SKETCHIMO_PT_panel)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Scene.sketchimo = PointerProperty(type=SketchimoSettings)
    bpy.types.Object.sketchimo_import = PointerProperty(type=SketchimoImport)


def unregister():
    del bpy.types.Object.sketchimo_import
    del bpy.types.Scene.sketchimo
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)

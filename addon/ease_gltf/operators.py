"""Operators: Apply Easing, Refresh from Keys, Restore Original."""

import bpy
from bpy.props import FloatProperty

from . import engine
from .prefs import preferences


def _eligible(context):
    return [o for o in context.selected_objects
            if o.animation_data is not None and o.animation_data.action is not None]


class EASE_GLTF_OT_apply(bpy.types.Operator):
    """Ease the location keys of the selected objects with ease-gltf (a new action; the \
original is kept)"""
    bl_idname = "ease_gltf.apply"
    bl_label = "Apply Easing"
    bl_options = {'REGISTER', 'UNDO'}

    accel: FloatProperty(
        name="Acceleration", default=0.2, soft_min=engine.ACCEL_MIN, soft_max=engine.ACCEL_MAX,
        step=1, precision=3,
        description="Δ for objects without per-subsequence values (default: the panel's slider)")

    @classmethod
    def poll(cls, context):
        return context.scene is not None

    def invoke(self, context, event):
        self.accel = context.scene.ease_gltf.accel
        return self.execute(context)

    def execute(self, context):
        try:
            accel = (self.accel if self.properties.is_property_set("accel")
                     else context.scene.ease_gltf.accel)
            objects = _eligible(context)
            if not objects:
                raise engine.EaseError("select the objects whose location keys should be eased")
            prefs = preferences(context)
            binary = engine.find_binary(prefs.binary_path if prefs is not None else "")
            summary = engine.apply(context, objects, accel, binary)
        except engine.EaseError as exc:
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        except Exception as exc:  # never let a traceback reach the animator
            self.report({'ERROR'}, f"Ease glTF: unexpected error: {type(exc).__name__}: {exc}")
            return {'CANCELLED'}
        if not summary["objects"]:
            self.report({'ERROR'}, "nothing was eased: " + "; ".join(summary["warnings"]))
            return {'CANCELLED'}
        for w in summary["warnings"]:
            self.report({'WARNING'}, w)
        parts = []
        for name, info in summary["objects"].items():
            measured = [s.get("measured_accel") for s in info["subsequences"]]
            shown = ", ".join("-" if m is None else f"{m:.3f}" for m in measured)
            parts.append(f"{name}: measured Δ {shown}")
        self.report({'INFO'}, "Eased " + "; ".join(parts))
        return {'FINISHED'}


class EASE_GLTF_OT_refresh(bpy.types.Operator):
    """Fill the per-subsequence list from the active object's location key frames"""
    bl_idname = "ease_gltf.refresh_subsequences"
    bl_label = "Refresh from Keys"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        return context.active_object is not None

    def execute(self, context):
        obj = context.active_object
        try:
            keys = engine.fill_rows(obj, context.scene.ease_gltf.accel)
        except engine.EaseError as exc:
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        except Exception as exc:
            self.report({'ERROR'}, f"Ease glTF: unexpected error: {type(exc).__name__}: {exc}")
            return {'CANCELLED'}
        self.report({'INFO'}, f"{obj.name}: {len(keys) - 1} subsequences")
        return {'FINISHED'}


class EASE_GLTF_OT_restore(bpy.types.Operator):
    """Put the original (un-eased) action back on the selected objects"""
    bl_idname = "ease_gltf.restore"
    bl_label = "Restore Original"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        restored = [o.name for o in context.selected_objects if engine.restore(o) is not None]
        if not restored:
            self.report({'WARNING'}, "no selected object has an eased action")
            return {'CANCELLED'}
        self.report({'INFO'}, "Restored " + ", ".join(restored))
        return {'FINISHED'}


classes = (EASE_GLTF_OT_apply, EASE_GLTF_OT_refresh, EASE_GLTF_OT_restore)

register, unregister = bpy.utils.register_classes_factory(classes)

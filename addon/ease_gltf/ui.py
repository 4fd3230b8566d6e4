"""The "Ease" sidebar tab of the 3D Viewport and of the Graph Editor."""

import bpy

from . import core, engine


class EASE_GLTF_UL_subsequences(bpy.types.UIList):
    bl_idname = "EASE_GLTF_UL_subsequences"

    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index=0):
        rows = data.subsequences
        start = rows[0].start if len(rows) else 0.0
        for r in rows[:index]:
            start += core.row_gap(r.frames, r.orig_frames)
        row = layout.row(align=True)
        label = f"{index + 1}: {item.start:g}"
        if abs(start - item.start) > core.FRAME_SNAP:
            label += f" → {start:g}"
        row.label(text=label)
        row.prop(item, "frames", text="F")
        row.prop(item, "accel", text="A", slider=True)


def _draw_rig(box, obj, osettings):
    """The driver bone (its timing retimes every bone) and where its spacing is measured."""
    box.prop_search(osettings, "driver_bone", obj.data, "bones", icon='BONE_DATA')
    if not osettings.driver_bone.strip():
        try:
            name, _picked = engine.driver_bone(obj)
            depth = len(obj.data.bones[name].parent_recursive)
            if any(d < depth for _n, d, _t in engine.driver_candidates(obj)):
                box.label(text=f"Automatic: {name} (the bones above it do not move: pick the "
                               f"driver)", icon='INFO')
            else:
                box.label(text=f"Automatic: {name}", icon='INFO')
        except core.EaseError as exc:
            box.label(text=str(exc), icon='ERROR')
    box.prop(osettings, "space")


def _last_result(context, obj):
    return engine.last_result(context).get("objects", {}).get(obj.name) if obj is not None else None


class EaseSidebarPanel:
    bl_region_type = 'UI'
    bl_category = "Ease"
    bl_label = "Hand-Animation Easing"

    def draw(self, context):
        layout = self.layout
        scene = context.scene
        settings = scene.ease_gltf
        col = layout.column()
        row = col.row(align=True)
        row.prop(settings, "accel", slider=True)
        row.prop(settings, "live_preview", text="", icon='PLAY')
        live_message = getattr(context.window_manager, "ease_gltf_live_message", "")
        if settings.live_preview and live_message:
            col.label(text=live_message, icon='ERROR')
        model, problem = engine.current_model(context)   # the categories are the program's
        category = (core.category_words(model.category(settings.accel)) if model is not None
                    else "category unknown")
        col.label(text=f"{category} · {engine.scene_fps(scene):g} fps (scene)")
        col.prop(settings, "path")
        col.prop(settings, "scope")
        col.prop(settings, "output")
        col.prop(settings, "show_motion_paths")
        if problem:
            col.label(text=problem, icon='ERROR')

        obj = context.active_object
        box = layout.box()
        if obj is None:
            box.label(text="No active object", icon='INFO')
        else:
            src, _ident, current = engine.source_action(obj)
            box.label(text=obj.name, icon='OBJECT_DATA')
            if src is None:
                box.label(text="No action", icon='INFO')
            else:
                box.label(text=f"Keys of: {src.name}", icon='ACTION')
                if current is not None and current != src:
                    box.label(text=f"Eased: {current.name}", icon='IPO_EASE_IN_OUT')
            osettings = obj.ease_gltf
            if obj.type == 'ARMATURE':
                _draw_rig(box, obj, osettings)
            box.prop(osettings, "use_per_subsequence")
            box.operator("ease_gltf.refresh_subsequences", icon='FILE_REFRESH')
            sub = box.column()
            sub.enabled = osettings.use_per_subsequence
            sub.template_list("EASE_GLTF_UL_subsequences", "", osettings, "subsequences",
                              osettings, "active_index", rows=4)
        row = layout.row(align=True)
        row.scale_y = 1.4
        row.operator("ease_gltf.apply", icon='IPO_EASE_IN_OUT')
        layout.operator("ease_gltf.interactive", icon='MOUSE_MOVE')
        layout.operator("ease_gltf.restore", icon='LOOP_BACK')

        info = _last_result(context, obj)
        if info:
            res = layout.box()
            res.label(text="Last result (measured Δ)")
            if info.get("path", "location") != "location":
                res.label(text=f"Eased along its {engine.path_word(info['path'])} (lengths in the path's "
                               f"unit: radians for a rotation)", icon='ORIENTATION_GIMBAL')
            if info.get("driver"):
                space = "world space" if info.get("space") == "world" else "its own space"
                res.label(text=f"Driver: {info['driver']} ({space})", icon='BONE_DATA')
            for i, s in enumerate(info["subsequences"]):
                m = s.get("measured_accel")
                text = "-" if m is None else f"{m:+.3f}"
                res.label(text=f"{i + 1}: {s.get('frames', 0):g} fr  Δ {text}  "
                               f"{core.category_words(s.get('category', ''))}")


class EASE_GLTF_PT_view3d(EaseSidebarPanel, bpy.types.Panel):
    bl_idname = "EASE_GLTF_PT_view3d"
    bl_space_type = 'VIEW_3D'


class EASE_GLTF_PT_graph(EaseSidebarPanel, bpy.types.Panel):
    bl_idname = "EASE_GLTF_PT_graph"
    bl_space_type = 'GRAPH_EDITOR'


classes = (EASE_GLTF_UL_subsequences, EASE_GLTF_PT_view3d, EASE_GLTF_PT_graph)

register, unregister = bpy.utils.register_classes_factory(classes)

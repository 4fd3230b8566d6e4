"""Operators: Apply Easing, Refresh from Keys, Restore Original, Ease Interactively (live preview)."""

import bpy
from bpy.props import BoolProperty

from . import core, engine, props
from .core import EaseError, measured_line
from .props import accel_property

SOFT = {"min": "soft_min", "max": "soft_max"}   # the operator's Δ: a drag range, typed values go to the tool
ACCEL_DESCRIPTION = "Δ for objects without per-subsequence values (default: the panel's slider)"


def _eligible(context):
    return [o for o in context.selected_objects
            if o.animation_data is not None and o.animation_data.action is not None]


def _rigs_of(objects):
    """The animated armatures that deform or parent the given (unanimated) objects."""
    rigs = []
    for o in objects:
        found = [m.object for m in getattr(o, "modifiers", []) if m.type == 'ARMATURE' and m.object]
        parent = o.parent
        while parent is not None:
            if parent.type == 'ARMATURE':
                found.append(parent)
            parent = parent.parent
        for r in found:
            if r.animation_data is not None and r.animation_data.action is not None and r not in rigs:
                rigs.append(r)
    return rigs


def _guarded(op, action):
    """action() -> {'FINISHED'} or {'CANCELLED'}; an error becomes one ERROR report line, and
    never a traceback: EaseError as it is, anything else as an unexpected error."""
    try:
        return action()
    except EaseError as exc:
        op.report({'ERROR'}, str(exc))
    except Exception as exc:  # never let a traceback reach the animator
        op.report({'ERROR'}, f"Ease glTF: unexpected error: {type(exc).__name__}: {exc}")
    return {'CANCELLED'}


def _apply(op, context):
    """Apply Easing (the operator's Δ when set, else the scene's slider)."""
    accel = (op.accel if op.properties.is_property_set("accel")
             else context.scene.ease_gltf.accel)
    objects = _eligible(context)
    if not objects:
        rigs = _rigs_of(context.selected_objects)
        if rigs:
            raise EaseError(f"the keys of this character are on its armature: select "
                            f"'{rigs[0].name}' (Object Mode) and Apply again")
        raise EaseError("select the objects whose location or rotation keys should be eased")
    summary = engine.apply(context, objects, accel, engine.preferred_binary(context),
                           discard_edits=op.discard_edits,
                           bezier=context.scene.ease_gltf.output == 'BEZIER')
    if not summary["objects"]:
        raise EaseError("nothing was eased: " + "; ".join(summary["warnings"]))
    if context.scene.ease_gltf.show_motion_paths:
        paths = []
        for o in objects:
            info = summary["objects"].get(o.name)
            if info:
                span = (info["new_key_frames"][0], info["new_key_frames"][-1])
                paths.append((o, info.get("driver"), span))
        summary["warnings"].extend(engine.show_motion_paths(context, paths))
    for w in summary["warnings"]:
        op.report({'WARNING'}, w)
    op.report({'INFO'}, measured_line(summary["objects"]))
    return {'FINISHED'}


def _refresh(op, context):
    obj = context.active_object
    keys = engine.fill_rows(obj, context.scene.ease_gltf.accel, engine.scope_span(context, obj))
    op.report({'INFO'}, f"{obj.name}: {len(keys) - 1} subsequences")
    return {'FINISHED'}


def _restore(op, context):
    if not op.discard_edits:
        engine.refuse_edited(context.selected_objects, "Restore Original")
    restored = [o.name for o in context.selected_objects
                if engine.restore(o, discard_edits=True) is not None]
    if not restored:
        op.report({'WARNING'}, "no selected object has an eased action")
        return {'CANCELLED'}
    op.report({'INFO'}, "Restored " + ", ".join(restored))
    return {'FINISHED'}


DISCARD = dict(name="Discard Edits", default=False, options={'SKIP_SAVE'},
               description="Replace an eased action even when its keys were edited after easing "
               "(the edits are lost; Undo brings them back)")


def _ask_if_edited(op, context, event, doing):
    """Ask before an edited eased action is replaced; None when nothing was edited."""
    edited = [o for o in context.selected_objects if engine.edited_eased_action(o) is not None]
    if not edited or op.discard_edits:
        return None
    op.discard_edits = True
    message = (f"The eased action of {', '.join(o.name for o in edited[:3])}"
               f"{' ...' if len(edited) > 3 else ''} has keys edited after easing: {doing} replaces it")
    try:
        return context.window_manager.invoke_confirm(op, event, title="Discard Edits?", message=message,
                                                     confirm_text="Discard Edits", icon='WARNING')
    except TypeError:   # Blender before 4.1: no title or message
        return context.window_manager.invoke_confirm(op, event)


class EASE_GLTF_OT_apply(bpy.types.Operator):
    """Ease the location (or rotation, see Path) keys of the selected objects with ease-gltf (a \
new action; the original is kept)"""
    bl_idname = "ease_gltf.apply"
    bl_label = "Apply Easing"
    bl_options = {'REGISTER', 'UNDO'}

    accel: accel_property("Acceleration", None, ACCEL_DESCRIPTION)
    discard_edits: BoolProperty(**DISCARD)

    @classmethod
    def poll(cls, context):
        return context.scene is not None

    def invoke(self, context, event):
        self.accel = context.scene.ease_gltf.accel
        asked = _ask_if_edited(self, context, event, "easing again")
        return asked if asked is not None else self.execute(context)

    def execute(self, context):
        return _guarded(self, lambda: _apply(self, context))


class EASE_GLTF_OT_refresh(bpy.types.Operator):
    """Fill the per-subsequence list from the active object's location key frames"""
    bl_idname = "ease_gltf.refresh_subsequences"
    bl_label = "Refresh from Keys"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        return context.active_object is not None

    def execute(self, context):
        return _guarded(self, lambda: _refresh(self, context))


class EASE_GLTF_OT_restore(bpy.types.Operator):
    """Put the original (un-eased) action back on the selected objects"""
    bl_idname = "ease_gltf.restore"
    bl_label = "Restore Original"
    bl_options = {'REGISTER', 'UNDO'}

    discard_edits: BoolProperty(**DISCARD)

    def invoke(self, context, event):
        asked = _ask_if_edited(self, context, event, "Restore Original")
        return asked if asked is not None else self.execute(context)

    def execute(self, context):
        return _guarded(self, lambda: _restore(self, context))


DRAG_PIXELS = 600.0    # a drag across this many pixels spans the whole Δ range


class EASE_GLTF_OT_interactive(bpy.types.Operator):
    """Drag left and right to change Δ and see the eased motion at once (as a tween machine): click or Enter applies, right-click or Esc puts back what was there"""
    bl_idname = "ease_gltf.interactive"
    bl_label = "Ease Interactively"
    bl_options = {'REGISTER', 'UNDO', 'BLOCKING'}

    def invoke(self, context, event):
        objects = _eligible(context)
        if not objects:
            self.report({'ERROR'}, "select the objects whose location or rotation keys should be eased")
            return {'CANCELLED'}
        try:
            self._preview = engine.Preview(context, objects)
        except EaseError as exc:
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        model, _problem = engine.current_model(context)
        self._model = model
        self._range = model.accepted_range if model is not None else (-1.0, 1.0)
        self._x0 = event.mouse_x
        self._a0 = context.scene.ease_gltf.accel
        self._show(context, self._a0)
        context.window_manager.modal_handler_add(self)
        return {'RUNNING_MODAL'}

    def _show(self, context, accel):
        summary = self._preview.show(accel)
        words = core.category_words(self._model.category(accel)) if self._model is not None else ""
        if summary is None:
            text = f"Δ {accel:+.3f}: {self._preview.error}"
        else:
            text = f"Δ {accel:+.3f} {words} · {measured_line(summary['objects'])}"
        if context.area is not None:
            context.area.header_text_set(text + "  |  click / Enter: apply · right-click / Esc: cancel")

    def _end(self, context):
        if context.area is not None:
            context.area.header_text_set(None)

    def modal(self, context, event):
        if event.type == 'MOUSEMOVE':
            lo, hi = self._range
            accel = self._a0 + (event.mouse_x - self._x0) * (hi - lo) / DRAG_PIXELS
            accel = round(min(hi, max(lo, accel)), 3)
            if accel != self._preview.last:
                self._show(context, accel)
        elif event.type in {'LEFTMOUSE', 'RET', 'NUMPAD_ENTER'} and event.value == 'PRESS':
            self._end(context)
            if self._preview.last is None:
                self._preview.cancel()
                return {'CANCELLED'}
            self._preview.commit()
            live = props._live
            live["busy"] = True          # the slider takes the Δ: no second easing by Live Preview
            try:
                context.scene.ease_gltf.accel = self._preview.last
            finally:
                live["busy"] = False
            return {'FINISHED'}
        elif event.type in {'RIGHTMOUSE', 'ESC'} and event.value == 'PRESS':
            self._end(context)
            self._preview.cancel()
            return {'CANCELLED'}
        return {'RUNNING_MODAL'}


classes = (EASE_GLTF_OT_apply, EASE_GLTF_OT_refresh, EASE_GLTF_OT_restore, EASE_GLTF_OT_interactive)

register, unregister = bpy.utils.register_classes_factory(classes)

_in_use = [None]   # the model range the Apply operator's Δ was last defined with


def use_model(model):
    """Give Apply's Δ (Adjust Last Operation) the model's range as its drag range.

    Operator properties are fixed when the class registers: a registered class registers again."""
    if _in_use[0] == model.accepted_range:
        return
    cls = EASE_GLTF_OT_apply
    cls.__annotations__["accel"] = accel_property("Acceleration", model, ACCEL_DESCRIPTION, **SOFT)
    if cls.is_registered:
        bpy.utils.unregister_class(cls)
        bpy.utils.register_class(cls)
    _in_use[0] = model.accepted_range

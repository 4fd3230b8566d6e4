"""Settings: the scene's acceleration, each object's per-subsequence list, the last report.

The Δ sliders' range and tooltip come from the program's model (`ease-gltf model --json`):
use_model() redefines them (stored values are kept) when the add-on is enabled and when the
program's path changes. Until a program answers, Δ has no hard limits (ease-gltf refuses a
value outside its range with its own error line).
"""

import bpy
from bpy.props import (BoolProperty, CollectionProperty, EnumProperty, FloatProperty, IntProperty,
                       PointerProperty, StringProperty)

NO_MODEL_DESCRIPTION = ("Average normalized acceleration Δ (its range and categories come from the "
                        "ease-gltf program: set its path in the add-on's preferences)")


def accel_property(name, model, description=None, update=None, **limits):
    """The FloatProperty of a Δ: limited to what the model's --accel accepts.

    limits: the property's range keywords for (lo, hi), by default min/max (hard limits);
    description: the tooltip, by default what Δ means with the model's thresholds;
    update: the property's update callback."""
    extra = {"update": update} if update is not None else {}
    if model is None:
        return FloatProperty(name=name, default=0.2, step=1, precision=3, soft_min=-1.0, soft_max=1.0,
                             description=description or NO_MODEL_DESCRIPTION, **extra)
    lo, hi = model.accepted_range
    keys = limits or {"min": "min", "max": "max"}
    return FloatProperty(name=name, default=0.2, step=1, precision=3,
                         description=description or model.describe(), **{keys["min"]: lo, keys["max"]: hi},
                         **extra)


_live = {"busy": False}


def _live_update(self, context):
    """Live Preview: the slider eases the selected objects again as it moves (errors go to the
    panel, not to a traceback)."""
    if not self.live_preview or _live["busy"] or context is None or context.scene is None:
        return
    from . import engine
    _live["busy"] = True
    wm = context.window_manager
    try:
        objects = [o for o in context.selected_objects
                   if o.animation_data is not None and o.animation_data.action is not None]
        if objects:
            engine.apply(context, objects, self.accel, engine.preferred_binary(context))
        wm.ease_gltf_live_message = ""
    except engine.EaseError as exc:
        wm.ease_gltf_live_message = str(exc)
    finally:
        _live["busy"] = False


class EASE_GLTF_PG_subsequence(bpy.types.PropertyGroup):
    start: FloatProperty(
        name="Start", description="Frame of the key-frame that starts this subsequence "
        "(as found by Refresh from Keys)")
    orig_frames: FloatProperty(
        name="Key Frames", description="Frames between the two key-frames as found by Refresh "
        "from Keys")
    frames: IntProperty(
        name="F", min=1, default=1, soft_max=240,
        description="Frames from this key-frame to the next. Changing it moves every later key "
        "of the eased result (key times are the cumulative sums of F from the first key)")
    accel: accel_property("A", None)


class EASE_GLTF_PG_object(bpy.types.PropertyGroup):
    use_per_subsequence: BoolProperty(
        name="Use Per-Subsequence Values", default=False,
        description="Ease this object with the F and A of each subsequence in the list instead "
        "of the global acceleration")
    subsequences: CollectionProperty(type=EASE_GLTF_PG_subsequence)
    active_index: IntProperty(name="Active Subsequence", default=0, min=0)
    driver_bone: StringProperty(
        name="Driver Bone", default="",
        description="The bone whose location sets the timing of the whole character (the hips or "
        "root); every bone's keys follow it. Empty: the top-most bone that has location keys")
    space: EnumProperty(
        name="Measured In", default='LOCAL',
        items=[('LOCAL', "Bone's Own Space", "The spacing of the driver bone's own location keys "
                "(the hips or root)"),
               ('WORLD', "World Space", "The spacing of the driver bone's position in the world, "
                "with its parents' motion (a hand, a foot, the head)")],
        description="Where the driver bone's spacing is measured and eased")


class EASE_GLTF_PG_scene(bpy.types.PropertyGroup):
    accel: accel_property("Acceleration", None, update=_live_update)
    live_preview: BoolProperty(
        name="Live Preview", default=False,
        description="Ease the selected objects again each time the Acceleration slider moves "
        "(Ctrl+Z undoes a change; an edited eased action is not replaced)")
    scope: EnumProperty(
        name="Scope", default='ACTION',
        items=[('ACTION', "Whole Action", "Every location key of the action"),
               ('SELECTED', "Selected Keys", "From the first to the last key selected in the Graph "
                "Editor or Dope Sheet; keys outside are left as they are"),
               ('RANGE', "Frame Range", "The scene's frame range (the preview range when it is on); "
                "keys outside are left as they are")],
        description="Which keys are eased")
    path: EnumProperty(
        name="Path", default='AUTO',
        items=[('AUTO', "Auto", "Each object's location if it has location keys, else its rotation "
                "(a door, a camera pan, a turret), else its scale"),
               ('LOCATION', "Location", "The location keys (objects without them are left as they are)"),
               ('ROTATION', "Rotation", "The rotation keys (Euler or Quaternion): the spacing of the "
                "angle turned"),
               ('SCALE', "Scale", "The scale keys (the spacing in log-scale)")],
        description="What each object is eased along: its spacing is that path's; the other channels "
        "follow (characters: the driver bone's location)")
    output: EnumProperty(
        name="Keys", default='BAKED',
        items=[('BAKED', "Every Frame", "One Linear key per frame (the eased spacing exactly)"),
               ('BEZIER', "Bezier at Key-Frames", "Bezier keys at the key-frames, more only where "
                "needed, reproducing every frame within 1e-3 of the channel's range (refine them "
                "in the Graph Editor)")],
        description="How the eased result is keyed")
    show_motion_paths: BoolProperty(
        name="Show Motion Paths", default=True,
        description="After Apply, show the eased objects' (or driver bones') motion paths with "
        "frame numbers: the spacing between the dots is the easing")


classes = (EASE_GLTF_PG_subsequence, EASE_GLTF_PG_object, EASE_GLTF_PG_scene)

_in_use = [None]   # what the sliders were last defined from: (range, thresholds)


def use_model(model):
    """Define the Δ sliders from the model (nothing to do when they already are)."""
    what = (model.accepted_range, model.ease_in_below, model.ease_out_above)
    if _in_use[0] == what:
        return
    EASE_GLTF_PG_subsequence.accel = accel_property("A", model)
    EASE_GLTF_PG_scene.accel = accel_property("Acceleration", model, update=_live_update)
    _in_use[0] = what


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Scene.ease_gltf = PointerProperty(type=EASE_GLTF_PG_scene)
    bpy.types.Object.ease_gltf = PointerProperty(type=EASE_GLTF_PG_object)
    bpy.types.WindowManager.ease_gltf_live_message = StringProperty(
        name="Live Preview Message", default="", description="Why the last live preview eased nothing")
    bpy.types.WindowManager.ease_gltf_last_report = StringProperty(
        name="Last Ease Report", description="JSON summary of the last Apply Easing "
        "(with ease-gltf's reports)", default="")


def unregister():
    _in_use[0] = None
    del bpy.types.WindowManager.ease_gltf_last_report
    del bpy.types.WindowManager.ease_gltf_live_message
    del bpy.types.Object.ease_gltf
    del bpy.types.Scene.ease_gltf
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)

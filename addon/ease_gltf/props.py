"""Settings: the scene's acceleration, each object's per-subsequence list, the last report."""

import bpy
from bpy.props import (BoolProperty, CollectionProperty, FloatProperty, IntProperty,
                       PointerProperty, StringProperty)

from .engine import ACCEL_MAX, ACCEL_MIN

ACCEL_DESCRIPTION = ("Average normalized acceleration Δ: > 0.11 ease-out (accelerating away from "
                     "a key-frame), < -0.10 ease-in (decelerating into one), otherwise even")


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
    accel: FloatProperty(
        name="A", min=ACCEL_MIN, max=ACCEL_MAX, default=0.2, step=1, precision=3,
        description=ACCEL_DESCRIPTION)


class EASE_GLTF_PG_object(bpy.types.PropertyGroup):
    use_per_subsequence: BoolProperty(
        name="Use Per-Subsequence Values", default=False,
        description="Ease this object with the F and A of each subsequence in the list instead "
        "of the global acceleration")
    subsequences: CollectionProperty(type=EASE_GLTF_PG_subsequence)
    active_index: IntProperty(name="Active Subsequence", default=0, min=0)


class EASE_GLTF_PG_scene(bpy.types.PropertyGroup):
    accel: FloatProperty(
        name="Acceleration", min=ACCEL_MIN, max=ACCEL_MAX, default=0.2, step=1, precision=3,
        description=ACCEL_DESCRIPTION)


classes = (EASE_GLTF_PG_subsequence, EASE_GLTF_PG_object, EASE_GLTF_PG_scene)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Scene.ease_gltf = PointerProperty(type=EASE_GLTF_PG_scene)
    bpy.types.Object.ease_gltf = PointerProperty(type=EASE_GLTF_PG_object)
    bpy.types.WindowManager.ease_gltf_last_report = StringProperty(
        name="Last Ease Report", description="JSON summary of the last Apply Easing "
        "(with ease-gltf's reports)", default="")


def unregister():
    del bpy.types.WindowManager.ease_gltf_last_report
    del bpy.types.Object.ease_gltf
    del bpy.types.Scene.ease_gltf
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)

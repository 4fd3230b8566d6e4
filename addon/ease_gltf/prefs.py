"""Add-on preferences: where the ease-gltf program is."""

import shutil

import bpy
from bpy.props import StringProperty

from . import engine


def _default_binary():
    return shutil.which(engine.BINARY_NAME) or ""


class EASE_GLTF_AP_preferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    binary_path: StringProperty(
        name="ease-gltf Program", subtype='FILE_PATH', default=_default_binary(),
        description="Path of the ease-gltf executable (empty: $EASE_GLTF_BIN, then PATH)")

    def draw(self, context):
        layout = self.layout
        layout.prop(self, "binary_path")
        try:
            found = engine.find_binary(self.binary_path)
            layout.label(text=f"Using {found}", icon='CHECKMARK')
        except engine.EaseError as exc:
            layout.label(text=str(exc), icon='ERROR')


def preferences(context=None):
    context = context or bpy.context
    addon = context.preferences.addons.get(__package__)
    return addon.preferences if addon is not None else None


classes = (EASE_GLTF_AP_preferences,)

register, unregister = bpy.utils.register_classes_factory(classes)

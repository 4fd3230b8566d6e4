"""Add-on preferences: where the ease-gltf program is, and whether it is one; the speed model
file it eases with (a table `ease-gltf fit` wrote), if any."""

import shutil

import bpy
from bpy.props import StringProperty

from . import core, engine


def _default_binary():
    return shutil.which(core.BINARY_NAME) or ""


def _binary_changed(self, context):
    from . import use_program_model   # the package's: the sliders take the new program's range
    use_program_model(context)


class EASE_GLTF_AP_preferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    binary_path: StringProperty(
        name="ease-gltf Program", subtype='FILE_PATH', default=_default_binary(),
        description="Path of the ease-gltf executable, used when the extension has none bundled "
        "(empty: $EASE_GLTF_BIN, then PATH)",
        update=_binary_changed)

    model_path: StringProperty(
        name="Speed Model File", subtype='FILE_PATH', default="",
        description="A speed model fitted to your studio's motion (`ease-gltf fit` writes one) "
        "or any coefficient table; empty: the program's built-in table (the paper's)",
        update=_binary_changed)

    def draw(self, context):
        layout = self.layout
        layout.prop(self, "binary_path")
        layout.prop(self, "model_path")
        for text, icon in program_status(self.binary_path, bpy.path.abspath(self.model_path) if self.model_path else ""):
            layout.label(text=text, icon=icon)


def program_status(pref_path, model_file=""):
    """[(line, icon)] under the path fields: which program runs (checked with `--version`), the
    model it eases with and the Δ range that model gives, or why there is none."""
    try:
        found = engine.find_binary(pref_path)
        version = core.binary_version(found)
    except core.EaseError as exc:
        return [(str(exc), 'ERROR')]
    packed = " bundled with the extension" if found == core.bundled_binary() else ""
    lines = [(f"Using {found} ({core.BINARY_NAME} {version}{packed})", 'CHECKMARK')]
    try:
        model = core.model_of(found, model_file)
    except core.EaseError as exc:
        return lines + [(f"its speed model: {exc}", 'ERROR')]
    if model_file:
        lines.append((f"Speed model '{model.name}' from {model_file}", 'CHECKMARK'))
    lo, hi = model.accepted_range
    lines.append((f"Δ from {lo:g} to {hi:g}: ease-in below {model.ease_in_below:g}, "
                  f"ease-out above {model.ease_out_above:g}", 'INFO'))
    return lines


def preferences(context=None):
    context = context or bpy.context
    addon = context.preferences.addons.get(__package__)
    return addon.preferences if addon is not None else None


classes = (EASE_GLTF_AP_preferences,)

register, unregister = bpy.utils.register_classes_factory(classes)

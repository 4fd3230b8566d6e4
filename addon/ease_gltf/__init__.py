"""Ease glTF: hand-animation easing of location keys (or, for an object keyed with rotation only,
rotation keys) with the Nowicki, Cowan, Mann speed model.

The easing itself is done by the ease-gltf program; this extension exports the selected
objects' keys, runs the program and puts its result on the objects as a new action.
core.py holds the logic (no bpy), engine.py the Blender side of Apply.
"""

from . import core, engine, glb, operators, prefs, props, ui  # noqa: F401  (core, engine, glb: for scripts and tests)

_modules = (props, prefs, operators, ui)


def use_program_model(context=None):
    """Give the Δ sliders the range of the program's model (`ease-gltf model --json`).

    Nothing changes while no program answers (the preferences say why)."""
    model, _problem = engine.current_model(context)
    if model is not None:
        props.use_model(model)
        operators.use_model(model)
    return model


def register():
    props.register()
    prefs.register()
    use_program_model()   # before the operator registers: its Δ is defined once
    operators.register()
    ui.register()


def unregister():
    for module in reversed(_modules):
        module.unregister()

"""Ease glTF: hand-animation easing of location keys (Nowicki, Cowan, Mann speed model).

The easing itself is done by the ease-gltf program; this extension exports the selected
objects' location keys, runs the program and puts its result on the objects as a new action.
"""

from . import engine, operators, prefs, props, ui  # noqa: F401  (engine: for scripts and tests)

_modules = (props, prefs, operators, ui)


def register():
    for module in _modules:
        module.register()


def unregister():
    for module in reversed(_modules):
        module.unregister()

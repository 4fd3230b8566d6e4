"""Helpers for tests/blender/test_addon.py: the binary, the extension zip, scenes, measuring.

Kept free of pytest fixtures so the test module does not depend on conftest.py.
"""

import math
import os
import subprocess
import sys
from pathlib import Path

import bpy

REPO = Path(__file__).resolve().parents[2]
ADDON_ID = "ease_gltf"
TEST_REPO_MODULE = "ease_gltf_test_repo"
MODULE = f"bl_ext.{TEST_REPO_MODULE}.{ADDON_ID}"


# --- the binary ----------------------------------------------------------------------------

def binary_path():
    return Path(os.environ.get("EASE_GLTF_BIN") or REPO / "target" / "release" / "ease-gltf")


def binary_problem():
    """None when the ease-gltf binary can be used, else why not (for a clear failure)."""
    path = binary_path()
    if not path.is_file():
        return (f"ease-gltf binary not found at {path}: build it (cargo build --release) "
                f"or set EASE_GLTF_BIN")
    if not os.access(path, os.X_OK):
        return f"ease-gltf binary {path} is not executable"
    return None


def binary_model():
    """What `ease-gltf model --json` prints (the add-on's slider range comes from it)."""
    import json
    out = subprocess.run([str(binary_path()), "model", "--json"], capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout)


# --- the extension -------------------------------------------------------------------------

def build_zip(out_dir):
    """Run scripts/package-addon into out_dir; return the zip's path."""
    proc = subprocess.run(["bash", str(REPO / "scripts" / "package-addon"), str(out_dir)],
                          capture_output=True, text=True, env={**os.environ, "PYTHON": sys.executable})
    if proc.returncode != 0:
        raise AssertionError(f"scripts/package-addon failed ({proc.returncode}):\n{proc.stderr}")
    zip_path = Path(proc.stdout.strip().splitlines()[-1])
    assert zip_path.is_file(), zip_path
    return zip_path


def install_extension(zip_path, repo_dir):
    """Install the zip into a local extension repository at repo_dir and enable it.

    Uses a throw-away repository so the user's extensions are not touched; preferences are
    not saved. Returns the add-on's Python module.
    """
    prefs = bpy.context.preferences
    prefs.use_preferences_save = False
    remove_test_repo()
    prefs.extensions.repos.new(name="ease-gltf tests", module=TEST_REPO_MODULE,
                               custom_directory=str(repo_dir), source='USER')
    result = bpy.ops.extensions.package_install_files(
        filepath=str(zip_path), repo=TEST_REPO_MODULE, enable_on_install=True, overwrite=True)
    assert result == {'FINISHED'}, result
    if MODULE not in prefs.addons:
        bpy.ops.preferences.addon_enable(module=MODULE)
    assert MODULE in prefs.addons, list(prefs.addons.keys())
    return sys.modules[MODULE]


def ensure_installed(zip_path, repo_dir):
    """The add-on's module, installing it again if the preferences were reset meanwhile."""
    if MODULE in bpy.context.preferences.addons and MODULE in sys.modules:
        return sys.modules[MODULE]
    return install_extension(zip_path, repo_dir)


def remove_test_repo():
    prefs = bpy.context.preferences
    if MODULE in prefs.addons:
        bpy.ops.preferences.addon_disable(module=MODULE)
    for i, repo in enumerate(prefs.extensions.repos):
        if repo.module == TEST_REPO_MODULE:
            prefs.extensions.repos.remove(repo)
            break


def addon_prefs():
    return bpy.context.preferences.addons[MODULE].preferences


# --- scenes --------------------------------------------------------------------------------

def new_scene(fps, fps_base=1.0):
    """An empty current scene (the add-on's settings registered on it)."""
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps = fps
    scene.render.fps_base = fps_base
    scene.frame_start = 1
    scene.frame_end = 250
    return scene


def channelbag_fcurves(action, obj):
    slot = obj.animation_data.action_slot
    for layer in action.layers:
        for strip in layer.strips:
            bag = strip.channelbag(slot)
            if bag is not None:
                return list(bag.fcurves)
    return []


def location_fcurves(action, obj):
    return sorted((fc for fc in channelbag_fcurves(action, obj) if fc.data_path == "location"),
                  key=lambda fc: fc.array_index)


def make_object(name, keys, interpolation='LINEAR', rotation_keys=True, mesh=True):
    """An object with location keys [(frame, (x, y, z))] (and rotation keys to copy over)."""
    scene = bpy.context.scene
    data = None
    if mesh:
        data = bpy.data.meshes.new(name + "Mesh")
        data.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
    obj = bpy.data.objects.new(name, data)
    scene.collection.objects.link(obj)
    for i, (frame, loc) in enumerate(keys):
        obj.location = loc
        obj.keyframe_insert("location", frame=frame)
        if rotation_keys:
            obj.rotation_euler = (0.1 * i, 0.0, 0.2 * i)
            obj.keyframe_insert("rotation_euler", frame=frame)
    action = obj.animation_data.action
    for fc in location_fcurves(action, obj):
        for kp in fc.keyframe_points:
            kp.interpolation = interpolation
    return obj


def select_only(*objs):
    for o in bpy.context.view_layer.objects:
        o.select_set(False)
    for o in objs:
        o.select_set(True)
    bpy.context.view_layer.objects.active = objs[0] if objs else None


def snapshot(action, obj=None):
    """Every F-curve of an action (all slots) as plain data, for 'unchanged' checks."""
    out = []
    for layer in action.layers:
        for strip in layer.strips:
            for bag in strip.channelbags:
                for fc in bag.fcurves:
                    out.append((bag.slot.identifier, fc.data_path, fc.array_index,
                                [(tuple(k.co), tuple(k.handle_left), tuple(k.handle_right),
                                  k.interpolation) for k in fc.keyframe_points]))
    return sorted(out)


def key_frames(action, obj):
    return sorted({kp.co[0] for fc in location_fcurves(action, obj) for kp in fc.keyframe_points})


def location_at(obj, frame):
    """obj.location evaluated at a (possibly fractional) frame."""
    scene = bpy.context.scene
    whole = math.floor(frame)
    scene.frame_set(int(whole), subframe=frame - whole)
    return tuple(obj.location)


def evaluate_action(obj, action, frames):
    """Locations of obj with `action` assigned, at frames (the current action restored)."""
    ad = obj.animation_data
    current, slot_id = ad.action, ad.action_slot.identifier
    ad.action = action
    ad.action_slot = action.slots[slot_id]
    try:
        return [location_at(obj, f) for f in frames]
    finally:
        ad.action = current
        ad.action_slot = current.slots[slot_id]


# --- the measure of docs/CLI.md ------------------------------------------------------------

def measured_accel(times, positions):
    """Δ of docs/CLI.md: least-squares slope of δ_k over t̂_k; None when L = 0 or N < 3."""
    n = len(times)
    if n < 3:
        return None
    d = [math.dist(positions[k + 1], positions[k]) for k in range(n - 1)]
    dt = [times[k + 1] - times[k] for k in range(n - 1)]
    length = sum(d)
    if length == 0:
        return None
    total = times[-1] - times[0]
    delta = [(d[k] / dt[k]) / (length / total) for k in range(n - 1)]
    t = times[:-1]
    mean_t = sum(t) / len(t)
    h = [x - mean_t for x in t]
    hmax = max(abs(x) for x in h)
    th = [x / hmax for x in h]
    mth = sum(th) / len(th)
    mdl = sum(delta) / len(delta)
    num = sum((a - mth) * (b - mdl) for a, b in zip(th, delta))
    den = sum((a - mth) ** 2 for a in th)
    return num / den


def subsequence_measures(frames, positions, key_frames_, fps):
    """Measured Δ of each subsequence between consecutive key frames (frames of the samples)."""
    out = []
    for a, b in zip(key_frames_, key_frames_[1:]):
        idx = [i for i, f in enumerate(frames) if a - 1e-3 <= f <= b + 1e-3]
        out.append(measured_accel([frames[i] / fps for i in idx], [positions[i] for i in idx]))
    return out


def float32_close(a, b, rel=1e-6, abs_=1e-6):
    return all(math.isclose(x, y, rel_tol=rel, abs_tol=abs_) for x, y in zip(a, b))


# --- rigs ----------------------------------------------------------------------------------

def make_rig(name="Rig"):
    """An armature Hips > Spine > Arm: the hips bounce forward (location keys at 1/13/25/37),
    the spine bends and the arm swings (rotation keys on other frames too), its scale squashes."""
    scene = bpy.context.scene
    data = bpy.data.armatures.new(name + "Data")
    arm = bpy.data.objects.new(name, data)
    scene.collection.objects.link(arm)
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode='EDIT')
    hips = data.edit_bones.new("Hips")
    hips.head, hips.tail = (0, 0, 1), (0, 0, 1.3)
    spine = data.edit_bones.new("Spine")
    spine.head, spine.tail, spine.parent = (0, 0, 1.3), (0, 0.2, 1.8), hips
    armb = data.edit_bones.new("Arm")
    armb.head, armb.tail, armb.parent = (0, 0.2, 1.8), (0.5, 0.2, 1.8), spine
    bpy.ops.object.mode_set(mode='OBJECT')
    pose = arm.pose.bones
    for i, f in enumerate((1, 13, 25, 37)):
        pose["Hips"].location = (0.0, 0.5 * (i % 2), 1.0 * i)     # bone axes: y up the bone
        pose["Hips"].keyframe_insert("location", frame=f)
        pose["Hips"].scale = (1.0, 0.8 if i % 2 else 1.0, 1.0)
        pose["Hips"].keyframe_insert("scale", frame=f)
    for f, a in ((1, 0.0), (7, 0.4), (19, -0.3), (31, 0.5), (37, 0.0)):
        pose["Spine"].rotation_mode = 'XYZ'
        pose["Spine"].rotation_euler = (a, 0.0, 0.0)
        pose["Spine"].keyframe_insert("rotation_euler", frame=f)
        pose["Arm"].rotation_quaternion = (math.cos(a), 0.0, 0.0, math.sin(a))
        pose["Arm"].keyframe_insert("rotation_quaternion", frame=f)
    for fc in channelbag_fcurves(arm.animation_data.action, arm):
        for kp in fc.keyframe_points:
            kp.interpolation = 'LINEAR'
    return arm


def bone_heads(arm, frame):
    """{bone: world position of its head} of an armature at a (fractional) frame."""
    whole = math.floor(frame)
    bpy.context.scene.frame_set(int(whole), subframe=frame - whole)
    return {pb.name: tuple(arm.matrix_world @ pb.head) for pb in arm.pose.bones}


def import_armatures(path):
    """Blender's glTF importer into the current scene; returns the armatures it made."""
    before = set(bpy.data.objects)
    result = bpy.ops.import_scene.gltf(filepath=str(path))
    assert result == {'FINISHED'}, result
    return [o for o in bpy.data.objects if o not in before and o.type == 'ARMATURE']


def import_glb(path, names):
    """Blender's glTF importer into the current scene: {node name: new object} for `names`.

    A file with no skin (the add-on exports the armature alone) imports its bones as empties,
    named after the nodes (".001" when an object of that name exists): their world positions
    are the bones' heads, whatever bone axes the importer would pick."""
    before = set(bpy.data.objects)
    result = bpy.ops.import_scene.gltf(filepath=str(path))
    assert result == {'FINISHED'}, result
    out = {}
    for o in bpy.data.objects:
        if o in before:
            continue
        base = o.name if o.name in names else o.name.rsplit(".", 1)[0]
        if base in names:
            out[base] = o
    return out


def node_positions(objects, frame):
    """{name: world position} of objects at a (fractional) frame."""
    whole = math.floor(frame)
    bpy.context.scene.frame_set(int(whole), subframe=frame - whole)
    return {name: tuple(o.matrix_world.translation) for name, o in objects.items()}

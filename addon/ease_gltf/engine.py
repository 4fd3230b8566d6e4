"""The Apply pipeline, Blender side: reads keys from bpy and writes the result back to it.

    selected objects -> the keys of the path each is eased along (the panel's Path; Auto:
    location if keyed, else rotation, else scale) -> one proxy empty per object
    -> temporary .glb (Blender's glTF exporter) -> ease-gltf (one run per distinct setting,
       `--path rotation|scale` for those paths)
    -> the eased channels read back from ease-gltf's .glb, and the time warp τ
    -> a new action "<source>.eased" on each original object: the path eased (a rotation in
       the object's own rotation mode, Euler angles continuous), every other channel of the
       action (rotation, scale, custom properties...) resampled through τ

    selected armatures with bone keys -> the driver bone's location keys (picked in the panel,
    else the top-most bone that moves) -> a copy of the armature in the temporary scene -> its
    own .glb and ease-gltf run with --driver (and --space) -> τ from the report -> every channel
    of the action (all bones, the armature object's own) resampled through τ

Resampling through τ in Blender rather than reading ease-gltf's resampled channels back: the
values are the F-curves' own (Euler angles stay Euler angles, spins past 180° stay spins,
properties glTF has no channel for follow too), at exactly the times ease-gltf samples them.

What happens between reading and writing (frames F, the time map, frames <-> seconds, the
command, the report, the baked samples as keys) is decided in core.py, which has no bpy.

Why proxies: a proxy is a parentless empty that carries only copies of the object's location,
rotation and scale F-curves. Its glTF node translation (rotation, scale) is then exactly the
object's `location` (rotation, scale) in glTF's Y-up axes, whatever the object's parent,
parent-inverse matrix, delta transforms or constraints are (a camera's: no camera correction),
and the export does not have to write the object's mesh. The proxies, their actions and the
temporary scene are removed before the operator returns.

Why the result is read from the .glb and not through Blender's glTF importer: the importer would
create objects, actions (and, for other files, meshes and materials) that collide with the
existing names, it maps seconds to frames with its own rules, and its keys would need to be
copied anyway. Reading the two accessors of each eased channel gives the float32 values exactly
as ease-gltf wrote them (and as its report measured them). The axis change is the importer's:
glTF (x, y, z) -> Blender (x, -z, y) (core.to_blender: rotations and scales too).
"""

import hashlib
import json
import math
import os
import shutil
import tempfile

import bpy

from . import core
from .core import EaseError
from .glb import Glb, GlbError

SOURCE_KEY = "ease_gltf_source"      # ID property on an eased action: its source action (a pointer)
DIGEST_KEY = "ease_gltf_keys"        # ID property on an eased action: a digest of its keys as made
EASED_SUFFIX = ".eased"
PROXY_PREFIX = "ease_gltf_proxy_"
TMP_SCENE_NAME = "ease_gltf_tmp"


def scene_fps(scene):
    return scene.render.fps / scene.render.fps_base


# --------------------------------------------------------------------------------------------
# The program and its model

def find_binary(pref_path):
    """core.find_binary with Blender's `//` (blend-relative) paths resolved."""
    return core.find_binary(pref_path, bpy.path.abspath)


def preferred_binary(context=None):
    """The program the add-on runs (the preference, $EASE_GLTF_BIN, PATH); raises EaseError."""
    from .prefs import preferences
    prefs = preferences(context)
    return find_binary(prefs.binary_path if prefs is not None else "")


def preferred_model_file(context=None):
    """The speed model file of the preferences (blend-relative paths resolved), "" for none:
    the program's built-in table."""
    from .prefs import preferences
    prefs = preferences(context)
    path = getattr(prefs, "model_path", "") if prefs is not None else ""
    return bpy.path.abspath(path) if path else ""


def current_model(context=None):
    """(the model the add-on eases with, None) or (None, why there is none): the program's, or
    the preferences' model file read by it."""
    try:
        return core.model_of(preferred_binary(context), preferred_model_file(context)), None
    except EaseError as exc:
        return None, str(exc)


# --------------------------------------------------------------------------------------------
# The last result: kept once, as JSON in WindowManager.ease_gltf_last_report (for scripts)

_parsed = ("", {})   # the JSON last parsed and its value: drawing a panel must not re-parse


def last_result(context=None):
    """The summary of the last Apply ({} before the first)."""
    global _parsed
    wm = (context or bpy.context).window_manager
    text = getattr(wm, "ease_gltf_last_report", "") if wm is not None else ""
    if text != _parsed[0]:
        try:
            _parsed = (text, json.loads(text) if text else {})
        except ValueError:
            _parsed = (text, {})
    return _parsed[1]


# --------------------------------------------------------------------------------------------
# Actions (Blender 4.4+ slotted actions; falls back to Action.fcurves of 4.2/4.3)

def object_slot(obj):
    ad = obj.animation_data
    return getattr(ad, "action_slot", None) if ad else None


def slot_in(action, identifier):
    if identifier is None or not hasattr(action, "slots"):
        return None
    return action.slots.get(identifier)


def action_fcurves(action, slot):
    """The F-curves of `action` that animate `slot` (or all of a legacy action)."""
    layers = getattr(action, "layers", None)
    if layers is not None and len(layers) > 0:
        if slot is None:
            return []
        for layer in layers:
            for strip in layer.strips:
                bag = strip.channelbag(slot)
                if bag is not None:
                    return list(bag.fcurves)
        return []
    legacy = getattr(action, "fcurves", None)
    return list(legacy) if legacy is not None else []


def location_fcurves(action, slot):
    fcs = [fc for fc in action_fcurves(action, slot) if fc.data_path == "location"]
    return sorted(fcs, key=lambda fc: fc.array_index)


GLTF_PATH = {"location": "translation", "rotation_euler": "rotation", "rotation_quaternion": "rotation",
             "scale": "scale"}
PATH_WORD = {"LOCATION": "location", "ROTATION": "rotation", "SCALE": "scale"}


def rotation_data_path(obj):
    """The F-curve path of an object's rotation in its rotation mode (None: Axis Angle, which
    glTF and the proxy do not carry)."""
    mode = obj.rotation_mode
    return "rotation_quaternion" if mode == 'QUATERNION' else None if mode == 'AXIS_ANGLE' else "rotation_euler"


def eased_data_path(obj, src, slot):
    """The F-curve path an object is eased along: the panel's Path, or (Auto) its location if
    keyed, else its rotation (in its rotation mode), else its scale; raises EaseError."""
    keyed_paths = {fc.data_path for fc in action_fcurves(src, slot) if len(fc.keyframe_points) > 0}
    data_paths = {"LOCATION": "location", "ROTATION": rotation_data_path(obj), "SCALE": "scale"}
    keyed = {p for p, dp in data_paths.items() if dp is not None and dp in keyed_paths}
    choice = bpy.context.scene.ease_gltf.path
    path = core.driving_path(choice, keyed)
    if path is not None:
        return data_paths[path]
    if rotation_data_path(obj) is None and choice in ("AUTO", "ROTATION") \
            and "rotation_axis_angle" in keyed_paths:
        raise EaseError(f"'{obj.name}': its rotation mode is Axis Angle: set Rotation Mode to "
                        f"Quaternion or an Euler order (Object > Transform) to ease its rotation")
    if choice == "AUTO":
        raise EaseError(f"'{obj.name}': action '{src.name}' has no location or rotation keys: key "
                        f"the object's location or rotation (its other channels follow)")
    word = PATH_WORD[choice]
    raise EaseError(f"'{obj.name}': action '{src.name}' has no {word} keys: key the object's "
                    f"{word}, or set Path to Auto in the Ease panel")


def linked_source(action):
    """The source action an eased action was made from (an ID pointer; None if not eased)."""
    if action is None:
        return None
    src = action.get(SOURCE_KEY)
    return src if isinstance(src, bpy.types.Action) else None


def source_action(obj):
    """(source action, slot identifier, current action) of an object, or (None, None, None).

    When the current action is an eased one made by this add-on and its source still exists,
    the source is what gets eased again (so that sliders can be changed and Apply pressed again).
    The link is an ID pointer on the eased action: renaming either action keeps it.
    """
    ad = obj.animation_data
    if ad is None or ad.action is None:
        return None, None, None
    current = ad.action
    slot = object_slot(obj)
    ident = slot.identifier if slot is not None else None
    src = linked_source(current) or current
    return src, ident, current


def keys_digest(action, slot_id):
    """A digest of an action's keys (frames, values, interpolation) in one slot."""
    h = hashlib.sha1()
    fcs = sorted(action_fcurves(action, slot_in(action, slot_id)), key=lambda fc: (fc.data_path, fc.array_index))
    for fc in fcs:
        co = [0.0] * (2 * len(fc.keyframe_points))
        fc.keyframe_points.foreach_get("co", co)
        h.update(repr((fc.data_path, fc.array_index, [round(x, 5) for x in co],
                       [kp.interpolation for kp in fc.keyframe_points])).encode())
    return h.hexdigest()


def edited_eased_action(obj):
    """The object's eased action when its keys were changed since Apply made it, else None."""
    ad = obj.animation_data
    current = ad.action if ad is not None else None
    if linked_source(current) is None or DIGEST_KEY not in current:
        return None
    slot = object_slot(obj)
    ident = slot.identifier if slot is not None else None
    return current if keys_digest(current, ident) != current[DIGEST_KEY] else None


def refuse_edited(objects, doing):
    """Raises when an eased action of `objects` has edits `doing` would throw away."""
    edited = [(o, edited_eased_action(o)) for o in objects]
    edited = [(o, a) for o, a in edited if a is not None]
    if edited:
        o, a = edited[0]
        more = f" (and {len(edited) - 1} more)" if len(edited) > 1 else ""
        raise EaseError(f"'{o.name}': the eased action '{a.name}' was edited after easing{more}; "
                        f"{doing} would replace it. Keep the edits: duplicate the action first; "
                        f"discard them: confirm when asked (or Discard Edits in the operator's panel)")


def bone_path(bone_name, prop):
    return f'pose.bones["{bpy.utils.escape_identifier(bone_name)}"].{prop}'


def bone_location_fcurves(action, slot, bone_name):
    path = bone_path(bone_name, "location")
    fcs = [fc for fc in action_fcurves(action, slot) if fc.data_path == path]
    return sorted(fcs, key=lambda fc: fc.array_index)


def is_rig(obj):
    """An armature whose action keys its bones (eased as a character, through a driver bone)."""
    if obj.type != 'ARMATURE':
        return False
    src, ident, _current = source_action(obj)
    return src is not None and any(fc.data_path.startswith("pose.bones[")
                                   for fc in action_fcurves(src, slot_in(src, ident)))


def chain(obj, bone_name):
    """The names of a bone and its parents (the driver's world position depends on them)."""
    bone = obj.data.bones[bone_name]
    return [bone.name] + [b.name for b in bone.parent_recursive]


def chain_fcurves(obj, action, slot, bone_name):
    """The F-curves that move a bone in the world: its own, its parents', the armature's
    transform (their key frames are the world-space key-frames, as ease-gltf picks them)."""
    prefixes = tuple(bone_path(n, "") for n in chain(obj, bone_name))
    own = ("location", "rotation_euler", "rotation_quaternion", "rotation_axis_angle", "scale")
    return [fc for fc in action_fcurves(action, slot)
            if fc.data_path.startswith(prefixes) or fc.data_path in own]


def _travel(fcs):
    """How far a location keys' values range (a bone that does not move has 0)."""
    vals = [[kp.co[1] for kp in fc.keyframe_points] for fc in fcs]
    return sum(max(v) - min(v) for v in vals if v)


def driver_candidates(obj):
    """[(bone name, depth, travel)] of the bones with location keys (source action)."""
    src, ident, _current = source_action(obj)
    if src is None:
        return []
    slot = slot_in(src, ident)
    out = []
    for bone in obj.data.bones:
        fcs = bone_location_fcurves(src, slot, bone.name)
        keys = core.merge_key_frames(kp.co[0] for fc in fcs for kp in fc.keyframe_points)
        if len(keys) >= 2:
            out.append((bone.name, len(bone.parent_recursive), _travel(fcs)))
    return out


def driver_bone(obj):
    """(the driver bone's name, picked in the panel or not); raises EaseError."""
    picked = obj.ease_gltf.driver_bone.strip()
    if picked:
        if picked not in obj.data.bones:
            raise EaseError(f"'{obj.name}': the driver bone '{picked}' is not a bone of the armature "
                            f"(pick one in the Ease panel)")
        return picked, True
    name = core.pick_driver(driver_candidates(obj))
    if name is None:
        raise EaseError(f"'{obj.name}': no bone has location keys to drive the timing: key the hips "
                        f"or root bone's location (or pick a driver bone in the Ease panel)")
    return name, False


def scope_span(context, obj):
    """The frames to ease, from the panel's Scope: None (the whole action), the scene's
    (preview) frame range, or the span of the keys selected in the Graph Editor / Dope Sheet."""
    settings = context.scene.ease_gltf
    if settings.scope == 'RANGE':
        scene = context.scene
        if scene.use_preview_range:
            return float(scene.frame_preview_start), float(scene.frame_preview_end)
        return float(scene.frame_start), float(scene.frame_end)
    if settings.scope == 'SELECTED':
        ad = obj.animation_data
        current = ad.action if ad is not None else None
        slot = object_slot(obj)
        frames = [kp.co[0] for fc in (action_fcurves(current, slot) if current else [])
                  for kp in fc.keyframe_points if kp.select_control_point]
        if len(frames) < 1:
            raise EaseError(f"'{obj.name}': no keys are selected (select the keys to ease in the "
                            f"Graph Editor or Dope Sheet, or set Scope to Whole Action)")
        return min(frames), max(frames)
    return None


def object_keys(obj, span=None):
    """(source action, slot identifier, location F-curves, key frames); raises EaseError.

    For a rig the location F-curves and key frames are the driver bone's. span: (first, last)
    frame of the keys to ease (None: all)."""
    src, ident, _current = source_action(obj)
    if src is None:
        raise EaseError(f"'{obj.name}' has no animation to ease (no action)")
    if is_rig(obj):
        bone, _picked = driver_bone(obj)
        slot = slot_in(src, ident)
        if obj.ease_gltf.space == 'WORLD':
            fcs = chain_fcurves(obj, src, slot, bone)
            what = f"the driver bone '{bone}' and its parents"
            if not fcs:
                raise EaseError(f"'{obj.name}': nothing moves {what}: pick another driver bone "
                                f"in the Ease panel")
        else:
            fcs = bone_location_fcurves(src, slot, bone)
            what = f"the driver bone '{bone}'"
            if not fcs:
                raise EaseError(f"'{obj.name}': {what} has no location keys: key its location, "
                                f"pick another driver bone in the Ease panel, or measure in World "
                                f"Space (a hand or foot moved by its parents)")
    else:
        slot = slot_in(src, ident)
        data_path = eased_data_path(obj, src, slot)
        fcs = sorted((fc for fc in action_fcurves(src, slot) if fc.data_path == data_path),
                     key=lambda fc: fc.array_index)
        what = f"action '{src.name}'"
    keys = core.merge_key_frames(kp.co[0] for fc in fcs for kp in fc.keyframe_points)
    if span is not None:
        if is_rig(obj) and obj.ease_gltf.space == 'WORLD':
            raise EaseError(f"'{obj.name}': a frame range or selected keys can be eased in the bone's "
                            f"own space only (set Measured In, or Scope to Whole Action)")
        keys = core.keys_in(keys, span)
        what += f" between frames {span[0]:g} and {span[1]:g}"
    if len(keys) < 2:
        word = "location" if is_rig(obj) else path_word(fcs[0].data_path)
        raise EaseError(f"'{obj.name}': {what} has fewer than 2 {word} keys")
    _refuse_mixed_constant(obj, fcs, what)
    return src, ident, fcs, keys


def path_word(data_path):
    """An F-curve path in the panel's words (rotation_euler -> rotation)."""
    return GLTF_PATH.get(data_path, data_path).replace("translation", "location")


def _refuse_mixed_constant(obj, fcs, what):
    """A Constant (stepped) key among Linear or Bezier ones: the exporter would bake the curve
    and easing would smooth the hold away, so it is refused (all-Constant keys are left as they
    are, with a warning)."""
    segments = [(kp.co[0], kp.interpolation) for fc in fcs for kp in list(fc.keyframe_points)[:-1]]
    kinds = {interp == 'CONSTANT' for _f, interp in segments}
    if kinds == {True, False}:
        frame = min(f for f, interp in segments if interp == 'CONSTANT')
        raise EaseError(f"'{obj.name}': {what} has a Constant (stepped) key at frame {frame:g} among "
                        f"smooth ones; easing would smooth its hold away: set that key's "
                        f"interpolation to Linear or Bezier (Key > Interpolation Mode), or key the "
                        f"hold with two keys")


def fill_rows(obj, accel, span=None):
    """Fill the object's per-subsequence list from the keys of its eased path (keeps A if the
    count matches)."""
    _src, _ident, _fcs, keys = object_keys(obj, span)
    settings = obj.ease_gltf
    rows = core.subsequence_rows(keys, [r.accel for r in settings.subsequences], accel)
    settings.subsequences.clear()
    for start, orig_frames, frames, row_accel in rows:
        row = settings.subsequences.add()
        row.start = start
        row.orig_frames = orig_frames
        row.frames = frames
        row.accel = row_accel
    settings.active_index = min(settings.active_index, max(0, len(keys) - 2))
    return keys


# --------------------------------------------------------------------------------------------
# Proxies and export

class Job:
    """One original object being eased (its location; its other channels follow τ)."""

    rig = False

    def __init__(self, obj, per_subsequence, span=None):
        self.obj = obj
        self.span = span
        self.src, self.slot_id, self.fcurves, self.keys = object_keys(obj, span)
        # the path eased: location, rotation_euler / rotation_quaternion or scale (a rig: location)
        self.data_path = "location" if self.rig else self.fcurves[0].data_path
        self.gltf_path = GLTF_PATH[self.data_path]
        if per_subsequence:
            rows = obj.ease_gltf.subsequences
            core.check_rows(obj.name, [r.start for r in rows], self.keys, path_word(self.data_path))
            self.accels = [float(r.accel) for r in rows]
            self.new_keys = core.new_key_frames(self.keys, [r.frames for r in rows])
        else:
            self.accels = None
            self.new_keys = list(self.keys)
        self.tmap = core.TimeMap(self.keys, self.new_keys)
        # glTF has no time before 0: what is exported is shifted by whole frames (and back)
        exported = self.exported_fcurves()
        first = min((kp.co[0] for fc in exported for kp in fc.keyframe_points), default=0.0)
        self.offset = core.export_offset(min(first, self.keys[0]))
        self.export_tmap = core.TimeMap(self.keys, [k + self.offset for k in self.new_keys])
        self.proxy = None
        self.proxy_action = None
        self.exported_times = None   # the key times the exporter wrote (seconds)
        self.key_seconds = None      # --keys
        self.report_channel = None
        self.frames = None
        self.values = None
        self.warp = None             # core.Warp: τ of this object (None: nothing follows)
        self.rate = None             # frames per second of the exported file

    def exported_fcurves(self):
        """The source F-curves the export carries (a proxy's: location, rotation, scale)."""
        paths = ("location",) + FOLLOWER_PATHS
        return [fc for fc in action_fcurves(self.src, slot_in(self.src, self.slot_id))
                if fc.data_path in paths]

    def moved_warp(self):
        """F's time map as the samples ease-gltf's input gets (see core.moved_frames)."""
        return core.Warp.identity(core.moved_frames(self.export_tmap))

    def speed_key_frames(self, rate):
        """(source frames, eased frames) of the speed key-frames: the keys', or (a baked rig)
        the ones ease-gltf found, from its report's subsequences."""
        subs = (self.report_channel or {}).get("subsequences") or []
        if not getattr(self, "baked", False) or not subs:
            return list(self.keys), list(self.new_keys)
        t0 = self.exported_times[0]
        frames = [core.snap_frame(self.new_keys[0] + (t - t0) * rate, self.new_keys)
                  for t in [subs[0]["start"]] + [s["end"] for s in subs]]
        return frames, frames

    def follows(self, fc):
        """Whether a channel of the eased action is resampled through τ (not the eased path)."""
        return fc.data_path != self.data_path

    @property
    def node(self):
        """The exported node whose translation is eased."""
        return self.proxy.name


class RigJob(Job):
    """One armature eased as a character: the driver bone's τ retimes every channel."""

    rig = True

    def __init__(self, obj, per_subsequence, span=None):
        self.driver, self.driver_picked = driver_bone(obj)
        super().__init__(obj, per_subsequence, span)
        self.space = obj.ease_gltf.space
        # keys on every frame (a baked or imported animation): ease-gltf finds the key-frames
        self.baked = all(b - a <= 1 + core.KEY_MERGE for a, b in zip(self.keys, self.keys[1:]))
        if self.baked and self.accels is not None:
            raise EaseError(f"'{obj.name}': the driver bone '{self.driver}' is keyed on every frame "
                            f"(a baked animation): its key-frames are found when easing, so "
                            f"per-subsequence values cannot be set; turn them off")

    def follows(self, fc):
        return True

    def exported_fcurves(self):
        return action_fcurves(self.src, slot_in(self.src, self.slot_id))

    @property
    def node(self):
        return self.driver


def _shift_keys(fc, frames):
    for kp in fc.keyframe_points:
        kp.co[0] += frames
        kp.handle_left[0] += frames
        kp.handle_right[0] += frames


def _copy_keys(src_fc, dst_fc, tmap, span=None):
    """Copy keys moved by tmap (span: only the keys between its key-frames)."""
    points = list(src_fc.keyframe_points)
    if span is not None:
        points = [p for p in points if span[0] - core.KEY_MERGE <= p.co[0] <= span[1] + core.KEY_MERGE]
    dst_fc.keyframe_points.add(len(points))
    for s, d in zip(points, dst_fc.keyframe_points):
        x, y = s.co
        nx, left_x, right_x = tmap.key(x, s.handle_left[0], s.handle_right[0])
        d.interpolation = s.interpolation
        d.easing = s.easing
        d.back = s.back
        d.amplitude = s.amplitude
        d.period = s.period
        d.handle_left_type = s.handle_left_type
        d.handle_right_type = s.handle_right_type
        d.co = (nx, y)
        d.handle_left = (left_x, s.handle_left[1])
        d.handle_right = (right_x, s.handle_right[1])


FOLLOWER_PATHS = ("rotation_euler", "rotation_quaternion", "scale")  # what the object proxy carries


def _new_fcurve(action, owner, path, index):
    if hasattr(action, "fcurve_ensure_for_datablock"):
        return action.fcurve_ensure_for_datablock(owner, path, index=index)
    return action.fcurves.new(path, index=index)


def _make_proxy(job, index, scene):
    """A parentless empty with copies of the object's location, rotation and scale F-curves
    (F applied): ease-gltf eases its translation, and its other channels make it write τ."""
    name = f"{PROXY_PREFIX}{index:03d}"
    while name in bpy.data.objects:
        name += "_"
    proxy = bpy.data.objects.new(name, None)
    scene.collection.objects.link(proxy)
    job.proxy = proxy
    proxy.rotation_mode = job.obj.rotation_mode if job.obj.rotation_mode != 'AXIS_ANGLE' else 'XYZ'
    proxy.animation_data_create()
    action = bpy.data.actions.new(name)
    job.proxy_action = action
    proxy.animation_data.action = action
    if job.data_path != "location":
        # what is not keyed is the object's own (a camera's tilt under its keyed pan)
        proxy.rotation_euler = job.obj.rotation_euler
        proxy.rotation_quaternion = job.obj.rotation_quaternion
        proxy.scale = job.obj.scale
    exported_keys = [k + job.offset for k in job.new_keys]
    for src_fc in job.fcurves:
        dst = _new_fcurve(action, proxy, job.data_path, src_fc.array_index)
        _copy_keys(src_fc, dst, job.export_tmap, (job.keys[0], job.keys[-1]))
        if job.data_path == "rotation_euler":
            # sampled on every frame: the exporter turns Euler Bezier keys into CUBICSPLINE
            # quaternions, which leave Blender's curve between keys (radians for a turret's
            # 200° segment); per-frame LINEAR samples keep the path Blender shows
            same = core.TimeMap(exported_keys, exported_keys)
            _retime_fcurve(dst, core.Warp.identity(core.moved_frames(same)), same)
    src_fcs = action_fcurves(job.src, slot_in(job.src, job.slot_id))
    wanted = {"scale"} | ({"rotation_quaternion"} if proxy.rotation_mode == 'QUATERNION'
                          else {"rotation_euler"} if proxy.rotation_mode != 'AXIS_ANGLE' else set())
    wanted.discard(job.data_path)
    followers = [fc for fc in src_fcs if fc.data_path in wanted and len(fc.keyframe_points) > 0]
    same = core.TimeMap(job.keys, job.keys)
    for src_fc in followers:
        dst = _new_fcurve(action, proxy, src_fc.data_path, src_fc.array_index)
        if job.new_keys != job.keys:
            _copy_keys(src_fc, dst, same)
            _retime_fcurve(dst, job.moved_warp(), job.export_tmap)
        else:
            _copy_keys(src_fc, dst, job.export_tmap)    # whole frames later when shifted
    still = "location" if job.data_path == "scale" else "scale"
    if not any(fc.data_path == still for fc in followers):
        # a follower, so that ease-gltf writes τ (a still scale, or location: nothing else changes)
        fc = _new_fcurve(action, proxy, still, 0)
        fc.keyframe_points.add(2)
        y = 1.0 if still == "scale" else 0.0
        for kp, x in zip(fc.keyframe_points, (job.new_keys[0], job.new_keys[-1])):
            x += job.offset
            kp.co, kp.handle_left, kp.handle_right = (x, y), (x - 1.0, y), (x + 1.0, y)
            kp.interpolation = 'LINEAR'
        fc.update()
    return proxy


def _make_rig_proxy(job, scene):
    """A parentless copy of the armature (same bones, the same world placement) with the
    source action, its keys moved by F when F changes."""
    proxy = job.obj.copy()
    scene.collection.objects.link(proxy)
    job.proxy = proxy
    proxy.parent = None
    proxy.matrix_world = job.obj.matrix_world.copy()
    proxy.constraints.clear()
    ad = proxy.animation_data
    action = job.src
    if job.new_keys != job.keys or job.offset or job.span is not None:
        action = job.src.copy()
        job.proxy_action = action
        slot = slot_in(action, job.slot_id)
        if job.span is not None:     # the driver's track: the keys in scope only
            for fc in bone_location_fcurves(action, slot, job.driver):
                for kp in reversed(list(fc.keyframe_points)):
                    if not job.keys[0] - core.KEY_MERGE <= kp.co[0] <= job.keys[-1] + core.KEY_MERGE:
                        fc.keyframe_points.remove(kp)
        for fc in action_fcurves(action, slot):
            if job.new_keys != job.keys:
                _retime_fcurve(fc, job.moved_warp(), job.export_tmap)
            elif job.offset:
                _shift_keys(fc, job.offset)
    _assign(proxy, action, job.slot_id)
    ad.use_nla = False
    return proxy


def _export(context, scene, proxies, path):
    view_layer = scene.view_layers[0]
    for o in scene.objects:
        o.select_set(o in proxies, view_layer=view_layer)
    kwargs = dict(
        filepath=path, export_format='GLB', check_existing=False, will_save_settings=False,
        use_selection=True, use_active_scene=True,
        export_animations=True, export_animation_mode='ACTIVE_ACTIONS',
        export_force_sampling=False, export_frame_range=False, export_anim_slide_to_zero=False,
        export_bake_animation=False, export_optimize_animation_size=False,
        export_optimize_animation_keep_anim_object=True, export_yup=True,
        export_materials='NONE', export_cameras=False, export_lights=False, export_extras=False,
        export_apply=False, export_skins=False, export_morph=False,
    )
    rna = bpy.ops.export_scene.gltf.get_rna_type().properties
    kwargs = {k: v for k, v in kwargs.items() if k in rna}  # options differ between versions
    with context.temp_override(scene=scene, view_layer=view_layer):
        result = bpy.ops.export_scene.gltf(**kwargs)
    if 'FINISHED' not in result or not os.path.isfile(path):
        raise EaseError("the glTF export of the keys failed")


def _exported_channels(glb, path="translation"):
    """{node name: (times, values)} of the exported channels of a glTF path."""
    out = {}
    for ai, anim in enumerate(glb.json.get("animations", [])):
        for ci, ch in enumerate(anim.get("channels", [])):
            target = ch.get("target", {})
            if target.get("path") == path and "node" in target:
                _n, _p, _interp, times, values = glb.channel_sampler(ai, ci)
                out[glb.node_name(target["node"])] = (times, values)
    return out


def _chain_times(glb, names):
    """The sorted key times of every channel of the named nodes (world space: the driver's
    chain; the armature node is named after the proxy)."""
    times = set()
    for ai, anim in enumerate(glb.json.get("animations", [])):
        for ci, ch in enumerate(anim.get("channels", [])):
            if glb.node_name(ch.get("target", {}).get("node")) in names:
                times.update(glb.channel_sampler(ai, ci)[3])
    return sorted(times)


def _export_rate(jobs, scene, tmp_scene):
    """Frames per second of the exporter's frame -> seconds conversion (see core.export_rate)."""
    spans = [(job.new_keys[-1] - job.new_keys[0], job.exported_times[-1] - job.exported_times[0])
             for job in jobs]
    fps = scene_fps(scene)
    render = tmp_scene.render
    return core.export_rate(spans, fps, (fps, render.fps * render.fps_base, render.fps / render.fps_base))


# --------------------------------------------------------------------------------------------
# Reading the result back and the new actions

def _read_result(job, out_glb, channel, rate):
    node, path, _interp, times, values = out_glb.channel_sampler(channel["animation"], channel["channel"])
    if path != job.gltf_path or out_glb.node_name(node) != job.proxy.name:
        raise EaseError(f"'{job.obj.name}': the report's channel does not match the output file")
    job.frames, job.values = core.baked_keys(job.obj.name, times, values, job.exported_times[0], rate,
                                             job.new_keys, job.gltf_path)
    if job.gltf_path == "rotation":
        job.values = _in_rotation_mode(job, job.values)


def _in_rotation_mode(job, quaternions):
    """Eased quaternions (Blender's w, x, y, z) as the object's rotation: quaternions on the
    source's first key's side (q and -q are one rotation), Euler angles in its order, each the
    one nearest the previous (continuous: no flips, spins past 180° stay spins), from the
    source's value at the first key."""
    from mathutils import Euler, Quaternion
    first = [fc.evaluate(job.keys[0]) for fc in job.fcurves]
    start = list(getattr(job.obj, job.data_path))
    for fc, v in zip(job.fcurves, first):
        start[fc.array_index] = v
    out = []
    if job.data_path == "rotation_quaternion":
        prev = Quaternion(start)
        for v in quaternions:
            q = Quaternion(v)
            if q.dot(prev) < 0:
                q.negate()
            out.append(tuple(q))
            prev = q
        return out
    prev = Euler(start, job.obj.rotation_mode)
    for v in quaternions:
        e = Quaternion(v).to_euler(job.obj.rotation_mode, prev)
        out.append(tuple(e))
        prev = e
    return out


def _read_warp(job, report, rate):
    """τ of the job from the report (the node's own warp, or the driver's)."""
    mode = "driver" if job.rig else "node"
    for w in report.get("warps") or []:
        if w.get("mode") == mode and w.get("node_name") == job.node:
            job.warp = core.Warp(job.obj.name, w.get("times") or [], w.get("source_times") or [],
                                 job.exported_times[0], rate, job.new_keys)
            job.warp_report = w
            return
    job.warp = None


def _assign(obj, action, slot_id):
    ad = obj.animation_data
    ad.action = action
    slot = slot_in(action, slot_id)
    if slot is not None and getattr(ad, "action_slot", None) != slot:
        ad.action_slot = slot


_KEY_FIELDS = ("interpolation", "easing", "back", "amplitude", "period", "handle_left_type",
               "handle_right_type")


def _retime_fcurve(fc, warp, tmap, keep=None):
    """Resample one channel of the eased action through τ (core.retimed_keys says where)."""
    old = _old_points(fc)
    if len(old) < 2 or len({o["co"][1] for o in old}) == 1:
        return   # still: it shows the same value at every frame, moved or not
    keys = [(o["co"][0], o["co"][1], o["interpolation"]) for o in old]
    new, linear_after = _with_end_keys(core.retimed_keys(keys, warp, tmap, fc.evaluate), old, tmap)
    _write_points(fc, new, old, linear_after, keep)


def _with_end_keys(new, old, tmap):
    """(new, ends): when keys are kept outside the eased span (a scope), the channel's own keys
    at the span's ends replace the first / last sample, so that the curve outside keeps its shape
    (its handles, made FREE); the first one's interpolation becomes LINEAR (into the samples)."""
    samples = [n for n, (_x, _v, i) in enumerate(new) if i is None]
    linear_after = set()
    if not samples:
        return new, linear_after
    ends = ((samples[0], tmap.keys[0], any(o["co"][0] < tmap.keys[0] - core.KEY_MERGE for o in old)),
            (samples[-1], tmap.keys[-1], any(o["co"][0] > tmap.keys[-1] + core.KEY_MERGE for o in old)))
    for n, frame, kept_outside in ends:
        j = next((j for j, o in enumerate(old) if abs(o["co"][0] - frame) < core.KEY_MERGE), None)
        if kept_outside and j is not None:
            new[n] = (new[n][0], old[j]["co"][1], j)
            linear_after.add(n)
    return new, linear_after


def _old_points(fc):
    return [dict(co=tuple(k.co), left=tuple(k.handle_left), right=tuple(k.handle_right),
                 **{f: getattr(k, f) for f in _KEY_FIELDS}) for k in fc.keyframe_points]


def _as_bezier(new, keep):
    """Runs of samples in `new` replaced by Bezier keys at the key-frames `keep` (more where
    needed, core.bezier_keys); such a key's third field is ("BEZIER", left, right)."""
    out, run = [], []

    def flush():
        if len(run) >= 2:
            for x, v, left, right in core.bezier_keys([e[0] for e in run], [e[1] for e in run], keep):
                out.append((x, v, ("BEZIER", left, right)))
        else:
            out.extend(run)
        run.clear()

    for e in new:
        if e[2] is None:
            run.append(e)
        else:
            flush()
            out.append(e)
    flush()
    return out


def _write_points(fc, new, old, linear_after=(), keep=None):
    """Replace an F-curve's keys: [(frame, value, index of an old key to copy or None)]; a None
    is a LINEAR sample with vector handles; linear_after: positions of end keys (_with_end_keys);
    keep: the key-frames, to write the samples as Bezier keys there (None: baked samples)."""
    if keep is not None:
        ends = {new[n][0] for n in linear_after}
        new = _as_bezier(new, keep)
        linear_after = {n for n, e in enumerate(new) if isinstance(e[2], int) and e[0] in ends}
    points = fc.keyframe_points
    points.clear()
    points.add(len(new))
    for n, (kp, (x, v, i)) in enumerate(zip(points, new)):
        if isinstance(i, tuple):
            kp.interpolation = 'BEZIER'
            kp.handle_left_type = kp.handle_right_type = 'FREE'
            kp.co, kp.handle_left, kp.handle_right = (x, v), i[1], i[2]
            continue
        if i is None:
            kp.co = kp.handle_left = kp.handle_right = (x, v)
            kp.interpolation = 'LINEAR'
            kp.handle_left_type = kp.handle_right_type = 'VECTOR'
            continue
        o = old[i]
        dx = x - o["co"][0]
        for f in _KEY_FIELDS:
            setattr(kp, f, o[f])
        kp.co = (x, v)
        kp.handle_left = (o["left"][0] + dx, o["left"][1])
        kp.handle_right = (o["right"][0] + dx, o["right"][1])
        if n in linear_after:
            # an end key: its handles as they were (automatic ones would follow the samples)
            kp.handle_left_type = kp.handle_right_type = 'FREE'
            kp.handle_left = (o["left"][0] + dx, o["left"][1])
            kp.handle_right = (o["right"][0] + dx, o["right"][1])
            if new[n - 1][2] is not None if n > 0 else True:
                kp.interpolation = 'LINEAR'     # the first end: into the samples
    fc.update()


def _write_location(fc, frames, values, tmap, keep=None):
    """The eased samples between the key-frames; the keys outside them kept (slope 1)."""
    i = fc.array_index
    old = _old_points(fc)
    lo, hi = tmap.keys[0], tmap.keys[-1]
    shift = tmap.new_keys[-1] - hi
    before = [(o["co"][0], o["co"][1], j) for j, o in enumerate(old) if o["co"][0] < lo - core.KEY_MERGE]
    after = [(o["co"][0] + shift, o["co"][1], j) for j, o in enumerate(old)
             if o["co"][0] > hi + core.KEY_MERGE]
    new, linear_after = _with_end_keys(
        before + [(f, v[i], None) for f, v in zip(frames, values)] + after, old, tmap)
    _write_points(fc, new, old, linear_after, keep)


def _make_eased_action(job, bezier=False):
    obj = job.obj
    old = obj.animation_data.action
    src = job.src
    src.use_fake_user = True
    new = src.copy()
    new[SOURCE_KEY] = src
    new.use_fake_user = False
    _assign(obj, new, job.slot_id)
    slot = slot_in(new, job.slot_id)
    keep = job.speed_key_frames(job.rate)[1] if bezier else None
    if not job.rig:
        for fc in action_fcurves(new, slot):
            if fc.data_path == job.data_path:
                _write_location(fc, job.frames, job.values, job.tmap, keep)
    if job.warp is not None:
        for fc in action_fcurves(new, slot):
            if job.follows(fc):
                _retime_fcurve(fc, job.warp, job.tmap, keep)
    if old is not None and old != src and old != new and linked_source(old) is not None \
            and old.users == 0:
        bpy.data.actions.remove(old)
    new.name = src.name + EASED_SUFFIX
    new[DIGEST_KEY] = keys_digest(new, job.slot_id)
    return new


# --------------------------------------------------------------------------------------------
# The whole Apply

def _jobs(context, objects, per_subsequence, warnings):
    jobs = []
    for obj in objects:
        try:
            span = scope_span(context, obj)
            jobs.append((RigJob if is_rig(obj) else Job)(obj, per_subsequence(obj), span))
        except EaseError as exc:
            if per_subsequence(obj):
                raise
            warnings.append(str(exc))
    return jobs


def _tmp_scene(scene):
    tmp_scene = bpy.data.scenes.new(TMP_SCENE_NAME)
    tmp_scene.render.fps = scene.render.fps
    # Blender's glTF exporter (5.0) writes frame / (fps * fps_base) seconds, where the
    # scene's real rate is fps / fps_base: with 1 / fps_base here its seconds are real ones
    # (for fps_base 1, the usual case, nothing changes). _export_rate checks what it wrote.
    tmp_scene.render.fps_base = 1.0 / scene.render.fps_base
    tmp_scene.frame_start = scene.frame_start
    tmp_scene.frame_end = scene.frame_end
    return tmp_scene


def _run_group(members, binary, in_path, out_path, rate, accel, runs, warnings):
    """One ease-gltf run for jobs that share key times and Δs (a rig: alone, with --driver)."""
    first = members[0]
    model = preferred_model_file()
    if first.rig:
        keys = "auto" if first.baked else first.key_seconds
        cmd = core.ease_command(binary, in_path, out_path, rate, None, keys, first.accels, accel,
                                driver=first.driver, space=first.space.lower(), model=model)
    else:
        cmd = core.ease_command(binary, in_path, out_path, rate, [j.proxy.name for j in members],
                                first.key_seconds, first.accels, accel, model=model,
                                path=first.gltf_path)
    names = {j.node: j.obj.name for j in members}
    if first.rig:
        names = {first.proxy.name: first.obj.name}
    try:
        report = core.run_binary(cmd)
    except EaseError as exc:
        raise EaseError(core.blender_words(str(exc), names)) from None
    runs.append({"command": cmd, "objects": {j.node: j.obj.name for j in members}, "report": report})
    t0 = None if first.exported_times is None else first.exported_times[0]

    def frame_of(t):
        return first.new_keys[0] + (t - t0) * rate

    for w in report.get("warnings") or []:
        warnings.append(core.blender_words(w, names, frame_of if t0 is not None else None))
    out_glb = None
    for job in members:
        job.rate = rate
        _read_warp(job, report, rate)
        if job.rig:
            if job.warp is None:
                warnings.append(f"'{job.obj.name}' left as it is: the driver bone '{job.driver}' "
                                f"does not move in {job.space.lower()} space")
                continue
            channel = core.driver_channel(report, job.driver, job.warp_report)
            job.report_channel = channel
            job.frames = job.warp.frames
            continue
        channel, reason = core.retimed_channel(report, job.proxy.name, job.obj.name)
        if channel is None:
            warnings.append(f"'{job.obj.name}' left as it is: {core.reason_words(reason, path_word(job.data_path))}")
            continue
        if out_glb is None:
            try:
                out_glb = Glb(out_path)
            except GlbError as exc:
                raise EaseError(f"cannot read ease-gltf's output: {exc}") from None
        job.report_channel = channel
        _read_result(job, out_glb, channel, rate)
        if job.warp is None:
            warnings.append(f"'{job.obj.name}': its other channels were not retimed (no time warp "
                            f"reported)")


def _exported_times(jobs, exported, what):
    for job in jobs:
        if job.node not in exported:
            raise EaseError(f"'{job.obj.name}': the export wrote no {path_word(job.data_path)} channel for "
                           f"{what(job)}")
        job.exported_times = exported[job.node][0]


def apply(context, objects, accel, binary, per_subsequence=None, keep_dir=None, discard_edits=False,
          bezier=False):
    """Ease the location (or rotation, scale: the panel's Path) keys of `objects`; return the
    summary (also kept: last_result()).

    accel: Δ for objects that do not use per-subsequence values. per_subsequence(obj) -> bool,
    default: the object's own "use per-subsequence values" toggle. keep_dir: a folder the
    temporary files are copied to (for tests and bug reports). An eased action edited since
    it was made is not replaced unless discard_edits. bezier: Bezier keys at the key-frames
    (within core.BEZIER_TOL) instead of one LINEAR key per frame. Raises EaseError.
    """
    if per_subsequence is None:
        def per_subsequence(o):
            return bool(o.ease_gltf.use_per_subsequence)
    scene = context.scene
    fps = scene_fps(scene)
    warnings = []
    if not discard_edits:
        refuse_edited(objects, "easing again")
    jobs = _jobs(context, objects, per_subsequence, warnings)
    if not jobs:
        raise EaseError("no selected object has location or rotation keys to ease" +
                        (f" ({warnings[0]})" if len(warnings) == 1 else ""))

    tmp_scene = None
    tmpdir = tempfile.mkdtemp(prefix="ease_gltf_")
    runs = []
    rate = fps
    try:
        tmp_scene = _tmp_scene(scene)
        plain = [j for j in jobs if not j.rig]
        rigs = [j for j in jobs if j.rig]
        if plain:
            proxies = [_make_proxy(job, i, tmp_scene) for i, job in enumerate(plain)]
            in_path = os.path.join(tmpdir, "keys.glb")
            _export(context, tmp_scene, proxies, in_path)
            glb = Glb(in_path)
            for gltf_path in sorted({j.gltf_path for j in plain}):
                _exported_times([j for j in plain if j.gltf_path == gltf_path],
                                _exported_channels(glb, gltf_path), lambda j: f"its {path_word(j.data_path)}")
            rate = _export_rate(plain, scene, tmp_scene)
            groups = {}   # one run per distinct (key times, accelerations)
            for job in plain:
                job.key_seconds = core.key_seconds(job.exported_times, job.new_keys, rate)
                groups.setdefault(core.run_key(job.key_seconds, job.accels, job.gltf_path), []).append(job)
            for gi, members in enumerate(groups.values()):
                _run_group(members, binary, in_path, os.path.join(tmpdir, f"eased_{gi:03d}.glb"),
                           rate, accel, runs, warnings)
        for ri, job in enumerate(rigs):
            proxy = _make_rig_proxy(job, tmp_scene)
            in_path = os.path.join(tmpdir, f"rig_{ri:03d}.glb")
            _export(context, tmp_scene, [proxy], in_path)
            glb = Glb(in_path)
            if job.space == 'WORLD':
                times = _chain_times(glb, set(chain(job.obj, job.driver)) | {proxy.name})
                if len(times) < 2:
                    raise EaseError(f"'{job.obj.name}': the export wrote no keys that move the "
                                    f"driver bone '{job.driver}'")
                job.exported_times = times
            else:
                _exported_times([job], _exported_channels(glb),
                                lambda j: f"the driver bone '{j.driver}'")
            rate = _export_rate([job], scene, tmp_scene)
            job.key_seconds = core.key_seconds(job.exported_times, job.new_keys, rate)
            _run_group([job], binary, in_path, os.path.join(tmpdir, f"rig_{ri:03d}_eased.glb"),
                       rate, accel, runs, warnings)
        if keep_dir:
            os.makedirs(keep_dir, exist_ok=True)
            for name in os.listdir(tmpdir):
                shutil.copy(os.path.join(tmpdir, name), keep_dir)
    except GlbError as exc:
        raise EaseError(str(exc)) from None
    finally:
        for job in jobs:
            if job.proxy is not None and job.proxy.name in bpy.data.objects:
                bpy.data.objects.remove(job.proxy, do_unlink=True)
            if job.proxy_action is not None and job.proxy_action.name in bpy.data.actions:
                bpy.data.actions.remove(job.proxy_action)
        if tmp_scene is not None:
            bpy.data.scenes.remove(tmp_scene)
        shutil.rmtree(tmpdir, ignore_errors=True)

    done = {}
    for job in jobs:
        if job.frames is None:
            continue
        new = _make_eased_action(job, bezier)
        ch = job.report_channel or {}
        info = {
            "source_action": job.src.name,
            "eased_action": new.name,
            "key_frames": list(job.keys),
            "new_key_frames": list(job.new_keys),
            "accels": job.accels if job.accels is not None else [accel] * (len(job.keys) - 1),
            "frames": len(job.frames),
            "subsequences": ch.get("subsequences", []),
            "followers": job.warp is not None,
            "export_offset": job.offset,     # frames added for the export (no time before 0)
            "output": "bezier" if bezier else "baked",
            "path": job.data_path,            # the F-curve path eased (location, rotation_..., scale)
        }
        info["speed_key_frames"], info["new_speed_key_frames"] = job.speed_key_frames(rate)
        if job.rig:
            info.update(driver=job.driver, space=job.space.lower(), baked=job.baked)
        done[job.obj.name] = info
    summary = {"fps": fps, "rate": rate, "accel": accel, "objects": done, "warnings": warnings,
               "runs": runs}
    (context.window_manager or bpy.context.window_manager).ease_gltf_last_report = json.dumps(summary)
    return summary


class Preview:
    """A live preview of Δ (the modal Ease Interactively): show(Δ) eases the objects again at
    once; commit() keeps the last result, cancel() puts back the actions they had before and
    removes every action the preview made. The actions assigned at the start are protected
    (fake user) meanwhile, so replacing an earlier eased action does not delete it."""

    def __init__(self, context, objects):
        refuse_edited(objects, "easing interactively")
        self.context = context
        self.objects = [o for o in objects if o.animation_data is not None and o.animation_data.action]
        self.binary = preferred_binary(context)
        self.before = {}
        for o in self.objects:
            slot = object_slot(o)
            act = o.animation_data.action
            self.before[o.name] = (o, act, slot.identifier if slot is not None else None, act.use_fake_user)
            act.use_fake_user = True
        self.last = None
        self.summary = None
        self.error = None

    def show(self, accel):
        """Ease with Δ = accel; returns the summary, or None (the error is kept in .error)."""
        try:
            self.summary = apply(self.context, self.objects, accel, self.binary)
        except EaseError as exc:
            self.error = str(exc)
            return None
        self.error = None
        self.last = accel
        return self.summary

    def _release(self):
        for _o, act, _slot, fake in self.before.values():
            act.use_fake_user = fake

    def commit(self):
        """Keep the last result; an earlier eased action it replaced is removed, as Apply does."""
        self._release()
        for o, act, _slot, _fake in self.before.values():
            if act != o.animation_data.action and linked_source(act) is not None and act.users == 0:
                bpy.data.actions.remove(act)

    def cancel(self):
        """The actions from before the preview, and no action it made."""
        made = {o.animation_data.action for o, *_ in self.before.values()}
        for o, act, slot, _fake in self.before.values():
            _assign(o, act, slot)
        self._release()
        for act in made:
            if act is not None and linked_source(act) is not None and act.users == 0:
                bpy.data.actions.remove(act)


def show_motion_paths(context, objects_frames):
    """Blender's motion paths with frame numbers over the eased range: [(object, bone name or
    None, (first, last frame))]. Returns what could not be shown (a line per object)."""
    problems = []
    view_layer = context.view_layer
    for obj, bone, (lo, hi) in objects_frames:
        viz = obj.pose.animation_visualization if bone else obj.animation_visualization
        mp = viz.motion_path
        mp.type = 'RANGE'
        mp.range = 'MANUAL'
        mp.frame_start, mp.frame_end = int(math.floor(lo)), int(math.ceil(hi))
        mp.show_frame_numbers = True
        mp.show_keyframe_highlight = True
        try:
            if bone:
                _bone_path(context, obj, bone)
            else:
                with context.temp_override(active_object=obj, object=obj, selected_objects=[obj],
                                           selected_editable_objects=[obj], view_layer=view_layer):
                    bpy.ops.object.paths_calculate(display_type='RANGE', range='MANUAL')
        except (RuntimeError, TypeError, AttributeError) as exc:
            problems.append(f"'{obj.name}': no motion path ({str(exc).splitlines()[0]})")
    return problems


def _bone_path(context, obj, bone):
    """The driver bone's path: Blender computes bone paths in Pose Mode for the selected bones,
    so both are set for the call and put back after it."""
    view_layer = context.view_layer
    prev_active, prev_mode = view_layer.objects.active, obj.mode
    view_layer.objects.active = obj
    selected = {pb.name: pb.select for pb in obj.pose.bones}
    try:
        with context.temp_override(active_object=obj, object=obj):
            bpy.ops.object.mode_set(mode='POSE')
        for pb in obj.pose.bones:
            pb.select = pb.name == bone
        with context.temp_override(active_object=obj, object=obj):
            bpy.ops.pose.paths_calculate(display_type='RANGE', range='MANUAL')
    finally:
        for pb in obj.pose.bones:
            pb.select = selected[pb.name]
        with context.temp_override(active_object=obj, object=obj):
            bpy.ops.object.mode_set(mode=prev_mode)
        view_layer.objects.active = prev_active


def restore(obj, discard_edits=False):
    """Put the source action back on an object that has an eased one; returns the source or None.

    Raises EaseError when the eased action was edited (unless discard_edits)."""
    src, ident, current = source_action(obj)
    if src is None or current is None or src == current:
        return None
    if not discard_edits:
        refuse_edited([obj], "Restore Original")
    _assign(obj, src, ident)
    if current.users == 0:
        bpy.data.actions.remove(current)
    return src

"""The Apply pipeline, Blender side: reads keys from bpy and writes the result back to it.

    selected objects -> location keys (of the source action) -> one proxy empty per object
    -> temporary .glb (Blender's glTF exporter) -> ease-gltf (one run per distinct setting)
    -> the eased translation channels read back from ease-gltf's .glb
    -> a new action "<source>.eased" on each original object (location eased, the rest copied)

What happens between reading and writing (frames F, the time map, frames <-> seconds, the
command, the report, the baked samples as keys) is decided in core.py, which has no bpy.

Why proxies: a proxy is a parentless empty that carries only copies of the object's location
F-curves. Its glTF node translation is then exactly the object's `location` (in glTF's Y-up
axes), whatever the object's parent, parent-inverse matrix, delta transforms or constraints are,
and the export does not have to write the object's mesh. The proxies, their actions and the
temporary scene are removed before the operator returns.

Why the result is read from the .glb and not through Blender's glTF importer: the importer would
create objects, actions (and, for other files, meshes and materials) that collide with the
existing names, it maps seconds to frames with its own rules, and its keys would need to be
copied anyway. Reading the two accessors of each eased channel gives the float32 values exactly
as ease-gltf wrote them (and as its report measured them). The axis change is the importer's:
glTF (x, y, z) -> Blender (x, -z, y).
"""

import json
import os
import shutil
import tempfile

import bpy

from . import core
from .core import EaseError
from .glb import Glb, GlbError

SOURCE_KEY = "ease_gltf_source"      # custom property on an eased action: name of its source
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


def current_model(context=None):
    """(the model of the program the add-on runs, None) or (None, why there is none)."""
    try:
        return core.model_of(preferred_binary(context)), None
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


def source_action(obj):
    """(source action, slot identifier, current action) of an object, or (None, None, None).

    When the current action is an eased one made by this add-on and its source still exists,
    the source is what gets eased again (so that sliders can be changed and Apply pressed again).
    """
    ad = obj.animation_data
    if ad is None or ad.action is None:
        return None, None, None
    current = ad.action
    slot = object_slot(obj)
    ident = slot.identifier if slot is not None else None
    src = current
    src_name = current.get(SOURCE_KEY)
    if src_name and src_name in bpy.data.actions:
        src = bpy.data.actions[src_name]
    return src, ident, current


def object_keys(obj):
    """(source action, slot identifier, location F-curves, key frames); raises EaseError."""
    src, ident, _current = source_action(obj)
    if src is None:
        raise EaseError(f"'{obj.name}' has no action")
    fcs = location_fcurves(src, slot_in(src, ident))
    if not fcs:
        raise EaseError(f"'{obj.name}': action '{src.name}' has no location keys")
    keys = core.merge_key_frames(kp.co[0] for fc in fcs for kp in fc.keyframe_points)
    if len(keys) < 2:
        raise EaseError(f"'{obj.name}': action '{src.name}' has fewer than 2 location keys")
    return src, ident, fcs, keys


def fill_rows(obj, accel):
    """Fill the object's per-subsequence list from its location keys (keeps A if the count matches)."""
    _src, _ident, _fcs, keys = object_keys(obj)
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
    """One original object being eased."""

    def __init__(self, obj, per_subsequence):
        self.obj = obj
        self.src, self.slot_id, self.fcurves, self.keys = object_keys(obj)
        if per_subsequence:
            rows = obj.ease_gltf.subsequences
            core.check_rows(obj.name, [r.start for r in rows], self.keys)
            self.accels = [float(r.accel) for r in rows]
            self.new_keys = core.new_key_frames(self.keys, [r.frames for r in rows])
        else:
            self.accels = None
            self.new_keys = list(self.keys)
        self.proxy = None
        self.proxy_action = None
        self.exported_times = None   # the key times the exporter wrote (seconds)
        self.key_seconds = None      # --keys
        self.report_channel = None
        self.frames = None
        self.values = None


def _copy_keys(src_fc, dst_fc, tmap):
    dst_fc.keyframe_points.add(len(src_fc.keyframe_points))
    for s, d in zip(src_fc.keyframe_points, dst_fc.keyframe_points):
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


def _make_proxy(job, index, scene):
    name = f"{PROXY_PREFIX}{index:03d}"
    while name in bpy.data.objects:
        name += "_"
    proxy = bpy.data.objects.new(name, None)
    scene.collection.objects.link(proxy)
    job.proxy = proxy
    proxy.animation_data_create()
    action = bpy.data.actions.new(name)
    job.proxy_action = action
    proxy.animation_data.action = action
    tmap = core.TimeMap(job.keys, job.new_keys)
    for src_fc in job.fcurves:
        if hasattr(action, "fcurve_ensure_for_datablock"):
            dst = action.fcurve_ensure_for_datablock(proxy, "location", index=src_fc.array_index)
        else:
            dst = action.fcurves.new("location", index=src_fc.array_index)
        _copy_keys(src_fc, dst, tmap)
    return proxy


def _export(context, scene, proxies, path):
    view_layer = scene.view_layers[0]
    for p in proxies:
        p.select_set(True, view_layer=view_layer)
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
        raise EaseError("the glTF export of the location keys failed")


def _exported_channels(glb):
    """{node name: (times, values)} of the exported translation channels."""
    out = {}
    for ai, ci, node in glb.translation_channels():
        _n, _p, _interp, times, values = glb.channel_sampler(ai, ci)
        out[glb.node_name(node)] = (times, values)
    return out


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
    if path != "translation" or out_glb.node_name(node) != job.proxy.name:
        raise EaseError(f"'{job.obj.name}': the report's channel does not match the output file")
    job.frames, job.values = core.baked_keys(job.obj.name, times, values, job.exported_times[0], rate,
                                             job.new_keys)


def _assign(obj, action, slot_id):
    ad = obj.animation_data
    ad.action = action
    slot = slot_in(action, slot_id)
    if slot is not None and getattr(ad, "action_slot", None) != slot:
        ad.action_slot = slot


def _make_eased_action(job):
    obj = job.obj
    old = obj.animation_data.action
    src = job.src
    src.use_fake_user = True
    new = src.copy()
    new[SOURCE_KEY] = src.name
    new.use_fake_user = False
    _assign(obj, new, job.slot_id)
    fcs = location_fcurves(new, slot_in(new, job.slot_id))
    n = len(job.frames)
    for fc in fcs:
        i = fc.array_index
        co = []
        for f, v in zip(job.frames, job.values):
            co.extend((f, v[i]))
        points = fc.keyframe_points
        points.clear()
        points.add(n)
        points.foreach_set("co", co)
        points.foreach_set("handle_left", co)
        points.foreach_set("handle_right", co)
        for kp in points:
            kp.interpolation = 'LINEAR'
            kp.handle_left_type = 'VECTOR'
            kp.handle_right_type = 'VECTOR'
        fc.update()
    if old is not None and old != src and old != new and old.get(SOURCE_KEY) and old.users == 0:
        bpy.data.actions.remove(old)
    new.name = src.name + EASED_SUFFIX
    return new


# --------------------------------------------------------------------------------------------
# The whole Apply

def apply(context, objects, accel, binary, per_subsequence=None):
    """Ease the location keys of `objects`; return the summary (also kept: last_result()).

    accel: Δ for objects that do not use per-subsequence values. per_subsequence(obj) -> bool,
    default: the object's own "use per-subsequence values" toggle. Raises EaseError.
    """
    if per_subsequence is None:
        def per_subsequence(o):
            return bool(o.ease_gltf.use_per_subsequence)
    scene = context.scene
    fps = scene_fps(scene)
    warnings = []
    jobs = []
    for obj in objects:
        try:
            jobs.append(Job(obj, per_subsequence(obj)))
        except EaseError as exc:
            if per_subsequence(obj):
                raise
            warnings.append(str(exc))
    if not jobs:
        raise EaseError("no selected object has location keys to ease" +
                        (f" ({warnings[0]})" if len(warnings) == 1 else ""))

    tmp_scene = None
    tmpdir = tempfile.mkdtemp(prefix="ease_gltf_")
    runs = []
    try:
        tmp_scene = bpy.data.scenes.new(TMP_SCENE_NAME)
        tmp_scene.render.fps = scene.render.fps
        # Blender's glTF exporter (5.0) writes frame / (fps * fps_base) seconds, where the
        # scene's real rate is fps / fps_base: with 1 / fps_base here its seconds are real ones
        # (for fps_base 1, the usual case, nothing changes). _export_rate checks what it wrote.
        tmp_scene.render.fps_base = 1.0 / scene.render.fps_base
        tmp_scene.frame_start = scene.frame_start
        tmp_scene.frame_end = scene.frame_end
        proxies = [_make_proxy(job, i, tmp_scene) for i, job in enumerate(jobs)]
        in_path = os.path.join(tmpdir, "keys.glb")
        _export(context, tmp_scene, proxies, in_path)

        exported = _exported_channels(Glb(in_path))
        for job in jobs:
            if job.proxy.name not in exported:
                raise EaseError(f"'{job.obj.name}': the export wrote no translation channel")
            job.exported_times = exported[job.proxy.name][0]
        rate = _export_rate(jobs, scene, tmp_scene)
        groups = {}   # one run per distinct (key times, accelerations)
        for job in jobs:
            job.key_seconds = core.key_seconds(job.exported_times, job.new_keys, rate)
            groups.setdefault(core.run_key(job.key_seconds, job.accels), []).append(job)

        for gi, members in enumerate(groups.values()):
            out_path = os.path.join(tmpdir, f"eased_{gi:03d}.glb")
            first = members[0]
            cmd = core.ease_command(binary, in_path, out_path, rate, [j.proxy.name for j in members],
                                    first.key_seconds, first.accels, accel)
            report = core.run_binary(cmd)
            runs.append({"command": cmd, "objects": {j.proxy.name: j.obj.name for j in members},
                         "report": report})
            for w in report.get("warnings") or []:
                warnings.append(str(w))
            out_glb = None
            for job in members:
                channel, reason = core.retimed_channel(report, job.proxy.name, job.obj.name)
                if channel is None:
                    warnings.append(f"'{job.obj.name}' left as it is: {reason}")
                    continue
                if out_glb is None:
                    try:
                        out_glb = Glb(out_path)
                    except GlbError as exc:
                        raise EaseError(f"cannot read ease-gltf's output: {exc}") from None
                job.report_channel = channel
                _read_result(job, out_glb, channel, rate)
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
        new = _make_eased_action(job)
        ch = job.report_channel
        done[job.obj.name] = {
            "source_action": job.src.name,
            "eased_action": new.name,
            "key_frames": list(job.keys),
            "new_key_frames": list(job.new_keys),
            "accels": job.accels if job.accels is not None else [accel] * (len(job.keys) - 1),
            "frames": len(job.frames),
            "subsequences": ch.get("subsequences", []),
        }
    summary = {"fps": fps, "rate": rate, "accel": accel, "objects": done, "warnings": warnings,
               "runs": runs}
    (context.window_manager or bpy.context.window_manager).ease_gltf_last_report = json.dumps(summary)
    return summary


def restore(obj):
    """Put the source action back on an object that has an eased one; returns the source or None."""
    src, ident, current = source_action(obj)
    if src is None or current is None or src == current:
        return None
    _assign(obj, src, ident)
    if current.users == 0:
        bpy.data.actions.remove(current)
    return src


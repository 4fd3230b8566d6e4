"""The Apply pipeline.

    selected objects -> location keys (of the source action) -> one proxy empty per object
    -> temporary .glb (Blender's glTF exporter) -> ease-gltf (one run per distinct setting)
    -> the eased translation channels read back from ease-gltf's .glb
    -> a new action "<source>.eased" on each original object (location eased, the rest copied)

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
import struct
import subprocess
import tempfile

import bpy

from .glb import Glb, GlbError

ACCEL_MIN = -0.68
ACCEL_MAX = 0.69
EASE_IN_BELOW = -0.10
EASE_OUT_ABOVE = 0.11

SOURCE_KEY = "ease_gltf_source"      # custom property on an eased action: name of its source
EASED_SUFFIX = ".eased"
PROXY_PREFIX = "ease_gltf_proxy_"
TMP_SCENE_NAME = "ease_gltf_tmp"
KEY_MERGE = 1e-4                     # frames: keys of x/y/z F-curves closer than this are one key
FRAME_SNAP = 1e-3                    # frames: eased sample times this close to a whole frame snap to it
BINARY_NAME = "ease-gltf"
BINARY_ENV = "EASE_GLTF_BIN"
RUN_TIMEOUT = 600.0                  # seconds for one ease-gltf run

# The last Apply's summary (also stored as JSON in WindowManager.ease_gltf_last_report).
LAST_RESULT = {}


class EaseError(Exception):
    """An error shown to the user with Operator.report({'ERROR'}, str(error))."""


def f32(x):
    return struct.unpack("<f", struct.pack("<f", float(x)))[0]


def category(accel):
    if accel is None:
        return "still"
    if accel < EASE_IN_BELOW:
        return "ease-in"
    if accel > EASE_OUT_ABOVE:
        return "ease-out"
    return "even"


def scene_fps(scene):
    return scene.render.fps / scene.render.fps_base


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


def key_frames(fcurves):
    """Sorted union of the key frames of the F-curves (keys closer than KEY_MERGE merged)."""
    frames = sorted(kp.co[0] for fc in fcurves for kp in fc.keyframe_points)
    out = []
    for f in frames:
        if out and f - out[-1] < KEY_MERGE:
            continue
        out.append(f)
    return out


def object_keys(obj):
    """(source action, slot identifier, location F-curves, key frames); raises EaseError."""
    src, ident, _current = source_action(obj)
    if src is None:
        raise EaseError(f"'{obj.name}' has no action")
    fcs = location_fcurves(src, slot_in(src, ident))
    if not fcs:
        raise EaseError(f"'{obj.name}': action '{src.name}' has no location keys")
    keys = key_frames(fcs)
    if len(keys) < 2:
        raise EaseError(f"'{obj.name}': action '{src.name}' has fewer than 2 location keys")
    return src, ident, fcs, keys


# --------------------------------------------------------------------------------------------
# Per-subsequence frames F

def row_gap(row, old_gap):
    """Frames of a subsequence after the user's F: an unchanged F keeps a fractional gap."""
    if row.frames == round(old_gap):
        return old_gap
    return float(row.frames)


def new_key_frames(keys, rows):
    """Key frames after the rows' F: the first key stays, the others are cumulative sums of F."""
    out = [keys[0]]
    for i, row in enumerate(rows):
        out.append(out[-1] + row_gap(row, keys[i + 1] - keys[i]))
    return out


def check_rows(obj, keys):
    rows = obj.ease_gltf.subsequences
    if len(rows) != len(keys) - 1 or any(abs(r.start - k) > FRAME_SNAP for r, k in zip(rows, keys)):
        raise EaseError(
            f"'{obj.name}': the per-subsequence list does not match its {len(keys)} location keys "
            f"(press 'Refresh from Keys')")
    return rows


def fill_rows(obj, accel):
    """Fill the object's per-subsequence list from its location keys (keeps A if the count matches)."""
    _src, _ident, _fcs, keys = object_keys(obj)
    settings = obj.ease_gltf
    old = [r.accel for r in settings.subsequences]
    settings.subsequences.clear()
    for i in range(len(keys) - 1):
        row = settings.subsequences.add()
        row.start = keys[i]
        row.orig_frames = keys[i + 1] - keys[i]
        row.frames = max(1, int(round(keys[i + 1] - keys[i])))
        row.accel = old[i] if len(old) == len(keys) - 1 else accel
    settings.active_index = min(settings.active_index, max(0, len(keys) - 2))
    return keys


def time_map(keys, new_keys):
    """frame -> new frame, piecewise linear between the key frames, and the segment scales."""
    scales = [(new_keys[i + 1] - new_keys[i]) / (keys[i + 1] - keys[i]) for i in range(len(keys) - 1)]

    def segment(x):
        for i in range(len(keys) - 1):
            if x < keys[i + 1] - KEY_MERGE:
                return i
        return len(keys) - 2

    def fmap(x):
        i = segment(x)
        return new_keys[i] + (x - keys[i]) * scales[i]

    return fmap, scales, segment


# --------------------------------------------------------------------------------------------
# The binary

def find_binary(pref_path):
    """Path of the ease-gltf executable: the preference, else $EASE_GLTF_BIN, else PATH."""
    path = (pref_path or "").strip()
    origin = "the add-on preferences"
    if not path:
        path = os.environ.get(BINARY_ENV, "").strip()
        origin = f"${BINARY_ENV}"
    if not path:
        found = shutil.which(BINARY_NAME)
        if found:
            return found
        raise EaseError(f"{BINARY_NAME} not found on PATH: set its path in Preferences > Add-ons > "
                        f"Ease glTF")
    path = os.path.expanduser(bpy.path.abspath(path))
    if not os.path.isfile(path):
        found = shutil.which(path) if os.sep not in path else None
        if found:
            return found
        raise EaseError(f"{BINARY_NAME} binary not found at '{path}' (set in {origin})")
    if not os.access(path, os.X_OK):
        raise EaseError(f"{BINARY_NAME} binary '{path}' is not executable (set in {origin})")
    return path


def stderr_line(stderr):
    lines = [ln.strip() for ln in (stderr or "").splitlines() if ln.strip()]
    errors = [ln for ln in lines if ln.lower().startswith("error")]
    if errors:
        return errors[-1]
    return lines[-1] if lines else ""


def run_binary(cmd):
    """Run ease-gltf, return its JSON report; raises EaseError with its stderr line."""
    try:
        proc = subprocess.run(cmd, stdin=subprocess.DEVNULL, capture_output=True, text=True,
                              errors="replace", timeout=RUN_TIMEOUT)
    except FileNotFoundError:
        raise EaseError(f"cannot run '{cmd[0]}': file not found") from None
    except PermissionError:
        raise EaseError(f"cannot run '{cmd[0]}': permission denied") from None
    except subprocess.TimeoutExpired:
        raise EaseError(f"'{cmd[0]}' did not finish in {RUN_TIMEOUT:.0f} s") from None
    except OSError as exc:
        raise EaseError(f"cannot run '{cmd[0]}': {exc.strerror or exc}") from None
    if proc.returncode != 0:
        line = stderr_line(proc.stderr)
        if not line:
            line = f"{os.path.basename(cmd[0])} exited with status {proc.returncode}"
        raise EaseError(line)
    try:
        report = json.loads(proc.stdout)
    except ValueError as exc:
        raise EaseError(f"{os.path.basename(cmd[0])} printed no readable JSON report ({exc})") from None
    if not isinstance(report, dict) or not isinstance(report.get("channels"), list):
        raise EaseError(f"{os.path.basename(cmd[0])}: the JSON report has no 'channels' list")
    return report


def fmt_float(x):
    """Full precision (times: the float32 values the exporter wrote round-trip exactly)."""
    return repr(float(x))


def fmt_f32(x):
    """The shortest decimal that reads back as the same float32 (UI values are float32)."""
    x = float(x)
    for digits in range(1, 10):
        s = f"{x:.{digits}g}"
        if f32(float(s)) == f32(x):
            return s
    return repr(x)


# --------------------------------------------------------------------------------------------
# Proxies and export

class Job:
    """One original object being eased."""

    def __init__(self, obj, per_subsequence):
        self.obj = obj
        self.src, self.slot_id, self.fcurves, self.keys = object_keys(obj)
        if per_subsequence:
            rows = check_rows(obj, self.keys)
            self.accels = [float(r.accel) for r in rows]
            self.new_keys = new_key_frames(self.keys, rows)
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


def _copy_keys(src_fc, dst_fc, fmap, scales, segment, keys):
    n = len(src_fc.keyframe_points)
    dst_fc.keyframe_points.add(n)
    last = len(scales) - 1
    for s, d in zip(src_fc.keyframe_points, dst_fc.keyframe_points):
        x, y = s.co
        i = segment(x)
        at_key = min(range(len(keys)), key=lambda k: abs(keys[k] - x))
        if abs(keys[at_key] - x) < KEY_MERGE:  # a key-frame: handles scale with their segment
            left = scales[max(at_key - 1, 0)]
            right = scales[min(at_key, last)]
        else:
            left = right = scales[i]
        nx = fmap(x)
        d.interpolation = s.interpolation
        d.easing = s.easing
        d.back = s.back
        d.amplitude = s.amplitude
        d.period = s.period
        d.handle_left_type = s.handle_left_type
        d.handle_right_type = s.handle_right_type
        d.co = (nx, y)
        d.handle_left = (nx + (s.handle_left[0] - x) * left, s.handle_left[1])
        d.handle_right = (nx + (s.handle_right[0] - x) * right, s.handle_right[1])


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
    fmap, scales, segment = time_map(job.keys, job.new_keys)
    for src_fc in job.fcurves:
        if hasattr(action, "fcurve_ensure_for_datablock"):
            dst = action.fcurve_ensure_for_datablock(proxy, "location", index=src_fc.array_index)
        else:
            dst = action.fcurves.new("location", index=src_fc.array_index)
        _copy_keys(src_fc, dst, fmap, scales, segment, job.keys)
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
    """Frames per second of the exporter's frame -> seconds conversion."""
    rates = []
    for job in jobs:
        times = job.exported_times
        span = times[-1] - times[0]
        if span > 0:
            rates.append((job.new_keys[-1] - job.new_keys[0]) / span)
    fps = scene_fps(scene)
    if not rates:
        return fps
    measured = sum(rates) / len(rates)
    render = tmp_scene.render
    for candidate in (fps, render.fps * render.fps_base, render.fps / render.fps_base):
        if abs(measured - candidate) <= 1e-4 * candidate:
            return candidate
    return measured


# --------------------------------------------------------------------------------------------
# Reading the result back and the new actions

def _read_result(job, out_glb, channel, rate):
    node, path, _interp, times, values = out_glb.channel_sampler(channel["animation"], channel["channel"])
    if path != "translation" or out_glb.node_name(node) != job.proxy.name:
        raise EaseError(f"'{job.obj.name}': the report's channel does not match the output file")
    if len(times) != len(values) or len(times) < 2:
        raise EaseError(f"'{job.obj.name}': eased channel has {len(times)} times, {len(values)} values")
    t0 = job.exported_times[0]
    frames, vals = [], []
    for t, v in zip(times, values):
        f = job.new_keys[0] + (t - t0) * rate
        near_key = min(job.new_keys, key=lambda k: abs(k - f))
        if abs(near_key - f) < FRAME_SNAP:
            f = near_key
        elif abs(round(f) - f) < FRAME_SNAP:
            f = float(round(f))
        blender = (v[0], -v[2], v[1])  # glTF Y-up -> Blender Z-up
        if frames and f - frames[-1] < KEY_MERGE:
            if f in job.new_keys:  # a duplicate of a key-frame time: keep the key-frame sample
                frames[-1], vals[-1] = f, blender
            continue
        frames.append(f)
        vals.append(blender)
    if abs(frames[0] - job.new_keys[0]) > FRAME_SNAP or abs(frames[-1] - job.new_keys[-1]) > FRAME_SNAP:
        raise EaseError(f"'{job.obj.name}': eased channel spans frames {frames[0]:g}-{frames[-1]:g}, "
                        f"its keys {job.new_keys[0]:g}-{job.new_keys[-1]:g}")
    job.frames, job.values = frames, vals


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
    """Ease the location keys of `objects`; return the summary (also kept in LAST_RESULT).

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
        for job in jobs:
            times = job.exported_times
            if len(times) == len(job.new_keys):
                job.key_seconds = list(times)
            else:  # the exporter sampled the curve: key times from the frame -> seconds rule
                job.key_seconds = [f32(times[0] + (k - job.new_keys[0]) / rate) for k in job.new_keys]

        # one run per distinct (key times, accelerations)
        groups = {}
        for job in jobs:
            if job.accels is not None:
                gkey = ("accels", tuple(job.key_seconds), tuple(job.accels))
            else:
                gkey = ("accel", tuple(job.key_seconds))
            groups.setdefault(gkey, []).append(job)

        for gi, (gkey, members) in enumerate(groups.items()):
            out_path = os.path.join(tmpdir, f"eased_{gi:03d}.glb")
            # "--flag=value": values that start with "-" must not read as flags
            cmd = [binary, in_path, "-o", out_path, "--json", "-q",
                   "--fps=" + fmt_float(rate),
                   "--nodes=" + ",".join(j.proxy.name for j in members),
                   "--keys=" + ",".join(fmt_float(t) for t in members[0].key_seconds)]
            if gkey[0] == "accels":
                cmd.append("--accels=" + ",".join(fmt_f32(a) for a in members[0].accels))
            else:
                cmd.append("--accel=" + fmt_f32(accel))
            report = run_binary(cmd)
            runs.append({"command": cmd, "objects": {j.proxy.name: j.obj.name for j in members},
                         "report": report})
            for w in report.get("warnings") or []:
                warnings.append(str(w))
            out_glb = None
            for job in members:
                chans = [c for c in report["channels"] if c.get("node_name") == job.proxy.name]
                retimed = [c for c in chans if c.get("status") == "retimed"]
                if not chans:
                    raise EaseError(f"ease-gltf reported no channel for '{job.obj.name}'")
                if not retimed:
                    reason = chans[0].get("reason") or chans[0].get("status")
                    warnings.append(f"'{job.obj.name}' left as it is: {reason}")
                    continue
                if out_glb is None:
                    try:
                        out_glb = Glb(out_path)
                    except GlbError as exc:
                        raise EaseError(f"cannot read ease-gltf's output: {exc}") from None
                job.report_channel = retimed[0]
                _read_result(job, out_glb, retimed[0], rate)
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
    LAST_RESULT.clear()
    LAST_RESULT.update(summary)
    try:
        context.window_manager.ease_gltf_last_report = json.dumps(summary)
    except (AttributeError, TypeError):
        pass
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


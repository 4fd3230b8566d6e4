"""Real-Blender checks of easing what turns (issue 19): a door and a camera pan keyed with
rotation only (rotation_euler, Blender's default Bezier keys), exported with Blender's glTF
exporter at its defaults (every frame sampled, LINEAR quaternions), eased with `--path auto`
(the node has no translation: its rotation drives) at the animator's key times.

Checked, with the output imported back into Blender and read independently (gltf_read):
- at every output time Blender's orientation equals the file's (relative to the first frame,
  so the exporter's camera correction cancels);
- key orientations are the input's at the key times;
- every output orientation lies on the input's rotation path (on the slerp arc of one of its
  per-frame segments), and the angle along the path never goes backwards;
- the measured Δ (Eq. 1-2 on the angle steps between the written rotations) is the Δ asked for.

Run: .venv/bin/python -m pytest tests/blender/test_rotation.py
"""

from __future__ import annotations

import math
import os
import sys
import tempfile

import bpy
import numpy as np
import pytest

from addon_util import measured_accel
from conftest import import_for_test
from gltf_read import Gltf

FPS = 24
ACCEL = 0.3

# (object, kind, [(frame, rotation_euler in degrees)])
CASES = [
    ("Door", "EMPTY", [(1, (0, 0, 0)), (25, (0, 0, 95)), (37, (0, 0, 80)), (61, (0, 0, 0))]),
    ("Pan", "CAMERA", [(1, (80, 0, -30)), (31, (80, 0, 40)), (49, (75, 5, 60)), (73, (85, 0, 10))]),
]


def _angle(a, b):
    """Rotation angle between glTF quaternions (x, y, z, w); q and -q are the same rotation."""
    a = np.asarray(a, dtype=np.float64) / np.linalg.norm(a)
    b = np.asarray(b, dtype=np.float64) / np.linalg.norm(b)
    if float(np.dot(a, b)) < 0:
        b = -b
    return 4.0 * math.atan2(float(np.linalg.norm(a - b)), float(np.linalg.norm(a + b)))


def _to_blender(q):
    """A glTF rotation (x, y, z, w) as the importer makes it: Blender (w, x, -z, y)."""
    from mathutils import Quaternion
    x, y, z, w = (float(v) for v in q)
    return Quaternion((w, x, -z, y))


def _export(path, name, kind, keys):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    sc.render.fps, sc.render.fps_base = FPS, 1.0
    data = bpy.data.cameras.new(name) if kind == "CAMERA" else None
    ob = bpy.data.objects.new(name, data)
    sc.collection.objects.link(ob)
    for frame, deg in keys:
        ob.rotation_euler = tuple(math.radians(d) for d in deg)
        ob.keyframe_insert("rotation_euler", frame=frame)
    sc.frame_start, sc.frame_end = keys[0][0], keys[-1][0]
    saved = os.dup(1)  # the exporter logs to stdout
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 1)
        try:
            res = bpy.ops.export_scene.gltf(filepath=str(path), export_cameras=(kind == "CAMERA"))
        finally:
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)
    assert res == {"FINISHED"}, res


def _rotation_channel(g: Gltf):
    for c, ch in enumerate(g.animations[0]["channels"]):
        if ch["target"].get("path") == "rotation":
            return c, ch["target"]["node"]
    raise AssertionError("no rotation channel")


@pytest.mark.parametrize("name,kind,keys", CASES, ids=[c[0] for c in CASES])
def test_rotation_only_objects_ease_along_their_rotation(name, kind, keys, ease, out_dir):
    src = out_dir / f"{name}.glb"
    _export(src, name, kind, keys)
    g_in = Gltf(str(src))
    assert not any(ch["target"].get("path") == "translation" for ch in g_in.animations[0]["channels"]), \
        "keyed with rotation only"
    key_times = [f / FPS for f, _ in keys]  # the exporter writes time = frame / fps
    in_c, node = _rotation_channel(g_in)
    in_times = g_in.channel_times(0, in_c)
    assert abs(in_times[0] - key_times[0]) < 1e-6 and abs(in_times[-1] - key_times[-1]) < 1e-6, in_times
    out = out_dir / f"{name}.eased.glb"
    run = ease(src, out, "--accel", str(ACCEL), "--keys", ",".join(f"{t:.9g}" for t in key_times))
    assert run.returncode == 0, run.describe()
    rows = [c for c in run.report["channels"] if c["status"] == "retimed"]
    assert len(rows) == 1 and rows[0]["path"] == "rotation" and rows[0]["unit"] == "rad", rows
    row = rows[0]

    g_out = Gltf(str(out))
    out_c, out_node = _rotation_channel(g_out)
    assert out_node == node
    h = np.array(row["times"], dtype=np.float64)
    assert np.allclose(h, g_out.channel_times(0, out_c)), "report times are the written times"
    q_out = np.array([g_out.sample_channel(0, out_c, float(t)) for t in h])

    # key orientations exact
    for t in key_times:
        i = int(np.argmin(np.abs(h - t)))
        assert abs(h[i] - t) < 1e-6
        want = g_in.sample_channel(0, in_c, float(h[i]))
        assert _angle(q_out[i], want) < 2e-6, f"key at {t}: {_angle(q_out[i], want)} rad off"

    # on the input's path, never backwards: locate each output rotation on a per-frame slerp arc
    q_in = np.array([g_in.sample_channel(0, in_c, float(t)) for t in in_times])
    spans = np.array([_angle(q_in[k], q_in[k + 1]) for k in range(len(q_in) - 1)])
    cum = np.concatenate([[0.0], np.cumsum(spans)])
    # (the door swings back over orientations it passed: each rotation is looked for from the
    # segment of the previous one on, at the first place along the path not behind it)
    last, seg = 0.0, 0
    for i, q in enumerate(q_out):
        to_keys = np.array([_angle(q, p) for p in q_in])
        off = to_keys[:-1] + to_keys[1:] - spans
        along = cum[:-1] + to_keys[:-1]
        ok = [k for k in range(seg, len(spans)) if off[k] < 2e-5 and along[k] >= last - 1e-5]
        assert ok, f"t {h[i]}: not on the input's path ahead of the previous sample (off by {off[seg:].min()} rad)"
        seg = ok[0]
        last = max(last, float(along[seg]))

    # measured Δ on the angle steps, per subsequence
    steps = np.array([_angle(q_out[k], q_out[k + 1]) for k in range(len(q_out) - 1)])
    w = np.concatenate([[0.0], np.cumsum(steps)])
    for j, (a, b) in enumerate(zip(key_times, key_times[1:])):
        idx = [i for i, t in enumerate(h) if a - 1e-6 <= t <= b + 1e-6]
        m = measured_accel([h[i] for i in idx], [(w[i], 0.0, 0.0) for i in idx])
        assert m is not None and abs(m - ACCEL) < 3e-3, f"subsequence {j}: measured Δ {m}"
        assert abs(row["subsequences"][j]["measured_accel"] - m) < 1e-4, (row["subsequences"][j], m)
        length = row["subsequences"][j]["length"]
        assert abs(length - (w[idx[-1]] - w[idx[0]])) < 1e-4, f"length {length} rad"

    # Blender's orientation at every output time equals the file's (relative to the first)
    scene = import_for_test(out, FPS, out_dir)
    assert scene.activate(0)
    ob = scene.vnode(out_node).blender_object
    first = None
    worst = 0.0
    for i, t in enumerate(h):
        scene.set_time(float(t))
        rb = ob.matrix_world.to_quaternion()
        if first is None:
            first = rb.copy()
            q0 = _to_blender(q_out[0])
        got = rb @ first.inverted()
        want = _to_blender(q_out[i]) @ q0.inverted()
        worst = max(worst, got.rotation_difference(want).angle)
    assert worst < 1e-5, f"Blender's orientation is {worst} rad from the file's"

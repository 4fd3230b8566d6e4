"""A DCC evaluation set keyed in real Blender (bpy): blocking-style location key poses, exported
with Blender's glTF exporter at its defaults (which samples every frame), and the animator's key
times, so that key-frame detection can be scored against what an animator actually keyed.

    .venv/bin/python tests/blender/dcc_set.py OUT_DIR [--seed S] [--count N] [--fps 24,30,60]
        [--interp bezier,linear,mixed]

writes OUT_DIR/<interp>-<fps>-<i>.glb and OUT_DIR/truth.json:
{"seed", "files": [{"file", "interp", "fps", "style", "key_frames": [Blender frames],
"key_times": [s, as exported: frame / fps], "poses": [[x, y, z] glTF]}]}.

Each file: one empty object "Mover", 8-14 location key poses 4-24 frames apart, from frame 1.
Styles (in turn): "random" (new random positions, sometimes a hold: the same pose keyed again, never twice in a row),
"holds" (every other key a hold), "bounce" (a ball: contacts on the ground (z = 0) and apexes,
moving on along x). Interpolation: "bezier" (Blender's default: Bezier, auto-clamped handles),
"linear" (every key LINEAR), "mixed" (each key BEZIER or LINEAR at random). The scene fps is set
before keying. glTF (x, y, z) is Blender (x, -z, y); the exporter writes time = frame / fps.
Seeded: the same arguments give the same poses (random.Random(seed)).
"""

from __future__ import annotations

import argparse
import json
import os
import random
import sys
import tempfile
from pathlib import Path

import bpy

STYLES = ("random", "holds", "bounce")


def poses(rng: random.Random, style: str) -> list[tuple[int, tuple[float, float, float]]]:
    """(Blender frame, Blender location) of each key pose."""
    n = rng.randint(8, 14)
    out = []
    frame = 1
    x = 0.0
    for i in range(n):
        if style == "bounce":
            x += rng.uniform(0.5, 1.5)
            z = 0.0 if i % 2 == 0 else rng.uniform(0.5, 2.5)
            p = (x, rng.uniform(-0.05, 0.05) * i, z)
        elif out and ((style == "holds" and i % 2 == 1) or (style == "random" and rng.random() < 0.2
                                                              and (len(out) < 2 or out[-1][1] != out[-2][1]))):
            p = out[-1][1]  # a hold (never two in a row: the middle of three equal poses is no break)
        else:
            p = (rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(0, 3))
        out.append((frame, p))
        frame += rng.randint(4, 24)
    return out


def fcurves(action):
    """The F-curves of an action (Blender 5: layered actions, one slot)."""
    if hasattr(action, "fcurves"):
        return list(action.fcurves)
    return [fc for layer in action.layers for strip in layer.strips for slot in action.slots
            for fc in strip.channelbag(slot).fcurves]


def keyed_mover(fps: int, keys):
    """A fresh scene at `fps` (set before keying, as an animator's scene is) with one empty,
    "Mover", location-keyed at `keys` ((frame, (x, y, z)) pairs); the scene's frame range is
    the keys'. Returns the object."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    sc.render.fps = fps
    sc.render.fps_base = 1.0
    ob = bpy.data.objects.new("Mover", None)
    sc.collection.objects.link(ob)
    for frame, p in keys:
        ob.location = p
        ob.keyframe_insert("location", frame=frame)
    sc.frame_start, sc.frame_end = keys[0][0], keys[-1][0]
    return ob


def key_file(path: Path, fps: int, interp: str, keys, rng: random.Random):
    """A fresh scene at `fps` with one object keyed at `keys`, exported to `path` (defaults)."""
    ob = keyed_mover(fps, keys)
    kinds = [("LINEAR" if interp == "linear" else "BEZIER" if interp == "bezier" else
              rng.choice(("BEZIER", "LINEAR"))) for _ in keys]
    for fc in fcurves(ob.animation_data.action):
        for kp, kind in zip(fc.keyframe_points, kinds):
            kp.interpolation = kind
        fc.update()
    saved = os.dup(1)  # the exporter logs to stdout
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 1)
        try:
            res = bpy.ops.export_scene.gltf(filepath=str(path))
        finally:
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)
    if res != {"FINISHED"}:
        raise RuntimeError(f"export of {path} failed: {res}")
    return kinds


def make_set(out_dir, seed: int = 1, count: int = 10, rates=(24, 30, 60),
             interps=("bezier", "linear", "mixed")) -> dict:
    """Keys and exports count files per (interpolation, rate) into out_dir; returns the truth
    (also written to out_dir/truth.json)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rng = random.Random(seed)
    files = []
    for interp in interps:
        for fps in rates:
            for i in range(count):
                style = STYLES[i % len(STYLES)]
                keys = poses(rng, style)
                name = f"{interp}-{fps}-{i:02}.glb"
                kinds = key_file(out_dir / name, fps, interp, keys, rng)
                files.append({
                    "file": name, "interp": interp, "fps": fps, "style": style,
                    "key_frames": [f for f, _ in keys],
                    "key_times": [f / fps for f, _ in keys],
                    "kinds": kinds,
                    "poses": [[p[0], p[2], -p[1]] for _, p in keys],
                })
    truth = {"seed": seed, "files": files}
    (out_dir / "truth.json").write_text(json.dumps(truth, indent=1))
    return truth


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out_dir")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--count", type=int, default=10)
    ap.add_argument("--fps", default="24,30,60")
    ap.add_argument("--interp", default="bezier,linear,mixed")
    a = ap.parse_args(argv)
    truth = make_set(a.out_dir, a.seed, a.count, [int(x) for x in a.fps.split(",")], a.interp.split(","))
    print(f"{len(truth['files'])} files, {sum(len(f['key_times']) for f in truth['files'])} key poses "
          f"in {a.out_dir}")


if __name__ == "__main__":
    main()

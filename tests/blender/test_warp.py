"""Real-Blender checks of coherent retiming (issue 6: --driver, --space world, --warp node).

A skinned character is retimed; its output is imported with Blender's own glTF importer and, at
every output time h of each time warp τ (from the --json report), the world position of every
joint (pose bone head) in Blender is compared with the INPUT evaluated at τ(h) by the
independent reader gltf_read (spec slerp). The output file itself, read with gltf_read, is
compared the same way (no Blender in between).

At the output's own key times Blender's evaluation is exact (no interpolation between keys), so
its nlerp-instead-of-slerp does not enter; every h of τ is a key of every following channel.

Run: .venv/bin/python -m pytest tests/blender/test_warp.py
"""

from __future__ import annotations

import numpy as np
import pytest

import gltf_read
from gltf_read import Gltf, gltf_to_blender
from conftest import STATS, import_for_test

POS_TOL_REL = 1e-5      # world position error, times max(1, extent of the compared joints)
KEYS = "0.5,1,1.5,2,2.5,3"

# (file, flags, label): two characters, driver mode in local and world space, and node mode.
CASES = [
    ("CesiumMan.glb", ["--driver", "Skeleton_torso_joint_1"], "driver local"),
    ("CesiumMan.glb", ["--driver", "Skeleton_arm_joint_L__4_", "--space", "world"], "driver world"),
    ("Fox.glb", ["--driver", "b_Hip_01"], "driver local"),
    ("Fox.glb", ["--driver", "b_Head_05", "--space", "world"], "driver world"),
    ("Fox.glb", [], "node"),
]


def _joints(G: Gltf) -> list[int]:
    return sorted(G.joints())


@pytest.mark.parametrize("name,flags,label", CASES, ids=[f"{c[0]}-{c[2].replace(' ', '-')}" for c in CASES])
def test_joint_world_positions_follow_tau(name, flags, label, corpus_dir, ease, out_dir):
    inp = corpus_dir / name
    out = out_dir / name
    run = ease(inp, out, "--accel", "0.3", "--keys", KEYS, *flags)
    assert run.returncode == 0, run.describe()
    warps = run.report["warps"]
    assert warps, f"no time warp in the report:\n{run.describe()}"
    G_in, G_out = Gltf(str(inp)), Gltf(str(out))
    joints = _joints(G_in)
    assert joints, f"{name} has no skin joints"
    scene = import_for_test(out, 24.0, out_dir)
    frames = points = 0
    worst_blender = worst_file = 0.0
    worst_at = ""
    shift = 0.0
    for w in warps:
        a = w["animation"]
        h = np.array(w["times"], dtype=np.float64)
        tau = np.array(w["source_times"], dtype=np.float64)
        assert len(h) == len(tau) and np.all(np.diff(tau) >= 0), "τ is monotone"
        shift = max(shift, float(np.max(np.abs(h - tau))))
        if w["mode"] == "node":
            # node mode: only the node's own channels follow; its world position is not only
            # its own (its ancestors have their own τ). Compare the node's local TRS instead.
            n = w["node"]
            for hk, tk in zip(h, tau):
                want = G_in.local_trs(n, float(tk), a)
                got = G_out.local_trs(n, float(hk), a)
                e = max(float(np.max(np.abs(want[0] - got[0]))),
                        2 * float(np.arccos(min(1.0, abs(float(np.dot(want[1], got[1])))))),
                        float(np.max(np.abs(want[2] - got[2]))))
                worst_file = max(worst_file, e)
                points += 1
            frames += len(h)
            continue
        found = scene.activate(a)
        assert found, f"animation {a} not found in Blender"
        ref_extent = 1.0
        for hk, tk in zip(h, tau):
            ref = G_in.world_positions(joints, float(tk), a, quat="slerp")
            written = G_out.world_positions(joints, float(hk), a, quat="slerp")
            scene.set_time(float(hk))
            for n in joints:
                r = ref[n]
                ref_extent = max(ref_extent, float(np.max(np.abs(r))))
                worst_file = max(worst_file, float(np.max(np.abs(written[n] - r))) / max(1.0, ref_extent))
                b = scene.world_position(n)
                assert b is not None, f"joint {n} not found in Blender"
                e = float(np.max(np.abs(b - gltf_to_blender(r))))
                STATS.position_error(e, ref_extent, f"warp {name} {label} anim {a} joint {n} h={hk:.4f}")
                rel = e / max(1.0, ref_extent)
                if rel > worst_blender:
                    worst_blender, worst_at = rel, f"anim {a} joint {n} h={hk:.4f} τ={tk:.4f}"
                points += 1
            frames += 1
    STATS.note(f"warp {name} [{label}]: {frames} frames, {points} joint positions compared with the input at τ(h); "
               f"largest |τ(h)-h| {shift:.3f} s; largest relative error Blender {worst_blender:.2e} "
               f"({worst_at or '-'}), file {worst_file:.2e}", kind=f"warp-{name}-{label}")
    assert worst_file < POS_TOL_REL, f"output file vs input at τ: {worst_file}"
    assert worst_blender < POS_TOL_REL, f"Blender vs input at τ: {worst_blender} at {worst_at}"
    assert shift > 0.01, "τ moves the input's clock (else this tests nothing)"

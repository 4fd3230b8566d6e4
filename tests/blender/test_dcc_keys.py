"""--keys auto on motion keyed in real Blender (issue 16): a small seeded blocking set keyed with
bpy (Bezier auto-clamped, LINEAR, mixed; 24, 30 and 60 fps; holds and bounces), exported with the
glTF exporter's defaults (every frame sampled), analyzed with `ease-gltf analyze --json`, and the
animator's key poses scored (dcc_set.py, eval_dcc.py: the full set is scripts/eval-dcc-keys).
Then a few files eased with the defaults and --accel 0.3, imported back into Blender: at the
animator's key frames the eased object is at its key poses."""

from __future__ import annotations

import numpy as np
import pytest

import dcc_set
import eval_dcc
from conftest import run_tool
from gltf_read import gltf_to_blender


@pytest.fixture(scope="module")
def dcc_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("dcc_set")
    return d, dcc_set.make_set(d, seed=16, count=2)


def test_dcc_key_poses_are_found(ease_bin, dcc_files):
    d, truth = dcc_files
    rows = {}
    for e in truth["files"]:
        s = eval_dcc.score_file(ease_bin, d, e, tolerance=1.0)
        assert s["keys_from"] == "detected", e["file"]
        for key in (e["interp"], e["fps"]):
            r = rows.setdefault(key, {"true": 0, "found": 0, "matched": 0})
            for k in r:
                r[k] += s[k]
    assert set(rows) == {"bezier", "linear", "mixed", 24, 30, 60}
    for key, r in rows.items():
        recall, precision = r["matched"] / r["true"], r["matched"] / r["found"]
        assert recall >= 0.95 and precision >= 0.90, (key, r)


@pytest.mark.parametrize("index", [0, 7, 14])
def test_eased_dcc_file_keeps_its_key_poses_in_blender(ease_bin, dcc_files, blender, out_dir, index):
    d, truth = dcc_files
    e = truth["files"][index]
    for extra in ([], ["--accel", "0.3"]):
        out = out_dir / f"eased{len(extra)}.glb"
        run = run_tool(ease_bin, d / e["file"], out, *extra)
        assert run.returncode == 0, run.describe()
        sc = blender.import_gltf(out, fps=e["fps"])
        for t, pose in zip(e["key_times"], e["poses"]):
            sc.set_time(t)
            got = sc.world_position(0)
            want = np.array(gltf_to_blender(pose))
            assert np.abs(got - want).max() <= 1e-5 * max(1.0, np.abs(want).max()), (e["file"], extra, t, got, want)

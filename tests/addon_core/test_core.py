"""The add-on's bpy-free core (addon/ease_gltf/core.py) with plain pytest, without Blender.

Run:  .venv/bin/python -m pytest tests/addon_core
The module is loaded straight from its file (the package's __init__ imports bpy); the binary
tests use $EASE_GLTF_BIN, default <repo>/target/release/ease-gltf (missing: they fail).
"""

import ast
import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
ADDON = REPO / "addon" / "ease_gltf"


def load(name):
    spec = importlib.util.spec_from_file_location(f"ease_gltf_{name}_under_test", ADDON / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


core = load("core")


def binary():
    path = Path(os.environ.get("EASE_GLTF_BIN") or REPO / "target" / "release" / "ease-gltf")
    assert path.is_file(), f"ease-gltf binary not found at {path}: cargo build --release or set EASE_GLTF_BIN"
    return str(path)


def script(tmp_path, name, body):
    path = tmp_path / name
    path.write_text("#!/bin/sh\n" + body + "\n")
    path.chmod(0o755)
    return str(path)


# --- no Blender ------------------------------------------------------------------------------

def test_importing_the_core_does_not_import_bpy():
    code = ("import importlib.util, sys\n"
            f"spec = importlib.util.spec_from_file_location('core', {str(ADDON / 'core.py')!r})\n"
            "m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m)\n"
            "blender = ('bpy', 'bpy.', 'bpy_', 'mathutils')\n"
            "print(sorted(n for n in sys.modules if n.startswith(blender)))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout


@pytest.mark.parametrize("name", ["core", "glb"])
def test_no_bpy_import_in_the_source(name):
    tree = ast.parse((ADDON / f"{name}.py").read_text())
    imported = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            imported |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{name}.py: relative import (it must load on its own)"
            imported.add(node.module.split(".")[0])
    assert not imported & {"bpy", "mathutils", "bmesh", "bl_ui", "addon_utils"}, imported


# --- key frames and F -----------------------------------------------------------------------

def test_merge_key_frames():
    assert core.merge_key_frames([13.5, 1.0, 1.00005, 13.5, 31.0]) == [1.0, 13.5, 31.0]
    assert core.merge_key_frames([]) == []


def test_row_gap_keeps_a_fractional_gap_when_f_is_unchanged():
    assert core.row_gap(12, 12.5) == 12.5            # the F Refresh wrote: round(12.5) == 12
    assert core.row_gap(13, 12.5) == 13.0
    assert core.row_gap(18, 12.5) == 18.0


def test_new_key_frames_are_cumulative_sums_of_f():
    keys = [1.0, 13.5, 31.0, 45.0]
    unchanged = [r[2] for r in core.subsequence_rows(keys, [], 0.0)]
    assert unchanged == [12, 18, 14]
    assert core.new_key_frames(keys, unchanged) == keys              # unchanged F: the same keys
    assert core.new_key_frames(keys, [12, 20, 14]) == [1.0, 13.5, 33.5, 47.5]


def test_check_rows():
    keys = [1.0, 13.0, 25.0]
    core.check_rows("Ball", [1.0, 13.0005], keys)
    for starts in ([1.0], [1.0, 14.0], [1.0, 13.0, 25.0]):
        with pytest.raises(core.EaseError, match="'Ball'.*3 location keys.*Refresh from Keys"):
            core.check_rows("Ball", starts, keys)


def test_subsequence_rows():
    keys = [1.0, 13.5, 31.0]
    assert core.subsequence_rows(keys, [], 0.2) == [(1.0, 12.5, 12, 0.2), (13.5, 17.5, 18, 0.2)]
    assert [r[3] for r in core.subsequence_rows(keys, [0.3, -0.3], 0.2)] == [0.3, -0.3]
    assert [r[3] for r in core.subsequence_rows(keys, [0.3], 0.2)] == [0.2, 0.2]   # count changed
    assert core.subsequence_rows([0.0, 0.25], [], 0.0)[0][2] == 1                   # F at least 1


def test_time_map_moves_keys_and_scales_handles_per_side():
    tm = core.TimeMap([0.0, 10.0, 20.0], [0.0, 20.0, 25.0])
    assert tm.scales == [2.0, 0.5]
    assert tm(5.0) == 10.0 and tm(10.0) == 20.0 and tm(15.0) == 22.5 and tm(20.0) == 25.0
    # a key-frame's left handle scales with the segment before it, its right with the one after
    assert tm.key(10.0, 8.0, 12.0) == (20.0, 16.0, 21.0)
    # between key-frames both handles scale with their segment
    assert tm.key(5.0, 4.0, 6.0) == (10.0, 8.0, 12.0)
    assert tm.key(0.0, -1.0, 1.0) == (0.0, -1.0, 2.0)
    # outside the key-frames: slope 1 (the first key-frame stays, later keys move with the last)
    assert tm(-3.0) == -3.0 and tm(22.0) == 27.0 and tm.key(22.0, 21.0, 23.0) == (27.0, 26.0, 28.0)


def test_time_map_inverse():
    tm = core.TimeMap([0.0, 10.0, 20.0], [0.0, 20.0, 25.0])
    for x in (-4.0, 0.0, 3.0, 10.0, 17.5, 20.0, 30.0):
        assert tm.inverse(tm(x)) == pytest.approx(x)


def test_warp_in_frames_snaps_and_extends_with_slope_one():
    # seconds of a 24 fps export whose first key is at frame 1 (t0 = 1/24); keys at 1 and 3
    t0 = 1 / 24
    times = [t0, t0 + 1 / 24 + 1e-7, t0 + 2 / 24]
    source = [t0, t0 + 0.5 / 24, t0 + 2 / 24]
    w = core.Warp("o", times, source, t0, 24.0, [1.0, 3.0])
    assert w.frames == [1.0, 2.0, 3.0]              # 2.0000024 snapped to the whole frame
    assert w.source == pytest.approx([1.0, 1.5, 3.0])
    assert w(1.5) == pytest.approx(1.25) and w(2.5) == pytest.approx(2.25)
    assert w(0.0) == pytest.approx(0.0) and w(5.0) == pytest.approx(5.0)   # slope 1 outside
    assert w.first_showing(1.4) == 2.0 and w.first_showing(1.5) == 2.0 and w.first_showing(1.6) == 3.0
    with pytest.raises(core.EaseError):
        core.Warp("o", [0.0, 1.0], [1.0, 0.0], 0.0, 24.0, [0.0, 24.0])   # backwards
    with pytest.raises(core.EaseError):
        core.Warp("o", [0.0], [0.0], 0.0, 24.0, [0.0, 24.0])


def test_retimed_keys_sample_inside_and_keep_outside():
    w = core.Warp("o", [0.0, 1 / 24, 2 / 24], [0.0, 0.5 / 24, 2 / 24], 0.0, 24.0, [0.0, 2.0])
    tm = core.TimeMap([0.0, 2.0], [0.0, 2.0])
    keys = [(-5.0, 7.0, 'BEZIER'), (0.0, 0.0, 'LINEAR'), (2.0, 4.0, 'LINEAR'), (9.0, 1.0, 'LINEAR')]
    out = core.retimed_keys(keys, w, tm, lambda f: 2.0 * f)
    assert out == [(-5.0, 7.0, 0), (0.0, 0.0, None), (1.0, 1.0, None), (2.0, 4.0, None), (9.0, 1.0, 3)]
    # F changed: keys after the last key-frame move with it; samples evaluate the source frames
    tm2 = core.TimeMap([0.0, 1.0], [0.0, 2.0])
    out = core.retimed_keys([(0.0, 0.0, 'LINEAR'), (1.0, 4.0, 'LINEAR'), (3.0, 0.0, 'LINEAR')], w, tm2,
                            lambda f: f)
    assert out[-1] == (4.0, 0.0, 2) and out[1] == (1.0, 0.25, None)
    # CONSTANT-only: each key moves to the first frame that shows it
    out = core.retimed_keys([(0.0, 0.0, 'CONSTANT'), (1.0, 1.0, 'CONSTANT'), (2.0, 2.0, 'CONSTANT')], w, tm,
                            lambda f: 0.0)
    assert out == [(0.0, 0.0, 0), (2.0, 1.0, 1), (2.0, 2.0, 2)]


def test_pick_driver_takes_the_top_most_moving_bone():
    assert core.pick_driver([("hand", 4, 2.0), ("hips", 1, 0.5), ("root", 0, 0.0)]) == "hips"
    assert core.pick_driver([("a", 1, 0.5), ("b", 1, 0.9)]) == "b"
    assert core.pick_driver([("root", 0, 0.0)]) is None and core.pick_driver([]) is None
    # CesiumMan's legs: location keys with float noise (5.8e-7) do not count as moving
    assert core.pick_driver([("leg", 1, 5.8e-7), ("torso", 2, 0.086)]) == "torso"


# --- frames <-> seconds ---------------------------------------------------------------------

def test_export_rate_snaps_to_a_candidate():
    assert core.export_rate([(24.0, 1.0), (48.0, 2.0)], 24.0, (24.0, 24.0, 24.0)) == 24.0
    ntsc = 30 / 1.001
    measured = [(30.0, 30.0 / ntsc * (1 + 1e-6))]
    assert core.export_rate(measured, ntsc, (ntsc, 30 * 1.001, ntsc)) == ntsc
    assert core.export_rate([(10.0, 0.0)], 25.0, (25.0,)) == 25.0                  # nothing measured
    assert core.export_rate([(20.0, 1.0)], 24.0, (24.0, 30.0)) == 20.0             # no candidate fits


def test_key_seconds():
    assert core.key_seconds([0.5, 1.0], [12.0, 24.0], 24.0) == [0.5, 1.0]         # keys as exported
    sampled = [0.0, 1 / 24, 2 / 24, 3 / 24, 4 / 24]
    assert core.key_seconds(sampled, [1.0, 3.5, 5.0], 24.0) == [
        0.0, core.f32(2.5 / 24), core.f32(4 / 24)]


def test_baked_keys_snap_convert_axes_and_drop_duplicates():
    rate, keys = 24.0, [1.0, 13.5, 25.0]
    times = [0.0, 1 / 24 + 1e-6, 12.5 / 24, 12.5 / 24 + 1e-9, 13 / 24, 24 / 24]
    values = [(0, 0, 0), (1, 2, 3), (4, 5, 6), (7, 8, 9), (1, 1, 1), (2, 2, 2)]
    frames, locations = core.baked_keys("Ball", times, values, 0.0, rate, keys)
    assert frames == [1.0, 2.0, 13.5, 14.0, 25.0]
    assert locations[1] == (1, -3, 2)                   # glTF (x, y, z) -> Blender (x, -z, y)
    assert locations[2] == (7, -9, 8)                   # the later sample at a key-frame time is kept


def test_baked_keys_of_rotations_and_scales_in_blender_axes():
    times, keys = [0.0, 1.0], [1.0, 25.0]
    _f, rot = core.baked_keys("Door", times, [(1, 2, 3, 4), (0, 0, 0, 1)], 0.0, 24.0, keys, "rotation")
    assert rot == [(4, 1, -3, 2), (1, 0, 0, 0)]         # glTF (x, y, z, w) -> Blender (w, x, -z, y)
    _f, sc = core.baked_keys("Door", times, [(1, 2, 3), (1, 1, 1)], 0.0, 24.0, keys, "scale")
    assert sc == [(1, 3, 2), (1, 1, 1)]                 # scales have no sign flip


def test_driving_path_is_the_clis_rule():
    assert core.driving_path("AUTO", {"LOCATION", "ROTATION", "SCALE"}) == "LOCATION"
    assert core.driving_path("AUTO", {"ROTATION", "SCALE"}) == "ROTATION"
    assert core.driving_path("AUTO", {"SCALE"}) == "SCALE"
    assert core.driving_path("AUTO", set()) is None
    assert core.driving_path("ROTATION", {"LOCATION", "ROTATION"}) == "ROTATION"
    assert core.driving_path("LOCATION", {"ROTATION"}) is None


def test_baked_keys_refuse_what_does_not_fit():
    with pytest.raises(core.EaseError, match="'Ball': eased channel has 2 times, 1 values"):
        core.baked_keys("Ball", [0.0, 1.0], [(0, 0, 0)], 0.0, 24.0, [0.0, 24.0])
    with pytest.raises(core.EaseError, match="spans frames 0-12, its keys 0-24"):
        core.baked_keys("Ball", [0.0, 0.5], [(0, 0, 0), (1, 0, 0)], 0.0, 24.0, [0.0, 24.0])


# --- runs and reports -----------------------------------------------------------------------

def test_numbers_as_the_tool_reads_them():
    assert core.fmt_f32(core.f32(0.3)) == "0.3"
    assert core.fmt_f32(-0.25) == "-0.25"
    assert core.fmt_float(core.f32(0.1)) == repr(core.f32(0.1))
    assert float(core.fmt_float(1 / 3)) == 1 / 3


def test_ease_command():
    cmd = core.ease_command("bin", "in.glb", "out.glb", 24.0, ["p0", "p1"], [0.0, 0.5], None, -0.3)
    assert cmd == ["bin", "in.glb", "-o", "out.glb", "--json", "-q", "--fps=24.0", "--nodes=p0,p1",
                   "--keys=0.0,0.5", "--accel=-0.3"]
    cmd = core.ease_command("bin", "in", "out", 24.0, ["p0"], [0.0, 0.5, 1.0], [0.3, -0.3], 0.2)
    assert cmd[-1] == "--accels=0.3,-0.3" and not any(a.startswith("--accel=") for a in cmd)
    cmd = core.ease_command("bin", "in", "out", 24.0, None, "auto", None, 0.2, driver="-Hips", space="world")
    assert cmd[6:] == ["--fps=24.0", "--driver=-Hips", "--space=world", "--keys=auto", "--accel=0.2"]
    cmd = core.ease_command("bin", "in", "out", 24.0, ["p0"], [0.0, 0.5], None, 0.3, path="rotation")
    assert cmd[6:9] == ["--fps=24.0", "--path=rotation", "--nodes=p0"]
    # location: no flag, the command as before
    assert not any(a.startswith("--path") for a in core.ease_command("b", "i", "o", 24.0, ["p"], [0.0, 1.0],
                                                                      None, 0.3, path="translation"))


def test_run_key_groups_equal_settings():
    assert core.run_key([0.0, 1.0], None) == core.run_key((0.0, 1.0), None)
    assert core.run_key([0.0, 1.0], None) != core.run_key([0.0, 1.0], [0.0])
    assert core.run_key([0.0, 1.0], [0.1]) != core.run_key([0.0, 1.0], [0.2])
    assert core.run_key([0.0, 1.0], None) != core.run_key([0.0, 1.0], None, "rotation")
    assert core.run_key([0.0, 1.0], None) == core.run_key([0.0, 1.0], None, "translation")


def test_retimed_channel():
    report = {"channels": [{"node_name": "a", "status": "kept", "reason": "STEP interpolation"},
                           {"node_name": "b", "status": "kept", "reason": None},
                           {"node_name": "b", "status": "retimed", "channel": 3}]}
    assert core.retimed_channel(report, "b", "B") == (report["channels"][2], None)
    assert core.retimed_channel(report, "a", "A") == (None, "STEP interpolation")
    with pytest.raises(core.EaseError, match="reported no channel for 'C'"):
        core.retimed_channel(report, "c", "C")


def test_reason_words_name_the_path():
    assert core.reason_words("STEP interpolation").startswith("its location keys are Constant")
    assert core.reason_words("STEP interpolation", "rotation").startswith("its rotation keys are Constant")


def test_measured_line():
    objects = {"Ball": {"subsequences": [{"measured_accel": 0.18123}, {"measured_accel": None}]}}
    assert core.measured_line(objects) == "Eased Ball: measured Δ 0.181, -"


def test_stderr_line():
    assert core.stderr_line("starting\nerror: a: b\nmore\n") == "error: a: b"
    assert core.stderr_line("one\ntwo\n") == "two"
    assert core.stderr_line("") == ""


def test_run_binary_errors(tmp_path):
    cases = {
        'echo "starting" >&2; echo "error: it broke" >&2; exit 1': "error: it broke",
        'echo "this is not json"; exit 0': "no readable JSON report",
        "exit 3": "exited with status 3",
        'echo "[1]"': "has no 'channels' list",
    }
    for i, (body, expected) in enumerate(cases.items()):
        with pytest.raises(core.EaseError, match=expected):
            core.run_binary([script(tmp_path, f"s{i}", body)])
    with pytest.raises(core.EaseError, match="file not found"):
        core.run_binary([str(tmp_path / "missing")])
    assert core.run_binary([script(tmp_path, "ok", "echo '{\"channels\": []}'")]) == {"channels": []}


# --- the program ----------------------------------------------------------------------------

def test_find_binary(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path / "nothing-here"))
    monkeypatch.delenv(core.BINARY_ENV, raising=False)
    with pytest.raises(core.EaseError, match="program was not found: set its path"):
        core.find_binary("")
    exe = script(tmp_path, "ease-gltf", "exit 0")
    monkeypatch.setenv(core.BINARY_ENV, exe)
    assert core.find_binary("  ") == exe
    assert core.find_binary("//rel", abspath=lambda p: exe) == exe
    plain = tmp_path / "plain"
    plain.write_text("x")
    with pytest.raises(core.EaseError, match="is not executable .set in the add-on preferences"):
        core.find_binary(str(plain))
    with pytest.raises(core.EaseError, match="not found at"):
        core.find_binary(str(tmp_path))
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.delenv(core.BINARY_ENV)
    assert core.find_binary("") == exe
    assert core.find_binary("ease-gltf") == exe       # a bare name is looked up on PATH


def test_the_model_is_the_binarys():
    path = binary()
    printed = json.loads(subprocess.run([path, "model", "--json"], capture_output=True, text=True,
                                        check=True).stdout)
    model = core.model_of(path)
    assert model.positive_range == tuple(printed["positive_range"])
    assert model.accepted_range == tuple(printed["accepted_range"])
    assert (model.ease_in_below, model.ease_out_above) == (
        printed["thresholds"]["ease_in_below"], printed["thresholds"]["ease_out_above"])
    lo, hi = model.positive_range
    assert lo <= model.accepted_range[0] <= 0 <= model.accepted_range[1] <= hi
    assert model.category(None) == "still"
    assert model.category(model.ease_in_below) == "even"
    assert model.category(model.ease_in_below - 1e-9) == "ease-in"
    assert model.category(model.ease_out_above) == "even"
    assert model.category(model.ease_out_above + 1e-9) == "ease-out"
    assert f"> {model.ease_out_above:g} ease-out" in model.describe()
    # the range --accel accepts: its ends pass, just beyond them the tool refuses (exit 2)
    for accel, ok in ((model.accepted_range[0], True), (model.accepted_range[1], True),
                      (model.accepted_range[1] + 1e-3, False)):
        out = subprocess.run([path, str(REPO / "fixtures" / "bouncing_ball.glb"), "-o", os.devnull + ".glb",
                              "-q", f"--accel={accel!r}", "--in-place"], capture_output=True, text=True)
        if ok:
            assert "outside" not in out.stderr, out.stderr
        else:
            assert out.returncode == 2 and "outside" in out.stderr, out.stderr
    assert core.binary_version(path) == printed["version"]


def test_model_and_version_are_asked_once_per_program_file(tmp_path):
    count = tmp_path / "count"
    model = json.dumps({"version": "9.9", "positive_range": [-0.5, 0.6], "accepted_range": [-0.5, 0.6],
                        "thresholds": {"ease_in_below": -0.1, "ease_out_above": 0.1}})
    body = (f'echo x >> "{count}"\n'
            f'if [ "$1" = --version ]; then echo "ease-gltf 9.9"; else echo \'{model}\'; fi')
    exe = script(tmp_path, "fake", body)
    assert core.model_of(exe).accepted_range == (-0.5, 0.6)
    assert core.model_of(exe).accepted_range == (-0.5, 0.6)
    assert core.binary_version(exe) == "9.9"
    assert core.binary_version(exe) == "9.9"
    assert len(count.read_text().split()) == 2
    # a new program at the same path is asked again
    script(tmp_path, "fake", body.replace("-0.5, 0.6", "-0.4, 0.3") + "\n# rebuilt")
    assert core.model_of(exe).accepted_range == (-0.4, 0.3)
    assert len(count.read_text().split()) == 3


def test_programs_that_are_not_ease_gltf(tmp_path):
    with pytest.raises(core.EaseError, match="is not ease-gltf .--version printed 'ls "):
        core.binary_version("/bin/ls")
    with pytest.raises(core.EaseError, match="error: it broke"):
        core.binary_version(script(tmp_path, "broken", 'echo "error: it broke" >&2; exit 1'))
    bad = [("garbage", "echo nope", "printed no readable JSON"),
           ("norange", "echo '{\"thresholds\": {}}'", "'positive_range' is not a range"),
           ("offrange", "echo '{\"positive_range\": [0.1, 1]}'", "'positive_range' is not a range"),
           ("badthr", "echo '{\"positive_range\": [-1, 1], \"accepted_range\": [-1, 1], "
                      "\"thresholds\": {\"ease_in_below\": 0.5, \"ease_out_above\": 0.1}}'",
            "ease_in_below <=")]
    for name, body, expected in bad:
        with pytest.raises(core.EaseError, match=expected):
            core.model_of(script(tmp_path, name, body))


def test_export_offset_makes_every_frame_non_negative():
    assert core.export_offset(5.0) == 0.0 and core.export_offset(0.0) == 0.0
    assert core.export_offset(-10.0) == 10.0 and core.export_offset(-0.5) == 1.0


def test_blender_words_drop_flags_and_paths():
    assert core.blender_words("error: --accels: expected 3 values, got 2") == (
        "ease-gltf: the per-subsequence A values: expected 3 values, got 2")
    assert core.blender_words("error: /tmp/x/keys.glb: bad", {}) == "ease-gltf: bad"
    assert core.blender_words("node ease_gltf_proxy_001 kept", {"ease_gltf_proxy_001": "Ball"}) == "node Ball kept"


def test_the_bundled_binary_comes_first_and_is_made_executable(tmp_path, monkeypatch):
    folder = tmp_path / "ext"
    (folder / "bin").mkdir(parents=True)
    exe = folder / "bin" / "ease-gltf"
    exe.write_text("#!/bin/sh\necho ease-gltf 0.1.0\n")
    exe.chmod(0o644)                         # as Python's zipfile extracts it
    found = core.bundled_binary(str(folder))
    assert found == str(exe) and os.access(found, os.X_OK)
    other = script(tmp_path, "pref-ease-gltf", "exit 0")
    monkeypatch.setenv("EASE_GLTF_BIN", other)
    assert core.find_binary(other, bundled=found) == found        # bundled, then the preference...
    assert core.find_binary(other) == other
    assert core.bundled_binary(str(tmp_path / "none")) is None


def test_category_words_say_both():
    assert core.category_words("ease-out") == "slow out of the key (accelerating; Blender: Ease In)"
    assert core.category_words("ease-in") == "slow into the key (decelerating; Blender: Ease Out)"
    assert core.keys_in([1.0, 13.0, 25.0, 37.0], (13.0, 30.0)) == [13.0, 25.0]


def test_bezier_keys_reproduce_the_samples_within_the_tolerance():
    import math
    frames = [float(f) for f in range(1, 50)]
    # a cubic in the frame between key-frames 1, 25, 49: exact with keys at the key-frames only
    values = [((f - 1) / 24) ** 3 if f <= 25 else 1 + (f - 25) / 24 for f in frames]
    keys = core.bezier_keys(frames, values, [1.0, 25.0, 49.0])
    assert [k[0] for k in keys] == [1.0, 25.0, 49.0]

    def evaluate(keys, h):
        for (a, ya, _l, r), (b, yb, l2, _r) in zip(keys, keys[1:]):
            if a <= h <= b:
                t = (h - a) / (b - a)
                b0, b1, b2, b3 = core._bezier_basis(t)
                return b0 * ya + b1 * r[1] + b2 * l2[1] + b3 * yb
    assert max(abs(evaluate(keys, f) - v) for f, v in zip(frames, values)) < 1e-12
    # not a cubic: more keys, each within the tolerance
    values = [math.sin(f / 4) for f in frames]
    keys = core.bezier_keys(frames, values, [1.0, 49.0], tol=1e-4)
    assert 2 < len(keys) < 20
    assert max(abs(evaluate(keys, f) - v) for f, v in zip(frames, values)) <= 1e-4

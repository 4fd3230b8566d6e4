"""The Blender extension (addon/ease_gltf) driven headless through bpy, with the real binary.

Run:  .venv/bin/python -m pytest tests/blender/test_addon.py
The binary: $EASE_GLTF_BIN, default <repo>/target/release/ease-gltf (missing: the tests that need
it FAIL). The extension is built with scripts/package-addon and installed from that zip into a
throw-away local extension repository (the user's extensions and preferences are not touched).

Not testable headless: Blender's undo (bpy.ops.ed.undo needs a window; its poll fails in
background mode) and drawing the panels (no window regions). The operator's UNDO flag, that the
original action is never modified, the Restore operator, and the panels' draw code (against a
recording layout that checks every property and operator it names) are tested instead.
"""

import json
import math
import stat
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

import bpy

sys.path.insert(0, str(Path(__file__).resolve().parent))
import addon_util as U  # noqa: E402

F32 = dict(rel=1e-6, abs=2e-6)     # float32 round trip of positions
DELTA_TOL = 1e-4                    # measured Δ from Blender's positions vs the tool's report


# --- fixtures -----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def zip_path(tmp_path_factory):
    return U.build_zip(tmp_path_factory.mktemp("dist"))


@pytest.fixture(scope="module")
def addon(zip_path, tmp_path_factory):
    repo_dir = tmp_path_factory.mktemp("extensions")
    U.install_extension(zip_path, repo_dir)
    yield (zip_path, repo_dir)
    U.remove_test_repo()


@pytest.fixture(scope="module")
def binary():
    problem = U.binary_problem()
    if problem:
        pytest.fail(problem)
    return str(U.binary_path())


@pytest.fixture
def eased(addon, binary):
    """The add-on with its preference pointing at the binary; a fresh empty scene at 24 fps."""
    mod = U.ensure_installed(*addon)   # another module may have reset the preferences
    U.new_scene(24)
    U.addon_prefs().binary_path = binary
    bpy.context.window_manager.ease_gltf_last_report = ""
    return mod


def data_names():
    return {kind: {x.name for x in getattr(bpy.data, kind)}
            for kind in ("objects", "meshes", "actions", "scenes", "collections", "materials",
                         "images", "cameras", "lights")}


def run_apply(**kwargs):
    return bpy.ops.ease_gltf.apply('EXEC_DEFAULT', **kwargs)


def last_report():
    return json.loads(bpy.context.window_manager.ease_gltf_last_report)


def non_location(snapshot):
    return [c for c in snapshot if c[1] != "location"]


def check_eased(obj, src_action, src_snapshot, src_keys, new_keys, fps, summary, before_names,
                also_new=()):
    """What every successful Apply must give; returns the Blender-measured Δ per subsequence.

    before_names: data_names() before the Apply; only the new action (and also_new) may be new.
    """
    act = obj.animation_data.action
    assert act is not None and act != src_action
    assert act.name == src_action.name + ".eased"
    assert act["ease_gltf_source"] == src_action.name
    # the original action: kept (fake user) and untouched
    assert src_action.name in bpy.data.actions
    assert src_action.use_fake_user
    assert U.snapshot(src_action) == src_snapshot
    # other channels copied unchanged
    assert non_location(U.snapshot(act)) == non_location(src_snapshot)
    # location keys: LINEAR, from the first to the last key-frame, every whole frame inside
    frames = U.key_frames(act, obj)
    assert frames[0] == pytest.approx(new_keys[0], abs=1e-3)
    assert frames[-1] == pytest.approx(new_keys[-1], abs=1e-3)
    for k in new_keys:
        assert any(abs(f - k) < 1e-3 for f in frames), (k, frames)
    whole = set(range(math.ceil(new_keys[0]), math.floor(new_keys[-1]) + 1))
    assert whole <= {round(f) for f in frames if abs(f - round(f)) < 1e-3}
    for fc in U.location_fcurves(act, obj):
        assert all(kp.interpolation == 'LINEAR' for kp in fc.keyframe_points)
    # key positions unchanged
    orig = U.evaluate_action(obj, src_action, src_keys)
    now = [U.location_at(obj, k) for k in new_keys]
    for a, b in zip(orig, now):
        assert b == pytest.approx(a, **F32)
    # measured Δ from Blender's positions == the tool's report
    positions = [U.location_at(obj, f) for f in frames]
    measured = U.subsequence_measures(frames, positions, new_keys, fps)
    info = summary["objects"][obj.name]
    subs = info["subsequences"]
    assert len(subs) == len(new_keys) - 1
    for m, s in zip(measured, subs):
        if s["measured_accel"] is None:
            assert m is None
        else:
            assert m == pytest.approx(s["measured_accel"], abs=DELTA_TOL), (measured, subs)
    # nothing temporary left behind: only the new action is new
    after = data_names()
    for kind, names in after.items():
        extra = names - before_names[kind]
        assert extra == ({act.name, *also_new} if kind == "actions" else set()), (kind, extra)
    return measured


# --- packaging and registration ------------------------------------------------------------

def test_package_zip_layout(zip_path):
    manifest_src = tomllib.loads((U.REPO / "addon/ease_gltf/blender_manifest.toml").read_text())
    assert manifest_src["schema_version"] == "1.0.0"
    assert manifest_src["id"] == "ease_gltf"
    assert manifest_src["type"] == "add-on"
    assert zip_path.name == f"ease_gltf-{manifest_src['version']}.zip"
    with zipfile.ZipFile(zip_path) as zf:
        names = zf.namelist()
        assert "blender_manifest.toml" in names
        assert "__init__.py" in names
        assert not any("__pycache__" in n or n.endswith(".pyc") for n in names)
        manifest = tomllib.loads(zf.read("blender_manifest.toml").decode())
    assert manifest["id"] == "ease_gltf"


def test_registration(addon):
    mod = U.ensure_installed(*addon)
    assert U.MODULE in bpy.context.preferences.addons
    panels = {bpy.types.EASE_GLTF_PT_view3d, bpy.types.EASE_GLTF_PT_graph}
    assert {(p.bl_space_type, p.bl_region_type, p.bl_category) for p in panels} == {
        ('VIEW_3D', 'UI', "Ease"), ('GRAPH_EDITOR', 'UI', "Ease")}
    # the Δ sliders span what the program's --accel accepts, as `model --json` prints it
    lo, hi = U.binary_model()["accepted_range"]
    accel = bpy.types.Scene.bl_rna.properties["ease_gltf"].fixed_type.properties["accel"]
    assert (accel.hard_min, accel.hard_max) == (pytest.approx(lo), pytest.approx(hi))
    assert accel.default == pytest.approx(0.2)
    row = mod.props.EASE_GLTF_PG_subsequence.bl_rna.properties
    assert row["frames"].hard_min == 1
    assert (row["accel"].hard_min, row["accel"].hard_max) == (pytest.approx(lo), pytest.approx(hi))
    op_accel = bpy.ops.ease_gltf.apply.get_rna_type().properties["accel"]
    assert (op_accel.soft_min, op_accel.soft_max) == (pytest.approx(lo), pytest.approx(hi))
    op = bpy.ops.ease_gltf.apply.get_rna_type()
    assert op.identifier == "EASE_GLTF_OT_apply"
    assert {'REGISTER', 'UNDO'} <= set(mod.operators.EASE_GLTF_OT_apply.bl_options)
    assert "binary_path" in U.addon_prefs().bl_rna.properties
    assert hasattr(bpy.types, "EASE_GLTF_UL_subsequences")


ICONS = set(bpy.types.UILayout.bl_rna.functions["label"].parameters["icon"].enum_items.keys())


class RecordingLayout:
    """Stands in for UILayout: checks each prop / operator / template_list / icon it is given."""

    def __init__(self, calls):
        self.calls = calls
        self.enabled = True
        self.scale_y = 1.0

    def _child(self, *a, **k):
        return RecordingLayout(self.calls)

    row = column = box = split = _child

    @staticmethod
    def _icon(k):
        assert k.get("icon", "NONE") in ICONS, k["icon"]

    def label(self, text="", **k):
        self._icon(k)
        self.calls.append(("label", text, k.get("icon", "NONE")))

    def prop(self, data, name, **k):
        self._icon(k)
        assert name in data.bl_rna.properties, (data, name)
        self.calls.append(("prop", name))

    def operator(self, idname, **k):
        self._icon(k)
        mod, op = idname.split(".")
        assert hasattr(getattr(bpy.ops, mod), op), idname
        self.calls.append(("operator", idname))

    def template_list(self, list_id, _list_name, data, prop, active_data, active_prop, **k):
        assert hasattr(bpy.types, list_id)
        assert prop in data.bl_rna.properties and active_prop in active_data.bl_rna.properties
        self.calls.append(("template_list", prop))


def test_panel_draw_code(eased):
    obj = U.make_object("Drawn", [(1, (0, 0, 0)), (13, (1, 0, 0)), (25, (1, 1, 0))])
    U.select_only(obj)
    bpy.ops.ease_gltf.refresh_subsequences()
    calls = []
    for panel_cls in (eased.ui.EASE_GLTF_PT_view3d, eased.ui.EASE_GLTF_PT_graph):
        fake = type("P", (), {"layout": RecordingLayout(calls)})()
        panel_cls.draw(fake, bpy.context)
    ops = {c[1] for c in calls if c[0] == "operator"}
    assert {"ease_gltf.apply", "ease_gltf.refresh_subsequences"} <= ops
    props = {c[1] for c in calls if c[0] == "prop"}
    assert {"accel", "use_per_subsequence"} <= props
    assert ("template_list", "subsequences") in calls
    # the list rows
    item_calls = []
    lst = type("L", (), {})()
    settings = obj.ease_gltf
    for i, item in enumerate(settings.subsequences):
        eased.ui.EASE_GLTF_UL_subsequences.draw_item(
            lst, bpy.context, RecordingLayout(item_calls), settings, item, 0, settings,
            "active_index", i)
    assert [c for c in item_calls if c[0] == "prop"] == [("prop", "frames"), ("prop", "accel")] * 2
    # after an Apply: the eased action and the measured Δ are shown
    assert run_apply(accel=0.25) == {'FINISHED'}
    calls.clear()
    fake = type("P", (), {"layout": RecordingLayout(calls)})()
    eased.ui.EASE_GLTF_PT_view3d.draw(fake, bpy.context)
    labels = [c[1] for c in calls if c[0] == "label"]
    assert "Eased: DrawnAction.eased" in labels, labels
    assert sum("ease-out" in t and "Δ" in t for t in labels) == 2, labels
    # the preferences
    calls.clear()
    prefs_fake = type("A", (), {"layout": RecordingLayout(calls),
                                "binary_path": U.addon_prefs().binary_path,
                                "bl_rna": U.addon_prefs().bl_rna})()
    eased.prefs.EASE_GLTF_AP_preferences.draw(prefs_fake, bpy.context)
    assert any(c[0] == "label" and c[1].startswith("Using ") for c in calls), calls


# --- global acceleration -------------------------------------------------------------------

CASES = {
    # fps: key frames (one fractional at 24 fps) and positions
    24: [(1, (0.0, 0.0, 0.0)), (13.5, (2.0, 1.0, 0.5)), (31, (2.5, 4.0, 1.5)), (45, (0.0, 4.0, 3.0))],
    30: [(1, (0.0, 0.0, 0.0)), (16, (-1.0, 3.0, 0.0)), (41, (3.0, 3.0, 2.0))],
}
EXPECTED_CATEGORY = {0.0: "even", 0.25: "ease-out", -0.3: "ease-in"}


@pytest.mark.parametrize("interpolation", ["LINEAR", "BEZIER"])
@pytest.mark.parametrize("fps", [24, 30])
@pytest.mark.parametrize("accel", [0.0, 0.25, -0.3])
def test_global_accel(eased, interpolation, fps, accel):
    bpy.context.scene.render.fps = fps
    keys = CASES[fps]
    obj = U.make_object(f"Obj_{interpolation}_{fps}", keys, interpolation)
    U.select_only(obj)
    src = obj.animation_data.action
    src_snapshot = U.snapshot(src)
    src_keys = U.key_frames(src, obj)
    assert src_keys == [k for k, _ in keys]
    before = data_names()
    bpy.context.scene.ease_gltf.accel = accel
    assert run_apply() == {'FINISHED'}   # no accel argument: the scene's slider
    summary = last_report()
    assert summary == eased.engine.last_result()
    measured = check_eased(obj, src, src_snapshot, src_keys, src_keys, fps, summary, before)

    (run,) = summary["runs"]
    report = run["report"]
    cmd = run["command"]
    assert report["fps"] == pytest.approx(fps)
    assert report["accel"] == pytest.approx(accel)
    assert f"--accel={accel:g}" in cmd or f"--accel={accel}" in cmd
    subs = summary["objects"][obj.name]["subsequences"]
    for s, m in zip(subs, measured):
        assert s["accel"] == pytest.approx(accel)
        assert s["category"] == EXPECTED_CATEGORY[accel], subs
        if interpolation == "LINEAR":  # straight segments: the input moves at constant speed
            assert abs(s["measured_accel_before"]) < 0.02
    # the report's frames per subsequence
    for s, a, b in zip(subs, src_keys, src_keys[1:]):
        assert s["frames"] == pytest.approx(b - a, abs=1e-3)


def test_apply_again_eases_the_source(eased):
    obj = U.make_object("Again", CASES[24])
    U.select_only(obj)
    src = obj.animation_data.action
    snap = U.snapshot(src)
    assert run_apply(accel=0.25) == {'FINISHED'}
    first = obj.animation_data.action
    first_keys = U.snapshot(first)
    before = data_names()
    before["actions"].discard(first.name)      # the first eased action is replaced
    assert run_apply(accel=-0.3) == {'FINISHED'}
    second = obj.animation_data.action
    assert second.name == src.name + ".eased"
    assert [a.name for a in bpy.data.actions if a.name.startswith(src.name)] == [
        src.name, src.name + ".eased"]
    assert U.snapshot(second) != first_keys
    keys = U.key_frames(src, obj)
    check_eased(obj, src, snap, keys, keys, 24, last_report(), before)
    subs = last_report()["objects"][obj.name]["subsequences"]
    assert all(s["category"] == "ease-in" for s in subs)
    # Refresh from Keys reads the source's keys, not the eased action's every-frame keys
    bpy.ops.ease_gltf.refresh_subsequences()
    assert [r.start for r in obj.ease_gltf.subsequences] == pytest.approx(keys[:-1])
    # Restore puts the original back and drops the eased action
    assert bpy.ops.ease_gltf.restore() == {'FINISHED'}
    assert obj.animation_data.action == src
    assert src.name + ".eased" not in bpy.data.actions
    assert U.snapshot(src) == snap


# --- per-subsequence values ----------------------------------------------------------------

@pytest.mark.parametrize("interpolation,fps", [("LINEAR", 24), ("BEZIER", 30)])
def test_per_subsequence(eased, interpolation, fps):
    scene = bpy.context.scene
    scene.render.fps = fps
    keys = [(1, (0.0, 0.0, 0.0)), (13, (3.0, 0.0, 0.0)), (25, (3.0, 3.0, 0.0)), (37, (0.0, 3.0, 1.0))]
    obj = U.make_object(f"Per_{interpolation}", keys, interpolation)
    other = U.make_object("Global", CASES[24], "LINEAR")
    U.select_only(obj, other)
    scene.ease_gltf.accel = 0.1
    assert bpy.ops.ease_gltf.refresh_subsequences() == {'FINISHED'}
    rows = obj.ease_gltf.subsequences
    assert [(r.start, r.frames) for r in rows] == [(1, 12), (13, 12), (25, 12)]
    assert [r.accel for r in rows] == pytest.approx([0.1] * 3)
    obj.ease_gltf.use_per_subsequence = True
    rows[0].accel = 0.3
    rows[1].accel = -0.3
    rows[1].frames = 18          # moves the keys at 25 and 37 by 6 frames
    rows[2].accel = 0.0
    src = obj.animation_data.action
    snap = U.snapshot(src)
    src_keys = U.key_frames(src, obj)
    new_keys = [1, 13, 31, 43]
    before = data_names()
    before_other = U.snapshot(other.animation_data.action)
    assert run_apply(accel=0.25) == {'FINISHED'}
    summary = last_report()
    # the key positions come at the moved frames
    check_eased(obj, src, snap, src_keys, new_keys, fps, summary, before,
                also_new=[other.name + "Action.eased"])
    subs = summary["objects"][obj.name]["subsequences"]
    assert [s["accel"] for s in subs] == pytest.approx([0.3, -0.3, 0.0])
    assert [s["category"] for s in subs] == ["ease-out", "ease-in", "even"]
    assert [s["frames"] for s in subs] == pytest.approx([12, 18, 12], abs=1e-3)
    assert summary["objects"][obj.name]["new_key_frames"] == new_keys
    # the other object: the operator's accel, in its own run
    assert len(summary["runs"]) == 2
    per_cmd = [r["command"] for r in summary["runs"] if obj.name in r["objects"].values()][0]
    assert any(a.startswith("--accels=") for a in per_cmd)
    assert any(a == "--accels=0.3,-0.3,0" for a in per_cmd), per_cmd
    gsubs = summary["objects"][other.name]["subsequences"]
    assert all(s["accel"] == pytest.approx(0.25) for s in gsubs)
    osrc = bpy.data.actions[other.name + "Action"]
    okeys = U.key_frames(osrc, other)
    check_eased(other, osrc, before_other, okeys, okeys, fps, summary, before,
                also_new=[obj.name + "Action.eased"])


def test_per_subsequence_list_out_of_date(eased):
    obj = U.make_object("Stale", CASES[24])
    U.select_only(obj)
    bpy.ops.ease_gltf.refresh_subsequences()
    obj.ease_gltf.use_per_subsequence = True
    obj.location = (9, 9, 9)
    obj.keyframe_insert("location", frame=60)   # a new key: the list no longer matches
    src_snap = U.snapshot(obj.animation_data.action)
    with pytest.raises(RuntimeError) as err:
        run_apply()
    assert "Refresh from Keys" in str(err.value)
    assert U.snapshot(obj.animation_data.action) == src_snap


# --- errors --------------------------------------------------------------------------------

def _fake_operator(accel=None):
    """An object that execute() can run on, recording report() calls."""
    reports = []

    class Props:
        def is_property_set(self, name):
            return accel is not None

    fake = type("Op", (), {})()
    fake.accel = accel if accel is not None else 0.0
    fake.properties = Props()
    fake.report = lambda kind, msg: reports.append((set(kind), msg))
    return fake, reports


def _assert_clean_error(obj, before, snap, expected):
    with pytest.raises(RuntimeError) as err:
        run_apply()
    msg = str(err.value)
    assert msg.startswith("Error: "), msg
    assert "Traceback" not in msg and "unexpected error" not in msg, msg
    assert expected in msg, msg
    assert obj.animation_data.action.name == obj.name + "Action"
    assert U.snapshot(obj.animation_data.action) == snap
    assert data_names() == before
    return msg


def _script(tmp_path, name, body):
    path = tmp_path / name
    path.write_text("#!/bin/sh\n" + body + "\n")
    path.chmod(path.stat().st_mode | stat.S_IXUSR)
    return str(path)


def test_bad_binary_paths(eased, tmp_path):
    obj = U.make_object("Err", CASES[24])
    U.select_only(obj)
    snap = U.snapshot(obj.animation_data.action)
    before = data_names()
    prefs = U.addon_prefs()
    prefs.binary_path = str(tmp_path / "no-such-ease-gltf")
    _assert_clean_error(obj, before, snap, "not found")
    # the operator's own return value and report call
    fake, reports = _fake_operator()
    assert eased.operators.EASE_GLTF_OT_apply.execute(fake, bpy.context) == {'CANCELLED'}
    assert len(reports) == 1 and reports[0][0] == {'ERROR'} and "not found" in reports[0][1]

    plain = tmp_path / "not-executable"
    plain.write_text("x")
    prefs.binary_path = str(plain)
    _assert_clean_error(obj, before, snap, "not executable")
    prefs.binary_path = str(tmp_path)
    _assert_clean_error(obj, before, snap, "not found")
    prefs.binary_path = _script(tmp_path, "fails", 'echo "starting" >&2; echo "error: it broke" >&2; exit 1')
    _assert_clean_error(obj, before, snap, "error: it broke")
    prefs.binary_path = _script(tmp_path, "garbage", 'echo "this is not json"; exit 0')
    _assert_clean_error(obj, before, snap, "no readable JSON report")
    prefs.binary_path = _script(tmp_path, "silent", 'exit 3')
    _assert_clean_error(obj, before, snap, "exited with status 3")
    prefs.binary_path = _script(tmp_path, "nooutput", 'echo "{\\"channels\\": []}"; exit 0')
    _assert_clean_error(obj, before, snap, "reported no channel")


def test_tool_stderr_reaches_report(eased, binary, tmp_path):
    obj = U.make_object("Wild", CASES[24])
    U.select_only(obj)
    snap = U.snapshot(obj.animation_data.action)
    before = data_names()
    with pytest.raises(RuntimeError) as err:
        run_apply(accel=0.9)            # outside the model's range: the tool refuses it (exit 2)
    msg = str(err.value)
    assert "Traceback" not in msg
    assert obj.animation_data.action.name == obj.name + "Action"
    assert U.snapshot(obj.animation_data.action) == snap
    assert data_names() == before
    # the same line as the binary prints for that value
    import subprocess
    dummy = tmp_path / "dummy.glb"
    bpy.ops.export_scene.gltf(filepath=str(dummy), export_format='GLB', use_selection=True)
    proc = subprocess.run([binary, str(dummy), "-o", str(tmp_path / "o.glb"), "--accel=0.9"],
                          capture_output=True, text=True)
    assert proc.returncode == 2, proc
    line = eased.core.stderr_line(proc.stderr)
    assert line, proc.stderr
    reported = msg[len("Error: "):].strip()
    assert reported.replace(str(dummy), "<in>") == line.replace(str(dummy), "<in>") or (
        line.split(":")[0] == reported.split(":")[0] and "0.9" in reported), (reported, line)
    # and through execute(): CANCELLED with one ERROR report
    fake, reports = _fake_operator(accel=0.9)
    assert eased.operators.EASE_GLTF_OT_apply.execute(fake, bpy.context) == {'CANCELLED'}
    assert [k for k, _ in reports] == [{'ERROR'}]
    assert reports[0][1] == reported


def _draw_prefs(eased, path):
    calls = []
    U.addon_prefs().binary_path = path
    fake = type("A", (), {"layout": RecordingLayout(calls), "binary_path": path,
                          "bl_rna": U.addon_prefs().bl_rna})()
    eased.prefs.EASE_GLTF_AP_preferences.draw(fake, bpy.context)
    return [(c[1], c[2]) for c in calls if c[0] == "label"]


def test_program_path_is_checked_with_version(eased, binary, tmp_path):
    """The preferences show a green check only for a program that says it is ease-gltf."""
    version = U.binary_model()["version"]
    lines = _draw_prefs(eased, binary)
    assert lines[0] == (f"Using {binary} (ease-gltf {version})", 'CHECKMARK'), lines
    lo, hi = U.binary_model()["accepted_range"]
    assert lines[1][0].startswith(f"Δ from {lo:g} to {hi:g}"), lines
    lines = _draw_prefs(eased, "/bin/ls")
    assert [icon for _t, icon in lines] == ['ERROR'], lines
    assert "'/bin/ls' is not ease-gltf (--version printed 'ls " in lines[0][0], lines
    broken = _script(tmp_path, "broken", 'echo "error: it broke" >&2; exit 1')
    assert _draw_prefs(eased, broken) == [("error: it broke", 'ERROR')]
    assert _draw_prefs(eased, str(tmp_path / "missing"))[0][1] == 'ERROR'
    # an ease-gltf that has no `model` subcommand (older than the add-on): checked, but no model
    old = _script(tmp_path, "old", 'if [ "$1" = --version ]; then echo "ease-gltf 0.0.9"; '
                  'else echo "error: model: no such file" >&2; exit 1; fi')
    lines = _draw_prefs(eased, old)
    assert lines == [(f"Using {old} (ease-gltf 0.0.9)", 'CHECKMARK'),
                     ("its speed model: error: model: no such file", 'ERROR')], lines


def _slider_ranges(eased):
    scene = bpy.types.Scene.bl_rna.properties["ease_gltf"].fixed_type.properties["accel"]
    row = eased.props.EASE_GLTF_PG_subsequence.bl_rna.properties["accel"]
    op = bpy.ops.ease_gltf.apply.get_rna_type().properties["accel"]
    pairs = ((scene.hard_min, scene.hard_max), (row.hard_min, row.hard_max), (op.soft_min, op.soft_max))
    return [tuple(round(x, 6) for x in pair) for pair in pairs]   # float32 limits


def test_sliders_follow_the_programs_model(eased, binary, tmp_path):
    """Another program (another model): the sliders take its range, the label its thresholds;
    the values set stay; back to the real program, its range again."""
    obj = U.make_object("Ranged", CASES[24])
    U.select_only(obj)
    bpy.ops.ease_gltf.refresh_subsequences()
    scene = bpy.context.scene
    scene.ease_gltf.accel = 0.2
    model = {"version": "9.9", "positive_range": [-0.5, 0.45], "accepted_range": [-0.5, 0.4],
             "thresholds": {"ease_in_below": -0.05, "ease_out_above": 0.3}}
    other = _script(tmp_path, "other", 'if [ "$1" = --version ]; then echo "ease-gltf 9.9"; '
                    f"else echo '{json.dumps(model)}'; fi")
    U.addon_prefs().binary_path = other
    assert _slider_ranges(eased) == [(-0.5, 0.4)] * 3
    assert scene.ease_gltf.accel == pytest.approx(0.2)
    assert obj.ease_gltf.subsequences[0].accel == pytest.approx(0.2)
    scene.ease_gltf.accel = 0.9
    assert scene.ease_gltf.accel == pytest.approx(0.4)          # the hard limit is the model's

    def category_label():
        calls = []
        eased.ui.EASE_GLTF_PT_view3d.draw(type("P", (), {"layout": RecordingLayout(calls)})(), bpy.context)
        return [c[1:] for c in calls if c[0] == "label"][:2]

    scene.ease_gltf.accel = 0.25
    assert category_label()[0][0].startswith("even · 24 fps")     # 0.25 < this model's 0.3
    U.addon_prefs().binary_path = binary
    lo, hi = U.binary_model()["accepted_range"]
    assert _slider_ranges(eased) == [(round(lo, 6), round(hi, 6))] * 3
    assert category_label()[0][0].startswith("ease-out · 24 fps")
    # no program: the category is unknown and the panel says why; the range stays the last one
    U.addon_prefs().binary_path = str(tmp_path / "missing")
    first, second = category_label()
    assert first[0].startswith("category unknown") and second[1] == 'ERROR', (first, second)
    assert _slider_ranges(eased) == [(round(lo, 6), round(hi, 6))] * 3
    U.addon_prefs().binary_path = binary


def test_slider_ends_are_accepted_by_the_tool(eased):
    """The slider stops where --accel stops: a value pushed beyond either end eases with the end."""
    obj = U.make_object("Ends", CASES[24])
    U.select_only(obj)
    lo, hi = U.binary_model()["accepted_range"]
    for pushed, end in ((5.0, hi), (-5.0, lo)):
        bpy.context.scene.ease_gltf.accel = pushed
        assert run_apply() == {'FINISHED'}
        (run,) = last_report()["runs"]
        assert f"--accel={end:g}" in run["command"], run["command"]


def test_nothing_selected(eased):
    U.make_object("Unselected", CASES[24])
    U.select_only()
    with pytest.raises(RuntimeError) as err:
        run_apply()
    assert "select the objects" in str(err.value)


def test_fps_base(eased):
    """29.97 fps (fps 30, fps_base 1.001): whole frames stay whole frames."""
    scene = bpy.context.scene
    scene.render.fps = 30
    scene.render.fps_base = 1.001
    obj = U.make_object("Ntsc", CASES[30])
    U.select_only(obj)
    src = obj.animation_data.action
    snap = U.snapshot(src)
    keys = U.key_frames(src, obj)
    before = data_names()
    assert run_apply(accel=0.25) == {'FINISHED'}
    summary = last_report()
    check_eased(obj, src, snap, keys, keys, 30 / 1.001, summary, before)
    assert summary["runs"][0]["report"]["fps"] == pytest.approx(30 / 1.001, rel=1e-6)


def test_parented_object(eased):
    """A child with a parent-inverse matrix: its own location is eased, positions kept."""
    parent = U.make_object("Parent", [(1, (0, 0, 0)), (2, (0, 0, 0))], rotation_keys=False)
    parent.animation_data_clear()
    parent.location = (5, 1, 2)
    parent.rotation_euler = (0.3, 0.2, 0.9)
    parent.scale = (2, 2, 2)
    bpy.context.view_layer.update()
    child = U.make_object("Child", CASES[24])
    child.parent = parent
    child.matrix_parent_inverse = parent.matrix_world.inverted()
    U.select_only(child)
    src = child.animation_data.action
    snap = U.snapshot(src)
    keys = U.key_frames(src, child)
    before = data_names()
    assert run_apply(accel=0.25) == {'FINISHED'}
    check_eased(child, src, snap, keys, keys, 24, last_report(), before)


def test_sampled_export(eased):
    """Keys on different frames per axis and mixed interpolation: the exporter bakes the curve
    (one key per frame); the key-frames still come from Blender's keys (--keys)."""
    obj = U.make_object("Sampled", [(1, (0, 0, 0)), (13, (3, 0, 0)), (25, (3, 3, 0))], 'BEZIER')
    fcs = U.location_fcurves(obj.animation_data.action, obj)
    fcs[0].keyframe_points.insert(19, 3.5)
    fcs[1].keyframe_points[1].interpolation = 'SINE'
    U.select_only(obj)
    src = obj.animation_data.action
    snap = U.snapshot(src)
    keys = U.key_frames(src, obj)
    assert keys == [1, 13, 19, 25]
    before = data_names()
    assert run_apply(accel=0.25) == {'FINISHED'}
    summary = last_report()
    check_eased(obj, src, snap, keys, keys, 24, summary, before)
    subs = summary["objects"][obj.name]["subsequences"]
    assert [s["samples"] for s in subs] == [13, 7, 7]
    assert all(s["category"] == "ease-out" for s in subs)


def test_constant_keys_are_left_alone(eased):
    """CONSTANT location keys export as STEP, which ease-gltf keeps: nothing is eased."""
    obj = U.make_object("Steps", CASES[24], 'CONSTANT')
    U.select_only(obj)
    snap = U.snapshot(obj.animation_data.action)
    before = data_names()
    with pytest.raises(RuntimeError) as err:
        run_apply(accel=0.25)
    msg = str(err.value)
    assert "nothing was eased" in msg and "Steps" in msg and "Traceback" not in msg, msg
    assert U.snapshot(obj.animation_data.action) == snap
    assert data_names() == before

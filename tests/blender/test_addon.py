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
import subprocess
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
    assert act["ease_gltf_source"] == src_action
    # the original action: kept (fake user) and untouched
    assert src_action.name in bpy.data.actions
    assert src_action.use_fake_user
    assert U.snapshot(src_action) == src_snapshot
    # other channels follow τ: at each key-frame they show the source's key pose
    src_fcs = {(fc.data_path, fc.array_index): fc for fc in U.channelbag_fcurves(src_action, obj)}
    for fc in U.channelbag_fcurves(act, obj):
        if fc.data_path != "location":
            old = src_fcs[(fc.data_path, fc.array_index)]
            for k_old, k_new in zip(src_keys, new_keys):
                assert fc.evaluate(k_new) == pytest.approx(old.evaluate(k_old), abs=1e-5)
    assert {c[:3] for c in non_location(U.snapshot(act))} == {c[:3] for c in non_location(src_snapshot)}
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

    def prop_search(self, data, name, search_data, search_prop, **k):
        self._icon(k)
        assert name in data.bl_rna.properties, (data, name)
        assert search_prop in search_data.bl_rna.properties, (search_data, search_prop)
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
    assert {"accel", "use_per_subsequence", "path", "scope", "output", "show_motion_paths"} <= props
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
    assert sum("slow out of the key (accelerating; Blender: Ease In)" in t and "Δ" in t
               for t in labels) == 2, labels
    # the preferences
    calls.clear()
    prefs_fake = type("A", (), {"layout": RecordingLayout(calls),
                                "binary_path": U.addon_prefs().binary_path, "model_path": "",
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
    fake.discard_edits = False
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
    _assert_clean_error(obj, before, snap, "ease-gltf: it broke")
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
    assert reported == eased.core.blender_words(line), (reported, line)
    assert reported.startswith("ease-gltf: the Acceleration: acceleration 0.9 is outside"), reported
    assert "--" not in reported
    # and through execute(): CANCELLED with one ERROR report
    fake, reports = _fake_operator(accel=0.9)
    assert eased.operators.EASE_GLTF_OT_apply.execute(fake, bpy.context) == {'CANCELLED'}
    assert [k for k, _ in reports] == [{'ERROR'}]
    assert reports[0][1] == reported


def _draw_prefs(eased, path):
    calls = []
    U.addon_prefs().binary_path = path
    fake = type("A", (), {"layout": RecordingLayout(calls), "binary_path": path, "model_path": "",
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
    assert category_label()[0][0].startswith(
        "even spacing (constant speed; Blender: Linear) · 24 fps")    # 0.25 < this model's 0.3
    U.addon_prefs().binary_path = binary
    lo, hi = U.binary_model()["accepted_range"]
    assert _slider_ranges(eased) == [(round(lo, 6), round(hi, 6))] * 3
    assert category_label()[0][0].startswith(
        "slow out of the key (accelerating; Blender: Ease In) · 24 fps")
    # no program: the category is unknown and the panel says why; the range stays the last one
    U.addon_prefs().binary_path = str(tmp_path / "missing")
    first, second = category_label()
    assert first[0].startswith("category unknown") and second[1] == 'ERROR', (first, second)
    assert _slider_ranges(eased) == [(round(lo, 6), round(hi, 6))] * 3
    U.addon_prefs().binary_path = binary


def test_a_fitted_model_file_is_what_the_add_on_eases_with(eased, binary, tmp_path):
    """Preferences > Speed Model File: a table `ease-gltf fit` wrote gives the sliders their range
    and every Apply passes it (--model); emptied, the program's own table again."""
    fitted = tmp_path / "studio.json"
    corpus = U.REPO / "tests" / "corpus"
    subprocess.run([binary, "fit", str(corpus / "CesiumMan.glb"), str(corpus / "Fox.glb"), "-o", str(fitted), "-q"],
                   check=True)
    model = json.loads(subprocess.run([binary, "model", "--json", "--model", str(fitted)], capture_output=True,
                                      text=True, check=True).stdout)
    prefs = U.addon_prefs()
    prefs.model_path = str(fitted)
    try:
        lo, hi = model["accepted_range"]
        assert _slider_ranges(eased) == [(round(lo, 6), round(hi, 6))] * 3
        calls = []
        fake = type("A", (), {"layout": RecordingLayout(calls), "binary_path": binary, "model_path": str(fitted),
                              "bl_rna": prefs.bl_rna})()
        eased.prefs.EASE_GLTF_AP_preferences.draw(fake, bpy.context)
        assert (f"Speed model '{model['name']}' from {fitted}", 'CHECKMARK') in [c[1:] for c in calls], calls
        obj = U.make_object("Fitted", CASES[24])
        U.select_only(obj)
        bpy.context.scene.ease_gltf.accel = 0.4
        assert run_apply() == {'FINISHED'}
        (run,) = last_report()["runs"]
        assert f"--model={fitted}" in run["command"]
        for s in last_report()["objects"][obj.name]["subsequences"]:
            assert s["measured_accel"] == pytest.approx(0.4, abs=1e-3)
    finally:
        prefs.model_path = ""
    lo, hi = U.binary_model()["accepted_range"]
    assert _slider_ranges(eased) == [(round(lo, 6), round(hi, 6))] * 3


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


# --- the object's other channels follow its time warp (as the CLI's --warp node) ------------

def _channel(glb, node_name, path):
    """(times, values) of one channel of a node in a .glb ease-gltf wrote."""
    for ai, anim in enumerate(glb.json.get("animations", [])):
        for ci, ch in enumerate(anim["channels"]):
            t = ch["target"]
            if t.get("path") == path and glb.node_name(t.get("node")) == node_name:
                _n, _p, _i, times, values = glb.channel_sampler(ai, ci)
                return times, values
    raise AssertionError(f"no {path} channel for {node_name}")


def _squash_ball(interpolation):
    """A ball bouncing with squash on contact and a spin about Z (keys at 1/13/25/37)."""
    obj = U.make_object("Ball", [(1, (0, 0, 3)), (13, (1, 0, 0)), (25, (2, 0, 3)), (37, (3, 0, 0))],
                        interpolation, rotation_keys=False)
    for f, sz, spin in ((1, 1.0, 0.0), (13, 0.6, 1.2), (25, 1.0, 2.6), (37, 0.6, 3.9)):
        obj.scale = (1 / sz ** 0.5, 1 / sz ** 0.5, sz)
        obj.keyframe_insert("scale", frame=f)
        obj.rotation_euler = (0.0, 0.0, spin)
        obj.keyframe_insert("rotation_euler", frame=f)
    for fc in U.channelbag_fcurves(obj.animation_data.action, obj):
        for kp in fc.keyframe_points:
            kp.interpolation = interpolation
    return obj


@pytest.mark.parametrize("interpolation,tol", [("LINEAR", 2e-6), ("BEZIER", 2e-3)])
def test_scale_and_rotation_follow_the_warp(eased, binary, tmp_path, interpolation, tol):
    """Changed F: squash and spin land on the moved key-frames; at every frame Blender's scale and
    rotation equal what ease-gltf wrote for the same options (LINEAR: to float32; BEZIER: the
    exporter's CUBICSPLINE and Blender's Bezier differ between keys, within `tol`)."""
    Glb = eased.glb.Glb
    from mathutils import Quaternion
    obj = _squash_ball(interpolation)
    U.select_only(obj)
    assert bpy.ops.ease_gltf.refresh_subsequences() == {'FINISHED'}
    settings = obj.ease_gltf
    settings.use_per_subsequence = True
    rows = settings.subsequences
    rows[0].frames, rows[0].accel = 18, 0.3
    rows[1].accel, rows[2].accel = -0.3, 0.3
    src = obj.animation_data.action
    snap = U.snapshot(src)
    summary = eased.engine.apply(bpy.context, [obj], 0.0, binary, keep_dir=str(tmp_path))
    info = summary["objects"]["Ball"]
    assert info["new_key_frames"] == [1, 19, 31, 43] and info["followers"]
    assert U.snapshot(src) == snap
    # the squash is on the contact frames 19 and 43, not 13 / 37
    for f, z, sz in ((19, 0.0, 0.6), (31, 3.0, 1.0), (43, 0.0, 0.6)):
        assert U.location_at(obj, f)[2] == pytest.approx(z, abs=1e-6)
        assert obj.scale[2] == pytest.approx(sz, abs=1e-6), f
    assert U.location_at(obj, 13)[2] > 0.5 and obj.scale[2] > 0.6 + 1e-3
    # the CLI's output for the same run: scale and rotation at every output time
    (run,) = summary["runs"]
    proxy = next(iter(run["objects"]))
    out = Glb(str(tmp_path / "eased_000.glb"))
    t0 = _channel(Glb(str(tmp_path / "keys.glb")), proxy, "translation")[0][0]
    st, sv = _channel(out, proxy, "scale")
    rt, rv = _channel(out, proxy, "rotation")
    assert st == rt and len(st) == 43
    worst = [0.0, 0.0]
    for t, s, q in zip(st, sv, rv):
        frame = 1 + (t - t0) * summary["rate"]
        U.location_at(obj, frame)
        blender_s = tuple(obj.scale)
        cli_s = (s[0], s[2], s[1])                       # glTF Y-up -> Blender Z-up
        worst[0] = max(worst[0], max(abs(a - b) for a, b in zip(blender_s, cli_s)))
        cli_q = Quaternion((q[3], q[0], -q[2], q[1]))
        angle = obj.rotation_euler.to_quaternion().rotation_difference(cli_q).angle
        worst[1] = max(worst[1], min(angle, 2 * math.pi - angle))   # q and -q: one rotation
    print(f"{interpolation}: largest |scale - CLI| {worst[0]:.2e}, rotation {worst[1]:.2e} rad")
    assert worst[0] <= tol, worst
    if interpolation == "LINEAR":
        assert worst[1] <= tol, worst
    # Euler Bezier keys: the exporter's CUBICSPLINE quaternions are not Blender's Euler curve
    # (2.7 rad apart here), so the rotation is checked against the source's Euler at τ(h)
    (warp,) = run["report"]["warps"]
    tau = eased.core.Warp("Ball", warp["times"], warp["source_times"], t0, summary["rate"],
                          info["new_key_frames"])
    tmap = eased.core.TimeMap(info["key_frames"], info["new_key_frames"])
    src_rot = [fc for fc in U.channelbag_fcurves(src, obj) if fc.data_path == "rotation_euler"]
    for h, u in zip(tau.frames, tau.source):
        U.location_at(obj, h)
        assert obj.rotation_euler[2] == pytest.approx(src_rot[2].evaluate(tmap.inverse(u)), abs=1e-6)


# --- characters: a driver bone's time warp retimes every bone ------------------------------

HEAD_TOL = 2e-5      # world head positions: Blender's eased pose vs ease-gltf's output imported


def _compare_with_cli(eased, binary, tmp_path, arm, accel, frames_of, between_keys=False):
    """Apply on a rig; then Blender's pose at every whole frame of the eased range equals
    ease-gltf's output for the same run imported with Blender's glTF importer. Returns
    (summary, largest head error, frames compared[, the source's own Blender-vs-glTF difference
    between whole frames])."""
    src = arm.animation_data.action
    snap = U.snapshot(src)
    before = data_names()
    summary = eased.engine.apply(bpy.context, [arm], accel, binary, keep_dir=str(tmp_path))
    info = summary["objects"][arm.name]
    assert U.snapshot(src) == snap
    assert arm.animation_data.action["ease_gltf_source"] == src
    after = data_names()
    assert {k: v - before[k] for k, v in after.items() if v - before[k]} == {
        "actions": {src.name + ".eased"}}
    lo, hi = info["new_key_frames"][0], info["new_key_frames"][-1]
    frames = frames_of(lo, hi)
    ours = {f: U.bone_heads(arm, f) for f in frames}
    # key poses: at each key-frame the eased pose is the source's pose at the old key-frame
    eased_action = arm.animation_data.action
    for k_old, k_new in zip(info["speed_key_frames"], info["new_speed_key_frames"]):
        arm.animation_data.action = src
        old_pose = U.bone_heads(arm, k_old)
        arm.animation_data.action = eased_action
        new_pose = U.bone_heads(arm, k_new)
        for name, p in old_pose.items():
            assert new_pose[name] == pytest.approx(p, abs=HEAD_TOL), (name, k_old, k_new)
    imported = U.import_glb(tmp_path / "rig_000_eased.glb", set(ours[frames[0]]))
    assert set(imported) == set(ours[frames[0]])
    worst = 0.0
    offset = info["export_offset"]       # the file's frames: shifted when keys come before 0
    for f in frames:
        theirs = U.node_positions(imported, f + offset)
        for name, p in ours[f].items():
            worst = max(worst, max(abs(a - b) for a, b in zip(p, theirs[name])))
    if between_keys:
        # Blender's quaternion F-curves lerp per component between keys, glTF slerps: the source
        # with its rotations resampled by slerp (16 per frame), evaluated at τ(h), must be
        # ease-gltf's output at h, and the eased pose at h the source's at τ(h)
        (run,) = summary["runs"]
        (w,) = run["report"]["warps"]
        t0 = _channel(eased.glb.Glb(str(tmp_path / "rig_000.glb")), info["driver"], "translation")[0][0]
        tau = eased.core.Warp(arm.name, w["times"], w["source_times"], t0, summary["rate"],
                              info["new_key_frames"])
        slerped = _slerp_copy(src, arm)
        gltf_like, own = 0.0, 0.0
        for h, u in zip(tau.frames, tau.source):
            if not (frames[0] <= h <= frames[-1]) or h != round(h):
                continue
            arm.animation_data.action = slerped
            a = U.bone_heads(arm, u)
            arm.animation_data.action = src
            b = U.bone_heads(arm, u)
            theirs = U.node_positions(imported, h + offset)
            gltf_like = max(gltf_like, max(max(abs(x - y) for x, y in zip(p, theirs[n])) for n, p in a.items()))
            own = max(own, max(max(abs(x - y) for x, y in zip(p, ours[h][n])) for n, p in b.items()))
        arm.animation_data.action = eased_action
        bpy.data.actions.remove(slerped)
        return summary, worst, len(frames), (gltf_like, own)
    return summary, worst, len(frames)


def _slerp_copy(action, arm):
    """A copy of an action whose quaternion keys are resampled 16 times per frame by slerp
    (Blender then interpolates them as glTF does, to ~θ³/16³)."""
    from mathutils import Quaternion
    cp = action.copy()
    groups = {}
    for fc in U.channelbag_fcurves(cp, arm):
        if fc.data_path.endswith("rotation_quaternion"):
            groups.setdefault(fc.data_path, [None] * 4)[fc.array_index] = fc
    for g in groups.values():
        if None in g:
            continue
        keys = sorted({kp.co[0] for fc in g for kp in fc.keyframe_points})
        qs = [Quaternion([fc.evaluate(f) for fc in g]) for f in keys]
        out = []
        for (f0, q0), (f1, q1) in zip(zip(keys, qs), zip(keys[1:], qs[1:])):
            if q0.dot(q1) < 0:
                q1 = -q1                       # the shorter arc, as glTF's slerp
            out += [(f0 + (f1 - f0) * j / 16, q0.slerp(q1, j / 16)) for j in range(16)]
        out.append((keys[-1], qs[-1]))
        for i, fc in enumerate(g):
            pts = fc.keyframe_points
            pts.clear()
            pts.add(len(out))
            pts.foreach_set("co", [x for f, q in out for x in (f, q[i])])
            for kp in pts:
                kp.interpolation = 'LINEAR'
            fc.update()
    return cp


def _whole_frames(lo, hi):
    return list(range(math.ceil(lo), math.floor(hi) + 1))


@pytest.mark.parametrize("space", ["LOCAL", "WORLD"])
def test_rig_built_in_bpy(eased, binary, tmp_path, space):
    arm = U.make_rig()
    U.select_only(arm)
    settings = arm.ease_gltf
    settings.space = space
    if space == "WORLD":
        settings.driver_bone = "Arm"      # a hand: moved by its parents only
    assert eased.engine.driver_bone(arm) == (("Arm", True) if space == "WORLD" else ("Hips", False))
    assert bpy.ops.ease_gltf.refresh_subsequences() == {'FINISHED'}
    settings.use_per_subsequence = True
    rows = settings.subsequences
    if space == "LOCAL":
        assert [r.start for r in rows] == [1, 13, 25]
        rows[0].frames = 18              # the first bounce takes longer: every bone follows
    for r, a in zip(rows, (0.3, -0.3, 0.25, 0.0)):
        r.accel = a
    summary, worst, n = _compare_with_cli(eased, binary, tmp_path, arm, 0.0, _whole_frames)
    info = summary["objects"]["Rig"]
    (run,) = summary["runs"]
    cmd = run["command"]
    assert f"--driver={info['driver']}" in cmd and f"--space={space.lower()}" in cmd
    if space == "LOCAL":
        assert info["new_key_frames"] == [1, 19, 31, 43]
        assert [s["category"] for s in info["subsequences"]] == ["ease-out", "ease-in", "ease-out"]
    print(f"rig {space}: {n} frames, largest bone-head difference from ease-gltf's output {worst:.2e}")
    assert worst <= HEAD_TOL


@pytest.mark.parametrize("name,driver", [("CesiumMan", None), ("Fox", "b_Hip_01"),
                                         ("RiggedFigure", None)])
def test_imported_character(eased, binary, tmp_path, name, driver):
    """A corpus character imported with Blender's importer, eased with the panel's defaults
    (the automatic driver; keys on every frame: ease-gltf finds the key-frames)."""
    arms = U.import_armatures(U.REPO / "tests" / "corpus" / f"{name}.glb")
    arm = arms[0]
    U.select_only(arm)
    picked, _ = eased.engine.driver_bone(arm)
    if driver:
        assert picked == driver
    summary, worst, n, (gltf_like, own) = _compare_with_cli(eased, binary, tmp_path, arm, 0.3,
                                                            _whole_frames, between_keys=True)
    info = summary["objects"][arm.name]
    print(f"{name}: driver {info['driver']}, {len(info['subsequences'])} subsequences, {n} frames; "
          f"largest bone-head difference: eased vs ease-gltf's output {worst:.2e}, the source "
          f"slerped at τ vs that output {gltf_like:.2e}, eased vs the source at τ {own:.2e}")
    assert info["subsequences"]
    extent = max(abs(x) for f in range(int(info["new_key_frames"][0]), int(info["new_key_frames"][-1]) + 1)
                 for p in U.bone_heads(arm, f).values() for x in p)
    tol = HEAD_TOL + 2e-6 * extent        # float32 through the bone chains (Fox: ~45 units)
    assert gltf_like <= tol and own <= tol, (gltf_like, own, tol)


def test_panel_for_a_rig(eased):
    """An armature: the driver bone (its automatic choice named) and the space are in the panel."""
    arm = U.make_rig()
    U.select_only(arm)
    calls = []
    eased.ui.EASE_GLTF_PT_view3d.draw(type("P", (), {"layout": RecordingLayout(calls)})(), bpy.context)
    props = [c[1] for c in calls if c[0] == "prop"]
    assert "driver_bone" in props and "space" in props
    assert ("label", "Automatic: Hips", 'INFO') in calls, calls
    arm.ease_gltf.driver_bone = "Nope"
    with pytest.raises(RuntimeError) as err:
        run_apply()
    assert "'Nope' is not a bone" in str(err.value)


# --- safe and in Blender's words -----------------------------------------------------------

def test_frames_before_zero(eased):
    """Keys before frame 0 are shifted for the export (glTF has no negative time) and back."""
    keys = [(-10, (0.0, 0.0, 0.0)), (2, (2.0, 1.0, 0.0)), (14, (2.0, 3.0, 1.0))]
    obj = U.make_object("Early", keys)
    U.select_only(obj)
    src = obj.animation_data.action
    snap = U.snapshot(src)
    before = data_names()
    assert run_apply(accel=0.25) == {'FINISHED'}
    check_eased(obj, src, snap, [-10, 2, 14], [-10, 2, 14], 24, last_report(), before)
    cmd = last_report()["runs"][0]["command"]
    assert "--keys=0.0,0.5,1.0" in cmd, cmd          # shifted by 10 frames for the file


def test_rig_before_zero(eased, binary, tmp_path):
    arm = U.make_rig()
    for fc in U.channelbag_fcurves(arm.animation_data.action, arm):
        for kp in fc.keyframe_points:
            kp.co[0] -= 20
            kp.handle_left[0] -= 20
            kp.handle_right[0] -= 20
    U.select_only(arm)
    summary, worst, n = _compare_with_cli(eased, binary, tmp_path, arm, 0.3, _whole_frames)
    assert summary["objects"]["Rig"]["new_key_frames"] == [-19, -7, 5, 17]
    assert summary["objects"]["Rig"]["export_offset"] == 19
    assert worst <= HEAD_TOL


def test_constant_key_among_linear_is_refused(eased):
    obj = U.make_object("Hold", CASES[24])
    for fc in U.location_fcurves(obj.animation_data.action, obj):
        fc.keyframe_points[1].interpolation = 'CONSTANT'
    U.select_only(obj)
    snap = U.snapshot(obj.animation_data.action)
    before = data_names()
    msg = _assert_clean_error(obj, before, snap, "Constant (stepped) key at frame 13.5")
    assert "--" not in msg and "STEP" not in msg


def test_edits_on_the_eased_action_are_not_thrown_away(eased):
    obj = U.make_object("Edited", CASES[24])
    U.select_only(obj)
    src = obj.animation_data.action
    assert run_apply(accel=0.25) == {'FINISHED'}
    eased_action = obj.animation_data.action
    # renaming either action keeps the link (an ID pointer, not a name)
    src.name = "Walk"
    eased_action.name = "Walk (my eased)"
    assert run_apply(accel=-0.2) == {'FINISHED'}
    eased_action = obj.animation_data.action
    assert eased_action["ease_gltf_source"] == src and eased_action.name == "Walk.eased"
    assert "Walk (my eased)" not in bpy.data.actions
    # an animator keys a correction on the eased action
    obj.location = (5, 5, 5)
    obj.keyframe_insert("location", frame=20)
    edited = U.snapshot(eased_action)
    for op in (run_apply, lambda: bpy.ops.ease_gltf.restore('EXEC_DEFAULT')):
        with pytest.raises(RuntimeError) as err:
            op()
        msg = str(err.value)
        assert "'Walk.eased' was edited after easing" in msg and "--" not in msg, msg
        assert obj.animation_data.action == eased_action and U.snapshot(eased_action) == edited
    # confirmed (Discard Edits): Restore puts the renamed source back
    assert bpy.ops.ease_gltf.restore('EXEC_DEFAULT', discard_edits=True) == {'FINISHED'}
    assert obj.animation_data.action == src and "Walk.eased" not in bpy.data.actions


def test_messages_speak_blender(eased):
    """The tool's warnings and errors without command-line flags, temporary paths, proxies."""
    words = eased.core.blender_words
    leap = ("animation Animation / ease_gltf_proxy_000: τ covers 11.1 steps of the input in the "
            "output step at 0.542 s: the trajectory pauses ... a speed key-frame there (--keys) avoids it")
    line = words(leap, {"ease_gltf_proxy_000": "Ball"}, lambda t: 1 + t * 24)
    assert line.startswith("'Ball': the motion pauses or crawls near frame 14") and "--" not in line
    short = ("animation 0 sampler 0: 3 of 4 subsequences have no frame between their key-frames "
             "(keys one frame apart, as in a baked animation): easing cannot act there; choose "
             "speed key-frames with --keys T1,T2,...")
    assert "--" not in words(short) and "3 of 4 subsequences" in words(short)
    err = words("error: /tmp/ease_gltf_x/keys.glb: --driver: no node named 'Hips'")
    assert err == "ease-gltf: the driver bone: no node named 'Hips'", err
    # the engine passes the run's warnings through it (proxy -> object, seconds -> frames)
    src = Path(eased.engine.__file__).read_text()
    assert "core.blender_words(w, names, frame_of" in src


def test_nothing_temporary_left_behind(eased):
    import tempfile
    tmp = Path(tempfile.gettempdir())
    before_dirs = {p.name for p in tmp.glob("ease_gltf_*")}
    obj = U.make_object("Clean", CASES[24])
    arm = U.make_rig()
    U.select_only(obj, arm)
    before = data_names()
    assert run_apply(accel=0.2) == {'FINISHED'}
    after = data_names()
    new = {k: v - before[k] for k, v in after.items() if v - before[k]}
    assert new == {"actions": {"CleanAction.eased", arm.animation_data.action.name}}, new
    assert {p.name for p in tmp.glob("ease_gltf_*")} == before_dirs
    assert [s.name for s in bpy.data.scenes] == [bpy.context.scene.name]


def test_rig_without_location_keys_says_what_to_do(eased):
    arm = U.make_rig()
    for fc in list(U.channelbag_fcurves(arm.animation_data.action, arm)):
        if fc.data_path.endswith(".location"):
            fc.id_data.layers[0].strips[0].channelbag(arm.animation_data.action_slot).fcurves.remove(fc)
    U.select_only(arm)
    snap = U.snapshot(arm.animation_data.action)
    with pytest.raises(RuntimeError) as err:
        run_apply(accel=0.2)
    msg = str(err.value)
    assert "no bone has location keys" in msg and "key the hips or root bone's location" in msg, msg
    assert "--" not in msg and U.snapshot(arm.animation_data.action) == snap
    # in world space a hand moved by its parents can drive the timing
    arm.ease_gltf.space = 'WORLD'
    arm.ease_gltf.driver_bone = "Arm"
    assert run_apply(accel=0.2) == {'FINISHED'}
    assert last_report()["objects"]["Rig"]["driver"] == "Arm"


# --- scope and seeing the spacing ----------------------------------------------------------

SCOPE_KEYS = [(1, (0, 0, 0)), (13, (2, 0, 0)), (25, (2, 2, 0)), (37, (0, 2, 1)), (49, (0, 0, 0))]


def _outside_unchanged(obj, src, frames):
    eased_action = obj.animation_data.action
    ours = [U.location_at(obj, f) for f in frames]
    rot = []
    for f in frames:
        U.location_at(obj, f)
        rot.append(tuple(obj.rotation_euler))
    theirs = U.evaluate_action(obj, src, frames)
    obj.animation_data.action = src
    src_rot = []
    for f in frames:
        U.location_at(obj, f)
        src_rot.append(tuple(obj.rotation_euler))
    obj.animation_data.action = eased_action
    for a, b in zip(ours + rot, theirs + src_rot):
        assert a == pytest.approx(b, abs=1e-6)


@pytest.mark.parametrize("scope", ["RANGE", "SELECTED"])
def test_scope(eased, scope):
    scene = bpy.context.scene
    obj = U.make_object("Scoped", SCOPE_KEYS)
    U.select_only(obj)
    src = obj.animation_data.action
    snap = U.snapshot(src)
    scene.ease_gltf.scope = scope
    if scope == "RANGE":
        scene.use_preview_range = True
        scene.frame_preview_start, scene.frame_preview_end = 13, 37
    else:
        for fc in U.channelbag_fcurves(src, obj):
            for kp in fc.keyframe_points:
                kp.select_control_point = kp.co[0] in (13, 37)
    assert run_apply(accel=0.3) == {'FINISHED'}
    summary = last_report()
    info = summary["objects"]["Scoped"]
    assert info["key_frames"] == [13, 25, 37]
    assert [s["category"] for s in info["subsequences"]] == ["ease-out", "ease-out"]
    assert U.snapshot(src) == snap
    # outside the scope: location and rotation as they were
    _outside_unchanged(obj, src, [1, 4.5, 7, 12, 38, 44, 49])
    # inside: eased (spacing changed), key poses kept, Δ measured in Blender as reported
    frames = list(range(13, 38))
    positions = [U.location_at(obj, f) for f in frames]
    measured = U.subsequence_measures(frames, positions, [13, 25, 37], 24)
    for m, s in zip(measured, info["subsequences"]):
        assert m == pytest.approx(s["measured_accel"], abs=DELTA_TOL)
    assert U.location_at(obj, 25) == pytest.approx((2, 2, 0), abs=1e-6)


def test_scope_on_a_rig(eased, binary, tmp_path):
    scene = bpy.context.scene
    arm = U.make_rig()
    U.select_only(arm)
    scene.ease_gltf.scope = 'RANGE'
    scene.use_preview_range = True
    scene.frame_preview_start, scene.frame_preview_end = 13, 37
    src = arm.animation_data.action
    summary, worst, n = _compare_with_cli(eased, binary, tmp_path, arm, 0.3,
                                          lambda lo, hi: list(range(13, 38)))
    assert summary["objects"]["Rig"]["key_frames"] == [13, 25, 37]
    assert worst <= HEAD_TOL
    eased_action = arm.animation_data.action
    outside = [1, 5, 9, 12]
    ours = [U.bone_heads(arm, f) for f in outside]
    arm.animation_data.action = src
    theirs = [U.bone_heads(arm, f) for f in outside]
    arm.animation_data.action = eased_action
    for a, b in zip(ours, theirs):
        for name in a:
            assert a[name] == pytest.approx(b[name], abs=1e-6)


def test_motion_paths_show_the_spacing(eased):
    scene = bpy.context.scene
    obj = U.make_object("Pathed", CASES[24])
    arm = U.make_rig()
    U.select_only(obj, arm)
    assert scene.ease_gltf.show_motion_paths
    assert run_apply(accel=0.3) == {'FINISHED'}
    assert obj.motion_path is not None and len(obj.motion_path.points) == 45
    assert obj.animation_visualization.motion_path.show_frame_numbers
    hips = arm.pose.bones["Hips"]
    assert hips.motion_path is not None and len(hips.motion_path.points) == 37
    # the path's dots are the eased positions
    assert tuple(obj.motion_path.points[10].co) == pytest.approx(U.location_at(obj, 11), abs=1e-5)


# --- refinable output ----------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["object", "rig"])
def test_bezier_output_reproduces_the_baked_result(eased, kind):
    """Keys: Bezier at Key-Frames: a few keys per channel (the key-frames, more where needed),
    every frame within 1e-3 of the channel's range of the baked result, and the measured Δ."""
    scene = bpy.context.scene
    obj = _squash_ball("BEZIER") if kind == "object" else U.make_rig()
    U.select_only(obj)
    scene.ease_gltf.accel = 0.3

    def per_frame():
        out = []
        for f in range(1, 38):
            U.location_at(obj, f)
            if kind == "object":
                out.append(tuple(obj.location) + tuple(obj.scale) + tuple(obj.rotation_euler))
            else:
                out.append(tuple(x for p in U.bone_heads(obj, f).values() for x in p))
        return out

    assert run_apply() == {'FINISHED'}
    baked = per_frame()
    baked_counts = {(fc.data_path, fc.array_index): len(fc.keyframe_points)
                    for fc in U.channelbag_fcurves(obj.animation_data.action, obj)}
    scene.ease_gltf.output = 'BEZIER'
    assert run_apply() == {'FINISHED'}
    info = last_report()["objects"][obj.name]
    assert info["output"] == "bezier"
    fcs = U.channelbag_fcurves(obj.animation_data.action, obj)
    moving = [fc for fc in fcs if baked_counts[(fc.data_path, fc.array_index)] > 5]
    assert moving
    for fc in moving:
        frames = [kp.co[0] for kp in fc.keyframe_points]
        assert {1.0, 13.0, 25.0, 37.0} <= set(frames), frames
        assert len(frames) <= 12 and all(kp.interpolation == 'BEZIER' for kp in fc.keyframe_points[:-1])
    now = per_frame()
    extent = max(1.0, max(max(abs(x) for x in row) for row in baked))
    worst = max(abs(a - b) for r0, r1 in zip(baked, now) for a, b in zip(r0, r1))
    print(f"{kind}: {sum(len(fc.keyframe_points) for fc in moving)} Bezier keys on {len(moving)} channels "
          f"(baked: {sum(baked_counts[(fc.data_path, fc.array_index)] for fc in moving)}), "
          f"largest difference {worst:.2e}")
    assert worst <= 1e-3 * extent * 3     # channels' tolerances compose through the bone chain
    if kind == "object":
        frames = list(range(1, 38))
        positions = [U.location_at(obj, f) for f in frames]
        measured = U.subsequence_measures(frames, positions, [1, 13, 25, 37], 24)
        for m, s in zip(measured, info["subsequences"]):
            assert m == pytest.approx(s["measured_accel"], abs=5e-3), (measured, info["subsequences"])


# --- live preview --------------------------------------------------------------------------

def _modal_driver(eased, objects):
    """The Ease Interactively operator's modal() driven with fake events (a modal handler needs a
    window): returns (send(event type, x, value), the fake operator)."""
    from types import SimpleNamespace
    op_cls = eased.operators.EASE_GLTF_OT_interactive
    model, _ = eased.engine.current_model()
    op = SimpleNamespace(_preview=eased.engine.Preview(bpy.context, objects), _model=model,
                         _range=model.accepted_range, _x0=100, _a0=bpy.context.scene.ease_gltf.accel)
    op._show = lambda c, a: op_cls._show(op, c, a)
    op._end = lambda c: op_cls._end(op, c)

    def send(kind, x=100, value='NOTHING'):
        return op_cls.modal(op, bpy.context, SimpleNamespace(type=kind, value=value, mouse_x=x))
    return send, op


def test_interactive_drag_previews_and_cancel_puts_back(eased):
    obj = U.make_object("Dragged", CASES[24])
    U.select_only(obj)
    assert run_apply(accel=0.1) == {'FINISHED'}          # an earlier eased action
    earlier = obj.animation_data.action
    earlier_keys = U.snapshot(earlier)
    before = data_names()
    bpy.context.scene.ease_gltf.accel = 0.2
    send, op = _modal_driver(eased, [obj])
    lo, hi = U.binary_model()["accepted_range"]
    a0 = op._a0                                          # the slider's float32 0.2
    for x, expected in ((160, a0 + 60 * (hi - lo) / 600), (40, a0 - 60 * (hi - lo) / 600)):
        assert send('MOUSEMOVE', x) == {'RUNNING_MODAL'}
        assert op._preview.last == pytest.approx(round(expected, 3))
        subs = last_report()["objects"]["Dragged"]["subsequences"]
        assert all(s["accel"] == pytest.approx(round(expected, 3)) for s in subs)
        assert obj.animation_data.action != earlier
    assert send('ESC', value='PRESS') == {'CANCELLED'}
    assert obj.animation_data.action == earlier and U.snapshot(earlier) == earlier_keys
    assert data_names() == before
    assert bpy.context.scene.ease_gltf.accel == pytest.approx(0.2)


def test_interactive_drag_applies_on_click(eased):
    obj = U.make_object("Clicked", CASES[24])
    U.select_only(obj)
    src = obj.animation_data.action
    bpy.context.scene.ease_gltf.accel = 0.0
    send, op = _modal_driver(eased, [obj])
    send('MOUSEMOVE', 200)
    send('MOUSEMOVE', 244)
    assert send('LEFTMOUSE', 244, 'PRESS') == {'FINISHED'}
    accel = op._preview.last
    assert accel > 0.1 and bpy.context.scene.ease_gltf.accel == pytest.approx(accel)
    act = obj.animation_data.action
    assert act["ease_gltf_source"] == src and act.name == src.name + ".eased"
    assert [a.name for a in bpy.data.actions] == sorted([src.name, act.name])
    assert hasattr(bpy.ops.ease_gltf, "interactive")


def test_panel_says_when_the_automatic_driver_is_not_the_root(eased):
    """RiggedFigure walks in place: its torso's location keys stand still, an arm's move."""
    (arm,) = U.import_armatures(U.REPO / "tests" / "corpus" / "RiggedFigure.glb")
    U.select_only(arm)
    calls = []
    eased.ui.EASE_GLTF_PT_view3d.draw(type("P", (), {"layout": RecordingLayout(calls)})(), bpy.context)
    auto = [c[1] for c in calls if c[0] == "label" and c[1].startswith("Automatic: ")]
    assert auto == ["Automatic: arm_joint_L_1 (the bones above it do not move: pick the driver)"], auto


def test_live_preview_slider(eased):
    scene = bpy.context.scene
    obj = U.make_object("Live", CASES[24])
    U.select_only(obj)
    src = obj.animation_data.action
    scene.ease_gltf.accel = 0.3                    # off: nothing happens
    assert obj.animation_data.action == src
    scene.ease_gltf.live_preview = True
    for a in (0.3, -0.25):
        scene.ease_gltf.accel = a
        subs = last_report()["objects"]["Live"]["subsequences"]
        assert all(s["accel"] == pytest.approx(a) for s in subs)
        assert obj.animation_data.action["ease_gltf_source"] == src
    assert [a.name for a in bpy.data.actions] == [src.name, src.name + ".eased"]
    # an edit on the eased action: the slider does not replace it, the panel says why
    obj.location = (5, 5, 5)
    obj.keyframe_insert("location", frame=20)
    edited = U.snapshot(obj.animation_data.action)
    scene.ease_gltf.accel = 0.1
    assert U.snapshot(obj.animation_data.action) == edited
    assert "was edited after easing" in bpy.context.window_manager.ease_gltf_live_message
    scene.ease_gltf.live_preview = False


def test_selecting_the_characters_mesh_points_to_its_armature(eased):
    arm = U.make_rig()
    mesh = U.make_object("Body", [(1, (0, 0, 0)), (2, (0, 0, 0))], rotation_keys=False)
    mesh.animation_data_clear()
    mesh.parent = arm
    mod = mesh.modifiers.new("Armature", 'ARMATURE')
    mod.object = arm
    U.select_only(mesh)
    with pytest.raises(RuntimeError) as err:
        run_apply(accel=0.2)
    assert "select 'Rig'" in str(err.value), str(err.value)


# --- objects keyed with rotation only (issue 19) ---------------------------------------------

ROT_ACCEL = 0.3
ROT_TOL = 1e-5           # rad: Blender's orientation vs the CLI's file, key orientations

# (object, rotation mode, [(frame, rotation_euler in degrees)]): a door swings open, overshoots,
# closes; a camera pans (Euler keys converted, for the quaternion-keyed one)
ROT_CASES = [
    ("Door", 'XYZ', [(1, (0, 0, 0)), (25, (0, 0, 95)), (37, (0, 0, 80)), (61, (0, 0, 0))]),
    ("Pan", 'QUATERNION', [(1, (80, 0, -30)), (31, (80, 0, 40)), (49, (75, 5, 60)), (73, (85, 0, 10))]),
    ("Turret", 'ZXY', [(1, (0, 0, 0)), (25, (0, 0, 200)), (49, (10, 0, 420))]),   # spins past 360°
]


def _rotation_only(name, mode, keys):
    from mathutils import Euler
    data = bpy.data.cameras.new(name) if mode == 'QUATERNION' else None
    obj = bpy.data.objects.new(name, data)
    bpy.context.scene.collection.objects.link(obj)
    obj.rotation_mode = mode
    prev = None
    for frame, deg in keys:
        e = Euler([math.radians(d) for d in deg], 'XYZ')
        if mode == 'QUATERNION':
            q = e.to_quaternion()
            if prev is not None and q.dot(prev) < 0:
                q.negate()
            obj.rotation_quaternion = prev = q
            obj.keyframe_insert("rotation_quaternion", frame=frame)
        else:
            obj.rotation_euler = e
            obj.keyframe_insert("rotation_euler", frame=frame)
    assert {fc.data_path for fc in U.channelbag_fcurves(obj.animation_data.action, obj)} == \
        {"rotation_quaternion" if mode == 'QUATERNION' else "rotation_euler"}
    return obj


def _orientation(obj, frame=None):
    """The object's own rotation as a unit quaternion (at a frame: evaluated there)."""
    if frame is not None:
        U.location_at(obj, frame)
    if obj.rotation_mode == 'QUATERNION':
        return obj.rotation_quaternion.normalized()
    return obj.rotation_euler.to_quaternion()


def _angle(a, b):
    """Rotation angle between two quaternions in float64 (q and -q: one rotation), by
    4 atan2(|a - b|, |a + b|) of the unit quaternions: accurate near 0, where 2 acos(w) of
    mathutils' float32 is not (its resolution there is ~7e-4 rad)."""
    a = [float(x) for x in a]
    b = [float(x) for x in b]
    na, nb = math.sqrt(sum(x * x for x in a)), math.sqrt(sum(x * x for x in b))
    a, b = [x / na for x in a], [x / nb for x in b]
    if sum(x * y for x, y in zip(a, b)) < 0:
        b = [-x for x in b]
    diff = math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b)))
    total = math.sqrt(sum((x + y) ** 2 for x, y in zip(a, b)))
    return 4.0 * math.atan2(diff, total)


def _rotation_keys(action, obj):
    return sorted({kp.co[0] for fc in U.channelbag_fcurves(action, obj)
                   if fc.data_path.startswith("rotation") for kp in fc.keyframe_points})


@pytest.mark.parametrize("name,mode,keys", ROT_CASES, ids=[c[0] for c in ROT_CASES])
def test_rotation_only_object_is_eased_along_its_rotation(eased, binary, tmp_path, name, mode, keys):
    """Apply with Δ 0.3 on an object keyed with rotation only: its rotation keys are the
    key-frames, the run eases the rotation (--path rotation); at every frame Blender's
    orientation equals what ease-gltf writes for the exported file and the same command, key
    orientations are exact, the angle along the path never goes back, the measured Δ (Blender's
    angle steps and the report) is 0.3; the result stays in the object's rotation mode."""
    from mathutils import Quaternion
    Glb = eased.glb.Glb
    obj = _rotation_only(name, mode, keys)
    U.select_only(obj)
    src = obj.animation_data.action
    snap = U.snapshot(src)
    key_frames = [float(k) for k, _ in keys]
    src_q = [_orientation(obj, k) for k in key_frames]
    before = data_names()
    summary = eased.engine.apply(bpy.context, [obj], ROT_ACCEL, binary, keep_dir=str(tmp_path))
    assert U.snapshot(src) == snap
    info = summary["objects"][name]
    assert info["key_frames"] == key_frames and info["followers"]
    (run,) = summary["runs"]
    assert "--path=rotation" in run["command"], run["command"]
    act = obj.animation_data.action
    assert act.name == src.name + ".eased"
    want_path = "rotation_quaternion" if mode == 'QUATERNION' else "rotation_euler"
    assert {fc.data_path for fc in U.channelbag_fcurves(act, obj)} == {want_path}
    after = data_names()
    assert {k: v - before[k] for k, v in after.items()} == {
        k: ({act.name} if k == "actions" else set()) for k in after}
    # the panel's last result: the path and the measured Δ of each subsequence
    assert info["path"] == want_path
    calls = []
    eased.ui.EASE_GLTF_PT_view3d.draw(type("P", (), {"layout": RecordingLayout(calls)})(), bpy.context)
    labels = [c[1] for c in calls if c[0] == "label"]
    assert any(t.startswith("Eased along its rotation") for t in labels), labels
    assert sum("Δ +0.3" in t for t in labels) == len(keys) - 1, labels
    subs = info["subsequences"]
    assert len(subs) == len(keys) - 1
    for s in subs:
        assert s["measured_accel"] == pytest.approx(ROT_ACCEL, abs=0.01), subs
    # the CLI's own output for the same file and command
    cmd = list(run["command"])
    cli_out = tmp_path / "cli.glb"
    cmd[1], cmd[cmd.index("-o") + 1] = str(tmp_path / "keys.glb"), str(cli_out)   # the kept copy
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["channels"] == run["report"]["channels"]
    proxy = next(iter(run["objects"]))
    t0 = _channel(Glb(str(tmp_path / "keys.glb")), proxy, "rotation")[0][0]
    times, values = _read_channel(cli_out, proxy, "rotation")    # an independent reader
    frames, worst = [], 0.0
    for t, q in zip(times, values):
        frame = key_frames[0] + (t - t0) * summary["rate"]
        frames.append(frame)
        worst = max(worst, _angle(_orientation(obj, frame), Quaternion((q[3], q[0], -q[2], q[1]))))
    print(f"{name}: largest angle Blender - CLI {worst:.2e} rad over {len(frames)} frames")
    assert worst <= ROT_TOL, worst
    assert frames[0] == pytest.approx(key_frames[0], abs=1e-4)
    assert frames[-1] == pytest.approx(key_frames[-1], abs=1e-4)
    # key orientations exact
    for k, q in zip(key_frames, src_q):
        assert _angle(_orientation(obj, k), q) <= ROT_TOL, k
    # Euler kept continuous: the door's Z goes 0 -> 95° -> 80° -> 0, the turret's to 420°,
    # without a 360° flip; at the keys the Euler angles are the keyed ones
    eased_q = [_orientation(obj, f) for f in frames]
    if mode != 'QUATERNION':
        zs = []
        for f in frames:
            U.location_at(obj, f)
            zs.append(math.degrees(obj.rotation_euler[2]))
        assert max(abs(b - a) for a, b in zip(zs, zs[1:])) < 20, zs
        for k, deg in keys:
            U.location_at(obj, k)
            assert [math.degrees(a) for a in obj.rotation_euler] == pytest.approx(deg, abs=1e-3), k
    # never backwards: along each subsequence the eased orientation's place on the source path
    # (the nearest of the source's orientations 1/100 frame apart) does not decrease
    far = 0.0
    for a, b in zip(key_frames, key_frames[1:]):
        n = int(round((b - a) * 100))
        path = [_orientation_of(obj, src, a + (b - a) * i / n) for i in range(n + 1)]
        last = -1
        for f, q in zip(frames, eased_q):
            if not a - 1e-4 <= f <= b + 1e-4:
                continue
            dists = [_angle(q, p) for p in path]
            at = min(range(len(path)), key=dists.__getitem__)
            assert dists[at] < 2e-3, (f, dists[at])
            assert at >= last - 1, (f, at, last)
            last = max(last, at)
            far = max(far, dists[at])
    print(f"{name}: largest angle to the source's path (1/100-frame samples) {far:.2e} rad")
    # measured Δ from Blender's angle steps
    steps = [0.0]
    for p, q in zip(eased_q, eased_q[1:]):
        steps.append(steps[-1] + _angle(p, q))
    measured = U.subsequence_measures(frames, [(w, 0.0, 0.0) for w in steps], key_frames, 24)
    print(f"{name}: measured Δ from Blender {[round(m, 4) for m in measured]}, report "
          f"{[round(s['measured_accel'], 4) for s in subs]}")
    for m, s in zip(measured, subs):
        assert m == pytest.approx(ROT_ACCEL, abs=0.01), measured
        assert m == pytest.approx(s["measured_accel"], abs=1e-3), (measured, subs)


def _read_channel(path, node_name, gltf_path):
    """(times, values) of a node's channel read by tests/blender/gltf_read.py."""
    from gltf_read import Gltf
    g = Gltf(str(path))
    node = g.node_index(node_name)
    for ci in range(len(g.animations[0]["channels"])):
        if g.channel_target(0, ci) == (node, gltf_path):
            times = g.channel_times(0, ci)
            return list(times), [g.sample_channel(0, ci, float(t)) for t in times]
    raise AssertionError(f"no {gltf_path} channel for {node_name}")


def _orientation_of(obj, action, frame):
    """The orientation an action gives the object at a frame (from its F-curves)."""
    from mathutils import Euler, Quaternion
    fcs = {fc.array_index: fc for fc in U.channelbag_fcurves(action, obj) if fc.data_path.startswith("rotation")}
    if obj.rotation_mode == 'QUATERNION':
        return Quaternion([fcs[i].evaluate(frame) for i in range(4)]).normalized()
    return Euler([fcs[i].evaluate(frame) for i in range(3)], obj.rotation_mode).to_quaternion()


def test_rotation_rows_move_the_later_rotation_keys(eased):
    """A door's rows come from its rotation keys; a longer F of the first row moves every
    later rotation key (the key orientations land on the moved key-frames)."""
    name, mode, keys = ROT_CASES[0]
    obj = _rotation_only(name, mode, keys)
    U.select_only(obj)
    src = obj.animation_data.action
    assert bpy.ops.ease_gltf.refresh_subsequences() == {'FINISHED'}
    settings = obj.ease_gltf
    rows = settings.subsequences
    assert [r.start for r in rows] == [1, 25, 37] and [r.frames for r in rows] == [24, 12, 24]
    settings.use_per_subsequence = True
    rows[0].frames = 30
    for r in rows:
        r.accel = ROT_ACCEL
    assert run_apply(accel=0.0) == {'FINISHED'}
    info = last_report()["objects"][name]
    assert info["new_key_frames"] == [1, 31, 43, 67]
    assert _rotation_keys(obj.animation_data.action, obj)[-1] == pytest.approx(67, abs=1e-4)
    for old, new in zip(info["key_frames"], info["new_key_frames"]):
        assert _angle(_orientation(obj, new), _orientation_of(obj, src, old)) <= ROT_TOL, new
    assert _angle(_orientation(obj, 37), _orientation_of(obj, src, 37)) > 0.05
    for s in info["subsequences"]:
        assert s["measured_accel"] == pytest.approx(ROT_ACCEL, abs=0.01), info["subsequences"]


def test_path_choice_and_messages(eased):
    """Path Location on a rotation-only door: one line in Blender's words; Auto on an object
    without location or rotation keys: the brief's line; the panel draws the choice."""
    name, mode, keys = ROT_CASES[0]
    obj = _rotation_only(name, mode, keys)
    U.select_only(obj)
    bpy.context.scene.ease_gltf.path = 'LOCATION'
    with pytest.raises(eased.core.EaseError, match="'Door': action '.*' has no location keys: key "
                       "the object's location, or set Path to Auto"):
        eased.engine.object_keys(obj)
    bpy.context.scene.ease_gltf.path = 'AUTO'
    still = bpy.data.objects.new("Still", None)
    bpy.context.scene.collection.objects.link(still)
    still.hide_viewport = False
    still.keyframe_insert("hide_viewport", frame=1)
    with pytest.raises(eased.core.EaseError, match="no location or rotation keys: key the object's "
                       "location or rotation"):
        eased.engine.object_keys(still)


def test_path_rotation_on_an_object_with_location_keys(eased, binary, tmp_path):
    """Path Rotation: a ball keyed with location and rotation is eased along its rotation (the
    run says --path=rotation, the report's channel is a rotation in radians), its location
    follows τ: at each key-frame it shows the key pose."""
    obj = U.make_object("Ball", [(1, (0, 0, 0)), (13, (2, 0, 0)), (25, (2, 3, 0))])
    U.select_only(obj)
    src = obj.animation_data.action
    bpy.context.scene.ease_gltf.path = 'ROTATION'
    summary = eased.engine.apply(bpy.context, [obj], ROT_ACCEL, binary)
    (run,) = summary["runs"]
    assert "--path=rotation" in run["command"]
    (ch,) = [c for c in run["report"]["channels"] if c["status"] == "retimed"]
    assert ch["path"] == "rotation" and ch["unit"] == "rad", ch
    for s in summary["objects"]["Ball"]["subsequences"]:
        assert s["measured_accel"] == pytest.approx(ROT_ACCEL, abs=0.01)
    for k, pos in ((1, (0, 0, 0)), (13, (2, 0, 0)), (25, (2, 3, 0))):
        assert U.location_at(obj, k) == pytest.approx(pos, abs=1e-5)
        assert _angle(_orientation(obj, k), _orientation_of(obj, src, k)) <= ROT_TOL
    # the location follows the eased rotation's τ, not its own spacing: between keys it differs
    (orig,) = U.evaluate_action(obj, src, [7])
    assert abs(U.location_at(obj, 7)[0] - orig[0]) > 1e-2, (U.location_at(obj, 7), orig)
    bpy.context.scene.ease_gltf.path = 'AUTO'
    summary = eased.engine.apply(bpy.context, [obj], ROT_ACCEL, binary)
    assert not any(a.startswith("--path") for a in summary["runs"][0]["command"])


def test_scale_only_object_is_eased_along_its_scale(eased, binary, tmp_path):
    """A pulse keyed with scale only (Auto: no location or rotation keys): eased along its
    scale (--path=scale), key scales exact, every frame's scale equals ease-gltf's file."""
    obj = bpy.data.objects.new("Pulse", None)
    bpy.context.scene.collection.objects.link(obj)
    keys = [(1, (1, 1, 1)), (13, (2, 2, 1)), (31, (0.5, 0.5, 1))]
    for f, sc in keys:
        obj.scale = sc
        obj.keyframe_insert("scale", frame=f)
    U.select_only(obj)
    summary = eased.engine.apply(bpy.context, [obj], ROT_ACCEL, binary, keep_dir=str(tmp_path))
    (run,) = summary["runs"]
    assert "--path=scale" in run["command"]
    for s in summary["objects"]["Pulse"]["subsequences"]:
        assert s["measured_accel"] == pytest.approx(ROT_ACCEL, abs=0.01)
    for f, sc in keys:
        U.location_at(obj, f)
        assert tuple(obj.scale) == pytest.approx(sc, abs=1e-6)
    proxy = next(iter(run["objects"]))
    t0 = _channel(eased.glb.Glb(str(tmp_path / "keys.glb")), proxy, "scale")[0][0]
    times, values = _read_channel(tmp_path / run["command"][3].split("/")[-1], proxy, "scale")
    worst = 0.0
    for t, v in zip(times, values):
        U.location_at(obj, 1 + (t - t0) * summary["rate"])
        worst = max(worst, max(abs(a - b) for a, b in zip(obj.scale, (v[0], v[2], v[1]))))
    assert worst <= 2e-6, worst


def test_constant_rotation_keys_are_left_alone(eased):
    """A door keyed with Constant (stepped) rotation keys: STEP, kept by ease-gltf; the line
    names its rotation keys."""
    name, mode, keys = ROT_CASES[0]
    obj = _rotation_only(name, mode, keys)
    for fc in U.channelbag_fcurves(obj.animation_data.action, obj):
        for kp in fc.keyframe_points:
            kp.interpolation = 'CONSTANT'
    U.select_only(obj)
    snap = U.snapshot(obj.animation_data.action)
    with pytest.raises(RuntimeError) as err:
        run_apply(accel=0.25)
    msg = str(err.value)
    assert "nothing was eased" in msg and "its rotation keys are Constant" in msg, msg
    assert U.snapshot(obj.animation_data.action) == snap


def test_a_door_and_a_ball_in_one_apply(eased, binary):
    """Selected together, a rotation-only door and a ball with location keys are eased in two
    runs (one per path): the ball's command as before, the door's with --path=rotation."""
    name, mode, keys = ROT_CASES[0]
    door = _rotation_only(name, mode, keys)
    ball = U.make_object("Ball", CASES[24])
    summary = eased.engine.apply(bpy.context, [door, ball], ROT_ACCEL, binary)
    runs = {next(iter(r["objects"].values())): r["command"] for r in summary["runs"]}
    assert set(runs) == {"Door", "Ball"}
    assert "--path=rotation" in runs["Door"]
    assert not any(a.startswith("--path") for a in runs["Ball"])
    for obj in ("Door", "Ball"):
        for s in summary["objects"][obj]["subsequences"]:
            assert s["measured_accel"] == pytest.approx(ROT_ACCEL, abs=0.01), (obj, s)

"""Shared fixtures for the real-Blender (bpy) tests.

Run from the repository root:

    .venv/bin/python -m pytest tests/blender

Environment:
    EASE_GLTF_BIN     the ease-gltf binary (default <repo>/target/release/ease-gltf)
    EASE_GLTF_CORPUS  the read-only corpus of real glTF files (default <repo>/tests/corpus)

Missing binary or corpus make the tests that need them FAIL with a clear message (never skip).

What the Blender 5.0.1 glTF importer does (found on this machine; the helpers below rely on it):
  * glTF (x, y, z) -> Blender (x, -z, y); time t -> frame float32(t * scene fps) from frame 0; it
    does not set the scene fps, so set it BEFORE import. Keys between frames stay fractional:
    evaluate with scene.frame_set(f, subframe=s) (ImportedScene.set_time hits the key exactly).
  * The first animation is the active action; every animation is also on a muted NLA track named
    after it. ImportedScene.activate(i) switches - after putting every object / pose bone back to
    its static glTF transform, because evaluating animation 0 overwrites the RNA values and an
    action that does not animate a property would keep the stale value.
  * Node index -> Blender object/bone: the importer's own `gltf.vnodes` (captured by wrapping
    BlenderScene.create_animations). Joints become pose bones: world position =
    armature.matrix_world @ pose_bone.matrix (translation = head).
  * LINEAR rotation keys are evaluated component-wise and normalized (nlerp), not slerp: compare
    against gltf_read with quat="nlerp" (a parent turning 90 degrees between keys moves a child by
    up to 3% of its offset between the two).
  * CUBICSPLINE tangents are dropped (Bezier with auto handles): compare only at the keys.
  * Skinned mesh nodes are placed at the armature (their glTF transform is ignored, as the spec
    says): not compared.
  * Objects parented to a bone are offset by the importer's bone_length, but with a scaled armature
    the edit bone gets a different length, so matrix_world is off (RobotExpressive): recomposed with
    the importer's bone_length.
  * KHR_animation_pointer to baseColorFactor of a textured material crashes the importer
    ('NodeSocket' object has no attribute 'links'); such files are imported without pointer channels.
  * F-Curve key lookup treats keys within 0.01 frame as one key.
  * Importer log lines go to stdout (captured here).
"""

from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
import tempfile
import urllib.parse
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

import gltf_read  # noqa: E402

try:  # bpy is required; a clear message if the venv is wrong
    import bpy  # noqa: E402
except ImportError as e:  # pragma: no cover
    raise pytest.UsageError(
        f"cannot import bpy ({e}); run with the project venv: .venv/bin/python -m pytest tests/blender "
        f"(pip install -r tests/blender/requirements.txt)") from e

DEFAULT_BIN = REPO / "target" / "release" / "ease-gltf"
DEFAULT_CORPUS = REPO / "tests" / "corpus"
FIXTURES = REPO / "fixtures"

# VNode types of the Blender glTF importer (io_scene_gltf2/blender/imp/vnode.py)
VNODE_OBJECT, VNODE_BONE = 0, 1


# ----------------------------------------------------------------------------------------------
# run statistics, printed at the end of the session


@dataclass
class Stats:
    files_imported: set = field(default_factory=set)   # distinct files imported into Blender
    imports: int = 0                                    # import_scene.gltf calls
    frames: int = 0                                     # scene.frame_set calls compared
    points: int = 0                                     # (node, time) world positions compared
    max_err: float = 0.0                                # largest |Blender - gltf_read| (scene units)
    max_err_at: str = ""
    max_rel_err: float = 0.0                            # largest error / max(1, extent)
    max_rel_err_at: str = ""
    tool_runs: int = 0
    tool_outputs_checked: int = 0
    refused: list = field(default_factory=list)         # (file, stderr line) exit 1
    retimed_channels: int = 0
    subsequences: int = 0
    delta_checks_file: int = 0                          # measured Δ from gltf_read (stored data)
    max_delta_err_file: float = 0.0
    delta_checks_blender: int = 0                       # measured Δ from Blender positions
    max_delta_err_blender: float = 0.0
    max_delta_err_blender_at: str = ""
    delta_checks_blender_strict: int = 0                # ... of which with the plain 1e-4 tolerance
    max_delta_err_blender_strict: float = 0.0
    delta_noise_dominated: int = 0                      # skipped: length at float32 noise level
    delta_blender_unresolvable: int = 0                 # skipped: output times < 0.02 frame apart
    delta_noise_widened: int = 0                        # Blender Δ checks whose tolerance exceeded 1e-4
    noise_subsequences: int = 0                         # written length at float32 rounding level
    noise_subsequences_categorized: int = 0             # ... of which got ease-in/ease-out
    delta_before_checks: int = 0
    max_delta_before_err: float = 0.0
    max_delta_before_err_at: str = ""
    keyframe_checks: int = 0
    max_keyframe_err: float = 0.0
    notes: list = field(default_factory=list)

    def position_error(self, err: float, extent: float, where: str):
        self.points += 1
        if err > self.max_err:
            self.max_err, self.max_err_at = err, where
        rel = err / max(1.0, extent)
        if rel > self.max_rel_err:
            self.max_rel_err, self.max_rel_err_at = rel, where

    def note(self, msg: str, kind: str | None = None):
        """Record an observation; notes of the same kind are counted, the first kept as example."""
        kind = kind or msg
        for n in self.notes:
            if n[0] == kind:
                n[2] += 1
                return
        self.notes.append([kind, msg, 1])


STATS = Stats()


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    s = STATS
    tr = terminalreporter
    tr.section("ease-gltf Blender summary")
    tr.write_line(f"files imported into Blender: {len(s.files_imported)} ({s.imports} imports)")
    tr.write_line(f"frames compared: {s.frames} frame_set calls, {s.points} node positions")
    tr.write_line(f"largest position error: {s.max_err:.3g} (at {s.max_err_at or '-'})")
    tr.write_line(f"largest relative position error (err / max(1, extent)): {s.max_rel_err:.3g} "
                  f"(at {s.max_rel_err_at or '-'})")
    tr.write_line(f"tool runs: {s.tool_runs}, outputs checked: {s.tool_outputs_checked}, "
                  f"retimed channels: {s.retimed_channels}, subsequences: {s.subsequences}")
    tr.write_line(f"measured Δ vs report: file data {s.delta_checks_file} checks, max err "
                  f"{s.max_delta_err_file:.3g}; Blender positions {s.delta_checks_blender} checks, max err "
                  f"{s.max_delta_err_blender:.3g} (at {s.max_delta_err_blender_at or '-'}; "
                  f"{s.delta_noise_widened} with float32-noise-widened tolerance, "
                  f"{s.delta_blender_unresolvable} skipped: times < 0.02 frame apart, "
                  f"{s.delta_noise_dominated} skipped: length at float32 noise level)")
    tr.write_line(f"measured Δ from Blender with the plain 1e-4 tolerance: {s.delta_checks_blender_strict} checks, "
                  f"max err {s.max_delta_err_blender_strict:.3g}")
    tr.write_line(f"subsequences with written length at float32 rounding level: {s.noise_subsequences} "
                  f"({s.noise_subsequences_categorized} of them categorized ease-in/ease-out)")
    tr.write_line(f"measured_accel_before vs input: {s.delta_before_checks} checks, max err "
                  f"{s.max_delta_before_err:.3g} (at {s.max_delta_before_err_at or '-'})")
    tr.write_line(f"key-frame output == input checks: {s.keyframe_checks}, max err {s.max_keyframe_err:.3g}")
    if s.refused:
        tr.write_line(f"refused by the tool (exit 1, clean error; Blender skipped): {len(s.refused)}")
        for f, msg in s.refused:
            tr.write_line(f"    {f}: {msg}")
    for kind, msg, count in s.notes:
        tr.write_line(f"note: {msg}" + (f"  [{count} times]" if count > 1 else ""))


# ----------------------------------------------------------------------------------------------
# paths


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO


@pytest.fixture(scope="session")
def ease_bin() -> Path:
    p = Path(os.environ.get("EASE_GLTF_BIN") or DEFAULT_BIN)
    if not p.is_absolute():
        p = REPO / p
    if not p.is_file() or not os.access(p, os.X_OK):
        pytest.fail(f"ease-gltf binary not found or not executable: {p} "
                    f"(build it with `cargo build --release` or set EASE_GLTF_BIN)", pytrace=False)
    return p


@pytest.fixture(scope="session")
def corpus_dir() -> Path:
    p = Path(os.environ.get("EASE_GLTF_CORPUS") or DEFAULT_CORPUS)
    if not p.is_absolute():
        p = REPO / p
    if not p.is_dir():
        pytest.fail(f"corpus directory not found: {p} (set EASE_GLTF_CORPUS)", pytrace=False)
    return p


@pytest.fixture(scope="session")
def fixtures_dir() -> Path:
    if not FIXTURES.is_dir():
        pytest.fail(f"fixtures directory not found: {FIXTURES} (run scripts/gen-fixtures)", pytrace=False)
    return FIXTURES


@pytest.fixture(scope="session")
def out_root(tmp_path_factory) -> Path:
    """Writable directory for tool outputs (the corpus is read-only)."""
    return tmp_path_factory.mktemp("ease_out")


@pytest.fixture
def out_dir(out_root, request) -> Path:
    name = "".join(c if c.isalnum() or c in "-_." else "_" for c in request.node.name)[:120]
    d = out_root / name
    d.mkdir(parents=True, exist_ok=True)
    return d


@pytest.fixture(scope="session")
def stats() -> Stats:
    return STATS


# ----------------------------------------------------------------------------------------------
# running the tool


@dataclass
class ToolRun:
    args: list
    returncode: int
    stdout: str
    stderr: str
    output: Path
    report: dict | None

    def describe(self) -> str:
        return (f"$ {' '.join(map(str, self.args))}\nexit {self.returncode}\n"
                f"--- stderr ---\n{self.stderr[-3000:]}\n--- stdout ---\n{self.stdout[:2000]}")


def run_tool(binary: Path, input_path, output_path, *extra, want_json: bool = True, timeout: float = 300) -> ToolRun:
    args = [str(binary), str(input_path), "-o", str(output_path), *map(str, extra)]
    if want_json and "--json" not in args:
        args.append("--json")
    p = subprocess.run(args, capture_output=True, text=True, timeout=timeout)
    STATS.tool_runs += 1
    report = None
    if p.returncode == 0 and "--json" in args:
        try:
            report = json.loads(p.stdout)
        except json.JSONDecodeError as e:
            raise AssertionError(f"--json stdout is not one JSON document: {e}\n{p.stdout[:2000]}") from e
    return ToolRun(args, p.returncode, p.stdout, p.stderr, Path(output_path), report)


@pytest.fixture(scope="session")
def ease(ease_bin):
    """ease(input, output, *flags) -> ToolRun; `--json` is added, the report parsed when exit 0.
    Without `--keys` in the flags, `--keys input` is passed: the checks compare the subsequence
    boundaries with the input's keys (the default, `auto`, is tested in test_auto_keys_in_blender)."""
    def _run(input_path, output_path, *extra, **kw):
        if not any(str(a).startswith("--keys") for a in extra):
            extra = (*extra, "--keys", "input")
        return run_tool(ease_bin, input_path, output_path, *extra, **kw)
    return _run


# ----------------------------------------------------------------------------------------------
# Blender import


def _install_importer_capture():
    """Keep a reference to the importer's internal `gltf` object (its vnodes map glTF node
    indices to Blender objects/bones). Wraps BlenderScene.create_animations, which is called
    once per import with that object; nothing else changes."""
    from io_scene_gltf2.blender.imp import scene as imp_scene
    cls = imp_scene.BlenderScene
    if getattr(cls, "_ease_test_capture", False):
        return
    orig = cls.create_animations

    def create_animations(gltf):
        _CAPTURE["gltf"] = gltf
        return orig(gltf)

    cls.create_animations = staticmethod(create_animations)
    cls._ease_test_capture = True


_CAPTURE: dict = {}


class BlenderImportError(Exception):
    pass


class ImportedScene:
    """A glTF file imported into a fresh Blender scene."""

    def __init__(self, path: Path, fps: float, importer_gltf, stdout: str):
        self.path = Path(path)
        self.fps = fps
        self.g = importer_gltf
        self.log = stdout
        self.scene = bpy.context.scene

    # --- animations ---------------------------------------------------------------------

    def track_name(self, anim: int) -> str:
        return self.g.data.animations[anim].track_name

    def _reset_rest(self):
        """Put every object and pose bone back to the node's static glTF transform, as the
        importer created it (evaluating an action overwrites the RNA values, and switching
        to an action that does not animate a property would otherwise keep the old value)."""
        for v in self.g.vnodes.values():
            if v.type == VNODE_BONE:
                arma = self.g.vnodes[v.bone_arma].blender_object
                pb = arma.pose.bones[v.blender_bone_name]
                t, r, s = v.trs()
                et, er = v.editbone_trans, v.editbone_rot
                pb.location = er.conjugated() @ (t - et)
                pb.rotation_mode = "QUATERNION"
                pb.rotation_quaternion = er.conjugated() @ r
                pb.scale = s
            elif v.type == VNODE_OBJECT and getattr(v, "blender_object", None) is not None:
                o = v.blender_object
                if hasattr(o, "gltf2_animation_rest"):
                    o.matrix_basis = o.gltf2_animation_rest

    def activate(self, anim: int):
        """Make glTF animation `anim` the active action of every object (the importer puts
        animation 0 there and every animation on a muted NLA track named after it)."""
        name = self.track_name(anim)
        self._reset_rest()
        found = 0
        for o in bpy.data.objects:
            ad = o.animation_data
            if not ad:
                continue
            hit = [t for t in ad.nla_tracks if t.name == name and len(t.strips) and t.strips[0].action]
            if hit:
                ad.action = hit[0].strips[0].action
                ad.action_slot = hit[0].strips[0].action_slot
                found += 1
            else:
                if ad.action is not None:
                    ad.action_slot = None
                ad.action = None
        return found

    def set_time(self, t: float):
        """Evaluate the scene at glTF time t (seconds). The importer keys time t at frame
        float32(t * fps); frame + subframe is chosen to hit exactly that float32 value, so
        STEP (CONSTANT) keys at t are not missed by one ulp."""
        co = np.float32(float(t) * self.fps)
        f = int(np.floor(co))
        sub = float(np.float32(co - np.float32(f)))
        if sub >= 1.0:
            f, sub = f + 1, 0.0
        self.scene.frame_set(f, subframe=sub)
        STATS.frames += 1

    # --- positions ----------------------------------------------------------------------

    def vnode(self, node: int):
        return self.g.vnodes.get(node)

    def kind(self, node: int) -> str | None:
        v = self.vnode(node)
        if v is None:
            return None
        if v.type == VNODE_BONE:
            return "bone"
        if v.type == VNODE_OBJECT and getattr(v, "blender_object", None) is not None:
            return "object"
        return None

    def world_matrix(self, node: int):
        """4x4 world matrix (mathutils) of the glTF node in Blender, or None."""
        from mathutils import Matrix
        v = self.vnode(node)
        if v is None:
            return None
        dg = bpy.context.evaluated_depsgraph_get()
        if v.type == VNODE_BONE:
            arma = self.g.vnodes[v.bone_arma].blender_object.evaluated_get(dg)
            pb = arma.pose.bones[v.blender_bone_name]
            return arma.matrix_world @ pb.matrix
        if v.type == VNODE_OBJECT and getattr(v, "blender_object", None) is not None:
            o = v.blender_object.evaluated_get(dg)
            if o.parent_type == "BONE" and o.parent is not None and v.parent is not None:
                # The importer offsets bone-parented objects by -bone_length along the bone so
                # that Blender's tail-relative parenting lands on the joint; but it then sets the
                # edit bone length to bone_length / max(armature scale), so with a scaled armature
                # (RobotExpressive) matrix_world is off. Recompose with the importer's bone_length.
                pv = self.g.vnodes[v.parent]
                pb = o.parent.pose.bones[o.parent_bone]
                return (o.parent.matrix_world @ pb.matrix @ Matrix.Translation((0, pv.bone_length, 0))
                        @ o.matrix_parent_inverse @ o.matrix_basis)
            return o.matrix_world.copy()
        return None

    def world_position(self, node: int):
        m = self.world_matrix(node)
        return None if m is None else np.array(m.translation, dtype=np.float64)


def import_gltf(path, fps: float = 24.0, capture_log: bool = True) -> ImportedScene:
    """Fresh empty scene, fps set BEFORE import (the importer maps t -> t * scene fps), then
    bpy.ops.import_scene.gltf. Raises BlenderImportError when the importer fails."""
    _install_importer_capture()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    if abs(fps - round(fps)) > 1e-9:
        raise ValueError(f"non-integer fps {fps} not supported by this helper")
    sc.render.fps = int(round(fps))
    sc.render.fps_base = 1.0
    _CAPTURE.clear()
    # the importer logs to stdout; keep it out of the terminal but available for messages
    log = ""
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        saved = os.dup(1)
        sys.stdout.flush()
        os.dup2(tmp.fileno(), 1)
        err = None
        try:
            res = bpy.ops.import_scene.gltf(filepath=str(path))
        except Exception as e:  # RuntimeError from a failing operator
            err, res = e, None
        finally:
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)
        tmp.seek(0)
        log = tmp.read().decode("utf-8", "replace")
    STATS.imports += 1
    if err is not None or res != {"FINISHED"}:
        raise BlenderImportError(f"Blender import of {path} failed: {err or res}\n{log[-3000:]}")
    STATS.files_imported.add(str(Path(path).resolve()))
    g = _CAPTURE.get("gltf")
    if g is None:
        raise BlenderImportError(f"importer state not captured for {path} (importer internals changed?)")
    return ImportedScene(Path(path), sc.render.fps, g, log)


def strip_pointer_channels(path: Path, dst_dir: Path) -> Path:
    """Copy of a glTF without KHR_animation_pointer channels, for Blender only.

    Blender 5.0.1's importer crashes on a KHR_animation_pointer to baseColorFactor of a
    material with a baseColorTexture ('NodeSocket' object has no attribute 'links') - the
    same happens on the unmodified input. Buffers stay byte-identical (GLB BIN chunk kept,
    external .bin referenced by absolute path)."""
    g = gltf_read.Gltf(str(path))
    doc = json.loads(json.dumps(g.json))
    for a in doc.get("animations", []):
        keep = [c for c in a.get("channels", []) if c.get("target", {}).get("path") != "pointer"]
        a["channels"] = keep
    for b in doc.get("buffers", []):
        uri = b.get("uri")
        if uri and not uri.startswith("data:"):
            b["uri"] = urllib.parse.quote(str(Path(g.base_dir) / urllib.parse.unquote(uri)))
    for im in doc.get("images", []):
        uri = im.get("uri")
        if uri and not uri.startswith("data:"):
            im["uri"] = urllib.parse.quote(str(Path(g.base_dir) / urllib.parse.unquote(uri)))
    dst = Path(dst_dir) / (Path(path).stem + ".blender-nopointer" + Path(path).suffix)
    if g.is_glb:
        js = json.dumps(doc).encode("utf-8")
        js += b" " * ((-len(js)) % 4)
        chunks = [(gltf_read.CHUNK_JSON, js)]
        if g.glb_bin is not None:
            b = g.glb_bin + b"\0" * ((-len(g.glb_bin)) % 4)
            chunks.append((gltf_read.CHUNK_BIN, b))
        body = b"".join(struct.pack("<II", len(c), t) + c for t, c in chunks)
        dst.write_bytes(struct.pack("<III", gltf_read.GLB_MAGIC, 2, 12 + len(body)) + body)
    else:
        dst.write_text(json.dumps(doc))
    return dst


def import_for_test(path, fps: float, work_dir: Path) -> ImportedScene:
    """import_gltf, retrying once without KHR_animation_pointer channels when the importer
    hits its known 5.0.1 crash on them (recorded in the summary)."""
    try:
        return import_gltf(path, fps)
    except BlenderImportError as e:
        g = gltf_read.Gltf(str(path))
        has_ptr = any(c.get("target", {}).get("path") == "pointer"
                      for a in g.animations for c in a.get("channels", []))
        if not has_ptr or "has no attribute 'links'" not in str(e):
            raise
        STATS.note(f"{Path(path).name}: Blender 5.0.1 importer crashes on its KHR_animation_pointer "
                   f"material channel (also on the unmodified input); imported a copy without pointer channels",
                   kind="pointer-crash")
        return import_gltf(strip_pointer_channels(Path(path), work_dir), fps)


@pytest.fixture(scope="session")
def blender():
    """Namespace with import_gltf(path, fps) and import_for_test(path, fps, work_dir)."""
    class _B:
        pass
    b = _B()
    b.import_gltf = import_gltf
    b.import_for_test = import_for_test
    b.ImportedScene = ImportedScene
    b.BlenderImportError = BlenderImportError
    return b

"""The extension built with `scripts/package-addon --bundle` (the release binary inside it),
installed from its zip into a throw-away repository with no ease-gltf anywhere else: no
preference, no $EASE_GLTF_BIN, nothing on PATH. Runs after test_addon.py (its own repository;
the plain extension is removed at the end).
"""

import json
import os
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

import bpy

sys.path.insert(0, str(Path(__file__).resolve().parent))
import addon_util as U  # noqa: E402


@pytest.fixture(scope="module")
def bundle_zip(tmp_path_factory):
    problem = U.binary_problem()
    if problem:
        pytest.fail(problem)
    out = tmp_path_factory.mktemp("dist_bundle")
    proc = subprocess.run(["bash", str(U.REPO / "scripts" / "package-addon"), "--bundle", str(out)],
                          capture_output=True, text=True, env={**os.environ, "PYTHON": sys.executable})
    assert proc.returncode == 0, proc.stderr
    return Path(proc.stdout.strip().splitlines()[-1])


def test_bundle_layout(bundle_zip):
    assert bundle_zip.name == "ease_gltf-0.1.0-linux-x64.zip" or bundle_zip.name.startswith("ease_gltf-")
    with zipfile.ZipFile(bundle_zip) as zf:
        names = zf.namelist()
        manifest = tomllib.loads(zf.read("blender_manifest.toml").decode())
    assert "bin/ease-gltf" in names or "bin/ease-gltf.exe" in names
    assert len(manifest["platforms"]) == 1 and bundle_zip.stem.endswith(manifest["platforms"][0])
    assert not (U.REPO / "addon" / "ease_gltf" / "bin").exists()   # the sources stay binary-free


def test_installed_bundle_runs_without_any_other_binary(bundle_zip, tmp_path_factory, monkeypatch):
    monkeypatch.delenv("EASE_GLTF_BIN", raising=False)
    monkeypatch.setenv("PATH", "/nonexistent")
    mod = U.install_extension(bundle_zip, tmp_path_factory.mktemp("extensions_bundle"))
    try:
        U.addon_prefs().binary_path = ""
        bundled = mod.core.bundled_binary()
        assert bundled and os.access(bundled, os.X_OK), bundled
        assert mod.engine.preferred_binary() == bundled
        # the bundled one comes first, even with a preference set
        U.addon_prefs().binary_path = "/bin/ls"
        assert mod.engine.preferred_binary() == bundled
        U.addon_prefs().binary_path = ""
        version = subprocess.run([bundled, "--version"], capture_output=True, text=True).stdout.split()
        lines = mod.prefs.program_status("")
        assert lines[0] == (f"Using {bundled} (ease-gltf {version[1]} bundled with the extension)",
                            'CHECKMARK'), lines
        U.new_scene(24)
        obj = U.make_object("Bundled", [(1, (0, 0, 0)), (13, (2, 1, 0)), (25, (2, 3, 1))])
        U.select_only(obj)
        assert bpy.ops.ease_gltf.apply('EXEC_DEFAULT', accel=0.25) == {'FINISHED'}
        summary = json.loads(bpy.context.window_manager.ease_gltf_last_report)
        assert summary["runs"][0]["command"][0] == bundled
        assert [s["category"] for s in summary["objects"]["Bundled"]["subsequences"]] == ["ease-out"] * 2
    finally:
        U.remove_test_repo()

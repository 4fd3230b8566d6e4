"""The add-on's speed model file (its preference "Speed Model File"): a table `ease-gltf fit`
wrote is what the sliders' range and labels come from and what every Apply eases with.

Plain pytest with the real binary ($EASE_GLTF_BIN, default target/release/ease-gltf).
"""

import json
import subprocess

import pytest

from test_core import REPO, binary, core


def fitted_model(tmp_path):
    """A model fitted by the real `fit` command to two corpus characters."""
    out = tmp_path / "studio.json"
    subprocess.run([binary(), "fit", str(REPO / "tests" / "corpus" / "CesiumMan.glb"),
                    str(REPO / "tests" / "corpus" / "Fox.glb"), "-o", str(out), "-q"], check=True)
    return str(out)


def test_the_model_file_gives_the_range_and_the_labels(tmp_path):
    path = fitted_model(tmp_path)
    built_in = core.model_of(binary())
    fitted = core.model_of(binary(), path)
    assert built_in.origin == "built-in" and fitted.origin == "file"
    assert fitted.name == json.loads(open(path).read())["name"] != built_in.name
    assert fitted.accepted_range != built_in.accepted_range
    # asked again once the file changes (a new fit written over it)
    data = json.loads(open(path).read())
    data["thresholds"] = {"ease_in_below": -0.2, "ease_out_above": 0.25}
    with open(path, "w") as f:
        json.dump(data, f)
    assert core.model_of(binary(), path).ease_out_above == 0.25


def test_apply_eases_with_the_model_file(tmp_path):
    path = fitted_model(tmp_path)
    fixture = str(REPO / "fixtures" / "bent_linear.gltf")
    outs = {}
    for model in ("", path):
        cmd = core.ease_command(binary(), fixture, str(tmp_path / f"o{len(outs)}.glb"), 24.0, ["Mover"],
                                [0.0, 0.5, 1.3, 2.0, 2.5], None, 0.4, model=model)
        assert (f"--model={path}" in cmd) == bool(model)
        outs[model] = core.run_binary(cmd)
    for report in outs.values():
        for sub in report["channels"][0]["subsequences"]:
            assert abs(sub["measured_accel"] - 0.4) < 1e-4, sub   # calibrated either way
    # the same Δ, another table: other positions
    assert (tmp_path / "o0.glb").read_bytes() != (tmp_path / "o1.glb").read_bytes()


def test_a_missing_or_broken_model_file_is_one_clear_line(tmp_path):
    with pytest.raises(core.EaseError, match="speed model file .*nowhere.json"):
        core.model_of(binary(), str(tmp_path / "nowhere.json"))
    bad = tmp_path / "bad.json"
    bad.write_text('{"coefficients": [1]}')
    with pytest.raises(core.EaseError) as err:
        core.model_of(binary(), str(bad))
    assert "bad.json" in str(err.value) and "\n" not in str(err.value)

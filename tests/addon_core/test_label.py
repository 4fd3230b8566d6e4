"""The add-on's slider and label mean what the written motion measures (the slider issue, item 5).

The sliders' range is the binary's accepted range and the panel's label is Model.category of the
requested Δ: with the default spacing, the Δ measured on the written data is the request, so the
report's category of every subsequence is the label the panel showed for the slider's value.
Plain pytest with the real binary ($EASE_GLTF_BIN, default target/release/ease-gltf).
"""

import json
import subprocess

from test_core import REPO, binary, core


def model():
    out = subprocess.run([binary(), "model", "--json"], capture_output=True, text=True, check=True).stdout
    return core.Model(json.loads(out), binary())


def slider_values(m):
    """Δ over the slider's range, both sides of each threshold; not on a threshold itself, where
    the f32 file's rounding of the measured Δ decides the side."""
    lo, hi = m.accepted_range
    values = [x / 10 for x in range(-6, 7) if lo <= x / 10 <= hi] + [lo, hi]
    values += [t + d for t in (m.ease_in_below, m.ease_out_above) for d in (-0.01, 0.01)]
    return [v for v in values if min(abs(v - m.ease_in_below), abs(v - m.ease_out_above)) > 1e-6]


def test_the_slider_range_is_what_the_binary_accepts_and_no_more(tmp_path):
    m = model()
    lo, hi = m.accepted_range
    fixture = str(REPO / "fixtures" / "bent_linear.gltf")
    for accel, ok in [(lo, True), (hi, True), (lo - 1e-3, False), (hi + 1e-3, False)]:
        run = subprocess.run([binary(), fixture, "--accel", repr(accel), "--keys", "input", "-o", str(tmp_path / "o.glb")],
                             capture_output=True, text=True)
        assert (run.returncode == 0) == ok, (accel, run.stderr)


def test_the_label_is_the_category_of_the_written_motion(tmp_path):
    m = model()
    fixture = str(REPO / "fixtures" / "bent_linear.gltf")
    checked = 0
    for accel in slider_values(m):
        out = subprocess.run([binary(), fixture, "--accel", repr(accel), "--keys", "input", "--json",
                              "-o", str(tmp_path / "o.glb")], capture_output=True, text=True, check=True).stdout
        label = m.category(accel)
        for channel in json.loads(out)["channels"]:
            for sub in channel["subsequences"]:
                if sub["category"] == "still":
                    continue
                assert abs(sub["measured_accel"] - accel) < 0.05, (accel, sub)
                assert sub["category"] == label, (accel, sub, label)
                checked += 1
    assert checked == 7 * len(slider_values(m))  # Mover 4, Pause 3 moving subsequences

"""Scoring of --keys auto on the DCC set of dcc_set.py (see scripts/eval-dcc-keys).

    .venv/bin/python tests/blender/eval_dcc.py [--set DIR] [--bin BIN] [--ease] [--json]

A found key-frame matches a true key pose within `tolerance` frames, one-to-one, closest pairs
first; the first and last keys are not counted.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
sys.path.insert(0, str(HERE))

import gltf_read  # noqa: E402


def match(truth: list[float], found: list[float], tol: float) -> list[tuple[float, float]]:
    """One-to-one pairs (true, found) within tol, closest first."""
    pairs = sorted((abs(t - f), i, j) for i, t in enumerate(truth) for j, f in enumerate(found) if abs(t - f) <= tol)
    ti, fj, out = set(), set(), []
    for _, i, j in pairs:
        if i not in ti and j not in fj:
            ti.add(i)
            fj.add(j)
            out.append((truth[i], found[j]))
    return out


def analyze(binary: Path, path: Path) -> dict:
    r = subprocess.run([str(binary), "analyze", str(path), "--json"], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"analyze {path}: exit {r.returncode}: {r.stderr.strip()}")
    return json.loads(r.stdout)


def score_file(binary: Path, set_dir: Path, entry: dict, tolerance: float = 1.0) -> dict:
    """Counts for one file of the set: true and found inner keys, matches, sum of |offset| (frames)."""
    fps = entry["fps"]
    a = analyze(binary, set_dir / entry["file"])
    (ch,) = a["channels"]
    found = [t * fps for t in ch["key_frames"][1:-1]]
    truth = [float(f) for f in entry["key_frames"][1:-1]]  # the exporter's time is frame / fps
    m = match(truth, found, tolerance + 1e-3)
    return {"true": len(truth), "found": len(found), "matched": len(m),
            "offset": sum(abs(t - f) for t, f in m), "keys_from": ch["keys_from"]}


def key_pose_error(binary: Path, set_dir: Path, entry: dict, work: Path) -> float:
    """max over the animator's key times of |eased - key pose| / the motion's extent."""
    src = set_dir / entry["file"]
    out = work / entry["file"]
    r = subprocess.run([str(binary), str(src), "--accel", "0.3", "-q", "-o", str(out)], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"ease {src}: exit {r.returncode}: {r.stderr.strip()}")
    g = gltf_read.Gltf(str(out))
    times = np.array(entry["key_times"])
    got = g.sample_channel_many(0, 0, times)
    want = np.array(entry["poses"])
    extent = float(np.linalg.norm(want.max(axis=0) - want.min(axis=0)))
    return float(np.linalg.norm(got - want, axis=1).max()) / max(extent, 1e-12)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--set", default=str(REPO / "target" / "dcc-set"))
    ap.add_argument("--bin", default=str(REPO / "target" / "release" / "ease-gltf"))
    ap.add_argument("--tolerance", type=float, default=1.0, help="match tolerance (frames)")
    ap.add_argument("--ease", action="store_true", help="also measure key poses moved by --accel 0.3")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    set_dir, binary = Path(a.set), Path(a.bin)
    if not (set_dir / "truth.json").exists():
        import dcc_set  # needs bpy
        dcc_set.make_set(set_dir)
    truth = json.loads((set_dir / "truth.json").read_text())
    rows = defaultdict(lambda: defaultdict(float))
    with tempfile.TemporaryDirectory() as work:
        for e in truth["files"]:
            s = score_file(binary, set_dir, e, a.tolerance)
            moved = key_pose_error(binary, set_dir, e, Path(work)) if a.ease else None
            for key in ((e["interp"], e["fps"]), (e["interp"], "all"), ("holds", e["fps"]) if e["style"] == "holds"
                        else None, ("all", "all")):
                if key is None:
                    continue
                r = rows[key]
                r["files"] += 1
                for k in ("true", "found", "matched", "offset"):
                    r[k] += s[k]
                if moved is not None:
                    r["moved_max"] = max(r["moved_max"], moved)
    out = []
    order = {"bezier": 0, "linear": 1, "mixed": 2, "holds": 3, "all": 4}
    for (interp, fps), r in sorted(rows.items(), key=lambda kv: (order[kv[0][0]], str(kv[0][1]).rjust(3))):
        out.append({"interp": interp, "fps": fps, "files": int(r["files"]), "keys": int(r["true"]),
                    "found": int(r["found"]),
                    "recall": r["matched"] / max(r["true"], 1), "precision": r["matched"] / max(r["found"], 1),
                    "mean_offset": r["offset"] / max(r["matched"], 1),
                    **({"moved_max": r["moved_max"]} if a.ease else {})})
    if a.json:
        print(json.dumps(out, indent=1))
        return
    head = "| interpolation | fps | files | key poses | found | recall | precision | mean \\|offset\\| (frames) |"
    head += " key poses moved (max / extent) |" if a.ease else ""
    print(head)
    print("|---" * (9 if a.ease else 8) + "|")
    for o in out:
        line = (f"| {o['interp']} | {o['fps']} | {o['files']} | {o['keys']} | {o['found']} | {100 * o['recall']:.1f}% | "
                f"{100 * o['precision']:.1f}% | {o['mean_offset']:.3f} |")
        if a.ease:
            line += f" {o['moved_max']:.1e} |"
        print(line)


if __name__ == "__main__":
    main()

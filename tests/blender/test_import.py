"""Real-Blender checks of what ease-gltf writes.

For every output: the --json report against CLI.md and against the file itself (read with the
independent gltf_read), key-frame positions against the input, and - imported with Blender's own
glTF importer into a fresh scene - the node WORLD positions at every baked time against gltf_read,
and the measured Δ recomputed from Blender's positions against the report.

Run: .venv/bin/python -m pytest tests/blender
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np
import pytest

import bpy
import gltf_read
from gltf_read import Gltf, gltf_to_blender, measured_accel
from conftest import STATS, DEFAULT_CORPUS, FIXTURES, import_for_test, import_gltf
from dcc_set import fcurves, keyed_mover

POS_TOL_REL = 1e-5          # Blender vs gltf_read world position, times max(1, extent)
KEY_TOL_REL = 1e-6          # output vs input local translation at key-frames
DELTA_TOL = 1e-4            # measured Δ from Blender positions vs report
DELTA_FILE_TOL = 1e-6       # measured Δ from the stored data (gltf_read) vs report
DELTA_BEFORE_TOL = 1e-4     # measured_accel_before vs the input sampled with gltf_read
TIME_TOL = 1e-6             # report times vs file times; key-frame lookup
STILL_REL = 1e-6            # the tool's "still": length <= 1e-6 * max(1, |coordinates|) (not in CLI.md)
F32_EPS = float(np.finfo(np.float32).eps)
ERROR_LINE = re.compile(r"^error: .+: .+$")


# ----------------------------------------------------------------------------------------------
# helpers


def category_of(m):
    if m is None:
        return "still"
    if m < -0.10:
        return "ease-in"
    if m > 0.11:
        return "ease-out"
    return "even"


def close_idx(times: np.ndarray, t: float, tol: float = TIME_TOL):
    i = int(np.argmin(np.abs(times - t)))
    return i if abs(times[i] - t) <= tol * max(1.0, abs(t)) else None


def cubic_guard(G: Gltf, anim: int, node: int):
    """Key-time sets of CUBICSPLINE samplers that move `node`'s origin in Blender (its own
    translation, any TRS of an ancestor). Blender drops the tangents on import, so positions
    are compared only where all of them are at a key."""
    chain = set(G.ancestors(node))
    guards = []
    for ci, c in enumerate(G.animations[anim].get("channels", [])):
        n, path = G.channel_target(anim, ci)
        if n is None:
            continue
        s = G.animations[anim]["samplers"][c["sampler"]]
        if s.get("interpolation") != "CUBICSPLINE":
            continue
        if n in chain or (n == node and path == "translation"):
            guards.append(G.channel_times(anim, ci))
    return guards


def guard_ok(guards, t: float) -> bool:
    for ts in guards:
        if len(ts) == 0 or t <= ts[0] or t >= ts[-1]:
            continue
        if np.min(np.abs(ts - t)) > 1e-7:
            return False
    return True


def compare_positions(scene, G: Gltf, anim: int, nodes, times, label: str, collect=None):
    """Blender world position of each node at each time vs gltf_read (glTF -> Blender axes).
    Returns (failures, max_err, extent, count)."""
    guards = {n: cubic_guard(G, anim, n) for n in nodes}
    if any(guards.values()):
        STATS.note(f"{label}: CUBICSPLINE ancestors/own translation - compared only at their keys "
                   f"(Blender drops tangents)", kind="cubic-guard")
    # scene size: largest world coordinate of the compared nodes and their ancestors
    extent = 1.0
    probe = sorted(set([times[0], times[len(times) // 2], times[-1]]))
    for t in probe:
        allnodes = set(nodes)
        for n in nodes:
            allnodes.update(G.ancestors(n))
        for p in G.world_positions(sorted(allnodes), float(t), anim).values():
            extent = max(extent, float(np.max(np.abs(p))))
    tol = POS_TOL_REL * extent
    fails, worst, count = [], 0.0, 0
    for t in times:
        scene.set_time(float(t))
        ref = G.world_positions(nodes, float(t), anim, quat="nlerp")
        for n in nodes:
            if not guard_ok(guards[n], float(t)):
                continue
            b = scene.world_position(n)
            if b is None:
                continue
            r = gltf_to_blender(ref[n])
            extent_here = max(extent, float(np.max(np.abs(r))))
            e = float(np.max(np.abs(b - r)))
            count += 1
            STATS.position_error(e, extent_here, f"{label} node {n} t={float(t):.6g}")
            worst = max(worst, e)
            if collect is not None:
                local, scale = b, float(np.max(np.abs(b)))
                p = G.parent.get(n)
                if p is not None:
                    M = scene.world_matrix(p)
                    W = scene.world_matrix(n)
                    if M is None or W is None:
                        local = None
                    else:
                        local = np.array((M.inverted() @ W).translation, dtype=np.float64)
                        scale = max(scale, float(np.max(np.abs(np.array(M.translation)))))
                collect[(n, float(t))] = (b, local, scale)
            if e > POS_TOL_REL * extent_here:
                fails.append(f"{label}: node {n} ({G.nodes[n].get('name')}) t={float(t):.9g}: "
                             f"Blender {b.round(7).tolist()} vs file {r.round(7).tolist()} err {e:.3g} "
                             f"(tol {tol:.3g})")
    return fails, worst, extent, count


# ----------------------------------------------------------------------------------------------
# the checker of one tool output


def recorded_rate(G, anim, ch):
    """The rate an earlier easing recorded in the channel's sampler (extras["ease-gltf"].fps),
    when it is one --fps accepts, else None."""
    a = G.animations[anim]
    sampler = a["samplers"][a["channels"][ch]["sampler"]]
    extras = sampler.get("extras")
    record = extras.get("ease-gltf") if isinstance(extras, dict) else None
    fps = record.get("fps") if isinstance(record, dict) else None
    ok = isinstance(fps, (int, float)) and not isinstance(fps, bool) and 0 < fps <= 1000
    return float(fps) if ok else None


def input_rate(G, retimed) -> float:
    """The output rate the tool must choose without --fps (docs/CLI.md): per retimed channel the
    rate recorded in its sampler, else the whole or NTSC rate of 10/s or more whose frames it
    sits on (to 1/1000 frame; 4 or more keys), the same for all; else 24. Written here again on
    purpose, from the file's times."""
    rates = set()
    for c in retimed:
        recorded = recorded_rate(G, c["animation"], c["channel"])
        if recorded is not None:
            rates.add(recorded)
            continue
        ts = np.asarray(G.channel_times(c["animation"], c["channel"]), dtype=np.float64)
        if len(ts) < 4:
            continue
        gap = float(np.min(np.diff(ts)))
        if not 0 < gap <= 0.1 + 1e-9:
            return 24.0
        raw = 1.0 / gap
        found = None
        for r in (round(raw), round(raw * 1.001) * 1000.0 / 1001.0):
            f = ts * r
            if abs(raw - r) <= 2e-3 * r and np.all(np.abs(f - np.round(f)) <= 1e-3 + 1e-6 * np.abs(f)):
                found = r
                break
        if found is None:
            return 24.0
        rates.add(found)
    return rates.pop() if len(rates) == 1 else 24.0



class OutputChecker:
    def __init__(self, run, input_path: Path, *, fps: float | None = None, on: int = 1, accel=0.2,
                 accels=None, keys: str = "input", blender: bool = True, work_dir: Path | None = None):
        self.run = run
        self.input_path = Path(input_path)
        self.fps, self.on, self.accel, self.accels, self.keys = fps, on, accel, accels, keys
        self.blender = blender
        self.work_dir = work_dir or run.output.parent
        self.errors: list[str] = []
        self.label = f"{self.input_path.name} {' '.join(map(str, run.args[4:]))}"

    def err(self, msg):
        self.errors.append(msg)

    def check(self):
        run = self.run
        assert run.returncode == 0, f"tool failed:\n{run.describe()}"
        assert run.report is not None, f"no JSON report:\n{run.describe()}"
        assert run.output.is_file(), f"output not written: {run.output}"
        rep = run.report
        self.G_in = Gltf(str(self.input_path))
        self.G_out = Gltf(str(run.output))
        if self.fps is None:  # no --fps: the input's own rate (CLI.md), checked independently
            self.fps = input_rate(self.G_in, [c for c in rep["channels"] if c.get("status") == "retimed"])
        for f in self.G_out.external_files():
            assert os.path.isfile(f), f"output references a missing file {f}"
        for key in ("buffers", "images"):
            for item in self.G_out.json.get(key, []):
                uri = item.get("uri", "")
                if uri and not uri.startswith("data:"):
                    if " " in uri or "\\" in uri:
                        self.err(f"output {key} uri {uri!r} is not a valid URI reference (not percent-encoded)")
        STATS.tool_outputs_checked += 1
        self.check_report_header(rep)
        retimed = [c for c in rep["channels"] if c.get("status") == "retimed"]
        for ch in rep["channels"]:
            self.check_channel(ch)
        self.check_untouched(rep)
        # positions in Blender: translations (rotation paths: test_rotation.py)
        retimed = [c for c in retimed if c.get("path") is None]
        if self.blender and retimed:
            self.check_blender(retimed)
        assert not self.errors, f"{self.label}: {len(self.errors)} problems:\n" + "\n".join(self.errors[:40])
        return rep

    # --- the report --------------------------------------------------------------------

    def check_report_header(self, rep):
        for k in ("tool", "version", "input", "output", "fps", "on", "accel", "keys", "channels", "warnings"):
            if k not in rep:
                self.err(f"report: missing top-level field {k!r}")
        if rep.get("tool") != "ease-gltf":
            self.err(f"report: tool = {rep.get('tool')!r}")
        if not isinstance(rep.get("version"), str):
            self.err(f"report: version {rep.get('version')!r} is not a string")
        if not str(rep.get("input", "")).endswith(self.input_path.name):
            self.err(f"report: input {rep.get('input')!r} does not name {self.input_path.name}")
        if not str(rep.get("output", "")).endswith(self.run.output.name):
            self.err(f"report: output {rep.get('output')!r} does not name {self.run.output.name}")
        if not isinstance(rep.get("fps"), (int, float)) or abs(rep["fps"] - self.fps) > 1e-9:
            self.err(f"report: fps {rep.get('fps')!r}, expected {self.fps}")
        if rep.get("on") != self.on:
            self.err(f"report: on {rep.get('on')!r}, expected {self.on}")
        if self.accels is None and (not isinstance(rep.get("accel"), (int, float))
                                    or abs(rep["accel"] - self.accel) > 1e-12):
            self.err(f"report: accel {rep.get('accel')!r}, expected {self.accel}")
        if rep.get("keys") != self.keys:
            self.err(f"report: keys {rep.get('keys')!r}, expected {self.keys!r}")
        if not isinstance(rep.get("warnings"), list):
            self.err("report: warnings is not a list")
        if not isinstance(rep.get("channels"), list):
            self.err("report: channels is not a list")
            rep["channels"] = []
        # every node-targeted translation channel of the input is reported (no --nodes/--animation)
        if "--nodes" in self.run.args or "--animation" in self.run.args:
            return
        reported = {(c.get("animation"), c.get("channel")) for c in rep["channels"]}
        for a, an in enumerate(self.G_in.animations):
            for ci in range(len(an.get("channels", []))):
                n, path = self.G_in.channel_target(a, ci)
                tgt = an["channels"][ci].get("target", {})
                try:
                    nkeys = len(self.G_in.channel_times(a, ci))
                except gltf_read.GltfError:
                    nkeys = 0
                if "node" in tgt and path == "translation" and nkeys and (a, ci) not in reported:
                    self.err(f"report: translation channel animation {a} channel {ci} (node {n}) not reported")

    def check_channel(self, ch):
        need = ("animation", "animation_name", "channel", "node", "node_name", "interpolation", "status",
                "reason", "times", "subsequences")
        missing = [k for k in need if k not in ch]
        if missing:
            self.err(f"report channel {ch.get('animation')}/{ch.get('channel')}: missing {missing}")
            return
        a, ci, node = ch["animation"], ch["channel"], ch["node"]
        where = f"anim {a} ch {ci} node {node} ({ch['node_name']})"
        Gi, Go = self.G_in, self.G_out
        try:
            tin = Gi.channel_target(a, ci)
            tout = Go.channel_target(a, ci)
        except (IndexError, KeyError):
            self.err(f"{where}: channel index not in input/output")
            return
        if tin[0] != node or tout[0] != node:
            self.err(f"{where}: report node {node} but input targets {tin}, output {tout}")
            return
        if Gi.nodes[node].get("name") != ch["node_name"] and not (ch["node_name"] is None and
                                                               "name" not in Gi.nodes[node]):
            self.err(f"{where}: node_name {ch['node_name']!r} != {Gi.nodes[node].get('name')!r}")
        if Gi.animations[a].get("name") != ch["animation_name"] and not (
                ch["animation_name"] is None and "name" not in Gi.animations[a]):
            self.err(f"{where}: animation_name {ch['animation_name']!r} != {Gi.animations[a].get('name')!r}")
        s_in = Gi.animations[a]["samplers"][Gi.animations[a]["channels"][ci]["sampler"]]
        if ch["interpolation"] != s_in.get("interpolation", "LINEAR"):
            self.err(f"{where}: report interpolation {ch['interpolation']} != input {s_in.get('interpolation', 'LINEAR')}")
        if ch["status"] == "kept":
            if not isinstance(ch["reason"], str) or not ch["reason"]:
                self.err(f"{where}: kept without a reason")
            self.check_same_channel(a, ci, where + " (kept)")
            return
        if ch["status"] != "retimed":
            self.err(f"{where}: status {ch['status']!r}")
            return
        if ch["reason"] is not None:
            self.err(f"{where}: retimed channel has reason {ch['reason']!r} (CLI.md: null)")
        if ch.get("path") is not None:
            self.check_turning(ch, a, ci, where, tin, tout)
            return
        if tout[1] != "translation" or tin[1] != "translation":
            self.err(f"{where}: retimed channel is not a translation ({tin}, {tout})")
            return
        STATS.retimed_channels += 1
        self.check_retimed(ch, a, ci, node, where)
        self.check_channel_extras(ch, where)

    def check_turning(self, ch, a, ci, where, tin, tout):
        """A rotation, scale or weights channel eased along its own path (--path, issue 19; the
        on-path and Blender checks are in test_rotation.py): the report's path and unit, its times
        the written ones, key values at the key-frames, measured Δ from the steps as written."""
        path = ch["path"]
        units = {"rotation": "rad", "scale": "log-scale", "weights": "weight"}
        if tin[1] != path or tout[1] != path:
            self.err(f"{where}: report path {path!r}, input targets {tin}, output {tout}")
            return
        if ch.get("unit") not in (units[path], "weight" if path == "scale" else None):
            self.err(f"{where}: unit {ch.get('unit')!r} for a {path}")
        STATS.retimed_channels += 1
        Gi, Go = self.G_in, self.G_out
        t_out = Go.channel_times(a, ci).astype(np.float64)
        h = np.array(ch["times"], dtype=np.float64)
        if len(h) != len(t_out) or np.max(np.abs(h - t_out)) > TIME_TOL:
            self.err(f"{where}: report times are not the written times")
            return
        _, vo, _ = Go.sampler_data(a, Go.animations[a]["channels"][ci]["sampler"])
        vo = np.asarray(vo, dtype=np.float64).reshape(len(t_out), -1)

        def step(p, q):
            if path == "rotation":
                p, q = p / np.linalg.norm(p), q / np.linalg.norm(q)
                q = -q if float(np.dot(p, q)) < 0 else q
                return 4.0 * math.atan2(float(np.linalg.norm(p - q)), float(np.linalg.norm(p + q)))
            if ch["unit"] == "log-scale":
                return float(np.linalg.norm(np.log(q) - np.log(p)))
            return float(np.linalg.norm(q - p))

        w = np.concatenate([[0.0], np.cumsum([step(vo[k], vo[k + 1]) for k in range(len(vo) - 1)])])
        for s in ch["subsequences"]:
            idx = [i for i, t in enumerate(h) if s["start"] - TIME_TOL <= t <= s["end"] + TIME_TOL]
            if not idx:
                self.err(f"{where}: no samples in subsequence {s['start']}..{s['end']}")
                continue
            for i in (idx[0], idx[-1]):  # key-frames keep their times: the input's value there
                want = Gi.sample_channel(a, ci, float(h[i]))
                tol = 2e-6 * max(1.0, float(np.max(np.abs(vo[i]))))
                if want is not None and step(np.asarray(want, dtype=np.float64), vo[i]) > tol:
                    self.err(f"{where}: value at key-frame {h[i]} is not the input's")
            m = s.get("measured_accel")
            if m is not None and len(idx) >= 3:
                got = measured_accel([h[i] for i in idx], [(w[i], 0.0, 0.0) for i in idx])
                if got is None or abs(got - m) > DELTA_TOL:
                    self.err(f"{where}: measured_accel {m} but the written steps give {got}")

    def check_channel_extras(self, ch, where):
        """Fields beyond CLI.md ("samples", "summary") must at least agree with the rest."""
        subs = ch["subsequences"]
        if "samples" in ch and ch["samples"] != len(ch["times"]):
            self.err(f"{where}: samples {ch['samples']} != len(times) {len(ch['times'])}")
        sm = ch.get("summary")
        if isinstance(sm, dict):
            cats = [s.get("category") for s in subs]
            want = {"subsequences": len(subs), "ease_in": cats.count("ease-in"), "even": cats.count("even"),
                    "ease_out": cats.count("ease-out"), "still": cats.count("still")}
            for k, v in want.items():
                if k in sm and sm[k] != v:
                    self.err(f"{where}: summary {k} = {sm[k]}, subsequences say {v}")
            ms = [s["measured_accel"] for s in subs if s.get("measured_accel") is not None]
            for k, f in (("measured_accel_min", min), ("measured_accel_max", max),
                         ("measured_accel_mean", lambda x: sum(x) / len(x))):
                if k in sm:
                    exp = f(ms) if ms else None
                    if (exp is None) != (sm[k] is None) or (exp is not None and abs(exp - sm[k]) > 1e-12):
                        self.err(f"{where}: summary {k} = {sm[k]!r}, subsequences give {exp!r}")

    def check_same_channel(self, a, ci, where):
        Gi, Go = self.G_in, self.G_out
        si = Gi.animations[a]["samplers"][Gi.animations[a]["channels"][ci]["sampler"]]
        so = Go.animations[a]["samplers"][Go.animations[a]["channels"][ci]["sampler"]]
        if si.get("interpolation", "LINEAR") != so.get("interpolation", "LINEAR"):
            self.err(f"{where}: interpolation changed {si.get('interpolation')} -> {so.get('interpolation')}")
        ti, vi = Gi.accessor(si["input"]), Gi.accessor(si["output"])
        to, vo = Go.accessor(so["input"]), Go.accessor(so["output"])
        if ti.shape != to.shape or not np.array_equal(ti, to, equal_nan=True):
            self.err(f"{where}: sampler input changed ({ti.shape} -> {to.shape})")
        if vi.shape != vo.shape or not np.array_equal(vi, vo, equal_nan=True):
            self.err(f"{where}: sampler output changed ({vi.shape} -> {vo.shape})")

    def check_untouched(self, rep):
        """Every channel that was not retimed is byte-for-value identical to the input's."""
        Gi, Go = self.G_in, self.G_out
        if len(Gi.animations) != len(Go.animations):
            self.err(f"animation count {len(Gi.animations)} -> {len(Go.animations)}")
            return
        retimed = {(c.get("animation"), c.get("channel")) for c in rep["channels"] if c.get("status") == "retimed"}
        # channels resampled through a time warp τ (--warp node, --driver): checked in test_warp.py
        retimed |= {(w.get("animation"), f.get("channel")) for w in rep.get("warps", []) for f in w.get("followers", [])}
        for a in range(len(Gi.animations)):
            ci_in = Gi.animations[a].get("channels", [])
            ci_out = Go.animations[a].get("channels", [])
            if len(ci_in) != len(ci_out):
                self.err(f"animation {a}: channel count {len(ci_in)} -> {len(ci_out)}")
                continue
            for ci in range(len(ci_in)):
                if ci_in[ci].get("target") != ci_out[ci].get("target"):
                    self.err(f"animation {a} channel {ci}: target changed")
                if (a, ci) in retimed:
                    continue
                try:
                    self.check_same_channel(a, ci, f"anim {a} ch {ci} (not retimed)")
                except gltf_read.GltfError as e:
                    # invalid input data (e.g. 0-key samplers) - only require that the output is no worse
                    try:
                        Gi.sampler_data(a, ci_in[ci]["sampler"])
                    except gltf_read.GltfError:
                        continue
                    self.err(f"anim {a} ch {ci}: output unreadable: {e}")

    def check_retimed(self, ch, a, ci, node, where):
        Gi, Go = self.G_in, self.G_out
        so = Go.animations[a]["samplers"][Go.animations[a]["channels"][ci]["sampler"]]
        want_interp = "LINEAR" if self.on == 1 else "STEP"
        if so.get("interpolation", "LINEAR") != want_interp:
            self.err(f"{where}: output interpolation {so.get('interpolation', 'LINEAR')}, expected {want_interp}")
        acc_o = Go.json["accessors"][so["output"]]
        if acc_o["type"] != "VEC3" or acc_o["componentType"] != 5126 or acc_o.get("normalized"):
            self.err(f"{where}: output accessor is not VEC3 float ({acc_o['type']}, {acc_o['componentType']})")
        acc_i = Go.json["accessors"][so["input"]]
        if acc_i["type"] != "SCALAR" or acc_i["componentType"] != 5126:
            self.err(f"{where}: input accessor is not SCALAR float")
        t_out = Go.channel_times(a, ci)
        v_out = Go.accessor(so["output"])
        if len(v_out) != len(t_out):
            self.err(f"{where}: {len(t_out)} times but {len(v_out)} values")
            return
        if "min" in acc_i and "max" in acc_i and len(t_out):
            if acc_i["min"][0] != float(np.float32(t_out.min())) or acc_i["max"][0] != float(np.float32(t_out.max())):
                self.err(f"{where}: input accessor min/max {acc_i['min']}/{acc_i['max']} != data "
                         f"{t_out.min()}/{t_out.max()}")
        if np.any(np.diff(t_out) <= 0):
            self.err(f"{where}: output times not strictly increasing")
        if not np.all(np.isfinite(v_out)):
            self.err(f"{where}: non-finite output values")
        # report times vs file times
        rt = np.asarray(ch["times"], dtype=np.float64)
        if rt.shape != t_out.shape:
            self.err(f"{where}: report has {len(rt)} times, file {len(t_out)}")
            return
        d = np.abs(rt - t_out)
        if np.any(d > TIME_TOL * np.maximum(1.0, np.abs(t_out))):
            k = int(np.argmax(d))
            self.err(f"{where}: report time {rt[k]!r} != file time {t_out[k]!r}")
        if not np.array_equal(rt.astype(np.float32), t_out.astype(np.float32)):
            STATS.note(f"report 'times' are not the exact f32 values written (e.g. {self.input_path.name} {where}: "
                       f"report {rt[np.argmax(d)]!r} vs f32 {t_out[np.argmax(d)]!r}); CLI.md says 'as written (f32)'",
                       kind="times-not-exact")
        # span and frame grid
        t_in = Gi.channel_times(a, ci)
        if len(t_in) == 0:
            self.err(f"{where}: retimed a channel with no input keys")
            return
        t0, t1 = float(t_in[0]), float(t_in[-1])
        if np.float32(t_out[0]) != np.float32(t0) or np.float32(t_out[-1]) != np.float32(t1):
            self.err(f"{where}: output span {t_out[0]}..{t_out[-1]} != input span {t0}..{t1}")
        subs = ch["subsequences"]
        keyframes = sorted({float(s["start"]) for s in subs} | {float(s["end"]) for s in subs}) if subs else []
        kf32 = np.array(keyframes, dtype=np.float32)
        t32 = t_out.astype(np.float32)
        for tk in keyframes:
            if not np.any(t32 == np.float32(tk)):
                near = close_idx(t_out, tk)
                self.err(f"{where}: key-frame time {tk!r} not exactly among the output times"
                         + (f" (nearest {t_out[near]!r})" if near is not None else ""))
        # near-duplicates: a frame a few ulps from a key-frame makes a near-zero step
        if len(t_out) > 1:
            dmin = float(np.min(np.diff(t_out)))
            if dmin < 1e-4:
                k = int(np.argmin(np.diff(t_out)))
                STATS.note(f"{self.input_path.name} {where}: output times {t_out[k]!r} and {t_out[k + 1]!r} are "
                           f"only {dmin:.3g} s apart (a frame next to an off-grid key-frame)", kind="near-dup-times")
        if self.keys == "input":
            missing = [float(x) for x in t_in if not np.any(t32 == np.float32(x))]
            if missing:
                self.err(f"{where}: input key times {missing[:5]} missing from output")
            want = set(np.float32(t_in).tolist())
            got = set(kf32.tolist())
            if want != got:
                self.err(f"{where}: subsequence boundaries {sorted(got)[:10]} != input keys {sorted(want)[:10]}")
        fps = self.fps
        k_lo, k_hi = math.ceil(t0 * fps - 1e-6), math.floor(t1 * fps + 1e-6)
        frames = np.arange(k_lo, k_hi + 1) / fps
        is_key = np.array([close_idx(kf32.astype(np.float64), float(t)) is not None for t in t_out]) \
            if len(kf32) else np.zeros(len(t_out), bool)
        on_grid = np.abs(t_out * fps - np.round(t_out * fps)) <= 1e-5 * np.maximum(1.0, t_out * fps)
        stray = [float(t) for t, k, g in zip(t_out, is_key, on_grid) if not (k or g)]
        if stray:
            self.err(f"{where}: output times neither frames k/{fps:g} nor key-frames: {stray[:5]}")
        if self.on == 1:
            miss = [float(f) for f in frames if close_idx(t_out, float(f), 1e-5) is None]
            if miss:
                dk = [min(abs(f - k) for k in keyframes) * fps for f in miss[:5]] if keyframes else []
                self.err(f"{where}: frames k/{fps:g} missing from output times (CLI.md: every frame in the span): "
                         f"{[round(f, 7) for f in miss[:5]]} ({len(miss)} of {len(frames)}; distance to the nearest "
                         f"key-frame in frames: {[round(x, 4) for x in dk]})")
        else:
            gaps = np.diff(t_out)
            if len(gaps) and gaps.max() > self.on / fps + 1e-5:
                self.err(f"{where}: gap {gaps.max():.6g}s > {self.on} frames between drawings")
            n_draw = int(np.sum(~is_key))
            if len(frames) > 2 * self.on and n_draw < len(frames) / self.on - len(keyframes) - 1:
                self.err(f"{where}: only {n_draw} drawings between key-frames for {len(frames)} frames on {self.on}s")
        # subsequences
        if not subs:
            self.err(f"{where}: no subsequences")
            return
        if abs(subs[0]["start"] - t0) > TIME_TOL * max(1, t0) or abs(subs[-1]["end"] - t1) > TIME_TOL * max(1, t1):
            self.err(f"{where}: subsequences span {subs[0]['start']}..{subs[-1]['end']} != channel {t0}..{t1}")
        for s0, s1 in zip(subs, subs[1:]):
            if s0["end"] != s1["start"]:
                self.err(f"{where}: subsequences not contiguous: end {s0['end']} != start {s1['start']}")
        in_vals_extent = max(1.0, float(np.max(np.abs(v_out))))
        for si, s in enumerate(subs):
            self.check_subsequence(ch, s, si, a, ci, node, t_out, v_out, where, in_vals_extent)

    def check_subsequence(self, ch, s, si, a, ci, node, t_out, v_out, where, extent):
        Gi = self.G_in
        STATS.subsequences += 1
        w = f"{where} sub {si} [{s.get('start')}, {s.get('end')}]"
        need = ("start", "end", "samples", "frames", "length", "accel", "measured_accel", "measured_accel_before",
                "category")
        missing = [k for k in need if k not in s]
        if missing:
            self.err(f"{w}: missing fields {missing}")
            return
        st, en = float(s["start"]), float(s["end"])
        # membership by exact f32 comparison: key-frame times are written exactly (CLI.md), and a
        # frame time may lie a few ulps from a key-frame
        t32 = t_out.astype(np.float32)
        idx = np.nonzero((t32 >= np.float32(st)) & (t32 <= np.float32(en)))[0]
        if s["samples"] != len(idx):
            self.err(f"{w}: samples {s['samples']} but {len(idx)} output times in [start, end]")
        if abs(s["frames"] - (en - st) * self.fps) > 1e-4:
            self.err(f"{w}: frames {s['frames']} != (end - start) * fps = {(en - st) * self.fps:.6g}")
        want_accel = self.accel if self.accels is None else (self.accels[si] if si < len(self.accels) else None)
        if want_accel is not None and abs(s["accel"] - want_accel) > 1e-12:
            self.err(f"{w}: accel {s['accel']} != requested {want_accel}")
        # key-frames: output local translation == input local translation
        for tk in (st, en):
            hit = np.nonzero(t32 == np.float32(tk))[0]
            if len(hit) == 0:
                continue
            k = int(hit[0])
            want = Gi.sample_channel(a, ci, tk)
            got = v_out[k]
            e = float(np.max(np.abs(got - want)))
            scale = max(1.0, float(np.max(np.abs(want))), extent)
            STATS.keyframe_checks += 1
            STATS.max_keyframe_err = max(STATS.max_keyframe_err, e / scale)
            if e > KEY_TOL_REL * scale:
                self.err(f"{w}: at key-frame t={tk}: output {got.tolist()} != input {want.tolist()} (err {e:.3g})")
        ts, ps = t_out[idx], v_out[idx]
        # the input path's arc length over the subsequence (the report's "length")
        t_keys_in = Gi.channel_times(a, ci)
        # exact for LINEAR input (its keys are in the grid); ~1e-6 relative for CUBICSPLINE
        dense = np.union1d(np.linspace(st, en, 257), t_keys_in[(t_keys_in > st) & (t_keys_in < en)])
        P_in = Gi.sample_channel_many(a, ci, dense)
        L_in = float(np.sum(np.linalg.norm(np.diff(P_in, axis=0), axis=1)))
        L_out = float(np.sum(np.linalg.norm(np.diff(ps, axis=0), axis=1))) if len(ps) > 1 else 0.0
        if abs(s["length"] - L_in) > 1e-4 * max(L_in, 1e-3):
            self.err(f"{w}: length {s['length']} != input arc length {L_in:.7g} (output polyline {L_out:.7g})")
        # "still": CLI.md says L = 0; the tool also calls motion below f32 resolution still
        # (length <= STILL_REL * max(1, |end points|)). Near that threshold either answer is accepted.
        scale = max(1.0, float(np.max(np.abs(ps))) if len(ps) else 1.0)
        thr = STILL_REL * scale
        still = L_in <= thr * 0.99 or L_out == 0.0
        ambiguous = (not still) and L_in <= thr * 1.01
        m = measured_accel(ts, ps)
        rm = s["measured_accel"]
        STATS.delta_checks_file += 1
        if rm is None:
            if m is not None and not (still or ambiguous):
                self.err(f"{w}: measured_accel null, but the written data give {m!r} "
                         f"(samples {len(ts)}, length {L_in:.3g})")
        elif still:
            self.err(f"{w}: measured_accel {rm!r} for a still subsequence (length {L_in:.3g} <= {thr:.3g})")
        elif m is None:
            self.err(f"{w}: measured_accel {rm!r}, but the written data give none (samples {len(ts)})")
        else:
            STATS.max_delta_err_file = max(STATS.max_delta_err_file, abs(m - rm))
            if abs(m - rm) > DELTA_FILE_TOL:
                self.err(f"{w}: measured_accel {rm!r}, recomputed from the file {m!r} (diff {abs(m - rm):.3g})")
        if rm is not None and len(ps) > 1:
            # motion at float32 resolution of the stored coordinates: the measured Δ is rounding noise
            noise_L = 4.0 * (len(ps) - 1) * F32_EPS * max(float(np.max(np.abs(ps))), 1e-30)
            if L_out <= noise_L:
                STATS.noise_subsequences += 1
                if s["category"] != "even":
                    STATS.noise_subsequences_categorized += 1
                    STATS.note(f"subsequences whose written length is at float32 rounding level still get a "
                               f"measured Δ and an ease category from rounding noise, e.g. {self.input_path.name} "
                               f"{w}: L = {L_out:.3g} at coordinates ~{float(np.max(np.abs(ps))):.3g}, measured_accel "
                               f"{rm:.3f} -> {s['category']!r}", kind="noise-category")
        # category
        if rm is not None:
            ok_cats = {category_of(rm)}
        elif still:
            ok_cats = {"still"}
        elif ambiguous:
            ok_cats = {"still", "even"}
        else:
            ok_cats = {"even"}      # null because N < 3 while moving: the tool says "even"
        if s["category"] not in ok_cats:
            self.err(f"{w}: category {s['category']!r} but measured_accel {rm!r}, length {L_in:.3g}, "
                     f"samples {len(ts)} -> {sorted(ok_cats)}")
        # still: the written positions do not move
        if still and L_out > thr:
            self.err(f"{w}: still subsequence (input length {L_in:.3g}) but the written positions move {L_out:.3g}")
        # before: the input sampled at the same times
        Pb = Gi.sample_channel_many(a, ci, ts) if len(ts) else np.zeros((0, 3))
        mb = measured_accel(ts, Pb)
        rb = s["measured_accel_before"]
        STATS.delta_before_checks += 1
        if rb is None:
            if mb is not None and not (still or ambiguous):
                self.err(f"{w}: measured_accel_before null, input at the same times gives {mb!r}")
        elif still:
            self.err(f"{w}: measured_accel_before {rb!r} for a still subsequence")
        elif mb is None:
            self.err(f"{w}: measured_accel_before {rb!r}, input at the same times gives none")
        else:
            if abs(mb - rb) > STATS.max_delta_before_err:
                STATS.max_delta_before_err = abs(mb - rb)
                STATS.max_delta_before_err_at = f"{self.input_path.name} {w} (input length {L_in:.3g})"
            if abs(mb - rb) > DELTA_BEFORE_TOL:
                self.err(f"{w}: measured_accel_before {rb!r}, input at the same times gives {mb!r}")
        s["_idx"] = idx

    # --- Blender -------------------------------------------------------------------------

    def check_blender(self, retimed):
        Go = self.G_out
        by_anim: dict[int, list] = {}
        for ch in retimed:
            by_anim.setdefault(ch["animation"], []).append(ch)
        in_scene = Go.scene_nodes()
        scene = None   # one fresh import per output; animations are switched in it
        for a, chans in sorted(by_anim.items()):
            nodes, skipped = [], []
            for ch in chans:
                n = ch["node"]
                if "skin" in Go.nodes[n]:
                    skipped.append(f"{n} (skinned mesh: transform ignored by glTF)")
                elif n not in in_scene:
                    skipped.append(f"{n} (not in the default scene)")
                elif n not in nodes:
                    nodes.append(n)
            if skipped:
                STATS.note(f"{self.label} anim {a}: not compared in Blender: {', '.join(skipped)}",
                           kind="not-in-blender")
            if not nodes:
                continue
            if scene is None:
                scene = import_for_test(self.run.output, self.fps, self.work_dir)
            if scene.activate(a) == 0:
                self.err(f"anim {a}: Blender has no NLA track {scene.track_name(a)!r} for it")
                continue
            for n in nodes:
                if scene.kind(n) is None:
                    self.err(f"anim {a}: node {n} ({Go.nodes[n].get('name')}) not found in the Blender scene")
            nodes = [n for n in nodes if scene.kind(n) is not None]
            times = sorted({float(t) for ch in chans for t in Go.channel_times(a, ch["channel"])})
            positions = {}
            fails, worst, extent, count = compare_positions(scene, Go, a, nodes, times,
                                                             f"{self.run.output.name} anim {a}", positions)
            self.errors.extend(fails[:20])
            if count == 0:
                self.err(f"anim {a}: no positions compared in Blender")
            # measured Δ from Blender's positions
            for ch in chans:
                n = ch["node"]
                if n not in nodes:
                    continue
                t_ch = Go.channel_times(a, ch["channel"])
                for si, s in enumerate(ch["subsequences"]):
                    if s.get("measured_accel") is None or "_idx" not in s:
                        continue
                    ts = [float(t_ch[i]) for i in s["_idx"]]
                    if len(ts) > 1 and float(np.min(np.diff(ts))) * self.fps < 0.02:
                        # Blender's F-Curve lookup treats keys within 0.01 frame as the same key
                        STATS.delta_blender_unresolvable += 1
                        STATS.note(f"measured Δ from Blender skipped where two output times are < 0.02 frame "
                                   f"apart (Blender cannot resolve them), e.g. {self.label} anim {a} node {n} sub {si}",
                                   kind="delta-unresolvable")
                        continue
                    pts, scale = [], extent
                    for t in ts:
                        got = positions.get((n, t))
                        if got is None or got[1] is None:
                            break
                        pts.append(got[1])
                        scale = max(scale, got[2])
                    if len(pts) != len(ts):
                        STATS.note(f"{self.label} anim {a} node {n}: measured Δ from Blender not computed "
                                   f"(parent not in the Blender scene or positions not compared)", kind="delta-no-parent")
                        continue
                    pts = np.array(pts)
                    rm = s["measured_accel"]
                    L = float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
                    noise = 8.0 * (len(ts) - 1) * F32_EPS * scale / max(L, 1e-30)
                    if noise > 0.05:
                        # the motion is at float32 noise level of Blender's world coordinates: Δ is noise
                        STATS.delta_noise_dominated += 1
                        STATS.note(f"measured Δ from Blender skipped where the subsequence length is at float32 "
                                   f"noise level (L = {L:.3g}, coordinates ~{scale:.3g}), e.g. {self.label} anim {a} "
                                   f"node {n} sub {si} (report measured_accel {rm!r})", kind="delta-noise")
                        continue
                    mb = measured_accel(ts, pts)
                    if mb is None:
                        self.err(f"anim {a} node {n} sub {si}: Blender positions give no measured Δ, report {rm}")
                        continue
                    tol = max(DELTA_TOL, noise)
                    if tol > DELTA_TOL:
                        STATS.delta_noise_widened += 1
                    e = abs(mb - rm)
                    STATS.delta_checks_blender += 1
                    if tol == DELTA_TOL:
                        STATS.delta_checks_blender_strict += 1
                        STATS.max_delta_err_blender_strict = max(STATS.max_delta_err_blender_strict, e)
                    if e > STATS.max_delta_err_blender:
                        STATS.max_delta_err_blender = e
                        STATS.max_delta_err_blender_at = f"{self.run.output.name} anim {a} node {n} sub {si}"
                    if e > tol:
                        self.err(f"anim {a} node {n} sub {si}: measured Δ from Blender {mb:.6g} != report {rm!r} "
                                 f"(err {e:.3g}, tol {tol:.3g})")


# ----------------------------------------------------------------------------------------------
# fixtures: tool outputs


FIXTURE_CASES = [
    # (id, input file, output name, flags, checker kwargs)
    ("ball-a0.2", "bouncing_ball.glb", "bouncing_ball.glb", ["--accel", "0.2"], dict(accel=0.2)),
    ("ball-a-0.3", "bouncing_ball.glb", "bouncing_ball.glb", ["--accel", "-0.3"], dict(accel=-0.3)),
    ("ball-fps30", "bouncing_ball.glb", "bouncing_ball.glb", ["--accel", "0.2", "--fps", "30"],
     dict(accel=0.2, fps=30)),
    ("ball-on2", "bouncing_ball.glb", "bouncing_ball.glb", ["--accel", "0.2", "--on", "2"], dict(accel=0.2, on=2)),
    ("ball-to-gltf", "bouncing_ball.glb", "ball out.gltf", ["--accel", "0.2"], dict(accel=0.2)),
    ("bent-a0.2", "bent_linear.gltf", "bent_linear.gltf", ["--accel", "0.2"], dict(accel=0.2)),
    ("bent-a-0.3", "bent_linear.gltf", "bent_linear.gltf", ["--accel", "-0.3"], dict(accel=-0.3)),
    ("bent-to-glb-fps30", "bent_linear.gltf", "bent_linear.glb", ["--accel", "-0.3", "--fps", "30"],
     dict(accel=-0.3, fps=30)),
    ("cubic-a0.2", "cubic.gltf", "cubic.gltf", ["--accel", "0.2"], dict(accel=0.2)),
    ("cubic-a-0.3", "cubic.gltf", "cubic.gltf", ["--accel", "-0.3"], dict(accel=-0.3)),
    ("hierarchy-a0.2", "hierarchy.glb", "hierarchy.glb", ["--accel", "0.2"], dict(accel=0.2)),
    ("hierarchy-a-0.3", "hierarchy.glb", "hierarchy.glb", ["--accel", "-0.3"], dict(accel=-0.3)),
    ("two-a0.2", "two_animations.glb", "two_animations.glb", ["--accel", "0.2"], dict(accel=0.2)),
    ("two-a-0.3", "two_animations.glb", "two_animations.glb", ["--accel", "-0.3"], dict(accel=-0.3)),
    ("sparse-a0.2", "sparse.gltf", "sparse.gltf", ["--accel", "0.2"], dict(accel=0.2)),
    ("sparse-a-0.3", "sparse.gltf", "sparse.gltf", ["--accel", "-0.3"], dict(accel=-0.3)),
    ("space-a0.2", "space name.gltf", "space name.gltf", ["--accel", "0.2"], dict(accel=0.2)),
    ("space-a-0.3", "space name.gltf", "space name.gltf", ["--accel", "-0.3"], dict(accel=-0.3)),
    ("datauri-a0.2", "data_uri.gltf", "data_uri.gltf", ["--accel", "0.2"], dict(accel=0.2)),
    ("datauri-embed", "data_uri.gltf", "data_uri.gltf", ["--accel", "-0.3", "--embed"], dict(accel=-0.3)),
    ("preserve-a0.2", "preserve.glb", "preserve.glb", ["--accel", "0.2"], dict(accel=0.2)),
    ("preserve-a-0.3", "preserve.glb", "preserve.glb", ["--accel", "-0.3"], dict(accel=-0.3)),
    ("preserve-to-gltf", "preserve.glb", "preserve.gltf", ["--accel", "0.2"], dict(accel=0.2)),
    ("preserve-to-embedded-gltf", "preserve.glb", "preserve.gltf", ["--accel", "0.2", "--embed"], dict(accel=0.2)),
    ("step-a0.2", "step.gltf", "step.gltf", ["--accel", "0.2"], dict(accel=0.2)),
    ("ball-accels", "bouncing_ball.glb", "bouncing_ball.glb", ["--accels", "0.2,-0.3,0,0.1,-0.1,0.3"],
     dict(accels=[0.2, -0.3, 0.0, 0.1, -0.1, 0.3])),
    ("baked-a0.2", "baked.glb", "baked.glb", ["--accel", "0.2"], dict(accel=0.2)),
    ("baked-keys", "baked.glb", "baked.glb", ["--accel", "-0.3", "--keys", "1.0"], dict(accel=-0.3, keys=[1.0])),
    ("bent-on3-fps30", "bent_linear.gltf", "bent_linear.gltf", ["--accel", "0.2", "--on", "3", "--fps", "30"],
     dict(accel=0.2, on=3, fps=30)),
]


@pytest.mark.parametrize("case", FIXTURE_CASES, ids=[c[0] for c in FIXTURE_CASES])
def test_fixture_output_in_blender(case, fixtures_dir, ease, out_dir):
    cid, src, out_name, flags, kw = case
    inp = fixtures_dir / src
    assert inp.is_file(), f"fixture missing: {inp}"
    out = out_dir / out_name
    run = ease(inp, out, *flags)
    rep = OutputChecker(run, inp, work_dir=out_dir, **kw).check()
    retimed = [c for c in rep["channels"] if c["status"] == "retimed"]
    assert retimed, f"{cid}: nothing retimed\n{run.describe()}"
    if "--embed" in flags:
        g = Gltf(str(out))
        ext = g.external_files()
        assert not ext, f"--embed output still references external files {ext}"
    if out.suffix == ".gltf" and "--embed" not in flags:
        g = Gltf(str(out))
        assert any(not b.get("uri", "data:").startswith("data:") for b in g.json.get("buffers", [])), \
            ".gltf output without --embed should write an external .bin"


def test_fixture_expectations(fixtures_dir, ease, out_dir):
    """Channel-level expectations that follow from the fixture descriptions (fixtures/README.md)."""
    out = out_dir / "bent_linear.gltf"
    run = ease(fixtures_dir / "bent_linear.gltf", out, "--accel", "0.2")
    assert run.returncode == 0, run.describe()
    chans = {c["node_name"]: c for c in run.report["channels"]}
    assert set(chans) >= {"Mover", "Still", "Pause"}, chans.keys()
    for s in chans["Still"]["subsequences"]:
        assert s["category"] == "still" and s["measured_accel"] is None, s
    pause = [s for s in chans["Pause"]["subsequences"] if abs(s["start"] - 1.0) < 1e-6]
    assert pause and pause[0]["category"] == "still" and pause[0]["measured_accel"] is None, pause
    mover = chans["Mover"]
    assert mover["status"] == "retimed"
    t = np.array(mover["times"])
    assert np.any(np.abs(t - np.float32(1.3)) < 1e-7), "off-grid key-frame 1.3 s missing from times"
    # a positive Δ accelerates: the measured Δ of the Mover's subsequences is positive
    ms = [s["measured_accel"] for s in mover["subsequences"] if s["measured_accel"] is not None]
    assert ms and all(m > 0 for m in ms), ms

    out = out_dir / "step.gltf"
    run = ease(fixtures_dir / "step.gltf", out, "--accel", "0.2")
    assert run.returncode == 0, run.describe()
    chans = {c["node_name"]: c for c in run.report["channels"]}
    assert chans["Stepper"]["status"] == "kept" and chans["Stepper"]["reason"], chans["Stepper"]
    assert chans["Linear"]["status"] == "retimed", chans["Linear"]

    out = out_dir / "two.glb"
    run = ease(fixtures_dir / "two_animations.glb", out, "--accel", "-0.3")
    assert run.returncode == 0, run.describe()
    seen = {(c["animation_name"], c["node_name"]) for c in run.report["channels"] if c["status"] == "retimed"}
    assert seen == {("Walk", "A"), ("Jump", "A"), ("Jump", "B")}, seen
    for c in run.report["channels"]:
        for s in c["subsequences"]:
            if s["measured_accel"] is not None:
                assert s["measured_accel"] < 0, (c["node_name"], s)


def test_auto_keys_in_blender(fixtures_dir, corpus_dir, ease, out_dir):
    """--keys auto (the default): detected key-frames on baked channels; output checked as usual."""
    for inp in (fixtures_dir / "baked.glb", corpus_dir / "CesiumMan.glb"):
        out = out_dir / f"auto_{inp.name}"
        run = ease(inp, out, "--accel", "0.2", "--keys", "auto")
        assert run.returncode == 0, run.describe()
        assert run.report.get("keys") == "auto", run.report.get("keys")
        rep = OutputChecker(run, inp, accel=0.2, keys="auto", work_dir=out_dir).check()
        retimed = [c for c in rep["channels"] if c["status"] == "retimed"]
        assert retimed, inp.name
        # the detected key-frames leave room for easing: subsequences of more than one frame
        assert any(s["samples"] > 2 for c in retimed for s in c["subsequences"]), inp.name


def test_keys_option_in_blender(fixtures_dir, ease, out_dir):
    """--keys T1,T2: key-frames at given times (plus channel start/end)."""
    inp = fixtures_dir / "bent_linear.gltf"
    out = out_dir / "bent_keys.glb"
    run = ease(inp, out, "--accel", "0.2", "--keys", "0.7,1.9", "--nodes", "Mover")
    assert run.returncode == 0, run.describe()
    keys = run.report.get("keys")
    # CLI.md only shows "input"; for times the tool reports the list of seconds
    assert keys == "0.7,1.9" or (isinstance(keys, list) and np.allclose(keys, [0.7, 1.9])), keys
    rep = OutputChecker(run, inp, accel=0.2, keys=keys, work_dir=out_dir).check()
    mover = [c for c in rep["channels"] if c["node_name"] == "Mover" and c["status"] == "retimed"]
    assert len(mover) == 1
    b = sorted({s["start"] for s in mover[0]["subsequences"]} | {s["end"] for s in mover[0]["subsequences"]})
    assert np.allclose(b, [0.0, 0.7, 1.9, 2.5], atol=1e-6), b
    others = [c for c in rep["channels"] if c["node_name"] != "Mover"]
    assert all(c["status"] == "kept" for c in others), [(c["node_name"], c["status"]) for c in others]


# ----------------------------------------------------------------------------------------------
# corpus: every file, --accel 0.2


def _corpus_files():
    d = Path(os.environ.get("EASE_GLTF_CORPUS") or DEFAULT_CORPUS)
    if not d.is_dir():
        return ["<corpus directory missing>"]
    return sorted(p.name for p in d.iterdir() if p.suffix.lower() in (".gltf", ".glb"))


CORPUS_RUNS = [
    ("a0.2", ["--accel", "0.2"], dict(accel=0.2)),
    ("a-0.3-fps30", ["--accel", "-0.3", "--fps", "30"], dict(accel=-0.3, fps=30)),
]


@pytest.mark.parametrize("run_id,flags,kw", CORPUS_RUNS, ids=[r[0] for r in CORPUS_RUNS])
@pytest.mark.parametrize("name", _corpus_files())
def test_corpus_output_in_blender(name, run_id, flags, kw, corpus_dir, ease, out_dir):
    inp = corpus_dir / name
    assert inp.is_file(), f"corpus file missing: {inp}"
    out = out_dir / name
    run = ease(inp, out, *flags)
    if run.returncode == 1:
        lines = [ln for ln in run.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and ERROR_LINE.match(lines[0]), \
            f"exit 1 without a clean one-line 'error: <file>: <what>':\n{run.describe()}"
        assert not run.stdout.strip() or run.stdout.strip().startswith("{"), run.describe()
        assert not out.exists(), f"exit 1 but an output was written: {out}"
        STATS.refused.append((f"{name} [{run_id}]", lines[0]))
        return
    assert run.returncode == 0, f"exit code {run.returncode} (only 0 or 1 allowed for a file):\n{run.describe()}"
    OutputChecker(run, inp, work_dir=out_dir, **kw).check()


# ----------------------------------------------------------------------------------------------
# a scene built in Blender, exported by Blender, retimed, imported back


def _build_and_export(path: Path, fps: int, keys):
    ob = keyed_mover(fps, keys)
    for fc in fcurves(ob.animation_data.action):
        for kp in fc.keyframe_points:
            kp.interpolation = "LINEAR"
    res = bpy.ops.export_scene.gltf(filepath=str(path), export_format="GLB", export_animations=True,
                                    export_force_sampling=False)
    assert res == {"FINISHED"}, res


@pytest.mark.parametrize("fps", [24, 30])
def test_blender_built_scene_roundtrip(fps, ease, out_dir):
    keys = [(0, (0.0, 0.0, 0.0)), (10, (1.0, 2.0, 0.5)), (25, (3.0, 2.0, 1.0)), (40, (3.5, -1.0, 2.0)),
            (47, (2.0, -1.5, 2.5))]
    src = out_dir / f"built_{fps}.glb"
    _build_and_export(src, fps, keys)
    G = Gltf(str(src))
    # the exporter keeps keys as keys: one translation channel, key times f / fps
    tr = [(a, c) for a in range(len(G.animations)) for c in range(len(G.animations[a]["channels"]))
          if G.channel_target(a, c)[1] == "translation"]
    assert len(tr) == 1, tr
    a, c = tr[0]
    t_in = G.channel_times(a, c)
    assert np.allclose(t_in, [f / fps for f, _ in keys], atol=1e-6), t_in
    out = out_dir / f"built_{fps}_eased.glb"
    run = ease(src, out, "--accel", "0.2", "--fps", str(fps))
    OutputChecker(run, src, fps=fps, accel=0.2, work_dir=out_dir).check()
    # imported back: the key positions at the key frames are the original Blender key values
    scene = import_gltf(out, fps)
    scene.activate(a)
    node = G.channel_target(a, c)[0]
    worst = 0.0
    for f, loc in keys:
        scene.scene.frame_set(f)
        STATS.frames += 1
        b = scene.world_position(node)
        e = float(np.max(np.abs(b - np.array(loc))))
        STATS.position_error(e, 4.0, f"built {fps} fps key frame {f}")
        worst = max(worst, e)
        assert e <= 1e-5, f"key frame {f}: Blender {b.tolist()} != key {loc} after retiming (err {e:.3g})"
    # and between the keys the motion follows the report: eased (not the input's even lerp)
    ch = [x for x in run.report["channels"] if x["status"] == "retimed"][0]
    moved = 0
    Gi, Go = G, Gltf(str(out))
    for t in ch["times"]:
        lin = gltf_to_blender(Gi.world_position(node, float(t), a))
        eased = gltf_to_blender(Go.world_position(node, float(t), a))
        scene.set_time(float(t))
        b = scene.world_position(node)
        assert float(np.max(np.abs(b - eased))) <= 1e-5 * 4, (t, b, eased)
        if float(np.max(np.abs(eased - lin))) > 1e-3:
            moved += 1
    assert moved > 0, "retimed motion is identical to the input's: no easing visible"


# ----------------------------------------------------------------------------------------------
# self-test: Blender vs gltf_read on the INPUT files (no tool involved)


def _input_files():
    out = [("fixtures", p.name) for p in sorted(FIXTURES.glob("*.gl*")) if p.suffix in (".gltf", ".glb")]
    d = Path(os.environ.get("EASE_GLTF_CORPUS") or DEFAULT_CORPUS)
    if d.is_dir():
        out += [("corpus", n) for n in _corpus_files()]
    else:
        out.append(("corpus", "<corpus directory missing>"))
    return out


@pytest.mark.parametrize("where,name", _input_files(), ids=[f"{w}/{n}" for w, n in _input_files()])
def test_gltf_read_matches_blender_on_inputs(where, name, fixtures_dir, corpus_dir, out_dir):
    path = (fixtures_dir if where == "fixtures" else corpus_dir) / name
    assert path.is_file(), f"missing {path}"
    G = Gltf(str(path))
    nodes_all = sorted(n for n in G.scene_nodes() if "skin" not in G.nodes[n])
    compared = 0
    fails = []
    anims = list(range(len(G.animations))) or [None]
    for a in anims:
        scene = import_for_test(path, 24, out_dir)
        if a is not None:
            scene.activate(a)
        times = {0.0}
        if a is not None:
            for ci, c in enumerate(G.animations[a].get("channels", [])):
                try:
                    ts = G.channel_times(a, ci).tolist()
                except gltf_read.GltfError:
                    continue
                times.update(ts)
                interp = G.animations[a]["samplers"][c["sampler"]].get("interpolation", "LINEAR")
                if interp != "CUBICSPLINE":
                    times.update((x + y) / 2 for x, y in zip(ts, ts[1:]))
        times = sorted(t for t in times if math.isfinite(t))
        if len(times) > 40:
            times = [times[i] for i in np.linspace(0, len(times) - 1, 40).round().astype(int)]
        nodes = [n for n in nodes_all if scene.kind(n) is not None]
        if not nodes:
            continue
        f, worst, extent, count = compare_positions(scene, G, a, nodes, times, f"input {name} anim {a}")
        fails += f
        compared += count
    assert not fails, "\n".join(fails[:20])
    assert compared > 0 or not nodes_all, f"nothing compared for {name}"


# ----------------------------------------------------------------------------------------------
# gltf_read unit checks (synthetic data, known answers)


def _data_uri(b: bytes) -> str:
    import base64
    return "data:application/octet-stream;base64," + base64.b64encode(b).decode()


def test_gltf_read_accessors_and_sampling(tmp_path):
    import json
    import struct
    # times 0, 1, 2 (float); normalized ubyte VEC2 with byteStride 4; MAT2 ubyte (column padding);
    # sparse over zeros; CUBICSPLINE translation.
    times = struct.pack("<3f", 0.0, 1.0, 2.0)
    ub = bytes([255, 0, 9, 9, 128, 51, 9, 9])                         # 2 elements, stride 4
    mat2 = bytes([1, 2, 0, 0, 3, 4, 0, 0])                           # MAT2 ubyte, columns padded to 4
    sp_idx = struct.pack("<2H", 1, 2)
    sp_val = struct.pack("<6f", 1, 2, 3, 4, 5, 6)
    # cubic: 2 keys at t=0,2: (a0, v0, b0), (a1, v1, b1)
    cub = struct.pack("<18f", 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 2, 0, 0, 0, 0, 0)
    ctimes = struct.pack("<2f", 0.0, 2.0)
    blobs = [times, ub, mat2, sp_idx, sp_val, cub, ctimes]
    buf, views = b"", []
    for bl in blobs:
        views.append({"buffer": 0, "byteOffset": len(buf), "byteLength": len(bl)})
        buf += bl + b"\0" * ((-len(bl)) % 4)
    views[1]["byteStride"] = 4
    doc = {
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": len(buf), "uri": _data_uri(buf)}],
        "bufferViews": views,
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "SCALAR"},
            {"bufferView": 1, "componentType": 5121, "normalized": True, "count": 2, "type": "VEC2"},
            {"bufferView": 2, "componentType": 5121, "count": 1, "type": "MAT2"},
            {"componentType": 5126, "count": 3, "type": "VEC3",
             "sparse": {"count": 2, "indices": {"bufferView": 3, "componentType": 5123},
                        "values": {"bufferView": 4}}},
            {"bufferView": 5, "componentType": 5126, "count": 6, "type": "VEC3"},
            {"bufferView": 6, "componentType": 5126, "count": 2, "type": "SCALAR"},
        ],
        "nodes": [{"name": "P", "children": [1], "translation": [10, 0, 0], "scale": [2, 2, 2]},
                  {"name": "C"}],
        "animations": [{"channels": [{"sampler": 0, "target": {"node": 1, "path": "translation"}},
                                     {"sampler": 1, "target": {"node": 0, "path": "translation"}}],
                        "samplers": [{"input": 0, "output": 3, "interpolation": "STEP"},
                                     {"input": 5, "output": 4, "interpolation": "CUBICSPLINE"}]}],
    }
    p = tmp_path / "t.gltf"
    p.write_text(json.dumps(doc))
    g = Gltf(str(p))
    assert np.allclose(g.accessor(1), [[1.0, 0.0], [128 / 255, 0.2]])
    assert np.allclose(g.accessor(2), [[1, 2, 3, 4]])
    assert np.allclose(g.accessor(3), [[0, 0, 0], [1, 2, 3], [4, 5, 6]])
    # STEP
    assert np.allclose(g.sample_channel(0, 0, 0.99), [0, 0, 0])
    assert np.allclose(g.sample_channel(0, 0, 1.0), [1, 2, 3])
    assert np.allclose(g.sample_channel(0, 0, 5.0), [4, 5, 6])
    # CUBICSPLINE with zero tangents: smoothstep 0 -> 2 (value at s = 0.25: 2 * (3s^2 - 2s^3))
    s = 0.25
    assert np.allclose(g.sample_channel(0, 1, 0.5), [2 * (3 * s * s - 2 * s ** 3), 0, 0])
    # world: parent T(10) S(2) at t=0.5 has translation (x_c(0.5), 0, 0), child STEP at 0.5 -> 0
    assert np.allclose(g.world_position(1, 0.5, 0), [2 * (3 * s * s - 2 * s ** 3), 0, 0])
    assert np.allclose(g.world_position(1, 1.5, 0), g.world_position(0, 1.5, 0) + 2 * np.array([1, 2, 3]))
    # tangents are scaled by the segment duration
    cub2 = struct.pack("<18f", 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)
    doc["buffers"][0]["uri"] = _data_uri(buf.replace(cub, cub2))
    p.write_text(json.dumps(doc))
    g = Gltf(str(p))
    td, s = 2.0, 0.5
    assert np.allclose(g.sample_channel(0, 1, 1.0), [td * (s ** 3 - 2 * s * s + s) * 1.0, 0, 0])


def test_gltf_read_slerp_and_measure():
    q0 = np.array([0, 0, 0, 1.0])
    q1 = np.array([0, math.sin(math.pi / 4), 0, math.cos(math.pi / 4)])   # 90° about Y
    q = gltf_read.quat_slerp(q0, q1, 0.5)
    assert np.allclose(q, [0, math.sin(math.pi / 8), 0, math.cos(math.pi / 8)])
    # the shortest arc is taken for antipodal input
    assert np.allclose(gltf_read.quat_slerp(q0, -q1, 0.5), q)
    # docs/MODEL.md reference: N=5, Δ=0.3 spacing measures 0.2719
    w = [0.000000, 0.203725, 0.413567, 0.656125, 1.000000]
    m = measured_accel(np.arange(5) / 12, np.array([[x, 0, 0] for x in w]))
    assert abs(m - 0.2719) < 1e-4, m
    w = [0.000000, 0.113131, 0.215144, 0.308412, 0.395012, 0.476727, 0.555048, 0.631168, 0.705989,
         0.780118, 0.853866, 0.927252, 1.000000]
    m = measured_accel(np.arange(13) / 24, np.array([[0, x, 0] for x in w]))
    assert abs(m - (-0.2132)) < 1e-4, m
    assert measured_accel([0, 1, 2], [[1, 1, 1]] * 3) is None
    assert measured_accel([0, 1], [[0, 0, 0], [1, 0, 0]]) is None


@pytest.mark.parametrize("bad", ["truncated.glb", "not_gltf.glb", "bad_json.gltf", "truncated_json.gltf",
                                 "oob_accessor.gltf", "missing_buffer.gltf"])
def test_gltf_read_rejects_bad_fixtures(bad, fixtures_dir):
    p = fixtures_dir / "bad" / bad
    assert p.is_file(), p
    with pytest.raises(Exception):
        g = Gltf(str(p))
        for i in range(len(g.json.get("accessors", []))):
            g.accessor(i)

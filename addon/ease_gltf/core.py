"""The add-on's logic without Blender: plain Python values in, plain values out.

    location key frames (floats) -> per-subsequence frames F -> the time map old -> new frames
    -> the exporter's frame -> seconds rate and the --keys times -> the ease-gltf command
    -> its JSON report (checked) -> the baked samples as Blender keys (frames, values)

and the program itself: where it is (preference, $EASE_GLTF_BIN, PATH), whether it is ease-gltf
(`--version`), and its speed model (`model --json`: the Δ range the sliders use and the category
thresholds), each asked once per program file (path, modification time, size).

Nothing here imports bpy (tests/addon_core checks it): engine.py reads the keys from Blender and
writes the result back, this module decides everything in between.
"""

import bisect
import json
import math
import os
import re
import shutil
import struct
import subprocess

KEY_MERGE = 1e-4                     # frames: keys of x/y/z F-curves closer than this are one key
FRAME_SNAP = 1e-3                    # frames: eased sample times this close to a whole frame snap to it
BINARY_NAME = "ease-gltf"
BINARY_ENV = "EASE_GLTF_BIN"
RUN_TIMEOUT = 600.0                  # seconds for one ease-gltf run
PROBE_TIMEOUT = 20.0                 # seconds for `--version` and `model --json`


class EaseError(Exception):
    """An error shown to the user as one line (Operator.report({'ERROR'}, str(error)))."""


# --------------------------------------------------------------------------------------------
# Numbers as the tool reads them

def f32(x):
    return struct.unpack("<f", struct.pack("<f", float(x)))[0]


def fmt_float(x):
    """Full precision (times: the float32 values the exporter wrote round-trip exactly)."""
    return repr(float(x))


def fmt_f32(x):
    """The shortest decimal that reads back as the same float32 (UI values are float32)."""
    x = float(x)
    for digits in range(1, 10):
        s = f"{x:.{digits}g}"
        if f32(float(s)) == f32(x):
            return s
    return repr(x)


# --------------------------------------------------------------------------------------------
# Key frames and the per-subsequence frames F

def merge_key_frames(frames):
    """Sorted union of key frames (of the x/y/z F-curves), keys closer than KEY_MERGE merged."""
    out = []
    for f in sorted(frames):
        if out and f - out[-1] < KEY_MERGE:
            continue
        out.append(f)
    return out


def keys_in(keys, span):
    """The key frames within span (first, last), ends included (to KEY_MERGE)."""
    lo, hi = span
    return [k for k in keys if lo - KEY_MERGE <= k <= hi + KEY_MERGE]


def row_gap(frames, old_gap):
    """Frames of a subsequence after the user's F: an unchanged F keeps a fractional gap."""
    if frames == round(old_gap):
        return old_gap
    return float(frames)


def new_key_frames(keys, row_frames):
    """Key frames after the rows' F: the first key stays, the others are cumulative sums of F."""
    out = [keys[0]]
    for i, frames in enumerate(row_frames):
        out.append(out[-1] + row_gap(frames, keys[i + 1] - keys[i]))
    return out


def check_rows(name, row_starts, keys, what="location"):
    """Raises when a per-subsequence list (its rows' start frames) no longer matches the keys."""
    if len(row_starts) != len(keys) - 1 or any(abs(s - k) > FRAME_SNAP for s, k in zip(row_starts, keys)):
        raise EaseError(
            f"'{name}': the per-subsequence list does not match its {len(keys)} {what} keys "
            f"(press 'Refresh from Keys')")


def subsequence_rows(keys, old_accels, accel):
    """The rows Refresh from Keys writes: (start, orig_frames, frames, accel) per subsequence.

    A is kept from the old rows when their count matches, else it is the slider's `accel`."""
    n = len(keys) - 1
    keep = len(old_accels) == n
    return [(keys[i], keys[i + 1] - keys[i], max(1, int(round(keys[i + 1] - keys[i]))),
             old_accels[i] if keep else accel) for i in range(n)]


class TimeMap:
    """frame -> new frame, piecewise linear between the key frames (F changes move the keys)."""

    def __init__(self, keys, new_keys):
        self.keys = list(keys)
        self.new_keys = list(new_keys)
        self.scales = [(new_keys[i + 1] - new_keys[i]) / (keys[i + 1] - keys[i])
                       for i in range(len(keys) - 1)]

    def segment(self, x):
        for i in range(len(self.keys) - 1):
            if x < self.keys[i + 1] - KEY_MERGE:
                return i
        return len(self.keys) - 2

    def __call__(self, x):
        if x < self.keys[0]:
            return x + self.new_keys[0] - self.keys[0]     # slope 1 outside, as τ
        if x > self.keys[-1]:
            return x + self.new_keys[-1] - self.keys[-1]
        i = self.segment(x)
        return self.new_keys[i] + (x - self.keys[i]) * self.scales[i]

    def key(self, x, left_x, right_x):
        """(frame, left handle frame, right handle frame) of a key moved by the map: a key on a
        key-frame scales each handle with its own side's segment (outside the key-frames: 1)."""
        keys, scales = self.keys, self.scales
        at_key = min(range(len(keys)), key=lambda k: abs(keys[k] - x))
        if abs(keys[at_key] - x) < KEY_MERGE:
            left = scales[at_key - 1] if at_key > 0 else 1.0
            right = scales[at_key] if at_key < len(scales) else 1.0
        elif x < keys[0] or x > keys[-1]:
            left = right = 1.0
        else:
            left = right = scales[self.segment(x)]
        nx = self(x)
        return nx, nx + (left_x - x) * left, nx + (right_x - x) * right


    def inverse(self, x):
        """new frame -> frame of the source keys (the map is increasing: F >= 1)."""
        if x < self.new_keys[0] or x > self.new_keys[-1]:
            return x - (self.new_keys[0] if x < self.new_keys[0] else self.new_keys[-1]) + (
                self.keys[0] if x < self.new_keys[0] else self.keys[-1])
        for i in range(len(self.new_keys) - 1):
            if x < self.new_keys[i + 1] - KEY_MERGE or i == len(self.new_keys) - 2:
                return self.keys[i] + (x - self.new_keys[i]) / self.scales[i]
        return x


# --------------------------------------------------------------------------------------------
# The time warp τ: every other channel follows the eased trajectory (docs/CLI.md, "Time warp")

def snap_frame(f, new_keys):
    """A frame within FRAME_SNAP of a key frame or of a whole frame snaps to it."""
    near_key = min(new_keys, key=lambda k: abs(k - f))
    if abs(near_key - f) < FRAME_SNAP:
        return near_key
    if abs(round(f) - f) < FRAME_SNAP:
        return float(round(f))
    return f


class Warp:
    """τ in frames: an output frame h -> the frame of the input whose pose is shown at h.

    From a report's warp (seconds of the exported file, first key at t0, `rate` frames per
    second); both frame lists snap to the key frames and whole frames; τ is linear between its
    samples and of slope 1 outside them, as ease-gltf resamples its followers."""

    def __init__(self, name, times, source_times, t0, rate, new_keys):
        if len(times) != len(source_times) or len(times) < 2:
            raise EaseError(f"'{name}': the time warp has {len(times)} times, "
                            f"{len(source_times)} source times")
        out, src = [], []
        for t, s in zip(times, source_times):
            h = snap_frame(new_keys[0] + (t - t0) * rate, new_keys)
            u = snap_frame(new_keys[0] + (s - t0) * rate, new_keys)
            if out and h - out[-1] < KEY_MERGE:
                if h in new_keys:
                    out[-1], src[-1] = h, u
                continue
            out.append(h)
            src.append(u)
        if any(b < a - KEY_MERGE for a, b in zip(src, src[1:])):
            raise EaseError(f"'{name}': the time warp goes backwards")
        self.frames, self.source = out, src

    @classmethod
    def identity(cls, frames):
        """τ(h) = h sampled at `frames` (with retimed_keys: a channel resampled at them)."""
        w = cls.__new__(cls)
        w.frames, w.source = list(frames), list(frames)
        return w

    def __call__(self, h):
        out, src = self.frames, self.source
        if h <= out[0]:
            return src[0] + (h - out[0])
        if h >= out[-1]:
            return src[-1] + (h - out[-1])
        i = bisect.bisect_right(out, h) - 1
        return src[i] + (h - out[i]) * (src[i + 1] - src[i]) / (out[i + 1] - out[i])

    def first_showing(self, u):
        """The first output frame whose pose is the input's at frame u or later (where a CONSTANT
        key moves: it shows exactly when the input shows it at τ(h))."""
        out, src = self.frames, self.source
        if u <= src[0] + KEY_MERGE:
            return out[0] + (u - src[0]) if u < src[0] - KEY_MERGE else out[0]
        if u > src[-1] + KEY_MERGE:
            return out[-1] + (u - src[-1])
        for h, s in zip(out, src):
            if s >= u - KEY_MERGE:
                return h
        return out[-1]


def export_offset(first_frame):
    """Whole frames added to what is exported so that no key comes before frame 0 (glTF
    times are >= 0); subtracted again when the result is read back."""
    return float(max(0, math.ceil(-first_frame - 1e-9))) if first_frame < 0 else 0.0


def moved_frames(tmap):
    """Where a channel is sampled when F moves the key-frames: every whole frame between the
    new key-frames, and the key-frames. Sampled, not keys moved: a channel's keys between two
    key-frames whose F differ would move the key poses (its value at a key-frame) otherwise;
    ease-gltf and Blender then both read the same LINEAR samples."""
    lo, hi = tmap.new_keys[0], tmap.new_keys[-1]
    frames = set(tmap.new_keys) | set(range(math.ceil(lo), math.floor(hi) + 1))
    return sorted(float(f) for f in frames)


def retimed_keys(keys, warp, tmap, evaluate):
    """The keys of a channel that follows τ: [(frame, value, source key index or None)].

    keys: [(frame, value, interpolation)] of the channel in the source action; tmap: the F time
    map (source frames -> the frames the warp's input has, its key-frames tmap.new_keys);
    evaluate(frame): the channel's value in the source action. Inside the key-frames one sample
    per warp frame, the input at τ(h) (written LINEAR, as ease-gltf writes its followers);
    outside, the channel's own keys with slope 1 (moved as the first / last key-frame is). A CONSTANT-only channel keeps its keys, each moved to the first
    frame that shows it. The index: the source key whose interpolation and handles to copy."""
    lo, hi = tmap.keys[0], tmap.keys[-1]
    shift = tmap.new_keys[-1] - hi
    before = [(x + tmap.new_keys[0] - lo, v, i) for i, (x, v, _) in enumerate(keys) if x < lo - KEY_MERGE]
    after = [(x + shift, v, i) for i, (x, v, _) in enumerate(keys) if x > hi + KEY_MERGE]
    if keys and all(interp == 'CONSTANT' for _x, _v, interp in keys):
        moved = [(warp.first_showing(tmap(x)), v, i) for i, (x, v, _) in enumerate(keys)
                 if lo - KEY_MERGE <= x <= hi + KEY_MERGE]
        return before + moved + after
    samples = [(h, evaluate(tmap.inverse(u)), None) for h, u in zip(warp.frames, warp.source)]
    return before + samples + after


# --------------------------------------------------------------------------------------------
# Refinable output: Bezier keys at the key-frames (more only where needed)

BEZIER_TOL = 1e-3            # relative to max(1, the channel's value range)


def _bezier_basis(t):
    u = 1.0 - t
    return u * u * u, 3 * u * u * t, 3 * u * t * t, t * t * t


def fit_segment(frames, values, i, j):
    """The inner control values (c1, c2) of one Bezier segment from sample i to sample j, handles
    at 1/3 and 2/3 of the frames (then the curve's value is a cubic in the frame): least squares
    over the samples between; and the largest error there."""
    a, b = frames[i], frames[j]
    y0, y1 = values[i], values[j]
    rows = []
    for k in range(i + 1, j):
        t = (frames[k] - a) / (b - a)
        b0, b1, b2, b3 = _bezier_basis(t)
        rows.append((b1, b2, values[k] - b0 * y0 - b3 * y1, k))
    c1, c2 = y0 + (y1 - y0) / 3, y0 + 2 * (y1 - y0) / 3
    if len(rows) >= 2:
        s11 = sum(r[0] * r[0] for r in rows)
        s12 = sum(r[0] * r[1] for r in rows)
        s22 = sum(r[1] * r[1] for r in rows)
        r1 = sum(r[0] * r[2] for r in rows)
        r2 = sum(r[1] * r[2] for r in rows)
        det = s11 * s22 - s12 * s12
        if abs(det) > 1e-15:
            c1, c2 = (r1 * s22 - r2 * s12) / det, (s11 * r2 - s12 * r1) / det
    worst, at = 0.0, None
    for b1, b2, rhs, k in rows:
        err = abs(b1 * c1 + b2 * c2 - rhs)
        if err > worst:
            worst, at = err, k
    return c1, c2, worst, at


def bezier_keys(frames, values, keep, tol=None):
    """Bezier keys that reproduce samples (frames, values) within tol: a key at every frame of
    `keep` (the key-frames) and at the ends, more where a segment is off by more than tol (split
    in halves). Returns [(frame, value, (left x, left y), (right x, right y))]."""
    if tol is None:
        tol = BEZIER_TOL * max(1.0, max(values) - min(values))
    n = len(frames)
    breaks = sorted({0, n - 1} | {k for k in range(n) if any(abs(frames[k] - f) < FRAME_SNAP for f in keep)})
    segments = []
    stack = list(zip(breaks, breaks[1:]))[::-1]
    while stack:
        i, j = stack.pop()
        c1, c2, worst, at = fit_segment(frames, values, i, j)
        if worst > tol and at is not None:
            mid = (i + j) // 2          # halves: fewer keys than splitting at the worst sample
            stack += [(mid, j), (i, mid)]
            continue
        segments.append((i, j, c1, c2))
    segments.sort()
    keys = []
    for i, j, c1, c2 in segments:
        a, b = frames[i], frames[j]
        right = (a + (b - a) / 3, c1)
        left_next = (b - (b - a) / 3, c2)
        if keys:
            keys[-1] = (keys[-1][0], keys[-1][1], keys[-1][2], right)
        else:
            keys.append((a, values[i], (a - (b - a) / 3, values[i]), right))
        keys.append((b, values[j], left_next, (b + (b - a) / 3, values[j])))
    return keys


# --------------------------------------------------------------------------------------------
# Frames <-> glTF seconds

def export_rate(spans, fps, candidates):
    """Frames per second of the exporter's frame -> seconds conversion.

    spans: (frames, seconds) of each exported channel from its first to its last key; the
    measured rate snaps to the first of `candidates` (fps, and the exporter's possible rules)
    within 1e-4; fps when nothing was measured."""
    rates = [frames / seconds for frames, seconds in spans if seconds > 0]
    if not rates:
        return fps
    measured = sum(rates) / len(rates)
    for candidate in candidates:
        if abs(measured - candidate) <= 1e-4 * candidate:
            return candidate
    return measured


def key_seconds(exported_times, new_keys, rate):
    """--keys: the times the exporter wrote for the keys, or (when it sampled the curve) the
    key frames through the frame -> seconds rule, as float32."""
    if len(exported_times) == len(new_keys):
        return list(exported_times)
    t0 = exported_times[0]
    return [f32(t0 + (k - new_keys[0]) / rate) for k in new_keys]


# The driving path of an object: its Blender F-curve paths, its glTF path, the --path value
PATHS = {
    "LOCATION": (("location",), "translation"),
    "ROTATION": (("rotation_euler", "rotation_quaternion"), "rotation"),
    "SCALE": (("scale",), "scale"),
}


def driving_path(choice, keyed):
    """The path an object is eased along: the panel's choice, or (AUTO, the CLI's rule)
    location if keyed, else rotation, else scale; keyed: the set of keyed PATHS names.
    None when the chosen (or no) path is keyed."""
    if choice != "AUTO":
        return choice if choice in keyed else None
    return next((p for p in ("LOCATION", "ROTATION", "SCALE") if p in keyed), None)


def to_blender(path, v):
    """A glTF value in Blender's axes (the importer's change): translation (x, y, z) ->
    (x, -z, y); scale (x, y, z) -> (x, z, y); rotation (x, y, z, w) -> quaternion (w, x, -z, y)."""
    if path == "rotation":
        return (v[3], v[0], -v[2], v[1])
    if path == "scale":
        return (v[0], v[2], v[1])
    return (v[0], -v[2], v[1])


def baked_keys(name, times, values, t0, rate, new_keys, path="translation"):
    """(frames, Blender values) of an eased channel (glTF seconds from t0, glTF axes).

    Sample times within FRAME_SNAP of a key frame or a whole frame snap to it; a duplicate of a
    key-frame time keeps the key-frame sample; values in Blender's axes (to_blender)."""
    if len(times) != len(values) or len(times) < 2:
        raise EaseError(f"'{name}': eased channel has {len(times)} times, {len(values)} values")
    frames, locations = [], []
    for t, v in zip(times, values):
        f = new_keys[0] + (t - t0) * rate
        near_key = min(new_keys, key=lambda k: abs(k - f))
        if abs(near_key - f) < FRAME_SNAP:
            f = near_key
        elif abs(round(f) - f) < FRAME_SNAP:
            f = float(round(f))
        location = to_blender(path, v)
        if frames and f - frames[-1] < KEY_MERGE:
            if f in new_keys:
                frames[-1], locations[-1] = f, location
            continue
        frames.append(f)
        locations.append(location)
    if abs(frames[0] - new_keys[0]) > FRAME_SNAP or abs(frames[-1] - new_keys[-1]) > FRAME_SNAP:
        raise EaseError(f"'{name}': eased channel spans frames {frames[0]:g}-{frames[-1]:g}, "
                        f"its keys {new_keys[0]:g}-{new_keys[-1]:g}")
    return frames, locations


# --------------------------------------------------------------------------------------------
# Runs and the report

def run_key(seconds, accels, path="translation"):
    """Objects with equal key times, per-subsequence Δs (None: the global one) and driving path
    share a run."""
    key = ("accel", tuple(seconds)) if accels is None else ("accels", tuple(seconds), tuple(accels))
    return key if path == "translation" else key + (path,)


def ease_command(binary, in_path, out_path, rate, nodes, seconds, accels, accel, driver=None,
                 space=None, model="", path="translation"):
    """The ease-gltf command of one run ("--flag=value": values that start with "-" must not
    read as flags). nodes: the eased nodes (None with a driver: every channel follows it);
    seconds: the key-frame times, or "auto" (ease-gltf finds them in a baked animation);
    model: a speed model file (`ease-gltf fit` writes them), "" for the program's own table;
    path: the glTF path the nodes are eased along (translation: the default, no flag)."""
    cmd = [binary, in_path, "-o", out_path, "--json", "-q", "--fps=" + fmt_float(rate)]
    if model:
        cmd.append("--model=" + model)
    if path != "translation":
        cmd.append("--path=" + path)
    if driver is not None:
        cmd.append("--driver=" + driver)
        cmd.append("--space=" + (space or "local"))
    else:
        cmd.append("--nodes=" + ",".join(nodes))
    if seconds == "auto":
        cmd.append("--keys=auto")
    else:
        cmd.append("--keys=" + ",".join(fmt_float(t) for t in seconds))
    if accels is not None:
        cmd.append("--accels=" + ",".join(fmt_f32(a) for a in accels))
    else:
        cmd.append("--accel=" + fmt_f32(accel))
    return cmd


def pick_driver(candidates):
    """The driver bone when none is picked: among [(name, depth, travel)] of the bones with
    location keys, the top-most one (fewest parents: the root or hips) that moves (travels more
    than 1e-4 of the furthest: imported keys carry float noise), the one that travels furthest
    among equals; None when no bone moves."""
    largest = max((c[2] for c in candidates), default=0.0)
    moving = [c for c in candidates if c[2] > 1e-4 * largest]   # float noise in imported keys: still
    if not moving or largest <= 0:
        return None
    return min(moving, key=lambda c: (c[1], -c[2]))[0]


def driver_channel(report, driver, warp):
    """The subsequences to show for a driver: its translation channel's (local space) or the
    world trajectory's, as {"subsequences": [...]}."""
    if warp.get("space") == "world":
        return {"subsequences": warp.get("subsequences") or []}
    for c in report.get("channels", []):
        if c.get("node_name") == driver and c.get("status") == "retimed":
            return c
    return {"subsequences": warp.get("subsequences") or []}


_FLAG_WORDS = (("--accels", "the per-subsequence A values"), ("--accel", "the Acceleration"),
               ("--keys", "the key frames"), ("--fps", "the frame rate"), ("--driver", "the driver bone"),
               ("--space", "Measured In"), ("--nodes", "the objects"), ("--warp", "the channels that follow"))
_LEAP = re.compile(r"τ covers ([0-9.]+) steps of the input in the output step at ([0-9.]+) s")
_SHORT = re.compile(r"(\d+) of (\d+) subsequences have no frame between their key-frames")


def blender_words(text, names=None, frame_of=None):
    """A line of ease-gltf (an error or a warning) in the animator's words: no command-line
    flags, no temporary file paths, object names for the exported nodes, frames for seconds.

    names: {exported node name: what to call it}; frame_of(seconds) -> frame."""
    text = str(text)
    names = names or {}
    m = _LEAP.search(text)
    who = next((label for node, label in names.items() if node in text), None)
    prefix = f"'{who}': " if who else ""
    if m:
        at = float(m.group(2))
        where = f"near frame {frame_of(at):.0f}" if frame_of else f"at {at:.3f} s"
        return (f"{prefix}the motion pauses or crawls {where}, inside a subsequence: the eased motion "
                f"does not, so the channels that follow hurry through it ({float(m.group(1)):.1f}x); "
                f"a location key there (a key pose) avoids it")
    m = _SHORT.search(text)
    if m:
        return (f"{prefix}{m.group(1)} of {m.group(2)} subsequences have their keys one frame apart "
                f"(as in a baked animation): easing cannot act there; keep only the key poses' "
                f"location keys")
    if text.startswith("error: "):
        parts = text[len("error: "):].split(": ", 1)
        if len(parts) == 2 and (os.sep in parts[0] or parts[0].endswith((".glb", ".gltf"))):
            text = "ease-gltf: " + parts[1]      # the temporary file's path says nothing
        else:
            text = "ease-gltf: " + text[len("error: "):]
    for node, label in names.items():
        text = text.replace(node, label)
    for flag, words in _FLAG_WORDS:
        text = re.sub(re.escape(flag) + r"(?![a-z-])", words, text)
    return text


def reason_words(reason, what="location"):
    """A report's reason for keeping a channel, in Blender's words (what: the path's word)."""
    text = str(reason or "")
    if text.startswith("STEP"):
        return f"its {what} keys are Constant (stepped): set them to Linear or Bezier to ease them"
    return text


def retimed_channel(report, node_name, label):
    """(the report's retimed channel of a node, None) or (None, why it was left as it is)."""
    chans = [c for c in report["channels"] if c.get("node_name") == node_name]
    if not chans:
        raise EaseError(f"ease-gltf reported no channel for '{label}'")
    for c in chans:
        if c.get("status") == "retimed":
            return c, None
    return None, chans[0].get("reason") or chans[0].get("status")


def measured_line(objects):
    """The status-bar line of an Apply: per object, the measured Δ of each subsequence."""
    parts = []
    for name, info in objects.items():
        measured = [s.get("measured_accel") for s in info["subsequences"]]
        shown = ", ".join("-" if m is None else f"{m:.3f}" for m in measured)
        parts.append(f"{name}: measured Δ {shown}")
    return "Eased " + "; ".join(parts)


# --------------------------------------------------------------------------------------------
# The program

def bundled_binary(folder=None):
    """The program packed inside the extension (scripts/package-addon --bundle), or None.

    Made executable when the zip extraction lost its mode bits (Python's zipfile does)."""
    folder = folder or os.path.dirname(os.path.abspath(__file__))
    name = BINARY_NAME + (".exe" if os.name == "nt" else "")
    path = os.path.join(folder, "bin", name)
    if not os.path.isfile(path):
        return None
    if not os.access(path, os.X_OK):
        try:
            os.chmod(path, os.stat(path).st_mode | 0o755)
        except OSError:
            return None
    return path


def find_binary(pref_path, abspath=None, bundled=None):
    """Path of the ease-gltf executable: the one bundled in the extension, else the preference,
    else $EASE_GLTF_BIN, else PATH.

    abspath: how a preference path is made absolute (Blender's `//` blend-relative paths);
    bundled: the bundled program's path (default: bundled_binary())."""
    bundled = bundled_binary() if bundled is None else bundled
    if bundled:
        return bundled
    path = (pref_path or "").strip()
    origin = "the add-on preferences"
    if not path:
        path = os.environ.get(BINARY_ENV, "").strip()
        origin = f"${BINARY_ENV}"
    if not path:
        found = shutil.which(BINARY_NAME)
        if found:
            return found
        raise EaseError(f"the {BINARY_NAME} program was not found: set its path in Preferences > "
                        f"Add-ons > Ease glTF, or install the extension's build that includes it")
    path = os.path.expanduser(abspath(path) if abspath else path)
    if not os.path.isfile(path):
        found = shutil.which(path) if os.sep not in path else None
        if found:
            return found
        raise EaseError(f"{BINARY_NAME} binary not found at '{path}' (set in {origin})")
    if not os.access(path, os.X_OK):
        raise EaseError(f"{BINARY_NAME} binary '{path}' is not executable (set in {origin})")
    return path


def stderr_line(stderr):
    """The line to show of a failed run: its last `error...` line, else its last line."""
    lines = [ln.strip() for ln in (stderr or "").splitlines() if ln.strip()]
    errors = [ln for ln in lines if ln.lower().startswith("error")]
    if errors:
        return errors[-1]
    return lines[-1] if lines else ""


def run(cmd, timeout=RUN_TIMEOUT):
    """stdout of a successful run of the program; raises EaseError with its error line."""
    try:
        proc = subprocess.run(cmd, stdin=subprocess.DEVNULL, capture_output=True, text=True,
                              errors="replace", timeout=timeout)
    except FileNotFoundError:
        raise EaseError(f"cannot run '{cmd[0]}': file not found") from None
    except PermissionError:
        raise EaseError(f"cannot run '{cmd[0]}': permission denied") from None
    except subprocess.TimeoutExpired:
        raise EaseError(f"'{cmd[0]}' did not finish in {timeout:.0f} s") from None
    except OSError as exc:
        raise EaseError(f"cannot run '{cmd[0]}': {exc.strerror or exc}") from None
    if proc.returncode != 0:
        line = stderr_line(proc.stderr)
        if not line:
            line = f"{os.path.basename(cmd[0])} exited with status {proc.returncode}"
        raise EaseError(line)
    return proc.stdout


def parse_report(stdout, program):
    """ease-gltf's JSON report, checked to have its `channels` list."""
    try:
        report = json.loads(stdout)
    except ValueError as exc:
        raise EaseError(f"{os.path.basename(program)} printed no readable JSON report ({exc})") from None
    if not isinstance(report, dict) or not isinstance(report.get("channels"), list):
        raise EaseError(f"{os.path.basename(program)}: the JSON report has no 'channels' list")
    return report


def run_binary(cmd):
    """Run ease-gltf, return its JSON report; raises EaseError with its stderr line."""
    return parse_report(run(cmd), cmd[0])


class Model:
    """The speed model as `ease-gltf model --json` prints it (docs/CLI.md).

    accepted_range is what --accel accepts (the sliders' range); the thresholds give the
    categories."""

    def __init__(self, data, program="ease-gltf"):
        def fail(what):
            raise EaseError(f"{os.path.basename(program)} model --json: {what}")

        def pair(key):
            v = data.get(key)
            ok = isinstance(v, list) and len(v) == 2 and all(_is_number(x) for x in v)
            if not (ok and v[0] <= 0 <= v[1]):
                fail(f"'{key}' is not a range [lo <= 0 <= hi]")
            return float(v[0]), float(v[1])

        if not isinstance(data, dict):
            fail("not a JSON object")
        self.version = data.get("version")
        self.name = data.get("name")
        self.origin = data.get("origin")
        self.positive_range = pair("positive_range")
        self.accepted_range = pair("accepted_range")
        th = data.get("thresholds")
        if not (isinstance(th, dict) and _is_number(th.get("ease_in_below"))
                and _is_number(th.get("ease_out_above")) and th["ease_in_below"] <= th["ease_out_above"]):
            fail("'thresholds' needs ease_in_below <= ease_out_above")
        self.ease_in_below = float(th["ease_in_below"])
        self.ease_out_above = float(th["ease_out_above"])
        self.coefficients = data.get("coefficients")

    def category(self, accel):
        """The report's category of a Δ (None: a part that stands still)."""
        if accel is None:
            return "still"
        if accel < self.ease_in_below:
            return "ease-in"
        if accel > self.ease_out_above:
            return "ease-out"
        return "even"

    def describe(self):
        """Δ's meaning with this model's thresholds (the sliders' tooltip)."""
        return (f"Average normalized acceleration Δ: > {self.ease_out_above:g} ease-out (accelerating "
                f"away from a key-frame), < {self.ease_in_below:g} ease-in (decelerating into one), "
                f"otherwise even")


CATEGORY_WORDS = {
    # the paper's category: (what the animator sees, the speed, Blender's easing of the same)
    "ease-out": ("slow out of the key", "accelerating", "Ease In"),
    "ease-in": ("slow into the key", "decelerating", "Ease Out"),
    "even": ("even spacing", "constant speed", "Linear"),
    "still": ("still", "not moving", "Constant"),
}


def category_words(category):
    """A category in both words: "slow out of the key (accelerating; Blender: Ease In)" — the
    paper's ease-out accelerates away from a key, which Blender's easing calls Ease In."""
    words = CATEGORY_WORDS.get(category)
    if words is None:
        return str(category)
    return f"{words[0]} ({words[1]}; Blender: {words[2]})"


def _is_number(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and x == x and abs(x) != float("inf")


_ASKED = {}   # (question, path) -> (file identity, answer or EaseError)


def _ask_once(question, path, answer):
    """answer(path), remembered until the file at path changes (mtime, size, inode)."""
    try:
        st = os.stat(path)
    except OSError as exc:
        raise EaseError(f"cannot run '{path}': {exc.strerror or exc}") from None
    ident = (st.st_mtime_ns, st.st_size, st.st_ino)
    hit = _ASKED.get((question, path))
    if hit is None or hit[0] != ident:
        try:
            hit = (ident, answer(path))
        except EaseError as exc:
            hit = (ident, exc)
        _ASKED[(question, path)] = hit
    if isinstance(hit[1], EaseError):
        raise hit[1]
    return hit[1]


def _version(path):
    out = run([path, "--version"], timeout=PROBE_TIMEOUT).strip()
    first = out.splitlines()[0] if out else ""
    words = first.split()
    if len(words) != 2 or words[0] != BINARY_NAME:
        shown = first if len(first) <= 60 else first[:57] + "..."
        raise EaseError(f"'{path}' is not {BINARY_NAME} (--version printed '{shown}')")
    return words[1]


def _model(path, model_file=""):
    stdout = run([path, "model", "--json"] + (["--model=" + model_file] if model_file else []),
                 timeout=PROBE_TIMEOUT)
    try:
        data = json.loads(stdout)
    except ValueError as exc:
        raise EaseError(f"{os.path.basename(path)} model --json printed no readable JSON ({exc})") from None
    return Model(data, path)


def binary_version(path):
    """The version `path --version` gives if the program is ease-gltf; raises EaseError."""
    return _ask_once("version", path, _version)


def model_of(path, model_file=""):
    """The speed model of the program at path (`model --json`), or of the model file it reads
    (`model --json --model=FILE`), asked once per program file and model file."""
    if not model_file:
        return _ask_once("model", path, _model)
    try:
        st = os.stat(model_file)
    except OSError as exc:
        raise EaseError(f"cannot read the speed model file '{model_file}': {exc.strerror or exc}") from None
    question = ("model", model_file, st.st_mtime_ns, st.st_size, st.st_ino)
    return _ask_once(question, path, lambda p: _model(p, model_file))

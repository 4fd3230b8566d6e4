"""A small, independent glTF 2.0 reader for the Blender tests.

Pure Python (stdlib + numpy). It shares no code with the Rust tool: it is the
independent check of what the tool wrote.

Covers: .glb and .gltf, external buffers (percent-encoded relative uris), data
URIs (base64 or percent-encoded), accessors (all component types, normalized,
byteStride, matrix column padding, sparse, accessors without bufferView = zeros),
animation sampling (LINEAR lerp, slerp for rotation, STEP, CUBICSPLINE per the
glTF spec with tangents scaled by the segment duration, clamping outside the
key range) and node local/world transforms at a time t (TRS of the parent chain;
`matrix` nodes used as they are).

    g = Gltf("out.glb")
    g.world_position(node, t, anim=0)           # glTF coordinates
    g.world_position(node, t, 0, quat="nlerp")  # rotations as Blender evaluates imported keys
    g.sample_channel_many(anim, channel, times) # vectorized sampling
    gltf_to_blender(p)                          # (x, y, z) -> (x, -z, y)
    measured_accel(times, positions)            # Δ exactly as docs/CLI.md defines it
"""

from __future__ import annotations

import base64
import bisect
import json
import math
import os
import struct
import urllib.parse

import numpy as np

__all__ = ["Gltf", "GltfError", "gltf_to_blender", "trs_matrix", "quat_slerp", "measured_accel"]


class GltfError(Exception):
    pass


GLB_MAGIC = 0x46546C67  # b"glTF"
CHUNK_JSON = 0x4E4F534A
CHUNK_BIN = 0x004E4942

COMPONENT = {
    # componentType: (numpy dtype, size in bytes)
    5120: (np.dtype("<i1"), 1),
    5121: (np.dtype("<u1"), 1),
    5122: (np.dtype("<i2"), 2),
    5123: (np.dtype("<u2"), 2),
    5125: (np.dtype("<u4"), 4),
    5126: (np.dtype("<f4"), 4),
}

NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}


def gltf_to_blender(p):
    """glTF is Y-up, Blender Z-up: (x, y, z) -> (x, -z, y)."""
    x, y, z = (float(v) for v in p)
    return np.array([x, -z, y])


def _normalize_ints(a: np.ndarray, ctype: int) -> np.ndarray:
    a = a.astype(np.float64)
    if ctype == 5120:
        return np.maximum(a / 127.0, -1.0)
    if ctype == 5121:
        return a / 255.0
    if ctype == 5122:
        return np.maximum(a / 32767.0, -1.0)
    if ctype == 5123:
        return a / 65535.0
    if ctype == 5125:
        return a / 4294967295.0
    raise GltfError(f"normalized accessor with componentType {ctype}")


def _decode_data_uri(uri: str) -> bytes:
    head, sep, payload = uri.partition(",")
    if not sep:
        raise GltfError("malformed data URI")
    if head.endswith(";base64"):
        return base64.b64decode(payload)
    return urllib.parse.unquote_to_bytes(payload)


# ----------------------------------------------------------------------------
# quaternions and matrices (glTF order x, y, z, w)


def quat_normalize(q):
    q = np.asarray(q, dtype=np.float64)
    n = math.sqrt(float(np.dot(q, q)))
    return q / n if n > 0 else np.array([0.0, 0.0, 0.0, 1.0])


def quat_slerp(a, b, s):
    """Spherical interpolation along the shortest arc (glTF spec appendix)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    d = float(np.dot(a, b))
    if d < 0.0:
        b = -b
        d = -d
    if d > 0.9995:
        return quat_normalize(a + s * (b - a))
    ang = math.acos(min(1.0, d))
    sa = math.sin(ang)
    return quat_normalize(a * (math.sin((1.0 - s) * ang) / sa) + b * (math.sin(s * ang) / sa))


def quat_matrix(q):
    x, y, z, w = (float(v) for v in quat_normalize(q))
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def trs_matrix(t, r, s):
    m = np.eye(4)
    m[:3, :3] = quat_matrix(r) * np.asarray(s, dtype=np.float64)[None, :]
    m[:3, 3] = np.asarray(t, dtype=np.float64)
    return m


# ----------------------------------------------------------------------------


class Gltf:
    def __init__(self, path: str):
        self.path = os.path.abspath(path)
        self.base_dir = os.path.dirname(self.path)
        with open(self.path, "rb") as f:
            data = f.read()
        self.glb_bin = None
        if data[:4] == b"glTF":
            self.is_glb = True
            self.json = self._parse_glb(data)
        else:
            self.is_glb = False
            self.json = json.loads(data.decode("utf-8"))
        self._buffers: dict[int, bytes] = {}
        self._acc_cache: dict[int, np.ndarray] = {}
        self._samp_cache: dict = {}
        self.nodes = self.json.get("nodes", [])
        self.animations = self.json.get("animations", [])
        self.parent: dict[int, int] = {}
        for i, n in enumerate(self.nodes):
            for c in n.get("children", []):
                self.parent[c] = i

    # --- container -----------------------------------------------------------

    def _parse_glb(self, data: bytes):
        magic, version, length = struct.unpack_from("<III", data, 0)
        if magic != GLB_MAGIC or version != 2:
            raise GltfError("not a glTF 2.0 GLB")
        if length > len(data):
            raise GltfError("GLB length beyond end of file")
        off = 12
        doc = None
        while off + 8 <= length:
            clen, ctype = struct.unpack_from("<II", data, off)
            chunk = data[off + 8: off + 8 + clen]
            if ctype == CHUNK_JSON and doc is None:
                doc = json.loads(chunk.decode("utf-8"))
            elif ctype == CHUNK_BIN and self.glb_bin is None:
                self.glb_bin = bytes(chunk)
            off += 8 + clen
            off += (-off) % 4
        if doc is None:
            raise GltfError("GLB without JSON chunk")
        return doc

    def buffer(self, i: int) -> bytes:
        if i not in self._buffers:
            b = self.json["buffers"][i]
            uri = b.get("uri")
            if uri is None:
                if not self.is_glb or i != 0 or self.glb_bin is None:
                    raise GltfError(f"buffer {i} has no uri and no GLB BIN chunk")
                data = self.glb_bin
            elif uri.startswith("data:"):
                data = _decode_data_uri(uri)
            else:
                p = os.path.join(self.base_dir, urllib.parse.unquote(uri))
                with open(p, "rb") as f:
                    data = f.read()
            if len(data) < b.get("byteLength", 0):
                raise GltfError(f"buffer {i} shorter than byteLength")
            self._buffers[i] = data
        return self._buffers[i]

    def external_files(self) -> list[str]:
        """Absolute paths of every external (non data:) buffer and image uri."""
        out = []
        for key in ("buffers", "images"):
            for item in self.json.get(key, []):
                uri = item.get("uri")
                if uri and not uri.startswith("data:"):
                    out.append(os.path.join(self.base_dir, urllib.parse.unquote(uri)))
        return out

    # --- accessors -----------------------------------------------------------

    def _view_elements(self, view_idx: int, byte_offset: int, count: int, ctype: int, ncomp: int,
                       atype: str) -> np.ndarray:
        """Raw elements (count, ncomp) in the component dtype (little-endian)."""
        view = self.json["bufferViews"][view_idx]
        buf = self.buffer(view["buffer"])
        dtype, csize = COMPONENT[ctype]
        if atype in ("MAT2", "MAT3", "MAT4"):
            # matrix columns start on 4-byte boundaries
            n = {"MAT2": 2, "MAT3": 3, "MAT4": 4}[atype]
            col = n * csize
            col_padded = col + (-col) % 4
            elem_size = n * col_padded
        else:
            n, col, col_padded = 1, ncomp * csize, ncomp * csize
            elem_size = col
        stride = view.get("byteStride") or elem_size
        if count == 0:
            return np.zeros((0, ncomp), dtype=dtype)
        start = view.get("byteOffset", 0) + byte_offset
        end = start + stride * (count - 1) + elem_size
        if end > view.get("byteOffset", 0) + view["byteLength"] or end > len(buf):
            raise GltfError(f"accessor data beyond bufferView {view_idx}")
        raw = np.frombuffer(buf, dtype=np.uint8, count=end - start, offset=start)
        rows = np.lib.stride_tricks.as_strided(raw, shape=(count, elem_size), strides=(stride, 1))
        if col_padded != col:
            rows = np.concatenate([rows[:, c * col_padded: c * col_padded + col] for c in range(n)], axis=1)
        return np.ascontiguousarray(rows).view(dtype).reshape(count, ncomp)

    def accessor(self, i: int) -> np.ndarray:
        """Accessor i as float64 array (count, ncomp), normalization applied."""
        if i in self._acc_cache:
            return self._acc_cache[i]
        acc = self.json["accessors"][i]
        ctype = acc["componentType"]
        atype = acc["type"]
        ncomp = NCOMP[atype]
        count = acc["count"]
        if "bufferView" in acc:
            raw = self._view_elements(acc["bufferView"], acc.get("byteOffset", 0), count, ctype, ncomp, atype)
        else:
            raw = np.zeros((count, ncomp), dtype=COMPONENT[ctype][0])
        raw = raw.copy()
        sp = acc.get("sparse")
        if sp:
            scount = sp["count"]
            ind = sp["indices"]
            idx = self._view_elements(ind["bufferView"], ind.get("byteOffset", 0), scount,
                                      ind["componentType"], 1, "SCALAR").reshape(scount).astype(np.int64)
            val = sp["values"]
            vals = self._view_elements(val["bufferView"], val.get("byteOffset", 0), scount, ctype, ncomp, atype)
            if scount and (idx.max() >= count or idx.min() < 0):
                raise GltfError(f"sparse index out of range in accessor {i}")
            raw[idx] = vals
        if acc.get("normalized") and ctype != 5126:
            out = _normalize_ints(raw, ctype)
        else:
            out = raw.astype(np.float64)
        self._acc_cache[i] = out
        return out

    def accessor_f32(self, i: int) -> np.ndarray:
        return self.accessor(i).astype(np.float32)

    # --- nodes ----------------------------------------------------------------

    def node_index(self, name_or_index) -> int:
        if isinstance(name_or_index, int):
            return name_or_index
        for i, n in enumerate(self.nodes):
            if n.get("name") == name_or_index:
                return i
        raise KeyError(name_or_index)

    def static_trs(self, node: int):
        n = self.nodes[node]
        return (np.array(n.get("translation", [0.0, 0.0, 0.0]), dtype=np.float64),
                np.array(n.get("rotation", [0.0, 0.0, 0.0, 1.0]), dtype=np.float64),
                np.array(n.get("scale", [1.0, 1.0, 1.0]), dtype=np.float64))

    def ancestors(self, node: int) -> list[int]:
        out = []
        seen = {node}
        p = self.parent.get(node)
        while p is not None and p not in seen:
            out.append(p)
            seen.add(p)
            p = self.parent.get(p)
        return out

    def scene_nodes(self) -> set[int]:
        """Nodes reachable from the default scene (what an importer shows)."""
        scenes = self.json.get("scenes", [])
        if not scenes:
            return set(range(len(self.nodes)))
        sc = scenes[self.json.get("scene", 0)]
        out, stack = set(), list(sc.get("nodes", []))
        while stack:
            n = stack.pop()
            if n in out:
                continue
            out.add(n)
            stack.extend(self.nodes[n].get("children", []))
        return out

    def joints(self) -> set[int]:
        out = set()
        for s in self.json.get("skins", []):
            out.update(s.get("joints", []))
        return out

    # --- animation ------------------------------------------------------------

    def channel_target(self, anim: int, ch: int):
        """(node, path) of a channel, also for KHR_animation_pointer to /nodes/N/trs; else (None, path)."""
        c = self.animations[anim]["channels"][ch]
        tgt = c.get("target", {})
        path = tgt.get("path")
        if "node" in tgt:
            return tgt["node"], path
        ptr = tgt.get("extensions", {}).get("KHR_animation_pointer", {}).get("pointer")
        if ptr:
            parts = ptr.split("/")
            if len(parts) == 4 and parts[1] == "nodes" and parts[3] in ("translation", "rotation", "scale"):
                return int(parts[2]), parts[3]
        return None, path

    def sampler_data(self, anim: int, sampler: int):
        key = (anim, sampler)
        if key not in self._samp_cache:
            self._samp_cache[key] = self._sampler_data(anim, sampler)
        return self._samp_cache[key][:3]

    def _sampler_data(self, anim: int, sampler: int):
        s = self.animations[anim]["samplers"][sampler]
        times = self.accessor(s["input"])[:, 0]
        out = self.accessor(s["output"])
        interp = s.get("interpolation", "LINEAR")
        n = len(times)
        if n == 0:
            return times, out.reshape(0, max(1, out.shape[1])), interp, []
        k = 3 if interp == "CUBICSPLINE" else 1
        if out.size % (n * k):
            raise GltfError(f"animation {anim} sampler {sampler}: output count does not match input")
        out = out.reshape(n * k, -1)
        if interp == "CUBICSPLINE":
            out = out.reshape(n, 3, -1)
        return times, out, interp, times.tolist()

    def sample(self, anim: int, sampler: int, t: float, path: str | None = None,
               quat: str = "slerp") -> np.ndarray | None:
        """Value of a sampler at time t (clamped outside the key range).

        Rotation: slerp (glTF spec); quat="nlerp" gives the normalized component-wise lerp
        along the shortest arc, which is what Blender evaluates from imported LINEAR keys.
        """
        self.sampler_data(anim, sampler)
        times, out, interp, tlist = self._samp_cache[(anim, sampler)]
        n = len(times)
        if n == 0:
            return None
        rot = path == "rotation"
        cubic = interp == "CUBICSPLINE"

        def value(i):
            return out[i, 1] if cubic else out[i]

        if t <= times[0] or n == 1:
            v = value(0)
        elif t >= times[-1]:
            v = value(n - 1)
        else:
            i = bisect.bisect_right(tlist, t) - 1
            t0, t1 = float(times[i]), float(times[i + 1])
            td = t1 - t0
            if td <= 0:
                v = value(i + 1)
            else:
                s = (t - t0) / td
                if interp == "STEP":
                    v = value(i)
                elif cubic:
                    v0, b0 = out[i, 1], out[i, 2]
                    v1, a1 = out[i + 1, 1], out[i + 1, 0]
                    s2, s3 = s * s, s * s * s
                    v = ((2 * s3 - 3 * s2 + 1) * v0 + td * (s3 - 2 * s2 + s) * b0
                         + (-2 * s3 + 3 * s2) * v1 + td * (s3 - s2) * a1)
                elif rot and quat == "slerp":
                    v = quat_slerp(value(i), value(i + 1), s)
                elif rot:
                    a, b = value(i), value(i + 1)
                    if float(np.dot(a, b)) < 0.0:
                        b = -b
                    v = a + s * (b - a)
                else:
                    v = value(i) + s * (value(i + 1) - value(i))   # exact when both keys are equal
        v = np.array(v, dtype=np.float64)
        if rot:
            v = quat_normalize(v)
        return v

    def sample_many(self, anim: int, sampler: int, ts, path: str | None = None) -> np.ndarray:
        """Vectorized sample() for many times (rotation falls back to the scalar slerp)."""
        ts = np.asarray(ts, dtype=np.float64)
        if path == "rotation":
            return np.array([self.sample(anim, sampler, float(t), path) for t in ts])
        self.sampler_data(anim, sampler)
        times, out, interp, _ = self._samp_cache[(anim, sampler)]
        n = len(times)
        if n == 0:
            raise GltfError("sampler without keys")
        cubic = interp == "CUBICSPLINE"
        vals = out[:, 1] if cubic else out
        if n == 1:
            return np.repeat(vals[:1], len(ts), axis=0)
        i = np.clip(np.searchsorted(times, ts, side="right") - 1, 0, n - 2)
        t0, t1 = times[i], times[i + 1]
        td = t1 - t0
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(td > 0, (ts - t0) / np.where(td > 0, td, 1.0), 1.0)
        s = np.clip(s, 0.0, 1.0)[:, None]
        if interp == "STEP":
            res = vals[i].copy()
            res[(ts >= t1)] = vals[i + 1][(ts >= t1)]
        elif cubic:
            s2, s3 = s * s, s * s * s
            tdc = td[:, None]
            res = ((2 * s3 - 3 * s2 + 1) * out[i, 1] + tdc * (s3 - 2 * s2 + s) * out[i, 2]
                   + (-2 * s3 + 3 * s2) * out[i + 1, 1] + tdc * (s3 - s2) * out[i + 1, 0])
        else:
            res = vals[i] + s * (vals[i + 1] - vals[i])
        res[ts <= times[0]] = vals[0]
        res[ts >= times[-1]] = vals[-1]
        return res

    def sample_channel_many(self, anim: int, ch: int, ts) -> np.ndarray:
        c = self.animations[anim]["channels"][ch]
        _, path = self.channel_target(anim, ch)
        return self.sample_many(anim, c["sampler"], ts, path)

    def channel_times(self, anim: int, ch: int) -> np.ndarray:
        c = self.animations[anim]["channels"][ch]
        return self.sampler_data(anim, c["sampler"])[0]

    def sample_channel(self, anim: int, ch: int, t: float) -> np.ndarray | None:
        c = self.animations[anim]["channels"][ch]
        _, path = self.channel_target(anim, ch)
        return self.sample(anim, c["sampler"], t, path)

    def _anim_overrides(self, anim: int | None, t: float, quat: str = "slerp") -> dict:
        """{(node, path): value} for the animation at time t. First channel wins on duplicates."""
        res = {}
        if anim is None or anim >= len(self.animations):
            return res
        for ci, c in enumerate(self.animations[anim].get("channels", [])):
            node, path = self.channel_target(anim, ci)
            if node is None or path not in ("translation", "rotation", "scale"):
                continue
            if (node, path) in res:
                continue
            v = self.sample(anim, c["sampler"], t, path, quat)
            if v is not None and len(v) == (4 if path == "rotation" else 3):
                res[(node, path)] = v
        return res

    def animated_nodes(self, anim: int | None) -> set[int]:
        if anim is None or anim >= len(self.animations):
            return set()
        out = set()
        for ci in range(len(self.animations[anim].get("channels", []))):
            node, path = self.channel_target(anim, ci)
            if node is not None and path in ("translation", "rotation", "scale"):
                out.add(node)
        return out

    def local_trs(self, node: int, t: float, anim: int | None = None, _ov=None):
        ov = self._anim_overrides(anim, t) if _ov is None else _ov
        tr, r, s = self.static_trs(node)
        tr = ov.get((node, "translation"), tr)
        r = ov.get((node, "rotation"), r)
        s = ov.get((node, "scale"), s)
        return tr, r, s

    def local_translation(self, node: int, t: float, anim: int | None = None) -> np.ndarray:
        return self.local_trs(node, t, anim)[0]

    def local_matrix(self, node: int, t: float, anim: int | None = None, _ov=None) -> np.ndarray:
        n = self.nodes[node]
        if "matrix" in n:
            return np.array(n["matrix"], dtype=np.float64).reshape(4, 4).T  # column-major
        return trs_matrix(*self.local_trs(node, t, anim, _ov))

    def world_matrices(self, nodes, t: float, anim: int | None = None, quat: str = "slerp") -> dict:
        """{node: 4x4 world matrix} at time t for the given nodes (and their ancestors)."""
        ov = self._anim_overrides(anim, t, quat)
        memo: dict[int, np.ndarray] = {}

        def world(n):
            if n in memo:
                return memo[n]
            chain = [n] + self.ancestors(n)
            # evaluate from the root down
            m = None
            for k in reversed(chain):
                if k in memo:
                    m = memo[k]
                    continue
                loc = self.local_matrix(k, t, anim, ov)
                m = loc if m is None else m @ loc
                memo[k] = m
            return memo[n]

        return {n: world(n) for n in nodes}

    def world_matrix(self, node: int, t: float, anim: int | None = None, quat: str = "slerp") -> np.ndarray:
        return self.world_matrices([node], t, anim, quat)[node]

    def world_position(self, node: int, t: float, anim: int | None = None, quat: str = "slerp") -> np.ndarray:
        return self.world_matrix(node, t, anim, quat)[:3, 3].copy()

    def world_positions(self, nodes, t: float, anim: int | None = None, quat: str = "slerp") -> dict:
        return {n: m[:3, 3].copy() for n, m in self.world_matrices(nodes, t, anim, quat).items()}

    def scene_extent(self, anim: int | None = None, times=None) -> float:
        """Largest |coordinate| of any scene node's world origin at the given times (rough scene size)."""
        nodes = self.scene_nodes()
        ts = list(times) if times is not None else [0.0]
        ext = 0.0
        for t in ts:
            for p in self.world_positions(nodes, t, anim).values():
                ext = max(ext, float(np.max(np.abs(p))))
        return ext


def measured_accel(times, positions):
    """Δ of CLI.md: least-squares slope of δ_k over t̂_k; None when L = 0 or N < 3."""
    t = np.asarray(times, dtype=np.float64)
    p = np.asarray(positions, dtype=np.float64)
    n = len(t)
    if n < 3:
        return None
    d = np.linalg.norm(p[1:] - p[:-1], axis=1)
    dt = t[1:] - t[:-1]
    L = float(d.sum())
    T = float(t[-1] - t[0])
    if L == 0.0 or T <= 0.0:
        return None
    delta = (d / dt) / (L / T)
    tk = t[:-1]
    h = tk - tk.mean()
    hm = float(np.max(np.abs(h)))
    if hm == 0.0:
        return None
    th = h / hm
    x = th - th.mean()
    den = float(np.dot(x, x))
    if den == 0.0:
        return None
    return float(np.dot(x, delta - delta.mean()) / den)

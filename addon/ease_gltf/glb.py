"""A minimal reader for the binary glTF (.glb) files that the exporter and ease-gltf write.

Only what the add-on needs: the JSON chunk and float accessors (with byteStride and sparse
substitution). Values are returned as Python floats holding the stored float32 values exactly.
"""

import json
import struct

_COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
_INDEX_FORMATS = {5121: ("B", 1), 5123: ("H", 2), 5125: ("I", 4)}


class GlbError(Exception):
    pass


class Glb:
    def __init__(self, path):
        self.path = path
        try:
            with open(path, "rb") as fh:
                data = fh.read()
        except OSError as exc:
            raise GlbError(f"{path}: {exc.strerror or exc}") from None
        if len(data) < 20 or data[:4] != b"glTF":
            raise GlbError(f"{path}: not a binary glTF (.glb) file")
        _magic, version, length = struct.unpack_from("<4sII", data, 0)
        if version != 2:
            raise GlbError(f"{path}: glTF container version {version}, expected 2")
        offset = 12
        self.json = None
        self.bin = b""
        while offset + 8 <= min(length, len(data)):
            chunk_len, chunk_type = struct.unpack_from("<II", data, offset)
            chunk = data[offset + 8: offset + 8 + chunk_len]
            if chunk_type == 0x4E4F534A:  # JSON
                try:
                    self.json = json.loads(chunk.decode("utf-8"))
                except ValueError as exc:
                    raise GlbError(f"{path}: unreadable JSON chunk ({exc})") from None
            elif chunk_type == 0x004E4942 and not self.bin:  # BIN
                self.bin = chunk
            offset += 8 + chunk_len + ((4 - chunk_len % 4) % 4 if chunk_len % 4 else 0)
        if self.json is None:
            raise GlbError(f"{path}: no JSON chunk")

    # -- accessors -------------------------------------------------------------------------
    def _view_bytes(self, view_index):
        view = self.json["bufferViews"][view_index]
        if view.get("buffer", 0) != 0:
            raise GlbError(f"{self.path}: buffer {view.get('buffer')} is not the GLB buffer")
        start = view.get("byteOffset", 0)
        return view, self.bin[start: start + view["byteLength"]]

    def accessor(self, index):
        """The accessor's elements as a list of tuples of floats."""
        acc = self.json["accessors"][index]
        if acc.get("componentType") != 5126:
            raise GlbError(f"{self.path}: accessor {index} is not float")
        n = _COMPONENTS[acc["type"]]
        count = acc["count"]
        if "bufferView" in acc:
            view, raw = self._view_bytes(acc["bufferView"])
            stride = view.get("byteStride") or 4 * n
            base = acc.get("byteOffset", 0)
            fmt = "<%df" % n
            out = [struct.unpack_from(fmt, raw, base + i * stride) for i in range(count)]
        else:
            out = [(0.0,) * n for _ in range(count)]
        sparse = acc.get("sparse")
        if sparse:
            ind = sparse["indices"]
            ifmt, isize = _INDEX_FORMATS[ind["componentType"]]
            _v, iraw = self._view_bytes(ind["bufferView"])
            _v, vraw = self._view_bytes(sparse["values"]["bufferView"])
            ib = ind.get("byteOffset", 0)
            vb = sparse["values"].get("byteOffset", 0)
            for k in range(sparse["count"]):
                (i,) = struct.unpack_from("<" + ifmt, iraw, ib + k * isize)
                out[i] = struct.unpack_from("<%df" % n, vraw, vb + k * 4 * n)
        return out

    def channel_sampler(self, animation, channel):
        """(target node index, path, interpolation, times, values) of one channel."""
        anim = self.json["animations"][animation]
        ch = anim["channels"][channel]
        sampler = anim["samplers"][ch["sampler"]]
        times = [t[0] for t in self.accessor(sampler["input"])]
        values = self.accessor(sampler["output"])
        target = ch.get("target", {})
        return (target.get("node"), target.get("path"), sampler.get("interpolation", "LINEAR"),
                times, values)

    def node_name(self, index):
        nodes = self.json.get("nodes", [])
        return nodes[index].get("name") if index is not None and 0 <= index < len(nodes) else None

    def translation_channels(self):
        """[(animation index, channel index, node index)] of every translation channel."""
        out = []
        for ai, anim in enumerate(self.json.get("animations", [])):
            for ci, ch in enumerate(anim.get("channels", [])):
                target = ch.get("target", {})
                if target.get("path") == "translation" and "node" in target:
                    out.append((ai, ci, target["node"]))
        return out

//! Accessors: typed views into buffers (glTF 2.0 spec, 3.6), decoded to f64.
//!
//! Handles every component type, `normalized` integers, `byteStride`, accessors without a
//! bufferView (zeros) and sparse substitution; every read is bounds-checked.

use super::document::{get_usize, number, Buffer, Document, ViewBytes};
use glam::DVec3;
use serde_json::{Map, Value};
use std::borrow::Cow;

/// Component type codes.
pub const FLOAT: u64 = 5126;

/// Number of components of an accessor `type`.
pub fn components_of(kind: &str) -> Option<usize> {
    Some(match kind {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        "VEC4" => 4,
        "MAT2" => 4,
        "MAT3" => 9,
        "MAT4" => 16,
        _ => return None,
    })
}

/// Byte size of a component type.
pub fn component_size(code: u64) -> Option<usize> {
    Some(match code {
        5120 | 5121 => 1,
        5122 | 5123 => 2,
        5125 | 5126 => 4,
        _ => return None,
    })
}

/// The layout facts of an accessor.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    pub count: usize,
    pub components: usize,
    pub component_type: u64,
    pub normalized: bool,
}

/// Reads the layout of accessor `index`.
pub fn layout(doc: &Document, index: usize) -> Result<Layout, String> {
    let acc = doc.get("accessors", index).ok_or_else(|| format!("accessor {index} does not exist"))?;
    layout_of(acc, index)
}

/// [`layout`] of accessor `acc`, which is accessor `index` (for the messages).
pub fn layout_of(acc: &Value, index: usize) -> Result<Layout, String> {
    let count = match acc.get("count") {
        None => return Err(format!("accessor {index} has no count")),
        Some(c) => c.as_u64().ok_or_else(|| format!("accessor {index}: count {c} is not a non-negative integer"))?,
    };
    let count = usize::try_from(count).map_err(|_| format!("accessor {index}: count {count} is too large"))?;
    let kind = acc.get("type").and_then(Value::as_str).unwrap_or("");
    let components = components_of(kind).ok_or_else(|| format!("accessor {index} has unknown type '{kind}'"))?;
    let component_type = acc.get("componentType").and_then(Value::as_u64).unwrap_or(0);
    component_size(component_type)
        .ok_or_else(|| format!("accessor {index} has unknown componentType {component_type}"))?;
    let normalized = acc.get("normalized").and_then(Value::as_bool).unwrap_or(false);
    Ok(Layout { count, components, component_type, normalized })
}

fn decode_component(bytes: &[u8], code: u64, normalized: bool) -> f64 {
    let v = match code {
        5120 => bytes[0] as i8 as f64,
        5121 => bytes[0] as f64,
        5122 => i16::from_le_bytes([bytes[0], bytes[1]]) as f64,
        5123 => u16::from_le_bytes([bytes[0], bytes[1]]) as f64,
        5125 => u32::from_le_bytes(bytes[..4].try_into().unwrap()) as f64,
        _ => return f32::from_le_bytes(bytes[..4].try_into().unwrap()) as f64,
    };
    if !normalized {
        return v;
    }
    // glTF 2.0 spec 3.11: normalized integers to [0, 1] / [-1, 1].
    match code {
        5120 => (v / 127.0).max(-1.0),
        5121 => v / 255.0,
        5122 => (v / 32767.0).max(-1.0),
        5123 => v / 65535.0,
        _ => v,
    }
}

/// A bufferView, bounds-checked against its buffer.
struct ViewSlice<'a> {
    buffer: &'a Buffer,
    offset: usize,
    len: usize,
    stride: Option<usize>,
}

impl ViewSlice<'_> {
    /// Bytes `[start, end)` of the view (`end <= len`, checked by the caller).
    fn bytes(&self, start: usize, end: usize) -> Result<Cow<'_, [u8]>, String> {
        self.buffer
            .bytes(self.offset + start, self.offset + end)
            .map_err(|e| format!("cannot read buffer data: {}", super::read::io_reason(&e)))
    }
}

/// BufferView `view`, bounds-checked.
fn view_slice<'a>(doc: &'a Document, view: usize, what: &str) -> Result<ViewSlice<'a>, String> {
    let v = doc.get("bufferViews", view).ok_or_else(|| format!("{what}: bufferView {view} does not exist"))?;
    let buffer = get_usize(v, "buffer").ok_or_else(|| format!("bufferView {view} has no buffer"))?;
    let offset = get_usize(v, "byteOffset").unwrap_or(0);
    let length = get_usize(v, "byteLength").ok_or_else(|| format!("bufferView {view} has no byteLength"))?;
    let data = doc.buffers.get(buffer).ok_or_else(|| format!("bufferView {view}: buffer {buffer} does not exist"))?;
    if offset.checked_add(length).is_none_or(|e| e > data.len()) {
        return Err(format!(
            "bufferView {view} (bytes {offset}..{}) is out of bounds of buffer {buffer} ({} bytes)",
            offset as u128 + length as u128,
            data.len()
        ));
    }
    Ok(ViewSlice { buffer: data, offset, len: length, stride: get_usize(v, "byteStride") })
}

/// Decodes accessor `index` to f64, flattened (`count * components` values).
pub fn read_f64(doc: &Document, index: usize) -> Result<(Vec<f64>, Layout), String> {
    let l = layout(doc, index)?;
    let mut out = match place(doc, index, &l)? {
        Some(p) => p.decode(&doc.buffers)?,
        None => {
            super::limits::check_zero_accessor(&l, index, doc.limits.max_accessor_bytes)?;
            vec![0.0; l.count * l.components]
        }
    };
    if let Some(sparse) = doc.array("accessors")[index].get("sparse") {
        apply_sparse(doc, index, sparse, &l, &mut out)?;
    }
    Ok((out, l))
}

/// The first and last values of a SCALAR accessor `index` (sparse: decoded whole), without
/// decoding the rest.
pub fn read_ends(doc: &Document, index: usize) -> Result<((f64, f64), Layout), String> {
    let l = layout(doc, index)?;
    if l.count == 0 || l.components != 1 {
        return Err(format!("accessor {index} is empty or not SCALAR"));
    }
    let p = match placed(doc, index)? {
        Some(p) => p,
        None => {
            let (v, l) = read_f64(doc, index)?;
            return Ok(((v[0], v[v.len() - 1]), l));
        }
    };
    let csize = component_size(l.component_type).unwrap();
    let at = |i: usize| -> Result<f64, String> {
        let start = p.offset + i * p.stride;
        let b = doc.buffers[p.buffer]
            .bytes(start, start + csize)
            .map_err(|e| format!("cannot read buffer data: {}", super::read::io_reason(&e)))?;
        Ok(decode_component(&b, l.component_type, l.normalized))
    };
    Ok(((at(0)?, at(l.count - 1)?), l))
}

/// A dense accessor (a bufferView, no sparse substitution) resolved to where its bytes are:
/// read later from the buffers alone, without the document's JSON (which a repack rewrites).
#[derive(Clone, Debug)]
pub struct Placed {
    pub layout: Layout,
    buffer: usize,
    /// Byte offset of the first element in the buffer.
    offset: usize,
    stride: usize,
}

/// Accessor `index` as a [`Placed`], or `None` when it is sparse or has no bufferView.
pub fn placed(doc: &Document, index: usize) -> Result<Option<Placed>, String> {
    let l = layout(doc, index)?;
    if doc.array("accessors")[index].get("sparse").is_some() {
        return Ok(None);
    }
    place(doc, index, &l)
}

/// The bytes' place of accessor `index` (bounds-checked), `None` without a bufferView.
fn place(doc: &Document, index: usize, l: &Layout) -> Result<Option<Placed>, String> {
    let acc = &doc.array("accessors")[index];
    let Some(view) = get_usize(acc, "bufferView") else {
        return Ok(None);
    };
    let slice = view_slice(doc, view, &format!("accessor {index}"))?;
    let elem = component_size(l.component_type).unwrap() * l.components;
    let offset = get_usize(acc, "byteOffset").unwrap_or(0);
    let stride = slice.stride.unwrap_or(elem);
    if stride < elem {
        return Err(format!("accessor {index}: byteStride {stride} is smaller than an element ({elem} bytes)"));
    }
    // u128: byteOffset, byteStride and count are each up to 2^64 - 1 in the file
    let needed = match l.count {
        0 => offset as u128,
        n => offset as u128 + stride as u128 * (n as u128 - 1) + elem as u128,
    };
    if needed > slice.len as u128 {
        return Err(format!(
            "accessor {index} is out of bounds: needs {needed} bytes of bufferView {view}, which has {}",
            slice.len
        ));
    }
    let buffer = get_usize(&doc.array("bufferViews")[view], "buffer").unwrap();
    Ok(Some(Placed { layout: l.clone(), buffer, offset: slice.offset + offset, stride }))
}

impl Placed {
    /// The values, flattened, from the buffers the place was resolved in.
    pub fn decode(&self, buffers: &[Buffer]) -> Result<Vec<f64>, String> {
        Ok(self.decode_bytes(&self.bytes(buffers)?))
    }

    /// The accessor's own bytes (a view may hold many accessors), as stored.
    pub fn bytes<'b>(&self, buffers: &'b [Buffer]) -> Result<Cow<'b, [u8]>, String> {
        let l = &self.layout;
        if l.count == 0 {
            return Ok(Cow::Borrowed(&[]));
        }
        let len = self.stride * (l.count - 1) + self.element_size();
        buffers[self.buffer]
            .bytes(self.offset, self.offset + len)
            .map_err(|e| format!("cannot read buffer data: {}", super::read::io_reason(&e)))
    }

    fn element_size(&self) -> usize {
        component_size(self.layout.component_type).unwrap() * self.layout.components
    }

    /// Whether the elements are tightly packed f32 (the common case for animation data).
    fn packed_f32(&self) -> bool {
        self.layout.component_type == FLOAT && self.stride == self.element_size()
    }

    /// The values, flattened, from the accessor's bytes ([`Placed::bytes`]).
    pub fn decode_bytes(&self, bytes: &[u8]) -> Vec<f64> {
        let l = &self.layout;
        if l.count == 0 {
            return Vec::new();
        }
        if self.packed_f32() {
            return bytes.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f64).collect();
        }
        let csize = component_size(l.component_type).unwrap();
        let mut out = vec![0.0; l.count * l.components];
        for i in 0..l.count {
            let base = i * self.stride;
            for c in 0..l.components {
                let at = base + c * csize;
                out[i * l.components + c] = decode_component(&bytes[at..at + csize], l.component_type, l.normalized);
            }
        }
        out
    }

    /// A VEC3 accessor's values as points (decoded straight from packed f32, without a
    /// flattened copy).
    pub fn decode_points(&self, buffers: &[Buffer]) -> Result<Vec<DVec3>, String> {
        assert_eq!(self.layout.components, 3, "points are VEC3");
        let bytes = self.bytes(buffers)?;
        if !self.packed_f32() {
            let flat = self.decode_bytes(&bytes);
            return Ok(flat.chunks_exact(3).map(|c| DVec3::new(c[0], c[1], c[2])).collect());
        }
        let f = |c: &[u8]| f32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f64;
        Ok(bytes.chunks_exact(12).map(|c| DVec3::new(f(&c[0..4]), f(&c[4..8]), f(&c[8..12]))).collect())
    }
}

fn apply_sparse(doc: &Document, index: usize, sparse: &Value, l: &Layout, out: &mut [f64]) -> Result<(), String> {
    let what = format!("accessor {index} sparse");
    let n = get_usize(sparse, "count").ok_or_else(|| format!("{what}: no count"))?;
    let ind = sparse.get("indices").ok_or_else(|| format!("{what}: no indices"))?;
    let val = sparse.get("values").ok_or_else(|| format!("{what}: no values"))?;
    let ind_type = ind.get("componentType").and_then(Value::as_u64).unwrap_or(0);
    let isize = match ind_type {
        5121 => 1,
        5123 => 2,
        5125 => 4,
        t => return Err(format!("{what}: indices componentType {t} is not an unsigned integer type")),
    };
    let iview = get_usize(ind, "bufferView").ok_or_else(|| format!("{what}: indices have no bufferView"))?;
    let vview = get_usize(val, "bufferView").ok_or_else(|| format!("{what}: values have no bufferView"))?;
    let islice = view_slice(doc, iview, &what)?;
    let vslice = view_slice(doc, vview, &what)?;
    let ioff = get_usize(ind, "byteOffset").unwrap_or(0);
    let voff = get_usize(val, "byteOffset").unwrap_or(0);
    let csize = component_size(l.component_type).unwrap();
    let elem = csize * l.components;
    let fits = |off: usize, size: usize, len: usize| off as u128 + n as u128 * size as u128 <= len as u128;
    if !fits(ioff, isize, islice.len) || !fits(voff, elem, vslice.len) {
        return Err(format!("{what}: indices or values are out of bounds of their bufferView"));
    }
    let ibytes = islice.bytes(ioff, ioff + n * isize)?;
    let vbytes = vslice.bytes(voff, voff + n * elem)?;
    let (ioff, voff) = (0, 0);
    let mut prev: Option<usize> = None;
    for k in 0..n {
        let at = ioff + k * isize;
        let target = decode_component(&ibytes[at..at + isize], ind_type, false) as usize;
        if target >= l.count || prev.is_some_and(|p| target <= p) {
            return Err(format!("{what}: index {target} at position {k} is out of range or not increasing"));
        }
        prev = Some(target);
        for c in 0..l.components {
            let at = voff + k * elem + c * csize;
            out[target * l.components + c] = decode_component(&vbytes[at..at + csize], l.component_type, l.normalized);
        }
    }
    Ok(())
}

/// f32 values with their per-component bounds, ready to become an accessor (the bounds can be
/// computed on a worker thread, away from the document).
#[derive(Clone, Debug)]
pub struct F32Data {
    pub values: Vec<f32>,
    pub components: usize,
    pub min: Vec<f32>,
    pub max: Vec<f32>,
}

impl F32Data {
    /// `values` (flattened, `components` per element) and their bounds.
    pub fn new(values: Vec<f32>, components: usize) -> Self {
        let (min, max) = match components {
            1 => bounds::<1>(&values),
            2 => bounds::<2>(&values),
            3 => bounds::<3>(&values),
            4 => bounds::<4>(&values),
            c => bounds_of(&values, c),
        };
        F32Data { values, components, min, max }
    }
}

/// Per-component bounds of elements of `C` components (a fixed size: the loop is unrolled).
fn bounds<const C: usize>(values: &[f32]) -> (Vec<f32>, Vec<f32>) {
    let (mut min, mut max) = ([f32::INFINITY; C], [f32::NEG_INFINITY; C]);
    fold_bounds(values, &mut min, &mut max);
    (min.to_vec(), max.to_vec())
}

/// [`bounds`] for any number of components.
fn bounds_of(values: &[f32], components: usize) -> (Vec<f32>, Vec<f32>) {
    let (mut min, mut max) = (vec![f32::INFINITY; components], vec![f32::NEG_INFINITY; components]);
    fold_bounds(values, &mut min, &mut max);
    (min, max)
}

#[inline(always)]
fn fold_bounds(values: &[f32], min: &mut [f32], max: &mut [f32]) {
    for e in values.chunks_exact(min.len()) {
        for ((&x, lo), hi) in e.iter().zip(min.iter_mut()).zip(max.iter_mut()) {
            // plain comparisons: the values are finite (NaN-aware f32::min is slower)
            if x < *lo {
                *lo = x;
            }
            if x > *hi {
                *hi = x;
            }
        }
    }
}

/// Appends a FLOAT accessor with `min`/`max`, in a bufferView of its own; returns its index.
pub fn add_f32_accessor(doc: &mut Document, values: Vec<f32>, components: usize) -> usize {
    add_f32_data(doc, F32Data::new(values, components))
}

/// [`add_f32_accessor`] for values whose bounds are known.
pub fn add_f32_data(doc: &mut Document, data: F32Data) -> usize {
    let count = data.values.len() / data.components;
    let components = data.components;
    let view = doc.add_view(ViewBytes::F32(data.values));
    push_f32_accessor(doc, view, count, components, &data.min, &data.max)
}

/// Appends a FLOAT accessor of `count` elements whose bytes are produced while the output is
/// written (a [`ViewBytes::Deferred`] view known by `id`); its bounds are set then with
/// [`set_deferred_bounds`]. Until then they hold the longest number text JSON can have, so that
/// the document's JSON never grows when they are set.
pub fn add_deferred_f32(doc: &mut Document, count: usize, components: usize, id: usize) -> usize {
    static WIDEST: std::sync::LazyLock<Value> =
        std::sync::LazyLock::new(|| serde_json::from_str(WIDEST_F32_TEXT).expect("a JSON number"));
    let view = doc.add_view(ViewBytes::Deferred { id, len: count * components * 4 });
    let widest = || Value::Array(vec![WIDEST.clone(); components]);
    push_accessor(doc, view, count, components, widest(), widest())
}

/// The longest text of an f32 widened to f64 as JSON writes it (24 bytes; found by search
/// over the f32 values).
const WIDEST_F32_TEXT: &str = "-0.000010003828720073216";

/// Sets the bounds of an accessor made by [`add_deferred_f32`] (its JSON never grows) to the
/// JSON arrays of [`bounds_json`].
pub fn set_deferred_bounds(accessor: &mut Value, min: Value, max: Value) {
    accessor["min"] = min;
    accessor["max"] = max;
}

/// Accessor bounds as JSON: each f32 widened exactly to f64, which reads back identically in
/// any parser.
pub fn bounds_json(b: &[f32]) -> Value {
    Value::Array(b.iter().map(|&x| number(x as f64)).collect())
}

fn push_f32_accessor(
    doc: &mut Document,
    view: usize,
    count: usize,
    components: usize,
    min: &[f32],
    max: &[f32],
) -> usize {
    push_accessor(doc, view, count, components, bounds_json(min), bounds_json(max))
}

/// Appends a FLOAT accessor with these bounds (JSON arrays); returns its index.
fn push_accessor(doc: &mut Document, view: usize, count: usize, components: usize, min: Value, max: Value) -> usize {
    let kind = match components {
        1 => "SCALAR",
        2 => "VEC2",
        3 => "VEC3",
        4 => "VEC4",
        c => panic!("unsupported component count {c}"),
    };
    let mut acc = Map::with_capacity(6);
    acc.insert("bufferView".into(), Value::from(view));
    acc.insert("componentType".into(), Value::from(FLOAT));
    acc.insert("count".into(), Value::from(count));
    acc.insert("type".into(), Value::from(kind));
    acc.insert("min".into(), min);
    acc.insert("max".into(), max);
    let accessors = doc.array_mut("accessors");
    accessors.push(Value::Object(acc));
    accessors.len() - 1
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gltf::read::parse;
    use std::path::Path;

    fn doc_with(accessors: &str, views: &str, bytes: &[u8]) -> Document {
        let uri = crate::gltf::uri::encode_data_uri("application/octet-stream", bytes);
        let text = format!(
            r#"{{"asset":{{"version":"2.0"}},"buffers":[{{"byteLength":{},"uri":"{uri}"}}],"bufferViews":{views},"accessors":{accessors}}}"#,
            bytes.len()
        );
        parse(text.as_bytes(), Path::new(".")).unwrap()
    }

    #[test]
    fn strided_normalized_and_sparse() {
        // u8 normalized VEC2 with stride 4; then sparse override of element 1.
        let bytes = [255u8, 0, 9, 9, 51, 102, 9, 9, 1, 0, 0, 0, 0, 128];
        let doc = doc_with(
            r#"[{"bufferView":0,"componentType":5121,"normalized":true,"count":2,"type":"VEC2",
                 "sparse":{"count":1,"indices":{"bufferView":1,"componentType":5121},"values":{"bufferView":1,"byteOffset":4}}}]"#,
            r#"[{"buffer":0,"byteLength":8,"byteStride":4},{"buffer":0,"byteOffset":8,"byteLength":6}]"#,
            &bytes,
        );
        let (v, l) = read_f64(&doc, 0).unwrap();
        assert_eq!(l.count, 2);
        assert_eq!(v[0], 1.0);
        assert_eq!(v[1], 0.0);
        assert_eq!(v[2], 0.0); // sparse value bytes 8+4.. = [0, 128]
        assert!((v[3] - 128.0 / 255.0).abs() < 1e-15);
    }

    #[test]
    fn out_of_bounds_is_reported() {
        let doc = doc_with(
            r#"[{"bufferView":0,"componentType":5126,"count":3,"type":"SCALAR"}]"#,
            r#"[{"buffer":0,"byteLength":8}]"#,
            &[0; 8],
        );
        let err = read_f64(&doc, 0).unwrap_err();
        assert!(err.contains("accessor 0 is out of bounds"), "{err}");
    }

    #[test]
    fn no_buffer_view_means_zeros() {
        let doc = doc_with(r#"[{"componentType":5126,"count":2,"type":"VEC3"}]"#, "[]", &[0; 4]);
        assert_eq!(read_f64(&doc, 0).unwrap().0, vec![0.0; 6]);
    }
}

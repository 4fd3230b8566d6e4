//! The in-memory asset.

use serde_json::{Map, Value};
use std::collections::HashMap;
use std::path::PathBuf;

/// Where a buffer's bytes came from, which decides how it may be written back.
#[derive(Clone, Debug, PartialEq)]
pub enum BufferSource {
    /// The GLB BIN chunk.
    GlbChunk,
    /// A `data:` URI.
    DataUri,
    /// A file beside the asset (the decoded relative path).
    File(String),
    /// No bytes: buffer created by the tool.
    New,
}

/// The bytes of one buffer: a range of an owned allocation, so that a GLB's BIN chunk is used
/// where it was read, without a copy.
#[derive(Clone, Debug, Default)]
pub struct Buffer {
    bytes: Vec<u8>,
    range: std::ops::Range<usize>,
}

impl Buffer {
    /// A buffer holding all of `bytes`.
    pub fn new(bytes: Vec<u8>) -> Self {
        let range = 0..bytes.len();
        Buffer { bytes, range }
    }

    /// A buffer holding `range` of `bytes`.
    pub fn slice_of(bytes: Vec<u8>, range: std::ops::Range<usize>) -> Self {
        assert!(range.end <= bytes.len());
        Buffer { bytes, range }
    }

    /// Shortens the buffer to `len` bytes.
    pub fn truncate(&mut self, len: usize) {
        self.range.end = self.range.end.min(self.range.start + len);
    }
}

impl std::ops::Deref for Buffer {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        &self.bytes[self.range.clone()]
    }
}

/// Bytes of a bufferView added by the tool.
#[derive(Clone, Debug)]
pub enum ViewBytes {
    Bytes(Vec<u8>),
    /// f32 values, stored little-endian.
    F32(Vec<f32>),
}

impl ViewBytes {
    /// Byte length.
    pub fn len(&self) -> usize {
        match self {
            ViewBytes::Bytes(b) => b.len(),
            ViewBytes::F32(v) => v.len() * 4,
        }
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Writes the bytes (little-endian) to `out`.
    pub fn write_to(&self, out: &mut impl std::io::Write) -> std::io::Result<()> {
        match self {
            ViewBytes::Bytes(b) => out.write_all(b),
            #[cfg(target_endian = "little")]
            ViewBytes::F32(v) => out.write_all(bytemuck::cast_slice(v)),
            #[cfg(not(target_endian = "little"))]
            ViewBytes::F32(v) => {
                for x in v {
                    out.write_all(&x.to_le_bytes())?;
                }
                Ok(())
            }
        }
    }

    /// The bytes as one vector.
    pub fn to_vec(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.len());
        self.write_to(&mut out).expect("writing to a Vec cannot fail");
        out
    }
}

/// A glTF asset: its JSON (lossless) and its buffers' bytes.
#[derive(Clone, Debug)]
pub struct Document {
    /// The root JSON object, numbers kept as their original text.
    pub json: Value,
    /// Bytes of each buffer, by buffer index.
    pub buffers: Vec<Buffer>,
    /// Where each buffer came from.
    pub sources: Vec<BufferSource>,
    /// Folder that relative URIs resolve against.
    pub base_dir: PathBuf,
    /// Bytes of bufferViews added by the tool, by bufferView index (laid out when written).
    pub pending_views: HashMap<usize, ViewBytes>,
}

impl Document {
    /// The array `key` of the root (empty if absent).
    pub fn array(&self, key: &str) -> &[Value] {
        self.json.get(key).and_then(Value::as_array).map(Vec::as_slice).unwrap_or(&[])
    }

    /// The array `key` of the root, created if absent.
    pub fn array_mut(&mut self, key: &str) -> &mut Vec<Value> {
        let root = self.json.as_object_mut().expect("root is an object");
        let v = root.entry(key).or_insert_with(|| Value::Array(Vec::new()));
        if !v.is_array() {
            *v = Value::Array(Vec::new());
        }
        v.as_array_mut().unwrap()
    }

    /// Element `i` of the root array `key`.
    pub fn get(&self, key: &str, i: usize) -> Option<&Value> {
        self.array(key).get(i)
    }

    /// Names of the extensions the asset declares in `extensionsUsed`.
    pub fn extensions_used(&self) -> Vec<String> {
        self.json
            .get("extensionsUsed")
            .and_then(Value::as_array)
            .map(|a| a.iter().filter_map(|v| v.as_str().map(String::from)).collect())
            .unwrap_or_default()
    }

    /// Appends a bufferView holding `bytes` (laid out in buffer 0 when written); returns its index.
    pub fn add_view(&mut self, bytes: ViewBytes) -> usize {
        let len = bytes.len();
        let views = self.array_mut("bufferViews");
        let mut view = Map::new();
        view.insert("buffer".into(), Value::from(0));
        view.insert("byteLength".into(), Value::from(len));
        views.push(Value::Object(view));
        let index = views.len() - 1;
        self.pending_views.insert(index, bytes);
        index
    }
}

/// A non-negative integer property of an object.
pub fn get_usize(v: &Value, key: &str) -> Option<usize> {
    v.get(key).and_then(Value::as_u64).map(|x| x as usize)
}

/// An f64 number as JSON, written as the shortest text that reads back as the same f64.
pub fn number(x: f64) -> Value {
    serde_json::Number::from_f64(x).map(Value::Number).unwrap_or(Value::Null)
}

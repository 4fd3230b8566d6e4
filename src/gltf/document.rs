//! The in-memory asset.

use serde_json::{Map, Value};
use std::borrow::Cow;
use std::collections::HashMap;
use std::ops::Range;
use std::path::PathBuf;
use std::sync::Arc;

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

/// The bytes of one buffer: in memory (possibly a range of a larger allocation, so that a
/// GLB's BIN chunk is used where it was read), or a range of the input file read on demand,
/// so that large assets are never held in memory whole.
#[derive(Clone, Debug)]
pub struct Buffer {
    store: Store,
}

#[derive(Clone, Debug)]
enum Store {
    Memory { bytes: Arc<Vec<u8>>, range: Range<usize> },
    File { file: Arc<FileSource>, offset: u64, len: usize },
}

/// An input file whose bytes are read on demand, with what it looked like when opened.
#[derive(Debug)]
pub struct FileSource {
    pub file: std::fs::File,
    pub path: PathBuf,
    pub len: u64,
    pub modified: Option<std::time::SystemTime>,
}

impl FileSource {
    /// Whether the file still has the size and modification time it had when opened.
    pub fn unchanged(&self) -> bool {
        std::fs::metadata(&self.path).is_ok_and(|m| m.len() == self.len && m.modified().ok() == self.modified)
    }
}

impl Buffer {
    /// A buffer holding all of `bytes`.
    pub fn new(bytes: Vec<u8>) -> Self {
        let range = 0..bytes.len();
        Buffer { store: Store::Memory { bytes: Arc::new(bytes), range } }
    }

    /// A buffer holding `range` of `bytes`.
    pub fn slice_of(bytes: Vec<u8>, range: Range<usize>) -> Self {
        assert!(range.end <= bytes.len());
        Buffer { store: Store::Memory { bytes: Arc::new(bytes), range } }
    }

    /// A buffer that is `len` bytes of `file` from `offset`, read when needed.
    pub fn in_file(file: Arc<FileSource>, offset: u64, len: usize) -> Self {
        Buffer { store: Store::File { file, offset, len } }
    }

    /// Byte length.
    pub fn len(&self) -> usize {
        match &self.store {
            Store::Memory { range, .. } => range.len(),
            Store::File { len, .. } => *len,
        }
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The file the bytes are read from, if they are not in memory.
    pub fn file(&self) -> Option<&FileSource> {
        match &self.store {
            Store::File { file, .. } => Some(file),
            Store::Memory { .. } => None,
        }
    }

    /// Shortens the buffer to `len` bytes.
    pub fn truncate(&mut self, new_len: usize) {
        match &mut self.store {
            Store::Memory { range, .. } => range.end = range.end.min(range.start + new_len),
            Store::File { len, .. } => *len = (*len).min(new_len),
        }
    }

    /// Bytes `[start, end)` (within the buffer: callers check the bounds).
    pub fn bytes(&self, start: usize, end: usize) -> std::io::Result<Cow<'_, [u8]>> {
        assert!(start <= end && end <= self.len(), "byte range checked by the caller");
        match &self.store {
            Store::Memory { bytes, range } => Ok(Cow::Borrowed(&bytes[range.start + start..range.start + end])),
            Store::File { file, offset, .. } => {
                let mut out = vec![0; end - start];
                read_exact_at(&file.file, &mut out, offset + start as u64)?;
                Ok(Cow::Owned(out))
            }
        }
    }

    /// Writes bytes `[start, end)` to `out` (from a file in 1 MiB pieces).
    pub fn copy_to(&self, start: usize, end: usize, out: &mut impl std::io::Write) -> std::io::Result<()> {
        match &self.store {
            Store::Memory { .. } => out.write_all(&self.bytes(start, end)?),
            Store::File { file, offset, .. } => {
                let mut chunk = vec![0; (end - start).min(1 << 20)];
                let mut at = start;
                while at < end {
                    let n = chunk.len().min(end - at);
                    read_exact_at(&file.file, &mut chunk[..n], offset + at as u64)?;
                    out.write_all(&chunk[..n])?;
                    at += n;
                }
                Ok(())
            }
        }
    }
}

/// Fills `buf` from `file` at `offset` (positional: safe from several threads at once).
#[cfg(unix)]
pub(crate) fn read_exact_at(file: &std::fs::File, buf: &mut [u8], offset: u64) -> std::io::Result<()> {
    std::os::unix::fs::FileExt::read_exact_at(file, buf, offset)
}

/// Fills `buf` from `file` at `offset`.
#[cfg(windows)]
pub(crate) fn read_exact_at(file: &std::fs::File, mut buf: &mut [u8], mut offset: u64) -> std::io::Result<()> {
    while !buf.is_empty() {
        let n = std::os::windows::fs::FileExt::seek_read(file, buf, offset)?;
        if n == 0 {
            return Err(std::io::ErrorKind::UnexpectedEof.into());
        }
        buf = &mut buf[n..];
        offset += n as u64;
    }
    Ok(())
}

/// Bytes of a bufferView added by the tool.
#[derive(Clone, Debug)]
pub enum ViewBytes {
    Bytes(Vec<u8>),
    /// f32 values, stored little-endian.
    F32(Vec<f32>),
    /// `len` bytes produced while the output is written (see [`super::write::write_with`]),
    /// known by `id`.
    Deferred {
        id: usize,
        len: usize,
    },
}

impl ViewBytes {
    /// Byte length.
    pub fn len(&self) -> usize {
        match self {
            ViewBytes::Bytes(b) => b.len(),
            ViewBytes::F32(v) => v.len() * 4,
            ViewBytes::Deferred { len, .. } => *len,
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
            ViewBytes::Deferred { id, .. } => Err(std::io::Error::other(format!(
                "deferred bufferView {id} has no bytes here (written only into a file)"
            ))),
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
    /// The file of each image with an external URI, by image index, resolved and checked when
    /// read ([`super::limits::resolve`]).
    pub images: HashMap<usize, PathBuf>,
    /// What the asset may make the tool read and allocate.
    pub limits: super::limits::Limits,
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

    /// The `name` of element `i` of the root array `key`, if it has one.
    pub fn name(&self, key: &str, i: usize) -> Option<String> {
        self.get(key, i).and_then(|v| v.get("name")).and_then(Value::as_str).map(String::from)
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
        let mut view = Map::with_capacity(3);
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

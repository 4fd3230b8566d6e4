//! Reading: bytes → [`Document`], with one clear message for whatever is wrong.

use super::document::{get_usize, Buffer, BufferSource, Document, FileSource};
use super::limits::{self, Limits};
use super::uri::{decode_data_uri, percent_decode};
use serde_json::Value;
use std::borrow::Cow;
use std::collections::HashMap;
use std::ops::Range;
use std::path::Path;
use std::sync::Arc;

const GLB_MAGIC: &[u8; 4] = b"glTF";
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;

/// Buffers larger than this are not loaded but read from their file when needed, so a large
/// asset costs the memory of what is written, not of what is read. It is also faster: loading
/// means fresh memory for every byte, read on one thread before any work starts, while the
/// tracks' own bytes are read by the threads that bake them (whole runs of `scripts/bench`'s
/// assets on two cores: 1.6 MB 10.7 → 9.4 ms, 16 MB 55 → 44 ms; no difference below 1 MB).
pub const FILE_BACKED_MIN: usize = 1 << 20;

/// Reads a .glb or .gltf file (the container is recognized by its first bytes, not its name).
pub fn read(path: &Path) -> Result<Document, String> {
    read_with(path, FILE_BACKED_MIN)
}

/// Whether [`read_with`] loads a file of `len` bytes whole: all but a GLB over
/// `file_backed_min`, whose BIN chunk is left in the file.
fn loaded_whole(is_glb: bool, len: u64, file_backed_min: usize) -> bool {
    !is_glb || len <= file_backed_min as u64
}

/// [`read_with`] for a file whose `bytes` were read already (a batch reads them to hash them):
/// they are parsed where `read_with` would have loaded the file whole; a large GLB is read
/// again the way `read_with` reads it, its BIN chunk left in the file.
pub fn read_from(path: &Path, bytes: Vec<u8>, file_backed_min: usize, limits: &Limits) -> Result<Document, String> {
    if !loaded_whole(bytes.starts_with(GLB_MAGIC), bytes.len() as u64, file_backed_min) {
        drop(bytes);
        return read_limited(path, file_backed_min, limits);
    }
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    parse_limited(bytes, &base, file_backed_min, limits)
}

/// [`read`], with buffers of more than `file_backed_min` bytes left in their files.
pub fn read_with(path: &Path, file_backed_min: usize) -> Result<Document, String> {
    read_limited(path, file_backed_min, &Limits::default())
}

/// [`read_with`] within `limits` (the folders its URIs may name files in, the sizes it may ask for).
pub fn read_limited(path: &Path, file_backed_min: usize, limits: &Limits) -> Result<Document, String> {
    let cannot = |e: std::io::Error| format!("cannot read: {}", io_reason(&e));
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let source = open_source(path).map_err(cannot)?;
    let mut magic = [0u8; 4];
    let is_glb = source.len >= 4 && read_at(&source, 0, &mut magic).is_ok() && &magic == GLB_MAGIC;
    if loaded_whole(is_glb, source.len, file_backed_min) {
        let bytes = read_whole(&source.file, source.len).map_err(cannot)?;
        return parse_limited(bytes, &base, file_backed_min, limits);
    }
    // A large GLB: only its JSON chunk is read now; the BIN chunk stays in the file.
    let source = Arc::new(source);
    let read = |at: usize, len: usize| -> Result<Cow<'_, [u8]>, String> {
        let mut buf = vec![0; len];
        read_at(&source, at as u64, &mut buf).map_err(cannot)?;
        Ok(Cow::Owned(buf))
    };
    let (json_range, bin) = glb_chunks(source.len as usize, &read)?;
    let json = parse_json(&read(json_range.start, json_range.len())?)?;
    let bin = bin.map(|r| Buffer::in_file(source.clone(), r.start as u64, r.len()));
    finish(json, bin, &base, file_backed_min, limits)
}

/// Opens a regular file (a device, FIFO or folder is refused before anything is read).
fn open_source(path: &Path) -> std::io::Result<FileSource> {
    let file = limits::open_regular(path)?;
    let meta = file.metadata()?;
    Ok(FileSource { file, path: path.to_path_buf(), len: meta.len(), modified: meta.modified().ok() })
}

/// The whole of an opened regular file of `len` bytes (as `std::fs::read`).
fn read_whole(mut file: &std::fs::File, len: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let mut bytes = Vec::with_capacity(len as usize);
    file.read_to_end(&mut bytes)?;
    Ok(bytes)
}

/// Reads a regular file whole: [`std::fs::read`] that refuses a device, FIFO or folder first.
pub fn read_regular(path: &Path) -> std::io::Result<Vec<u8>> {
    let file = limits::open_regular(path)?;
    let len = file.metadata()?.len();
    read_whole(&file, len)
}

fn read_at(source: &FileSource, at: u64, buf: &mut [u8]) -> std::io::Result<()> {
    super::document::read_exact_at(&source.file, buf, at)
}

/// The reason of an I/O error without the OS error number.
pub fn io_reason(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "no such file".into(),
        std::io::ErrorKind::PermissionDenied => "permission denied".into(),
        _ => {
            let s = e.to_string();
            s.split(" (os error").next().unwrap_or(&s).to_string()
        }
    }
}

/// Parses a GLB container or glTF JSON; external files resolve against `base_dir`.
pub fn parse(bytes: &[u8], base_dir: &Path) -> Result<Document, String> {
    parse_limited(bytes.to_vec(), base_dir, FILE_BACKED_MIN, &Limits::default())
}

/// [`parse`], keeping a GLB's BIN chunk inside `bytes` instead of copying it.
fn parse_limited(bytes: Vec<u8>, base_dir: &Path, file_backed_min: usize, limits: &Limits) -> Result<Document, String> {
    if bytes.starts_with(GLB_MAGIC) {
        let read = |at: usize, len: usize| -> Result<Cow<'_, [u8]>, String> {
            Ok(Cow::Borrowed(&bytes[at..at + len])) // glb_chunks checks every range against the length
        };
        let (json_range, bin) = glb_chunks(bytes.len(), &read)?;
        let json = parse_json(&bytes[json_range])?;
        let bin = bin.map(|r| Buffer::slice_of(bytes, r));
        return finish(json, bin, base_dir, file_backed_min, limits);
    }
    let start = bytes.iter().position(|b| !b.is_ascii_whitespace());
    let looks_json = start.map(|i| bytes[i] == b'{').unwrap_or(false) || bytes.starts_with(b"\xEF\xBB\xBF");
    if !looks_json {
        return Err("not a glTF file (neither a GLB container nor JSON)".into());
    }
    let json = parse_json(&bytes)?;
    finish(json, None, base_dir, file_backed_min, limits)
}

fn finish(
    json: Value,
    bin: Option<Buffer>,
    base_dir: &Path,
    file_backed_min: usize,
    limits: &Limits,
) -> Result<Document, String> {
    // the node tree is checked in every mode, not only where world space needs it
    let nodes = json.get("nodes").and_then(Value::as_array).map_or(&[][..], Vec::as_slice);
    super::scene::parents(nodes, limits.max_depth)?;
    let roots = limits::roots(base_dir, &limits.allow_roots);
    let (buffers, sources) = load_buffers(&json, bin, base_dir, &roots, file_backed_min, limits.max_buffer_bytes)?;
    let images = resolve_images(&json, base_dir, &roots, limits.max_image_bytes)?;
    Ok(Document {
        json,
        buffers,
        sources,
        base_dir: base_dir.to_path_buf(),
        pending_views: HashMap::new(),
        images,
        limits: limits.clone(),
    })
}

/// The file of every image with an external URI (by image index), checked as buffers' are
/// ([`limits::resolve`]) so that a refused, missing or too large image is the input's error.
fn resolve_images(
    json: &Value,
    base_dir: &Path,
    roots: &[std::path::PathBuf],
    max_bytes: u64,
) -> Result<HashMap<usize, std::path::PathBuf>, String> {
    let mut out = HashMap::new();
    for (i, img) in json.get("images").and_then(Value::as_array).into_iter().flatten().enumerate() {
        let Some(uri) = img.get("uri").and_then(Value::as_str) else { continue };
        if uri.starts_with("data:") {
            continue;
        }
        let path = limits::resolve(base_dir, roots, uri).map_err(|e| format!("image {i}: {e}"))?;
        let len = std::fs::metadata(&path).map_or(0, |m| m.len()); // unreadable: said when it is read
        limits::check_image(i, &percent_decode(uri), len, max_bytes)?;
        out.insert(i, path);
    }
    Ok(out)
}

/// The JSON of a glTF, checked to be a glTF 2.0 asset.
fn parse_json(json_bytes: &[u8]) -> Result<Value, String> {
    let json_bytes = json_bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(json_bytes);
    let json: Value = super::json::parse(json_bytes).map_err(|e| {
        if e.is_eof() {
            format!("JSON is cut off (line {}, column {})", e.line(), e.column())
        } else {
            format!("invalid JSON at line {}, column {}: {}", e.line(), e.column(), strip_position(&e.to_string()))
        }
    })?;
    check_asset(&json)?;
    Ok(json)
}

fn strip_position(msg: &str) -> String {
    msg.split(" at line ").next().unwrap_or(msg).to_string()
}

/// Reads `len` bytes at an offset of the container.
type ReadAt<'a> = dyn Fn(usize, usize) -> Result<Cow<'a, [u8]>, String> + 'a;

/// The byte ranges of a GLB's JSON chunk and optional BIN chunk (glTF 2.0 spec, section 4.4),
/// for a container of `total` bytes read through `read` (only headers are read here).
fn glb_chunks(total: usize, read: &ReadAt<'_>) -> Result<(Range<usize>, Option<Range<usize>>), String> {
    let u32_at = |i: usize| -> Result<u32, String> {
        if i + 4 > total {
            return Err("truncated GLB: header is shorter than 12 bytes".into());
        }
        Ok(u32::from_le_bytes(read(i, 4)?.as_ref().try_into().unwrap()))
    };
    let version = u32_at(4)?;
    if version != 2 {
        return Err(format!("GLB version {version} is not supported (glTF 2.0 uses version 2)"));
    }
    let length = u32_at(8)? as usize;
    if length > total {
        return Err(format!("truncated GLB: header says {length} bytes, file has {total}"));
    }
    let mut pos = 12;
    let mut json = None;
    let mut bin = None;
    while pos < length {
        if pos + 8 > length {
            return Err(format!("truncated GLB: chunk header at byte {pos} is cut off"));
        }
        let (chunk_len, kind) = (u32_at(pos)?, u32_at(pos + 4)?);
        let start = pos + 8;
        let end = start.checked_add(chunk_len as usize).filter(|&e| e <= length).ok_or_else(|| {
            format!(
                "truncated GLB: chunk at byte {pos} needs {chunk_len} bytes, {} remain",
                length.saturating_sub(start)
            )
        })?;
        match kind {
            _ if pos == 12 && kind != CHUNK_JSON => {
                return Err("the first chunk of a GLB must be its JSON chunk (this one is not)".into())
            }
            CHUNK_JSON if json.is_none() && pos == 12 => json = Some(start..end),
            CHUNK_JSON => return Err("GLB has a second JSON chunk".into()),
            CHUNK_BIN if bin.is_none() => bin = Some(start..end),
            CHUNK_BIN => return Err("GLB has a second BIN chunk".into()),
            _ => {} // unknown chunk types must be ignored (spec)
        }
        pos = end;
    }
    let json = json.ok_or("GLB has no JSON chunk")?;
    Ok((json, bin))
}

fn check_asset(json: &Value) -> Result<(), String> {
    if !json.is_object() {
        return Err("glTF JSON must be an object".into());
    }
    let version = json.get("asset").and_then(|a| a.get("version")).and_then(Value::as_str);
    match version {
        Some(v) if v.starts_with("2.") => Ok(()),
        Some(v) => Err(format!("glTF version {v} is not supported (2.x only)")),
        None => Err("missing asset.version (not a glTF 2.0 file)".into()),
    }
}

type Buffers = (Vec<Buffer>, Vec<BufferSource>);

fn load_buffers(
    json: &Value,
    mut bin: Option<Buffer>,
    base_dir: &Path,
    roots: &[std::path::PathBuf],
    file_backed_min: usize,
    max_bytes: u64,
) -> Result<Buffers, String> {
    let mut buffers = Vec::new();
    let mut sources = Vec::new();
    let list = json.get("buffers").and_then(Value::as_array).cloned().unwrap_or_default();
    for (i, b) in list.iter().enumerate() {
        let declared = get_usize(b, "byteLength").ok_or_else(|| format!("buffer {i} has no byteLength"))?;
        limits::check_buffer(i, declared, max_bytes)?;
        let (bytes, source) = match b.get("uri").and_then(Value::as_str) {
            None if i == 0 => {
                let chunk = bin.take().ok_or("buffer 0 has no uri and the file has no GLB BIN chunk")?;
                (chunk, BufferSource::GlbChunk)
            }
            None => return Err(format!("buffer {i} has no uri (only buffer 0 may refer to the GLB BIN chunk)")),
            Some(uri) => match decode_data_uri(uri) {
                Some(decoded) => {
                    (Buffer::new(decoded.map_err(|e| format!("buffer {i}: {e}"))?.1), BufferSource::DataUri)
                }
                None => {
                    let rel = percent_decode(uri);
                    let path = limits::resolve(base_dir, roots, uri).map_err(|e| format!("buffer {i}: {e}"))?;
                    let cannot = |e: std::io::Error| format!("buffer {i}: cannot read '{}': {}", rel, io_reason(&e));
                    let source = open_source(&path).map_err(cannot)?;
                    let buffer = if source.len as usize > file_backed_min {
                        let len = source.len as usize;
                        Buffer::in_file(Arc::new(source), 0, len)
                    } else {
                        Buffer::new(read_whole(&source.file, source.len).map_err(cannot)?)
                    };
                    (buffer, BufferSource::File(rel))
                }
            },
        };
        if bytes.len() < declared {
            return Err(format!("buffer {i}: byteLength is {declared} but only {} bytes are there", bytes.len()));
        }
        let mut bytes = bytes;
        bytes.truncate(declared);
        buffers.push(bytes);
        sources.push(source);
    }
    Ok((buffers, sources))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
        let mut j = json.as_bytes().to_vec();
        while j.len() % 4 != 0 {
            j.push(b' ');
        }
        let mut out = Vec::new();
        let total = 12 + 8 + j.len() + 8 + bin.len();
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(j.len() as u32).to_le_bytes());
        out.extend_from_slice(&CHUNK_JSON.to_le_bytes());
        out.extend_from_slice(&j);
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(&CHUNK_BIN.to_le_bytes());
        out.extend_from_slice(bin);
        out
    }

    const MIN: &str = r#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":4}]}"#;

    #[test]
    fn reads_glb_with_bin() {
        let doc = parse(&glb(MIN, &[1, 2, 3, 4]), Path::new(".")).unwrap();
        assert_eq!(doc.buffers[0].bytes(0, 4).unwrap().as_ref(), &[1, 2, 3, 4]);
        assert_eq!(doc.sources[0], BufferSource::GlbChunk);
    }

    #[test]
    fn truncated_glb_is_named() {
        let bytes = glb(MIN, &[1, 2, 3, 4]);
        let err = parse(&bytes[..bytes.len() - 2], Path::new(".")).unwrap_err();
        assert!(err.starts_with("truncated GLB"), "{err}");
        assert!(parse(b"glTF\x02\0", Path::new(".")).unwrap_err().starts_with("truncated GLB"));
    }

    #[test]
    fn json_errors_are_located() {
        let err = parse(b"{\"asset\": {\"version\": \"2.0\"},}", Path::new(".")).unwrap_err();
        assert!(err.starts_with("invalid JSON at line 1"), "{err}");
        let err = parse(b"{\"asset\": {\"version\": ", Path::new(".")).unwrap_err();
        assert!(err.starts_with("JSON is cut off"), "{err}");
        let err = parse(b"\x89PNG....", Path::new(".")).unwrap_err();
        assert!(err.starts_with("not a glTF file"), "{err}");
        let err = parse(b"{\"asset\": {\"version\": \"1.0\"}}", Path::new(".")).unwrap_err();
        assert!(err.contains("not supported"), "{err}");
    }

    #[test]
    fn short_buffer_is_an_error() {
        let err = parse(&glb(MIN, &[1, 2]), Path::new(".")).unwrap_err();
        assert!(err.contains("byteLength is 4"), "{err}");
    }

    #[test]
    fn numbers_keep_their_text() {
        let text = r#"{"asset":{"version":"2.0","extras":{"a":0.1,"b":1e-7,"c":12345678901234567}}}"#;
        let doc = parse(text.as_bytes(), Path::new(".")).unwrap();
        assert_eq!(serde_json::to_string(&doc.json).unwrap(), text);
    }
}

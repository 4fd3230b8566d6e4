//! Writing: [`Document`] → .glb or .gltf (+ .bin files, images), atomically.
//!
//! Every file is first written to a temporary file beside its destination, flushed, then
//! renamed over it; the .gltf (or .glb) itself is renamed last, so an interrupted run leaves
//! either the old output or the new one, never a partial file.

use super::document::{Document, ViewBytes};
use super::read::io_reason;
use super::repack::{repack, LaidOut, RepackOptions, RepackStats};
use super::uri::{decode_data_uri, encode_data_uri, image_mime, percent_decode, percent_encode};
use serde_json::Value;
use std::io::Write;
use std::path::{Component, Path, PathBuf};

/// The output container.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Container {
    /// Binary glTF: one file, buffer 0 in the BIN chunk.
    Glb,
    /// JSON glTF; `embed`: buffers and images as data URIs, else `.bin` files beside it.
    Gltf { embed: bool },
}

impl Container {
    /// The container for an output path, by its extension (`.glb` or `.gltf`).
    pub fn for_path(path: &Path, embed: bool) -> Option<Self> {
        match path.extension()?.to_str()?.to_ascii_lowercase().as_str() {
            "glb" => Some(Container::Glb),
            "gltf" => Some(Container::Gltf { embed }),
            _ => None,
        }
    }
}

/// What a file to be written holds.
enum Content {
    Bytes(Vec<u8>),
    /// Output buffer `i` of the layout.
    Buffer(usize),
    /// A GLB: the document's JSON as its JSON chunk and output buffer 0 (if any) as the BIN chunk.
    Glb {
        bin: Option<usize>,
    },
}

/// A file to be written.
struct Output {
    path: PathBuf,
    content: Content,
}

/// Lays out, serializes and writes `doc` to `path`. `dropped` lists accessors the edit stopped
/// referencing (removed if nothing else refers to them). Returns the repack statistics and
/// the paths written.
pub fn write(
    doc: &mut Document,
    dropped: &[usize],
    path: &Path,
    container: Container,
) -> Result<(RepackStats, Vec<PathBuf>), String> {
    let out_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut files = place_images(doc, &out_dir, container)?;
    let (stats, laid) = repack(doc, dropped, RepackOptions { merge_buffers: container == Container::Glb })?;
    let main = match container {
        Container::Glb => glb_content(doc, &laid)?,
        Container::Gltf { embed } => {
            files.extend(place_buffers(doc, &laid, path, embed));
            let mut text = serde_json::to_vec_pretty(&doc.json).map_err(|e| e.to_string())?;
            text.push(b'\n');
            Content::Bytes(text)
        }
    };
    files.push(Output { path: path.to_path_buf(), content: main });
    if doc.buffers.iter().filter_map(|b| b.file()).any(|f| !f.unchanged()) {
        return Err("the input changed while it was being processed; nothing was written".into());
    }
    let written = files.iter().map(|f| f.path.clone()).collect();
    commit(doc, &laid, files)?;
    Ok((stats, written))
}

/// Every file the written output would consist of (for refusing to overwrite the input).
pub fn planned_paths(doc: &Document, path: &Path, container: Container) -> Vec<PathBuf> {
    let mut out = vec![path.to_path_buf()];
    if let Container::Gltf { embed: false } = container {
        let n = doc.buffers.len().max(1);
        out.extend((0..n).map(|i| buffer_path(path, i)));
    }
    out
}

fn buffer_path(path: &Path, i: usize) -> PathBuf {
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("out");
    let name = if i == 0 { format!("{stem}.bin") } else { format!("{stem}_{i}.bin") };
    path.with_file_name(name)
}

/// Images: into the BIN chunk (GLB), into data URIs (--embed), or copied beside the output.
fn place_images(doc: &mut Document, out_dir: &Path, container: Container) -> Result<Vec<Output>, String> {
    let mut copies = Vec::new();
    let count = doc.array("images").len();
    for i in 0..count {
        let Some(uri) = doc.array("images")[i].get("uri").and_then(Value::as_str).map(String::from) else {
            continue;
        };
        if decode_data_uri(&uri).is_some() {
            continue;
        }
        let rel = percent_decode(&uri);
        let src = doc.base_dir.join(&rel);
        let read = || std::fs::read(&src).map_err(|e| format!("image {i}: cannot read '{rel}': {}", io_reason(&e)));
        match container {
            Container::Glb | Container::Gltf { embed: true } => {
                let bytes = read()?;
                let mime = doc.array("images")[i]
                    .get("mimeType")
                    .and_then(Value::as_str)
                    .map(String::from)
                    .or_else(|| image_mime(&rel).map(String::from))
                    .ok_or_else(|| format!("image {i}: cannot tell the media type of '{rel}'"))?;
                let img = doc.array_mut("images")[i].as_object_mut().unwrap();
                img.remove("uri");
                if container == Container::Glb {
                    let view = doc.add_view(ViewBytes::Bytes(bytes));
                    let img = doc.array_mut("images")[i].as_object_mut().unwrap();
                    img.insert("bufferView".into(), Value::from(view));
                    img.insert("mimeType".into(), Value::from(mime));
                } else {
                    img.insert("uri".into(), Value::from(encode_data_uri(&mime, &bytes)));
                }
            }
            Container::Gltf { embed: false } => {
                let inside = Path::new(&rel).components().all(|c| matches!(c, Component::Normal(_)));
                let dst_rel = if inside {
                    rel.clone()
                } else {
                    Path::new(&rel).file_name().and_then(|n| n.to_str()).unwrap_or("image").to_string()
                };
                let dst = out_dir.join(&dst_rel);
                if same_file(&src, &dst) {
                    continue;
                }
                let bytes = read()?;
                if std::fs::read(&dst).ok().as_deref() != Some(bytes.as_slice()) {
                    copies.push(Output { path: dst, content: Content::Bytes(bytes) });
                }
                if dst_rel != rel {
                    doc.array_mut("images")[i]["uri"] = Value::from(percent_encode(&dst_rel));
                }
            }
        }
    }
    Ok(copies)
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

/// .gltf buffers: `<stem>.bin`, `<stem>_1.bin`, … beside the output, or data URIs.
fn place_buffers(doc: &mut Document, laid: &LaidOut, path: &Path, embed: bool) -> Vec<Output> {
    let mut files = Vec::new();
    for i in 0..laid.pieces.len() {
        let uri = if embed {
            encode_data_uri("application/octet-stream", &laid.buffer_bytes(doc, i))
        } else {
            let p = buffer_path(path, i);
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            files.push(Output { path: p, content: Content::Buffer(i) });
            percent_encode(&name)
        };
        doc.array_mut("buffers")[i]["uri"] = Value::from(uri);
    }
    files
}

/// GLB container: 12-byte header, JSON chunk (space padded), BIN chunk (zero padded).
fn glb_content(doc: &mut Document, laid: &LaidOut) -> Result<Content, String> {
    // Buffer 0 goes in the BIN chunk; any other buffer (kept apart for an unknown extension)
    // becomes a data URI so the single file stays self-contained.
    for i in 0..laid.pieces.len() {
        let uri = (i > 0).then(|| encode_data_uri("application/octet-stream", &laid.buffer_bytes(doc, i)));
        let obj = doc.array_mut("buffers")[i].as_object_mut().unwrap();
        match uri {
            None => obj.remove("uri"),
            Some(u) => obj.insert("uri".into(), Value::from(u)),
        };
    }
    Ok(Content::Glb { bin: (!laid.pieces.is_empty()).then_some(0) })
}

/// Counts bytes instead of storing them: the JSON chunk's length is needed before the JSON,
/// and serializing twice is cheaper than holding a large asset's JSON in memory.
struct Counter(usize);

impl Write for Counter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0 += buf.len();
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

fn write_content(doc: &Document, laid: &LaidOut, content: &Content, out: &mut impl Write) -> std::io::Result<()> {
    match content {
        Content::Bytes(b) => out.write_all(b),
        Content::Buffer(i) => laid.write_buffer(doc, *i, out),
        Content::Glb { bin } => {
            let mut count = Counter(0);
            serde_json::to_writer(&mut count, &doc.json)?;
            let json_len = count.0;
            let json_padded = (json_len + 3) & !3;
            let bin_len = bin.map(|i| laid.buffer_len(i));
            let padded = bin_len.map(|l| (l + 3) & !3);
            let total = 12 + 8 + json_padded + padded.map_or(0, |p| 8 + p);
            out.write_all(b"glTF")?;
            out.write_all(&2u32.to_le_bytes())?;
            out.write_all(&(total as u32).to_le_bytes())?;
            out.write_all(&(json_padded as u32).to_le_bytes())?;
            out.write_all(&0x4E4F_534Au32.to_le_bytes())?;
            serde_json::to_writer(&mut *out, &doc.json)?;
            out.write_all(&b"   "[..json_padded - json_len])?;
            if let (Some(i), Some(len), Some(padded)) = (bin, bin_len, padded) {
                out.write_all(&(padded as u32).to_le_bytes())?;
                out.write_all(&0x004E_4942u32.to_le_bytes())?;
                laid.write_buffer(doc, *i, out)?;
                out.write_all(&[0u8; 3][..padded - len])?;
            }
            Ok(())
        }
    }
}

/// Writes every file to a temporary sibling, then renames them into place, main file last.
fn commit(doc: &Document, laid: &LaidOut, files: Vec<Output>) -> Result<(), String> {
    let mut temps: Vec<(PathBuf, PathBuf)> = Vec::new();
    let cleanup = |temps: &[(PathBuf, PathBuf)]| {
        for (t, _) in temps {
            let _ = std::fs::remove_file(t);
        }
    };
    for f in &files {
        let tmp = temp_path(&f.path);
        if let Err(e) = write_file(&tmp, |w| write_content(doc, laid, &f.content, w)) {
            let _ = std::fs::remove_file(&tmp);
            cleanup(&temps);
            return Err(format!("cannot write '{}': {}", f.path.display(), io_reason(&e)));
        }
        temps.push((tmp, f.path.clone()));
    }
    for (i, (tmp, dst)) in temps.iter().enumerate() {
        if let Err(e) = std::fs::rename(tmp, dst) {
            cleanup(&temps[i..]);
            return Err(format!("cannot write '{}': {}", dst.display(), io_reason(&e)));
        }
    }
    Ok(())
}

/// `.NAME.ease-gltf-PID-N.tmp`: unique per process and call, so threads writing the same
/// destination (a shared image in a batch) never share a temporary file.
fn temp_path(path: &Path) -> PathBuf {
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.ease-gltf-{}-{n}.tmp", std::process::id()))
}

/// Writes a file through a buffer. Not fsync'ed: the rename makes the output appear whole or
/// not at all if the tool is interrupted; durability against power loss is the file system's.
fn write_file(
    path: &Path,
    fill: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    let mut w = std::io::BufWriter::with_capacity(1 << 20, std::fs::File::create(path)?);
    fill(&mut w)?;
    w.flush()
}

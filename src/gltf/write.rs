//! Writing: [`Document`] → .glb or .gltf (+ .bin files, images), atomically.
//!
//! Every file is first written to a temporary file beside its destination, flushed, then
//! renamed over it; the .gltf (or .glb) itself is renamed last, so an interrupted run leaves
//! either the old output or the new one, never a partial file.
//!
//! **A .glb** (or an embedded .gltf) is one file: its single rename is the commit, and a kill at
//! any moment leaves the old file or the new one (plus, at worst, the hidden temporary sibling
//! of [`Temp`], which the next run writing that output removes: [`remove_leftovers`]).
//!
//! **A .gltf set** (.gltf + .bin files + copied images) is committed by [`commit_set`] through a
//! journal `.NAME.ease-gltf-journal` beside the .gltf ([`journal_path`]), in these steps; what a
//! SIGKILL after each leaves, and what the next run writing that output (single-file or
//! `batch`, through [`recover`], before anything else) does:
//!
//! 1. the new files are written unnamed (or as hidden temporaries): killed here, the old set is
//!    untouched, and there is no journal;
//! 2. the journal (the writer's PID, and for each destination: its backup name, the hidden name
//!    its new file is renamed from, whether it existed) is written to a temporary, fsynced,
//!    linked into place only if that name is free, and its folder fsynced: killed before the
//!    link, no journal and the old set; after, recovery finds the journal and rolls back
//!    (nothing to undo yet);
//! 3. each existing destination gets a hard link under its backup name: killed here, the
//!    destinations are still the old files; recovery puts each backup back (a no-op rename onto
//!    the same file) and removes the backup names;
//! 4. the new files are renamed into place, the .gltf last: killed between two renames, part of
//!    the new set is in place; recovery renames each backup over its destination, removes the
//!    destinations that did not exist before and the hidden names of new files: the old set,
//!    whole;
//! 5. the journal is renamed `.NAME.ease-gltf-committed` ([`committed_path`]; it still lists
//!    the backups), the commit point: killed before, recovery rolls back to the old set (as in
//!    4); after, the new set stands, and recovery only removes the backups a committed journal
//!    lists (never a destination), then that journal;
//! 6. the backup names are removed: killed here, recovery removes those left (as in 5);
//! 7. the committed journal is removed: killed before, recovery only removes it; after, there
//!    is nothing to recover.
//!
//! So every hidden name a commit gives a file, an image's included, is in its journal until
//! it is gone. Recovery acts only on a journal whose writer is known not to run
//! ([`process_gone`], for a PID of this host and PID namespace: [`writer_gone`]; one of
//! another, a container's or a host's sharing the folder, cannot be told) or is this process
//! (then it was an earlier process with the same id: one process commits an output once at a
//! time, as `batch` refuses two inputs with one output). A live writer's journal is another
//! run's commit in progress, which the run writing that output too does not undo: it fails,
//! naming the output and that run's PID ([`Busy`]), unless the journal is over a minute old
//! ([`STALE_JOURNAL`]: a commit takes milliseconds, so its writer is dead and its PID reused,
//! or cannot be told, off Unix). Step 2's link makes the journal a lock over steps 2-4: a run
//! reaching it while another one's journal is there recovers that one first (a dead writer's)
//! or fails (steps 6-7 touch only the committing run's own hidden names). A journal without a
//! PID (written by an earlier version) is taken for a dead writer's.
//!
//! A failure in step 4 or 5 (a folder in the way, an immutable file) rolls back in process the
//! same way. Where hard links are not available, a replaced destination cannot be restored and
//! keeps its new file, and the journal is renamed into place (not a lock). Paths that are not
//! UTF-8 cannot be journaled: such a set is committed with the in-process rollback only.

use super::document::{get_usize, Document, ViewBytes};
use super::positioned::{write_all_at, Positioned};
use super::read::io_reason;
use super::repack::{repack, LaidOut, RepackOptions, RepackStats};
use super::uri::{decode_data_uri, encode_data_uri, image_mime, percent_decode, percent_encode};
use serde_json::Value;
use std::collections::HashMap;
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
    /// The document's JSON, pretty-printed (a .gltf).
    Json,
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
    let nothing_deferred = |_: &DeferredSink| Ok::<_, std::convert::Infallible>((Vec::new(), ()));
    write_with(doc, dropped, path, container, nothing_deferred).map(|(stats, paths, ())| (stats, paths)).map_err(|e| {
        match e {
            WriteError::Output(m) | WriteError::Input(m) => m,
            WriteError::Fill(never) => match never {},
        }
    })
}

/// Bounds (min, max) of the accessor of each deferred view, by the view's id.
pub type DeferredBounds = Vec<(usize, Value, Value)>;

/// Why [`write_with`] wrote nothing: the output could not be written, a file of the input read
/// only now (an image) could not be, or `fill` failed (with its own error).
#[derive(Debug)]
pub enum WriteError<E> {
    Output(String),
    /// Something of the input that is read only when writing (an image's file or media type).
    Input(String),
    Fill(E),
}

/// [`write`] for a document with deferred views (accessors made by
/// [`super::accessor::add_deferred_f32`]): the output files are laid out and written with holes
/// where those views go, `fill` writes them (from any threads: the writes are positional), then
/// the accessors get their bounds and the JSON is written. The views' bytes are never all in
/// memory at once, and the writing overlaps with producing them. `fill` returns the views'
/// bounds and a value of its own (`R`), handed back with the statistics and the paths written.
/// Nothing is written unless everything succeeds.
///
/// A GLB's JSON chunk must come before its BIN chunk, so its length is reserved from the JSON
/// with the widest bounds text; the real bounds are never longer, and the chunk is padded with
/// spaces (as the GLB format pads JSON chunks; about 10 bytes per bound).
pub fn write_with<R, E>(
    doc: &mut Document,
    dropped: &[usize],
    path: &Path,
    container: Container,
    fill: impl FnOnce(&DeferredSink) -> Result<(DeferredBounds, R), E>,
) -> Result<(RepackStats, Vec<PathBuf>, R), WriteError<E>> {
    let output = WriteError::Output;
    // a run killed while committing this output left its journal (or one is committing it now)
    recover(path).map_err(|busy| output(busy.to_string()))?;
    let out_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut files = place_images(doc, path, &out_dir, container)?;
    let (stats, laid) =
        repack(doc, dropped, RepackOptions { merge_buffers: container == Container::Glb }).map_err(output)?;
    let main = match container {
        Container::Glb => glb_content(doc, &laid).map_err(output)?,
        Container::Gltf { embed } => {
            files.extend(place_buffers(doc, &laid, path, embed));
            Content::Json
        }
    };
    files.push(Output { path: path.to_path_buf(), content: main });
    refuse_overwriting_images(doc, &files).map_err(output)?;
    if doc.buffers.iter().filter_map(|b| b.file()).any(|f| !f.unchanged()) {
        return Err(output(INPUT_CHANGED.into()));
    }
    let written = files.iter().map(|f| f.path.clone()).collect();
    let filled = commit(doc, &laid, files, fill)?;
    Ok((stats, written, filled))
}

const INPUT_CHANGED: &str = "the input changed while it was being processed; nothing was written";

/// The input's images are protected like its buffers: no output file may replace one (an
/// output `tex.gltf` writes `tex.bin`, which may be the input's image).
fn refuse_overwriting_images(doc: &Document, files: &[Output]) -> Result<(), String> {
    for f in files {
        let Ok(c) = f.path.canonicalize() else { continue };
        if let Some((i, _)) = doc.images.iter().find(|(_, p)| **p == c) {
            return Err(format!(
                "writing '{}' would overwrite the input's image {i}: choose another -o",
                f.path.display()
            ));
        }
    }
    Ok(())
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
/// An image's file that cannot be read, or whose media type is unknown, is the input's error.
fn place_images<E>(
    doc: &mut Document,
    path: &Path,
    out_dir: &Path,
    container: Container,
) -> Result<Vec<Output>, WriteError<E>> {
    let input = WriteError::Input;
    let mut copies = Vec::new();
    let mut copies_to = ImageNames::new(path);
    let count = doc.array("images").len();
    for i in 0..count {
        let Some(uri) = doc.array("images")[i].get("uri").and_then(Value::as_str).map(String::from) else {
            continue;
        };
        if decode_data_uri(&uri).is_some() {
            continue;
        }
        let rel = percent_decode(&uri);
        let src = match doc.images.get(&i) {
            Some(p) => p.clone(),
            None => {
                let roots = super::limits::roots(&doc.base_dir, &doc.limits.allow_roots);
                super::limits::resolve(&doc.base_dir, &roots, &uri).map_err(|e| input(format!("image {i}: {e}")))?
            }
        };
        let max = doc.limits.max_image_bytes;
        let read = || {
            // checked when read too (an image resolved only now, or one that grew since)
            let len = std::fs::metadata(&src).map_or(0, |m| m.len());
            super::limits::check_image(i, &rel, len, max).map_err(input)?;
            super::read::read_regular(&src)
                .map_err(|e| input(format!("image {i}: cannot read '{}': {}", src.display(), io_reason(&e))))
        };
        match container {
            Container::Glb | Container::Gltf { embed: true } => {
                let bytes = read()?;
                let mime = doc.array("images")[i]
                    .get("mimeType")
                    .and_then(Value::as_str)
                    .map(String::from)
                    .or_else(|| image_mime(&rel).map(String::from))
                    .ok_or_else(|| input(format!("image {i}: cannot tell the media type of '{rel}'")))?;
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
                let candidate = if inside {
                    rel.clone()
                } else {
                    Path::new(&rel).file_name().and_then(|n| n.to_str()).unwrap_or("image").to_string()
                };
                if same_file(&src, &out_dir.join(&candidate)) {
                    continue;
                }
                let bytes = read()?;
                let dst_rel = copies_to.place(&candidate, &src, &bytes, out_dir).map_err(WriteError::Output)?;
                let dst = out_dir.join(&dst_rel);
                if super::read::read_regular(&dst).ok().as_deref() != Some(bytes.as_slice())
                    && !copies.iter().any(|o: &Output| o.path == dst)
                {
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

/// Where images copied beside a .gltf go: their own relative path, or their file name when it
/// leaves the folder, made unique (`wood_1.png`) when that name is taken by another image of
/// this output, or by a file that is not this output's previous version of it (a copy never
/// overwrites anything that is not part of this output).
struct ImageNames {
    /// The output, whose previous version's image URIs may be replaced.
    output: PathBuf,
    /// The previous version's image files, read when first needed.
    previous: Option<Vec<String>>,
    /// Names given in this output, with the source they copy.
    given: HashMap<String, PathBuf>,
}

impl ImageNames {
    fn new(output: &Path) -> Self {
        ImageNames { output: output.to_path_buf(), previous: None, given: HashMap::new() }
    }

    /// The name below `out_dir` for the image at `src` (its `bytes`), from `candidate`.
    fn place(&mut self, candidate: &str, src: &Path, bytes: &[u8], out_dir: &Path) -> Result<String, String> {
        for k in 0..1000 {
            let name = if k == 0 { candidate.to_string() } else { numbered(candidate, k) };
            match self.given.get(&name) {
                Some(s) if s == src => return Ok(name),
                Some(_) => continue,
                None => {}
            }
            let dst = out_dir.join(&name);
            let free = !dst.exists()
                || super::read::read_regular(&dst).ok().as_deref() == Some(bytes)
                || self.previous_images().contains(&name);
            if free && !dst.is_dir() {
                self.given.insert(name.clone(), src.to_path_buf());
                return Ok(name);
            }
        }
        Err(format!("no free name for a copy of '{candidate}' beside the output"))
    }

    /// The image URIs (decoded) of the output's previous version, if it is a .gltf.
    fn previous_images(&mut self) -> &[String] {
        let output = &self.output;
        self.previous.get_or_insert_with(|| {
            let json: Option<Value> =
                super::read::read_regular(output).ok().and_then(|b| serde_json::from_slice(&b).ok());
            let images = json.as_ref().and_then(|j| j.get("images")).and_then(Value::as_array);
            images
                .into_iter()
                .flatten()
                .filter_map(|i| i.get("uri").and_then(Value::as_str))
                .filter(|u| !u.starts_with("data:"))
                .map(percent_decode)
                .collect()
        })
    }
}

/// `dir/wood.png` → `dir/wood_k.png`.
fn numbered(name: &str, k: usize) -> String {
    let (dir, file) = name.rsplit_once('/').map_or(("", name), |(d, f)| (d, f));
    let (stem, ext) = file.rsplit_once('.').filter(|(s, _)| !s.is_empty()).map_or((file, ""), |(s, e)| (s, e));
    let file = if ext.is_empty() { format!("{stem}_{k}") } else { format!("{stem}_{k}.{ext}") };
    if dir.is_empty() {
        file
    } else {
        format!("{dir}/{file}")
    }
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

/// Where the deferred views' bytes go: positional writes into the output's temporary files,
/// safe from several threads at once.
pub struct DeferredSink<'a> {
    /// The input's buffers (to read what the views are made from).
    pub buffers: &'a [super::document::Buffer],
    places: HashMap<usize, (&'a std::fs::File, u64, usize)>,
}

impl DeferredSink<'_> {
    /// Writes the bytes of deferred view `id` (exactly its length).
    pub fn write(&self, id: usize, bytes: &[u8]) -> Result<(), String> {
        let &(file, at, len) = self.places.get(&id).ok_or_else(|| format!("no deferred view {id}"))?;
        if bytes.len() != len {
            return Err(format!("deferred view {id}: {} bytes for a view of {len}", bytes.len()));
        }
        write_all_at(file, bytes, at).map_err(|e| format!("cannot write the output: {}", io_reason(&e)))
    }

    /// Writes f32 values (little-endian) as the bytes of deferred view `id`.
    pub fn write_f32(&self, id: usize, values: &[f32]) -> Result<(), String> {
        #[cfg(target_endian = "little")]
        return self.write(id, bytemuck::cast_slice(values));
        #[cfg(not(target_endian = "little"))]
        return self.write(id, &values.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>());
    }
}

/// Every 10 ms until `done` (and woken when it is set), starts writing back (without waiting) the pages of `files` that are
/// dirty so far. ext4 flushes a file that replaces another when it is renamed over it (its
/// protection against an empty file after a crash); started here, that flush overlaps the bake
/// instead of holding up the rename (on the benchmark: the rename 50 ms → 15 ms).
fn write_back_until(files: &[&std::fs::File], done: &std::sync::atomic::AtomicBool) {
    loop {
        std::thread::park_timeout(std::time::Duration::from_millis(10));
        if done.load(std::sync::atomic::Ordering::Acquire) {
            return;
        }
        for f in files {
            start_writeback(f);
        }
    }
}

/// Outputs whose deferred views hold at least this many bytes are written back while they are
/// baked ([`write_back_until`]).
const WRITEBACK_FROM: usize = 8 << 20;

/// Starts the writeback of `file`'s dirty pages (advisory: where it fails or is not available,
/// the kernel does it later).
fn start_writeback(file: &std::fs::File) {
    #[cfg(target_os = "linux")]
    {
        use std::os::fd::AsRawFd;
        // SAFETY: a valid open descriptor; the call only schedules I/O
        unsafe { libc::sync_file_range(file.as_raw_fd(), 0, 0, libc::SYNC_FILE_RANGE_WRITE) };
    }
    #[cfg(not(target_os = "linux"))]
    let _ = file;
}

/// A temporary file being written for `dst`, removed on drop unless kept.
///
/// On Linux it has no name while it is written (`O_TMPFILE` in `dst`'s directory), so that a
/// process killed meanwhile, even by SIGKILL, leaves nothing behind. When done it is linked as
/// `dst` if nothing is there, else under its hidden sibling name (`staging`, [`temp_path`])
/// renamed over `dst` right away (a kill between the two leaves that sibling, which the next
/// run writing `dst` removes: [`remove_leftovers`], or a set's journal lists). Elsewhere, and on
/// file systems without unnamed files, it is the hidden sibling from the start.
struct Temp {
    /// The hidden sibling, once the file has a name.
    path: Option<PathBuf>,
    /// The hidden sibling's name, chosen when created (so that a set's journal can list it).
    staging: PathBuf,
    dst: PathBuf,
    file: std::fs::File,
    keep: bool,
}

impl Temp {
    fn create(dst: &Path) -> std::io::Result<Temp> {
        let staging = temp_path(dst);
        #[cfg(target_os = "linux")]
        if let Some(file) = unnamed_file_beside(dst) {
            return Ok(Temp { path: None, staging, dst: dst.to_path_buf(), file, keep: false });
        }
        let file = std::fs::File::create(&staging)?;
        Ok(Temp { path: Some(staging.clone()), staging, dst: dst.to_path_buf(), file, keep: false })
    }

    /// Moves the finished file to `dst` (atomically replacing what was there).
    fn commit(&mut self) -> std::io::Result<()> {
        #[cfg(target_os = "linux")]
        if self.path.is_none() {
            // nothing at `dst` yet: the file gets that name directly, never having had another
            match link_unnamed(&self.file, &self.dst) {
                Ok(()) => {
                    self.keep = true;
                    return Ok(());
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
                Err(e) => return Err(e),
            }
            link_unnamed(&self.file, &self.staging)?;
            self.path = Some(self.staging.clone());
        }
        std::fs::rename(self.path.as_ref().expect("named when created or above"), &self.dst)?;
        self.keep = true;
        Ok(())
    }
}

impl Drop for Temp {
    fn drop(&mut self) {
        if let Some(path) = self.path.as_ref().filter(|_| !self.keep) {
            let _ = std::fs::remove_file(path);
        }
    }
}

/// Writes `bytes` to `path` atomically, as the models are written: an interrupted run leaves
/// the previous file (or none), never part of the new one.
pub fn write_file(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut t = Temp::create(path)?;
    write_all_at(&t.file, bytes, 0)?;
    t.commit()
}

/// An unnamed file in `dst`'s directory, or `None` where the file system (or the kernel, or a
/// missing /proc to name it later) does not allow one.
#[cfg(target_os = "linux")]
fn unnamed_file_beside(dst: &Path) -> Option<std::fs::File> {
    use std::os::unix::fs::OpenOptionsExt;
    if !Path::new("/proc/self/fd").is_dir() {
        return None;
    }
    let dir = dst.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::OpenOptions::new().read(true).write(true).custom_flags(libc::O_TMPFILE).open(dir).ok()
}

/// Gives the unnamed `file` the name `path` (linkat through /proc/self/fd, as open(2) shows).
#[cfg(target_os = "linux")]
fn link_unnamed(file: &std::fs::File, path: &Path) -> std::io::Result<()> {
    use std::os::unix::ffi::OsStrExt;
    use std::os::unix::io::AsRawFd;
    let from = std::ffi::CString::new(format!("/proc/self/fd/{}", file.as_raw_fd())).expect("no NUL");
    let to = std::ffi::CString::new(path.as_os_str().as_bytes())
        .map_err(|_| std::io::Error::new(std::io::ErrorKind::InvalidInput, "path contains NUL"))?;
    // SAFETY: both are valid NUL-terminated paths; AT_FDCWD resolves them like open(2) does
    let r =
        unsafe { libc::linkat(libc::AT_FDCWD, from.as_ptr(), libc::AT_FDCWD, to.as_ptr(), libc::AT_SYMLINK_FOLLOW) };
    match r {
        0 => Ok(()),
        _ => Err(std::io::Error::last_os_error()),
    }
}

/// Writes every file to a temporary sibling, then renames them into place, main file last.
/// Deferred views (see [`write_with`]) are left as holes, filled by `fill`, then the JSON is
/// written.
fn commit<R, E>(
    doc: &mut Document,
    laid: &LaidOut,
    files: Vec<Output>,
    fill: impl FnOnce(&DeferredSink) -> Result<(DeferredBounds, R), E>,
) -> Result<R, WriteError<E>> {
    let deferred = &laid.deferred()[..];
    let fail = |path: &Path, e: std::io::Error| {
        WriteError::Output(format!("cannot write '{}': {}", path.display(), io_reason(&e)))
    };
    let mut temps = Vec::new();
    // Where each output buffer starts in which file (deferred views sit in buffers).
    let mut buffer_at: HashMap<usize, (usize, u64)> = HashMap::new();
    let mut reserved = 0;
    for f in &files {
        // (a batch writes many files into folders that exist: one stat, not mkdir and stat)
        if let Some(dir) = f.path.parent().filter(|d| !d.as_os_str().is_empty() && !d.is_dir()) {
            std::fs::create_dir_all(dir).map_err(|e| fail(&f.path, e))?;
        }
        let t = Temp::create(&f.path).map_err(|e| fail(&f.path, e))?;
        let body = |w: &mut Positioned| -> std::io::Result<()> {
            match &f.content {
                Content::Buffer(i) => laid.write_buffer_around_deferred(doc, *i, w),
                Content::Glb { bin: Some(i) } => {
                    let len = laid.buffer_len(*i) as u64;
                    laid.write_buffer_around_deferred(doc, *i, w)?;
                    w.flush()?;
                    // zero padding of the BIN chunk, and the end of a trailing hole
                    w.file.set_len(w.at - len + ((len + 3) & !3))
                }
                Content::Glb { bin: None } | Content::Json => Ok(()),
                Content::Bytes(b) => w.write_all(b),
            }
        };
        let start = match &f.content {
            Content::Glb { bin } => {
                reserved = json_len(&doc.json).map_err(|e| fail(&f.path, e))?;
                if let Some(i) = bin {
                    buffer_at.insert(*i, (temps.len(), glb_bin_start(reserved)));
                }
                glb_bin_start(reserved)
            }
            Content::Buffer(i) => {
                buffer_at.insert(*i, (temps.len(), 0));
                0
            }
            _ => 0,
        };
        let mut w = Positioned::new(&t.file, start);
        body(&mut w).and_then(|_| w.flush()).map_err(|e| fail(&f.path, e))?;
        temps.push(t);
    }
    let mut places = HashMap::new();
    for d in deferred {
        let &(file, start) = buffer_at
            .get(&d.buffer)
            .ok_or_else(|| WriteError::Output(format!("deferred view {} is in no file", d.id)))?;
        places.insert(d.id, (&temps[file].file, start + d.offset as u64, d.len));
    }
    // the bake runs on the workers while another thread keeps starting the writeback of what they
    // wrote (large outputs only: a small file's flush at the rename costs nothing)
    let baked = std::sync::atomic::AtomicBool::new(false);
    let open: Vec<&std::fs::File> = temps.iter().map(|t| &t.file).collect();
    let large = deferred.iter().map(|d| d.len).sum::<usize>() >= WRITEBACK_FROM;
    let (bounds, filled) = std::thread::scope(|scope| {
        let writeback = large.then(|| scope.spawn(|| write_back_until(&open, &baked)));
        // set when the bake ends, also by unwinding: the writeback thread must stop for the scope to end
        struct Done<'a>(&'a std::sync::atomic::AtomicBool, Option<&'a std::thread::Thread>);
        impl Drop for Done<'_> {
            fn drop(&mut self) {
                self.0.store(true, std::sync::atomic::Ordering::Release);
                if let Some(t) = self.1 {
                    t.unpark();
                }
            }
        }
        let _done = Done(&baked, writeback.as_ref().map(|h| h.thread()));
        fill(&DeferredSink { buffers: &doc.buffers, places })
    })
    .map_err(WriteError::Fill)?;
    if doc.buffers.iter().filter_map(|b| b.file()).any(|f| !f.unchanged()) {
        return Err(WriteError::Output(INPUT_CHANGED.into()));
    }
    set_bounds(doc, deferred, bounds).map_err(WriteError::Output)?;
    // the JSON, now final
    for (f, t) in files.iter().zip(&temps) {
        let mut w = Positioned::new(&t.file, 0);
        match &f.content {
            Content::Glb { bin } => {
                let bin_len = bin.map(|i| laid.buffer_len(i));
                super::json::to_vec(&doc.json)
                    .map_err(std::io::Error::from)
                    .and_then(|text| write_glb_head(&text, reserved, bin_len, &mut w))
            }
            Content::Json => serde_json::to_writer_pretty(&mut w, &doc.json)
                .map_err(std::io::Error::from)
                .and_then(|_| w.write_all(b"\n")),
            _ => Ok(()),
        }
        .and_then(|_| w.flush())
        .map_err(|e| fail(&f.path, e))?;
    }
    commit_set(&mut temps).map_err(|(dst, e)| fail(&dst, e))?;
    Ok(filled)
}

/// The module doc's steps 2-7: renames every finished file into place, the main file last, as
/// one: when one cannot be (a folder of that name, an immutable file, a full directory), or the
/// process is killed meanwhile, the previous set is put back ([`roll_back`]). A single file
/// needs none of this: its rename is atomic.
fn commit_set(temps: &mut [Temp]) -> Result<(), (PathBuf, std::io::Error)> {
    if let Some(t) = temps.iter().find(|t| t.dst.is_dir()) {
        return Err((t.dst.clone(), std::io::Error::other("a folder of that name is in the way")));
    }
    if temps.len() == 1 {
        return temps[0].commit().map_err(|e| (temps[0].dst.clone(), e));
    }
    let main = temps.last().expect("two files or more").dst.clone();
    let (journal, mut path) = begin_journal(&main, temps).map_err(|e| (main.clone(), e))?;
    // the previous files, kept under hidden names until every new one is in place
    for e in journal.entries.iter().filter(|e| e.existed && e.dst.is_file()) {
        let _ = std::fs::hard_link(&e.dst, &e.backup); // none on this file system: the new file stays
    }
    let mut result = Ok(());
    for (k, t) in temps.iter_mut().enumerate() {
        fault_point(Step::Rename(k));
        if let Err(e) = t.commit() {
            result = Err((t.dst.clone(), e));
            break;
        }
    }
    if let (Ok(()), Some(pending)) = (&result, &path) {
        fault_point(Step::Commit);
        // A rename, not a rewrite: the text is on disk since step 2 (a new text renamed over it
        // took 0.4 ms, ext4 flushing it at the rename; this rename 0.03 ms: strace -T, a run
        // writing cubic.gltf, ext4 on a virtual disk). Not fsynced: a kill needs no sync, and
        // after a power loss a file system that keeps its metadata changes in order (ext4's
        // journal) cannot have step 6's removals without this rename; one that does not could
        // lose it as it could lose step 4's renames.
        let committed = committed_path(&main);
        match std::fs::rename(pending, &committed) {
            Ok(()) => path = Some(committed),
            Err(e) => result = Err((main.clone(), e)),
        }
    }
    if result.is_err() {
        roll_back(&journal.entries);
    }
    for (k, e) in journal.entries.iter().enumerate() {
        fault_point(Step::RemoveBackup(k));
        let _ = std::fs::remove_file(&e.backup); // gone already when restored
    }
    if let Some(path) = path {
        fault_point(Step::RemoveJournal);
        let _ = std::fs::remove_file(path);
    }
    result
}

/// Where a test can kill a set's commit (`EASE_GLTF_TEST_ABORT_BEFORE`, this step's Debug
/// text): before the `k`-th rename, the commit point, the `k`-th backup's removal, or the
/// journal's removal.
#[derive(Clone, Copy, Debug)]
#[allow(dead_code)] // the numbers are read through Debug only
enum Step {
    Rename(usize),
    Commit,
    RemoveBackup(usize),
    RemoveJournal,
}

#[cfg(test)]
use tests::fault_point;
#[cfg(not(test))]
fn fault_point(_step: Step) {}

/// The journal of a set being committed (module doc).
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Journal {
    /// The process committing the set; `None` in a journal written by an earlier version
    /// (taken for a dead process's).
    pid: Option<u32>,
    /// Where `pid` is a process id ([`pid_space`]): absent in an earlier version's journal and
    /// where it cannot be read (then `pid` is taken for one of this process's space).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pid_space: Option<String>,
    entries: Vec<Entry>,
}

/// One destination of a set being committed.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Entry {
    dst: PathBuf,
    backup: PathBuf,
    /// The hidden name the new file is renamed from (absent in an earlier version's journal).
    #[serde(default)]
    staged: Option<PathBuf>,
    existed: bool,
}

impl Journal {
    /// A journal's text, in this version's form or an earlier one's (the entries alone); `None`
    /// when it is neither, or names a backup or hidden file that is not its destination's
    /// hidden sibling (recovery renames and removes only such names).
    fn parse(bytes: &[u8]) -> Option<Journal> {
        #[derive(serde::Deserialize)]
        #[serde(untagged)]
        enum Stored {
            Current(Journal),
            Entries(Vec<Entry>),
        }
        let journal = match serde_json::from_slice(bytes).ok()? {
            Stored::Current(j) => j,
            Stored::Entries(entries) => Journal { pid: None, pid_space: None, entries },
        };
        let sibling = |e: &Entry, p: &Path| {
            p.parent() == e.dst.parent()
                && p.file_name().and_then(|n| n.to_str()).and_then(leftover_of).map(|(name, _)| name)
                    == e.dst.file_name().and_then(|n| n.to_str())
        };
        let plausible = |e: &Entry| sibling(e, &e.backup) && e.staged.as_ref().is_none_or(|s| sibling(e, s));
        journal.entries.iter().all(plausible).then_some(journal)
    }
}

/// `.NAME.ease-gltf-journal` beside the main file `main` of a set: its journal until the commit
/// point (steps 2-4).
pub fn journal_path(main: &Path) -> PathBuf {
    beside(main, "journal")
}

/// `.NAME.ease-gltf-committed`: the journal of a set past its commit point (steps 5-7).
pub fn committed_path(main: &Path) -> PathBuf {
    beside(main, "committed")
}

/// `.NAME.ease-gltf-STATE` beside `main` (NAME its file name).
fn beside(main: &Path, state: &str) -> PathBuf {
    let name = main.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    main.with_file_name(format!(".{name}.ease-gltf-{state}"))
}

/// Step 2: the pending journal of the set of `temps` (main file `main`), in place, and its
/// path: `None` when a path is not UTF-8 (the set then has the in-process rollback only).
/// A journal already there is another run's: recovered first if its writer is dead, else
/// this commit fails ([`Busy`]).
fn begin_journal(main: &Path, temps: &[Temp]) -> std::io::Result<(Journal, Option<PathBuf>)> {
    let path = journal_path(main);
    let mut attempts = 0;
    loop {
        let entries: Vec<Entry> = temps
            .iter()
            .map(|t| Entry {
                dst: t.dst.clone(),
                backup: temp_path(&t.dst),
                staged: Some(t.staging.clone()),
                existed: t.dst.exists(),
            })
            .collect();
        let journal = Journal { pid: Some(std::process::id()), pid_space: pid_space(), entries };
        let utf8 = |p: &Path| p.to_str().is_some();
        if !journal.entries.iter().all(|e| utf8(&e.dst) && utf8(&e.backup) && e.staged.as_deref().is_none_or(utf8)) {
            return Ok((journal, None));
        }
        match write_journal(&path, &journal) {
            Ok(()) => return Ok((journal, Some(path))),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && attempts < 2 => {
                attempts += 1;
                recover(main).map_err(|busy| std::io::Error::other(busy.to_string()))?;
            }
            Err(e) => return Err(e),
        }
    }
}

/// Writes a set's journal to `path` durably (file and folder fsynced), only if there is none
/// there (a hard link; renamed where links are not available).
fn write_journal(path: &Path, journal: &Journal) -> std::io::Result<()> {
    let text = serde_json::to_vec(journal).map_err(std::io::Error::from)?;
    let tmp = temp_path(path);
    let written = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(&text)?;
        f.sync_all()?;
        match std::fs::hard_link(&tmp, path) {
            Err(e) if e.kind() != std::io::ErrorKind::AlreadyExists => std::fs::rename(&tmp, path),
            linked => linked.and_then(|()| std::fs::remove_file(&tmp)),
        }
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::File::open(dir)?.sync_all()
}

/// Puts a set's previous files back: each backup renamed over its destination (then its name
/// removed: a rename onto the same file does nothing), each destination that did not exist
/// removed, each new file's hidden name removed.
fn roll_back(entries: &[Entry]) {
    for e in entries.iter().rev() {
        if e.backup.is_file() {
            let _ = std::fs::rename(&e.backup, &e.dst);
            let _ = std::fs::remove_file(&e.backup);
        } else if !e.existed {
            let _ = std::fs::remove_file(&e.dst);
        }
        if let Some(staged) = &e.staged {
            let _ = std::fs::remove_file(staged);
        }
    }
}

/// What [`recover`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Recovery {
    /// A commit killed before its commit point was rolled back: the previous set is back.
    pub rolled_back: bool,
    /// Hidden files a commit killed past its commit point left (backups of the previous
    /// files) removed; the new set stands.
    pub removed: usize,
}

/// Why [`recover`] left a journal alone: the run that wrote it (`pid`) is still running, in
/// the middle of committing that output set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Busy {
    pub pid: u32,
}

impl std::fmt::Display for Busy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "another run (process {}) is writing this output set; nothing was written", self.pid)
    }
}

/// Repairs the output set `main` (its .gltf) if a run writing it was killed mid-commit: past the
/// commit point, removes the backups its committed journal lists; before, rolls it back to the
/// previous set by its journal (module doc); then removes the journal. A journal whose writer
/// still runs (not this process) is left alone: [`Busy`]; one that cannot be read (no version
/// writes such a file: each is put in place whole) is only removed. Run before anything is
/// written there.
pub fn recover(main: &Path) -> Result<Recovery, Busy> {
    let mut done = Recovery::default();
    // (a committed journal first: the pending one, if any, is a later commit's)
    for (path, committed) in [(committed_path(main), true), (journal_path(main), false)] {
        let Ok(bytes) = std::fs::read(&path) else { continue };
        if let Some(journal) = Journal::parse(&bytes) {
            if let Some(pid) = journal.pid.filter(|_| !is_stale(&path)) {
                if !writer_gone(pid, journal.pid_space.as_deref()) {
                    return Err(Busy { pid });
                }
            }
            if committed {
                let hidden = journal.entries.iter().flat_map(|e| [Some(&e.backup), e.staged.as_ref()]).flatten();
                done.removed += hidden.filter(|p| std::fs::remove_file(p).is_ok()).count();
            } else {
                roll_back(&journal.entries);
                done.rolled_back = true;
            }
        }
        let _ = std::fs::remove_file(&path);
    }
    Ok(done)
}

/// Whether the writer `pid` of a journal is known not to run: it is an id of this process's
/// [`pid_space`] (or the journal does not say) and no process has it ([`process_gone`]) or this
/// one does (an earlier process had the same id). A writer in another space (another host
/// sharing the folder, another container's PID namespace) cannot be told: not gone.
fn writer_gone(pid: u32, space: Option<&str>) -> bool {
    let here = space.is_none_or(|s| pid_space().as_deref() == Some(s));
    here && (pid == std::process::id() || process_gone(pid))
}

/// This process's PID space: its host name and PID namespace (`/proc/self/ns/pid`, Linux);
/// `None` where they cannot be read.
fn pid_space() -> Option<String> {
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").ok()?;
    let ns = std::fs::read_link("/proc/self/ns/pid").ok()?;
    Some(format!("{} {}", host.trim(), ns.to_string_lossy()))
}

/// A journal older than this is a dead (or stopped) writer's whatever its PID says: steps 2-7
/// are links, renames and removals, which take milliseconds, and a PID can be reused (or not be
/// told at all, off Unix), where waiting for it would block that output for good.
const STALE_JOURNAL: std::time::Duration = std::time::Duration::from_secs(60);

/// Whether the journal at `path` was last written more than [`STALE_JOURNAL`] ago (not when its
/// time is unknown or in the future).
fn is_stale(path: &Path) -> bool {
    let modified = std::fs::metadata(path).and_then(|m| m.modified());
    modified.ok().and_then(|t| t.elapsed().ok()).is_some_and(|age| age > STALE_JOURNAL)
}

/// Removes the hidden temporary files (`.NAME.ease-gltf-PID-N.tmp`, [`temp_path`]) that killed
/// processes left beside the outputs `outputs` (each a .glb or .gltf), for their own names only:
/// the output's, its journal's and, for a .gltf, its buffers' (`STEM.bin`, `STEM_K.bin`).
/// A file is removed only when process PID is known not to be running ([`process_gone`]), or
/// is this process: call this before this process writes any of these outputs (a file with its
/// id is then an earlier process's that had the same id, as in a container). Where it cannot
/// be told whether PID runs, the file stays. Run after [`recover`]: a journal's backups are such
/// files. Returns how many were removed.
pub fn remove_leftovers(outputs: &[&Path]) -> usize {
    let mut by_dir: HashMap<&Path, Vec<String>> = HashMap::new();
    for out in outputs {
        let dir = out.parent().unwrap_or(Path::new(""));
        let name = out.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let names = by_dir.entry(dir).or_default();
        if Container::for_path(out, false) == Some(Container::Gltf { embed: false }) {
            let stem = out.file_stem().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            names.extend([format!("{stem}.bin"), format!("{stem}_")]);
        }
        let journal = journal_path(out).file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        names.extend([journal, name]);
    }
    let mut removed = 0;
    for (dir, names) in by_dir {
        let Ok(rd) = std::fs::read_dir(if dir.as_os_str().is_empty() { Path::new(".") } else { dir }) else {
            continue;
        };
        let names: std::collections::HashSet<&str> = names.iter().map(String::as_str).collect();
        for e in rd.flatten() {
            let file = e.file_name().to_string_lossy().into_owned();
            let Some((name, pid)) = leftover_of(&file) else { continue };
            let extra_bin = name.rsplit_once('_').is_some_and(|(s, k)| {
                names.contains(format!("{s}_").as_str())
                    && k.strip_suffix(".bin").is_some_and(|k| k.parse::<u32>().is_ok())
            });
            let ours = names.contains(name) || extra_bin;
            if ours && (pid == std::process::id() || process_gone(pid)) && std::fs::remove_file(e.path()).is_ok() {
                removed += 1;
            }
        }
    }
    removed
}

/// `.NAME.ease-gltf-PID-N.tmp` → (NAME, PID); `None` for any other file name.
fn leftover_of(file: &str) -> Option<(&str, u32)> {
    let inner = file.strip_prefix('.')?.strip_suffix(".tmp")?;
    let (name, tag) = inner.rsplit_once(".ease-gltf-")?;
    let (pid, n) = tag.split_once('-')?;
    n.parse::<u64>().ok()?;
    Some((name, pid.parse().ok()?))
}

/// Whether process `pid` is known not to be running: `kill(pid, 0)` fails with ESRCH (POSIX;
/// EPERM means it runs as another user). False where that cannot be told (not Unix, an id
/// out of range), so that a live process's file is never taken for a leftover.
fn process_gone(pid: u32) -> bool {
    #[cfg(unix)]
    {
        let Ok(id) = libc::pid_t::try_from(pid) else { return false };
        if id <= 0 {
            return false; // 0 would ask about this process group, not a process
        }
        // SAFETY: signal 0 sends nothing; it only checks that the process exists
        let r = unsafe { libc::kill(id, 0) };
        r != 0 && std::io::Error::last_os_error().raw_os_error() == Some(libc::ESRCH)
    }
    #[cfg(not(unix))]
    {
        let _ = pid;
        false
    }
}

/// Byte length of the compact JSON.
fn json_len(json: &Value) -> std::io::Result<usize> {
    let mut count = Counter(0);
    serde_json::to_writer(&mut count, json)?;
    Ok(count.0)
}

/// Where a GLB's BIN chunk data starts when the JSON chunk holds `json_len` bytes.
fn glb_bin_start(json_len: usize) -> u64 {
    (12 + 8 + ((json_len + 3) & !3) + 8) as u64
}

/// A GLB's header, JSON chunk (the compact JSON text `json`, padded with spaces to hold
/// `reserved` bytes) and BIN chunk header: everything before the BIN data.
fn write_glb_head(json: &[u8], reserved: usize, bin_len: Option<usize>, out: &mut impl Write) -> std::io::Result<()> {
    let json_len = json.len();
    if json_len > reserved {
        return Err(std::io::Error::other(format!("the JSON grew from {reserved} to {json_len} bytes")));
    }
    let json_padded = (reserved + 3) & !3;
    let padded = bin_len.map(|l| (l + 3) & !3);
    let total = 12 + 8 + json_padded + padded.map_or(0, |p| 8 + p);
    out.write_all(b"glTF")?;
    out.write_all(&2u32.to_le_bytes())?;
    out.write_all(&(total as u32).to_le_bytes())?;
    out.write_all(&(json_padded as u32).to_le_bytes())?;
    out.write_all(&0x4E4F_534Au32.to_le_bytes())?;
    out.write_all(json)?;
    out.write_all(&vec![b' '; json_padded - json_len])?;
    if let Some(padded) = padded {
        out.write_all(&(padded as u32).to_le_bytes())?;
        out.write_all(&0x004E_4942u32.to_le_bytes())?;
    }
    Ok(())
}

/// Sets the bounds of the accessors of the deferred views (found by where their views are).
fn set_bounds(doc: &mut Document, deferred: &[super::repack::Deferred], bounds: DeferredBounds) -> Result<(), String> {
    let place: HashMap<(usize, usize), usize> = deferred.iter().map(|d| ((d.buffer, d.offset), d.id)).collect();
    let view_id: HashMap<usize, usize> = doc
        .array("bufferViews")
        .iter()
        .enumerate()
        .filter_map(|(v, view)| {
            let at = (get_usize(view, "buffer")?, get_usize(view, "byteOffset").unwrap_or(0));
            place.get(&at).map(|&id| (v, id))
        })
        .collect();
    let mut by_id: HashMap<usize, (Value, Value)> = bounds.into_iter().map(|(id, lo, hi)| (id, (lo, hi))).collect();
    let mut set = 0;
    for acc in doc.array_mut("accessors") {
        let Some(id) = get_usize(acc, "bufferView").and_then(|v| view_id.get(&v)) else {
            continue;
        };
        let (lo, hi) = by_id.remove(id).ok_or_else(|| format!("deferred view {id} was not written"))?;
        super::accessor::set_deferred_bounds(acc, lo, hi);
        set += 1;
    }
    if set != deferred.len() {
        return Err(format!("{} deferred views but {set} accessors of them", deferred.len()));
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

#[cfg(test)]
mod tests {
    use super::*;

    /// `EASE_GLTF_TEST_ABORT_BEFORE=STEP` (a [`Step`]'s Debug text: `Rename(1)`, `Commit`): the
    /// process aborts there (a test-only fault point: a real kill mid-commit).
    pub(super) fn fault_point(step: Step) {
        if std::env::var("EASE_GLTF_TEST_ABORT_BEFORE").is_ok_and(|v| v == format!("{step:?}")) {
            std::process::abort();
        }
    }

    /// The old set (tex.png, a.bin, a.gltf; no a_1.bin) and a new one of four files, written
    /// unnamed, in the order a .gltf's files are committed: images, buffers, the .gltf.
    fn a_set(dir: &Path) -> Vec<Temp> {
        std::fs::write(dir.join("tex.png"), "old png").unwrap();
        std::fs::write(dir.join("a.bin"), "old bin").unwrap();
        std::fs::write(dir.join("a.gltf"), "old gltf").unwrap();
        ["tex.png", "a.bin", "a_1.bin", "a.gltf"]
            .iter()
            .map(|n| {
                let t = Temp::create(&dir.join(n)).unwrap();
                write_all_at(&t.file, format!("new {n}").as_bytes(), 0).unwrap();
                t
            })
            .collect()
    }

    /// Commits [`a_set`] in `dir` in a child process (this test binary running `test`) that
    /// aborts at `step`.
    fn a_set_killed_at(test: &str, dir: &Path, step: &str) {
        let status = std::process::Command::new(std::env::current_exe().unwrap())
            .args(["--exact", &format!("gltf::write::tests::{test}")])
            .env("EASE_GLTF_TEST_SET_DIR", dir)
            .env("EASE_GLTF_TEST_ABORT_BEFORE", step)
            .stderr(std::process::Stdio::null())
            .status()
            .unwrap();
        assert!(!status.success(), "aborted");
    }

    /// In the child process of [`a_set_killed_at`]: commits [`a_set`] up to the fault point.
    fn commit_a_set_in_child() {
        if let Some(dir) = std::env::var_os("EASE_GLTF_TEST_SET_DIR") {
            let mut temps = a_set(Path::new(&dir));
            let _ = commit_set(&mut temps);
            unreachable!("the fault point aborts");
        }
    }

    const ROLLED_BACK: Recovery = Recovery { rolled_back: true, removed: 0 };

    fn read(dir: &Path, name: &str) -> String {
        std::fs::read_to_string(dir.join(name)).unwrap()
    }

    /// Issue 17: a process killed between two renames of a set, or just before its commit point
    /// (a real abort, in a child process running this test with the fault point set), leaves a
    /// journal; the next run writing there puts the old set back, whole, and leaves no hidden
    /// file.
    #[test]
    fn a_set_killed_mid_commit_is_rolled_back_by_the_next_run() {
        commit_a_set_in_child();
        for step in ["Rename(2)", "Rename(3)", "Commit"] {
            let d = tempfile::tempdir().unwrap();
            a_set_killed_at("a_set_killed_mid_commit_is_rolled_back_by_the_next_run", d.path(), step);
            let main = d.path().join("a.gltf");
            assert!(journal_path(&main).exists(), "killed with its journal");
            assert_eq!(read(d.path(), "a.bin"), "new a.bin", "part of the new set");
            assert_eq!(recover(&main), Ok(ROLLED_BACK));
            assert_eq!(names(d.path()), ["a.bin", "a.gltf", "tex.png"], "{step}: no new file, backup or journal left");
            assert_eq!([read(d.path(), "a.bin"), read(d.path(), "a.gltf")], ["old bin", "old gltf"]);
            assert_eq!(read(d.path(), "tex.png"), "old png");
            assert_eq!(recover(&main), Ok(Recovery::default()), "nothing more to do");
        }
        // not killed: the new set, and nothing else
        let d = tempfile::tempdir().unwrap();
        commit_set(&mut a_set(d.path())).unwrap();
        assert_eq!(names(d.path()), ["a.bin", "a.gltf", "a_1.bin", "tex.png"]);
        assert_eq!(read(d.path(), "a.gltf"), "new a.gltf");
    }

    /// A process killed past the commit point, while removing the backups of the previous files
    /// (an image's too, whose name is not the output's: [`remove_leftovers`] would not know it)
    /// or the journal, leaves the new set and a committed journal that still lists those
    /// backups: the next run removes them, and no destination.
    #[test]
    fn a_set_killed_past_its_commit_point_keeps_the_new_set_and_leaves_no_hidden_file() {
        commit_a_set_in_child();
        for (step, backups) in [("RemoveBackup(0)", 3), ("RemoveBackup(2)", 1), ("RemoveJournal", 0)] {
            let d = tempfile::tempdir().unwrap();
            a_set_killed_at(
                "a_set_killed_past_its_commit_point_keeps_the_new_set_and_leaves_no_hidden_file",
                d.path(),
                step,
            );
            let main = d.path().join("a.gltf");
            assert!(!journal_path(&main).exists(), "{step}: past the commit point");
            let journal = Journal::parse(&std::fs::read(committed_path(&main)).unwrap()).unwrap();
            let image_backup = journal.entries[0].backup.clone();
            assert_eq!(image_backup.exists(), step == "RemoveBackup(0)", "{step}: the old image's backup");
            let finished = Recovery { rolled_back: false, removed: backups };
            assert_eq!(recover(&main), Ok(finished), "{step}");
            assert_eq!(names(d.path()), ["a.bin", "a.gltf", "a_1.bin", "tex.png"], "{step}: no backup or journal left");
            for n in ["tex.png", "a.bin", "a_1.bin", "a.gltf"] {
                assert_eq!(read(d.path(), n), format!("new {n}"), "{step}: the new set stands");
            }
            assert_eq!(recover(&main), Ok(Recovery::default()));
        }
    }

    /// The state a run that `pid` names in its journal leaves when killed right after renaming
    /// the new a.bin into place (a.gltf's not yet): the old a.bin under its backup name. `pid`
    /// `None`: a journal of an earlier version (its entries alone).
    fn killed_after_the_bin(dir: &Path, pid: Option<u32>) {
        let (bin, main) = (dir.join("a.bin"), dir.join("a.gltf"));
        let entries: Vec<Entry> = [&bin, &main]
            .into_iter()
            .map(|dst| Entry { dst: dst.clone(), backup: temp_path(dst), staged: Some(temp_path(dst)), existed: true })
            .collect();
        for e in &entries {
            std::fs::hard_link(&e.dst, &e.backup).unwrap();
        }
        std::fs::write(dir.join("new"), "new a.bin").unwrap();
        std::fs::rename(dir.join("new"), &bin).unwrap();
        let text = match pid {
            Some(_) => serde_json::to_vec(&Journal { pid, pid_space: pid_space(), entries }),
            None => serde_json::to_vec(&entries),
        };
        std::fs::write(journal_path(&main), text.unwrap()).unwrap();
    }

    /// A journal whose writer still runs (here the test's parent) is a commit in progress: it is
    /// neither rolled back nor written over (the run fails, naming that process); one of a dead
    /// process, of this process's id (an earlier process's), or without a PID (an earlier
    /// version's) is rolled back.
    #[cfg(unix)]
    #[test]
    fn a_live_runs_commit_is_left_alone() {
        let old_set = |pid: Option<u32>| {
            let d = tempfile::tempdir().unwrap();
            std::fs::write(d.path().join("a.gltf"), "old gltf").unwrap();
            std::fs::write(d.path().join("a.bin"), "old bin").unwrap();
            killed_after_the_bin(d.path(), pid);
            d
        };
        let live = std::os::unix::process::parent_id();
        let d = old_set(Some(live));
        let main = d.path().join("a.gltf");
        let state = || (names(d.path()), read(d.path(), "a.bin"), std::fs::read(journal_path(&main)).unwrap());
        let before = state();
        assert_eq!(recover(&main), Err(Busy { pid: live }));
        let mut temps: Vec<Temp> =
            ["a.bin", "a.gltf"].iter().map(|n| Temp::create(&d.path().join(n)).unwrap()).collect();
        let (dst, e) = commit_set(&mut temps).unwrap_err();
        drop(temps);
        assert_eq!((dst, e.to_string()), (main.clone(), Busy { pid: live }.to_string()), "nor written over");
        assert_eq!(state(), before, "untouched");
        // a live PID in a journal over a minute old: a reused id (the writer died long ago)
        let d = old_set(Some(live));
        let journal = std::fs::File::options().write(true).open(journal_path(&d.path().join("a.gltf"))).unwrap();
        journal.set_modified(std::time::SystemTime::now() - 2 * STALE_JOURNAL).unwrap();
        assert_eq!(recover(&d.path().join("a.gltf")), Ok(ROLLED_BACK), "a stale journal");
        assert_eq!(read(d.path(), "a.bin"), "old bin", "a stale journal");
        // a dead PID of another PID space (another host or container) cannot be told from a live
        // one there: left alone until its journal is stale; a journal naming no space is this one's
        let in_space = |d: &tempfile::TempDir, space: Option<&str>| {
            let path = journal_path(&d.path().join("a.gltf"));
            let mut j: Journal = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
            j.pid_space = space.map(String::from);
            std::fs::write(&path, serde_json::to_vec(&j).unwrap()).unwrap();
            path
        };
        let dead = dead_pid();
        let d = old_set(Some(dead));
        let path = in_space(&d, Some("elsewhere pid:[1]"));
        assert_eq!(recover(&d.path().join("a.gltf")), Err(Busy { pid: dead }), "another space");
        let journal = std::fs::File::options().write(true).open(&path).unwrap();
        journal.set_modified(std::time::SystemTime::now() - 2 * STALE_JOURNAL).unwrap();
        assert_eq!(recover(&d.path().join("a.gltf")), Ok(ROLLED_BACK), "another space, stale");
        let d = old_set(Some(dead_pid()));
        in_space(&d, None);
        assert_eq!(recover(&d.path().join("a.gltf")), Ok(ROLLED_BACK), "no space named");
        for pid in [Some(dead_pid()), Some(std::process::id()), None] {
            let d = old_set(pid);
            assert_eq!(recover(&d.path().join("a.gltf")), Ok(ROLLED_BACK), "{pid:?}");
            assert_eq!(read(d.path(), "a.bin"), "old bin", "{pid:?}");
            assert_eq!(names(d.path()), ["a.bin", "a.gltf"], "{pid:?}: no backup or journal left");
        }
        // a dead run's journal found when taking the journal's name: rolled back, then committed
        let d = old_set(Some(dead_pid()));
        let mut temps: Vec<Temp> = ["a.bin", "a.gltf"]
            .iter()
            .map(|n| {
                let t = Temp::create(&d.path().join(n)).unwrap();
                write_all_at(&t.file, format!("newer {n}").as_bytes(), 0).unwrap();
                t
            })
            .collect();
        commit_set(&mut temps).unwrap();
        assert_eq!(names(d.path()), ["a.bin", "a.gltf"]);
        assert_eq!([read(d.path(), "a.bin"), read(d.path(), "a.gltf")], ["newer a.bin", "newer a.gltf"]);
    }

    /// A journal that cannot be read, or names as a backup or hidden file anything but its
    /// destination's hidden sibling, is not acted on (only removed): recovery renames and removes
    /// no other file.
    #[test]
    fn a_journal_naming_other_files_is_not_acted_on() {
        let d = tempfile::tempdir().unwrap();
        let (main, bin, other) = (d.path().join("a.gltf"), d.path().join("a.bin"), d.path().join("notes.txt"));
        for p in [&main, &bin, &other] {
            std::fs::write(p, "kept").unwrap();
        }
        let entry = |backup: &Path, staged: &Path| Entry {
            dst: bin.clone(),
            backup: backup.to_path_buf(),
            staged: Some(staged.to_path_buf()),
            existed: false,
        };
        let sibling = temp_path(&bin);
        // the name of a.bin's hidden sibling, in another folder
        let elsewhere = d.path().join("sub").join(sibling.file_name().unwrap());
        std::fs::create_dir(d.path().join("sub")).unwrap();
        std::fs::write(&elsewhere, "kept").unwrap();
        let journals = [
            (journal_path(&main), entry(&other, &sibling)),
            (committed_path(&main), entry(&sibling, &main)),
            (committed_path(&main), entry(&elsewhere, &sibling)),
        ];
        let untouched = || {
            assert_eq!(names(d.path()), ["a.bin", "a.gltf", "notes.txt", "sub"]);
            assert!(elsewhere.exists());
        };
        for (path, entry) in journals {
            let j = Journal { pid: None, pid_space: None, entries: vec![entry] };
            std::fs::write(&path, serde_json::to_vec(&j).unwrap()).unwrap();
            assert_eq!(recover(&main), Ok(Recovery::default()), "{j:?}");
            untouched();
        }
        std::fs::write(journal_path(&main), "{not json").unwrap();
        assert_eq!(recover(&main), Ok(Recovery::default()));
        untouched();
    }

    /// The id of a process that has ended (this binary, run to list its tests).
    #[cfg(unix)]
    fn dead_pid() -> u32 {
        let mut child = std::process::Command::new(std::env::current_exe().unwrap())
            .arg("--list")
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap();
        child.wait().unwrap();
        child.id()
    }

    /// Issue 17: the leftovers of dead processes named for the given outputs are removed (an
    /// output's, its journal's, a .gltf's buffers'), and nothing else: not a live process's
    /// (here the test's parent), not another output's, not a file of another form.
    #[cfg(unix)]
    #[test]
    fn leftovers_of_dead_processes_are_removed_for_the_outputs_names_only() {
        let d = tempfile::tempdir().unwrap();
        let dead = dead_pid();
        let live = std::os::unix::process::parent_id();
        let me = std::process::id();
        let gone = [
            format!(".a.gltf.ease-gltf-{dead}-0.tmp"),
            format!(".a.bin.ease-gltf-{dead}-1.tmp"),
            format!(".a_2.bin.ease-gltf-{dead}-7.tmp"),
            format!("..a.gltf.ease-gltf-journal.ease-gltf-{dead}-2.tmp"),
            format!(".b.glb.ease-gltf-{dead}-0.tmp"),
            format!(".b.glb.ease-gltf-{me}-3.tmp"), // an earlier process that had this id
        ];
        let kept = [
            format!(".a.gltf.ease-gltf-{live}-0.tmp"),
            format!(".a.bin.ease-gltf-{live}-4.tmp"),
            format!(".c.gltf.ease-gltf-{dead}-0.tmp"),
            format!(".b.bin.ease-gltf-{dead}-0.tmp"), // b is a .glb: it has no .bin
            format!(".a_x.bin.ease-gltf-{dead}-0.tmp"),
            format!(".a.gltf.ease-gltf-{dead}-x.tmp"),
            ".a.gltf.ease-gltf-0-0.tmp".to_string(), // no process 0
            format!("a.gltf.ease-gltf-{dead}-0.tmp"),
            "a.gltf".to_string(),
        ];
        for n in gone.iter().chain(&kept) {
            std::fs::write(d.path().join(n), "x").unwrap();
        }
        let (a, b) = (d.path().join("a.gltf"), d.path().join("b.glb"));
        assert_eq!(remove_leftovers(&[&a, &b]), gone.len());
        let mut want: Vec<String> = kept.to_vec();
        want.sort();
        assert_eq!(names(d.path()), want);
        assert!(!process_gone(live) && !process_gone(me) && process_gone(dead));
    }

    /// Issue 17: when one file of a set cannot be put in place, the others are put back.
    #[cfg(target_os = "linux")]
    #[test]
    fn a_set_is_committed_whole_or_not_at_all() {
        let d = tempfile::tempdir().unwrap();
        let (bin, sub) = (d.path().join("a.bin"), d.path().join("sub"));
        std::fs::write(&bin, "old").unwrap();
        std::fs::create_dir(&sub).unwrap();
        let mut temps = Vec::new();
        for dst in [bin.clone(), d.path().join("new.bin"), sub.join("a.gltf")] {
            let t = Temp::create(&dst).unwrap();
            write_all_at(&t.file, b"new", 0).unwrap();
            temps.push(t);
        }
        std::fs::remove_dir(&sub).unwrap(); // the last file can no longer be named
        let (dst, _) = commit_set(&mut temps).unwrap_err();
        assert_eq!(dst, sub.join("a.gltf"));
        assert_eq!(std::fs::read(&bin).unwrap(), b"old", "the previous file is back");
        assert_eq!(names(d.path()), ["a.bin"], "the new one is gone, no backup is left");
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut n: Vec<String> =
            std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        n.sort();
        n
    }

    #[test]
    fn a_temporary_file_has_no_name_until_committed_and_is_gone_if_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let dst = dir.path().join("out.glb");
        std::fs::write(&dst, b"old").unwrap();
        let mut t = Temp::create(&dst).unwrap();
        write_all_at(&t.file, b"new bytes", 0).unwrap();
        #[cfg(target_os = "linux")]
        assert_eq!(names(dir.path()), ["out.glb"], "unnamed while written");
        assert_eq!(std::fs::read(&dst).unwrap(), b"old", "the old file until the rename");
        t.commit().unwrap();
        drop(t);
        assert_eq!(names(dir.path()), ["out.glb"]);
        assert_eq!(std::fs::read(&dst).unwrap(), b"new bytes");
        // dropped before the commit: nothing left, the old file untouched
        let t = Temp::create(&dst).unwrap();
        write_all_at(&t.file, b"abandoned", 0).unwrap();
        drop(t);
        assert_eq!(names(dir.path()), ["out.glb"]);
        assert_eq!(std::fs::read(&dst).unwrap(), b"new bytes");
        // nothing at the destination yet
        let fresh = dir.path().join("fresh.glb");
        write_file(&fresh, b"fresh").unwrap();
        assert_eq!(names(dir.path()), ["fresh.glb", "out.glb"]);
        assert_eq!(std::fs::read(&fresh).unwrap(), b"fresh");
    }

    #[cfg(unix)]
    #[test]
    fn committed_files_get_the_permissions_of_a_created_file() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let plain = dir.path().join("plain");
        std::fs::File::create(&plain).unwrap();
        let written = dir.path().join("written");
        write_file(&written, b"x").unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o7777;
        assert_eq!(mode(&written), mode(&plain));
    }
}

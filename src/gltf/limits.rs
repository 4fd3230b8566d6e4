//! What an input may make the tool do: which files its URIs may name, and how much work and
//! memory it may ask for, each bounded before the work is done.
//!
//! - **Reads stay inside the asset.** An external `uri` (buffer or image) is percent-decoded,
//!   joined to the asset's folder and resolved with its symlinks; the file it names must lie in
//!   that folder (or below a root the user allows, [`Limits::allow_roots`]) and be a regular
//!   file. Absolute paths, `..` escapes, symlinks out, devices, FIFOs and folders are refused.
//! - **Frames per channel.** A retimed channel gets a key per frame of its span: a span of
//!   [0, 1e9] s asks for 2.4e10 keys. Each translation channel's span × fps / on is checked
//!   against [`Limits::max_frames`] before anything is allocated.
//! - **Hierarchy depth.** A node's world transform composes every ancestor's: the node tree is
//!   checked when read (one parent per node, no cycle, in every mode) and its depth against
//!   [`Limits::max_depth`], in one pass over the nodes.
//! - **Accessors without a bufferView** are zeros of the declared count (a 759-byte file may
//!   declare 2^31 of them): the bytes they decode to are checked against
//!   [`Limits::max_accessor_bytes`]. Accessors with a bufferView are bounded by their buffer.
//! - **Buffers and images.** A buffer's declared `byteLength` (its GLB chunk, data URI or file)
//!   is checked against [`Limits::max_buffer_bytes`] before it is read, and an external image's
//!   file size against [`Limits::max_image_bytes`] (an output copies or embeds every byte of
//!   both; images are read whole).

use super::accessor::Layout;
use std::path::{Component, Path, PathBuf};

/// Limits on what an input may make the tool read, compute and allocate. The defaults refuse
/// nothing a real asset needs.
#[derive(Clone, Debug, PartialEq)]
pub struct Limits {
    /// Folders, besides the asset's own, below which its URIs may name files (`--allow-root`;
    /// a batch allows its library root). Default: none.
    pub allow_roots: Vec<PathBuf>,
    /// Output frames of one channel (`--max-frames`). Default 1,000,000 (11.5 hours at 24 fps).
    pub max_frames: u64,
    /// Bytes an accessor without a bufferView may decode to, 8 per component
    /// (`--max-accessor-bytes`). Default 1 GiB.
    pub max_accessor_bytes: u64,
    /// Levels of the node hierarchy below a root (`--max-depth`). Default 10,000 (skeletons
    /// have tens to hundreds).
    pub max_depth: u64,
    /// Bytes of one buffer, as its `byteLength` declares (`--max-buffer-bytes`). Default 4 GiB,
    /// the most a GLB can hold.
    pub max_buffer_bytes: u64,
    /// Bytes of one external image file (`--max-image-bytes`). Default 1 GiB (a 16k × 16k RGBA
    /// image uncompressed).
    pub max_image_bytes: u64,
}

/// Default of [`Limits::max_frames`].
pub const MAX_FRAMES: u64 = 1_000_000;
/// Default of [`Limits::max_accessor_bytes`].
pub const MAX_ACCESSOR_BYTES: u64 = 1 << 30;
/// Default of [`Limits::max_depth`].
pub const MAX_DEPTH: u64 = 10_000;
/// Default of [`Limits::max_buffer_bytes`].
pub const MAX_BUFFER_BYTES: u64 = 1 << 32;
/// Default of [`Limits::max_image_bytes`].
pub const MAX_IMAGE_BYTES: u64 = 1 << 30;

impl Default for Limits {
    fn default() -> Self {
        Limits {
            allow_roots: Vec::new(),
            max_frames: MAX_FRAMES,
            max_accessor_bytes: MAX_ACCESSOR_BYTES,
            max_depth: MAX_DEPTH,
            max_buffer_bytes: MAX_BUFFER_BYTES,
            max_image_bytes: MAX_IMAGE_BYTES,
        }
    }
}

/// The folders a document's URIs may name files in: its own (`base_dir`) and `allowed`,
/// canonical (a folder that cannot be resolved allows nothing).
pub fn roots(base_dir: &Path, allowed: &[PathBuf]) -> Vec<PathBuf> {
    let base = if base_dir.as_os_str().is_empty() { Path::new(".") } else { base_dir };
    std::iter::once(base).chain(allowed.iter().map(PathBuf::as_path)).filter_map(|p| p.canonicalize().ok()).collect()
}

/// The file an external `uri` names, resolved against `base_dir` (symlinks followed), checked
/// to be a regular file below one of `roots` ([`roots`]). The error names the URI and why.
pub fn resolve(base_dir: &Path, roots: &[PathBuf], uri: &str) -> Result<PathBuf, String> {
    let rel = super::uri::percent_decode(uri);
    let refuse = |why: &str| Err(format!("uri '{uri}' {why}"));
    if rel.contains('\0') {
        return refuse("contains a NUL byte");
    }
    if Path::new(&rel).components().any(|c| matches!(c, Component::RootDir | Component::Prefix(_))) {
        return refuse("is an absolute path: refused (a URI is relative to the asset's folder)");
    }
    let joined = base_dir.join(&rel);
    let canon = joined.canonicalize().map_err(|e| format!("cannot read '{rel}': {}", super::read::io_reason(&e)))?;
    if !roots.iter().any(|r| canon.starts_with(r)) {
        return refuse("resolves outside the asset's folder: refused (--allow-root DIR allows reads below DIR)");
    }
    let meta = std::fs::metadata(&canon).map_err(|e| format!("cannot read '{rel}': {}", super::read::io_reason(&e)))?;
    if !meta.is_file() {
        return refuse(&format!("names {}, not a regular file: refused", kind_of(&meta)));
    }
    Ok(canon)
}

/// What a non-regular file is, for messages.
pub fn kind_of(meta: &std::fs::Metadata) -> &'static str {
    let t = meta.file_type();
    if t.is_dir() {
        return "a folder";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_char_device() || t.is_block_device() {
            return "a device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    "a special file"
}

/// Opens `path` for reading if it is a regular file (a FIFO is opened without waiting for a
/// writer, then refused; a device is refused before it is read).
pub fn open_regular(path: &Path) -> std::io::Result<std::fs::File> {
    let mut opts = std::fs::OpenOptions::new();
    opts.read(true);
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::fs::OpenOptionsExt;
        opts.custom_flags(libc::O_NONBLOCK); // no effect on regular files
    }
    let file = opts.open(path)?;
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(std::io::Error::other(format!("{}, not a regular file", kind_of(&meta))));
    }
    Ok(file)
}

/// Checks the bytes accessor `index` without a bufferView, of layout `l`, decodes to (8 per
/// component) against the limit.
pub fn check_zero_accessor(l: &Layout, index: usize, max_bytes: u64) -> Result<(), String> {
    let bytes = (l.count as u128) * (l.components as u128) * 8;
    if bytes > max_bytes as u128 {
        return Err(format!(
            "accessor {index} has no bufferView and a count of {}: {bytes} bytes of values, more than the limit of {max_bytes} (--max-accessor-bytes raises it)",
            l.count
        ));
    }
    Ok(())
}

/// Checks buffer `index`'s declared `byte_length` against the limit (before it is read).
pub fn check_buffer(index: usize, byte_length: usize, max_bytes: u64) -> Result<(), String> {
    if byte_length as u64 > max_bytes {
        return Err(format!(
            "buffer {index} has a byteLength of {byte_length} bytes, more than the limit of {max_bytes} (--max-buffer-bytes raises it)"
        ));
    }
    Ok(())
}

/// Checks the size of image `index`'s file (`len` bytes, named `rel` in its URI) against the
/// limit (before it is read).
pub fn check_image(index: usize, rel: &str, len: u64, max_bytes: u64) -> Result<(), String> {
    if len > max_bytes {
        return Err(format!(
            "image {index}: '{rel}' is {len} bytes, more than the limit of {max_bytes} (--max-image-bytes raises it)"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir() -> tempfile::TempDir {
        let d = tempfile::tempdir().unwrap();
        std::fs::create_dir(d.path().join("asset")).unwrap();
        std::fs::write(d.path().join("asset/a.bin"), [1, 2]).unwrap();
        std::fs::write(d.path().join("secret"), "s").unwrap();
        d
    }

    #[test]
    fn uris_resolve_inside_the_asset_folder_only() {
        let d = dir();
        let base = d.path().join("asset");
        let r = roots(&base, &[]);
        assert!(resolve(&base, &r, "a.bin").is_ok());
        assert!(resolve(&base, &r, "./sub/../a.bin").is_err()); // sub does not exist
        assert!(resolve(&base, &r, "../asset/a.bin").is_ok());
        for bad in ["../secret", "..%2Fsecret", "/etc/passwd", "%2Fetc%2Fpasswd", "/proc/self/environ"] {
            let e = resolve(&base, &r, bad).unwrap_err();
            assert!(e.contains(bad) && e.contains("refused"), "{bad}: {e}");
        }
        let wide = roots(&base, &[d.path().to_path_buf()]);
        assert!(resolve(&base, &wide, "../secret").is_ok());
        assert!(resolve(&base, &wide, "/etc/passwd").is_err(), "absolute paths stay refused");
    }

    #[cfg(unix)]
    #[test]
    fn symlinks_out_devices_fifos_and_folders_are_refused() {
        let d = dir();
        let base = d.path().join("asset");
        std::os::unix::fs::symlink(d.path().join("secret"), base.join("link.bin")).unwrap();
        std::os::unix::fs::symlink("/dev/zero", base.join("zero.bin")).unwrap();
        std::fs::create_dir(base.join("folder.bin")).unwrap();
        let fifo = std::ffi::CString::new(base.join("fifo.bin").to_str().unwrap()).unwrap();
        assert_eq!(unsafe { libc::mkfifo(fifo.as_ptr(), 0o600) }, 0);
        let r = roots(&base, &[]);
        assert!(resolve(&base, &r, "link.bin").unwrap_err().contains("outside"));
        let wide = roots(&base, &[PathBuf::from("/")]);
        assert!(resolve(&base, &wide, "zero.bin").unwrap_err().contains("a device"));
        assert!(resolve(&base, &r, "folder.bin").unwrap_err().contains("a folder"));
        assert!(resolve(&base, &r, "fifo.bin").unwrap_err().contains("a FIFO"));
        assert!(open_regular(&base.join("fifo.bin")).is_err(), "opened without blocking, then refused");
        assert!(open_regular(Path::new("/dev/zero")).is_err());
    }
}

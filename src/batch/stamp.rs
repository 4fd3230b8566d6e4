//! The up-to-date check: every output carries `asset.extras["ease-gltf"]` =
//! `{"version", "input_sha256", "options_sha256"}`; an output whose stamp matches the input's
//! bytes (the file and every external file it refers to), the options and the tool version is
//! skipped. Reading the stamp back parses only the JSON (the GLB's first chunk).

use super::outline::Outline;
use crate::gltf::limits;
use crate::gltf::uri::percent_decode;
use serde_json::Value;
use sha2::{Digest, Sha256};
use std::io::Read;
use std::path::{Path, PathBuf};

/// Lower-case hex sha256 of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

fn hex(d: &[u8]) -> String {
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// The stamp written into an output.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Stamp {
    pub version: String,
    pub input_sha256: String,
    pub options_sha256: String,
}

impl Stamp {
    pub fn to_json(&self) -> Value {
        serde_json::json!({
            "version": self.version,
            "input_sha256": self.input_sha256,
            "options_sha256": self.options_sha256,
        })
    }

    fn from_json(v: &Value) -> Option<Stamp> {
        let s = |k: &str| v.get(k).and_then(Value::as_str).map(String::from);
        Some(Stamp { version: s("version")?, input_sha256: s("input_sha256")?, options_sha256: s("options_sha256")? })
    }
}

/// The outline of the glTF JSON of a .glb (its first chunk) or .gltf file, from its bytes.
pub fn outline_of(bytes: &[u8]) -> Option<Outline> {
    let json = if bytes.starts_with(b"glTF") {
        let len = u32::from_le_bytes(bytes.get(12..16)?.try_into().ok()?) as usize;
        bytes.get(20..20 + len)?
    } else {
        bytes
    };
    let json = json.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(json);
    Outline::parse(json)
}

/// Reads the outline of a glTF file's JSON (for a .glb: the 20-byte header and the JSON chunk).
pub fn read_outline(path: &Path) -> Option<Outline> {
    let mut f = limits::open_regular(path).ok()?; // an output path that is a FIFO is not waited on
    let mut head = [0u8; 20];
    let n = read_up_to(&mut f, &mut head).ok()?;
    if n >= 20 && &head[..4] == b"glTF" {
        let len = u32::from_le_bytes(head[12..16].try_into().ok()?) as usize;
        let mut json = vec![0u8; len];
        f.read_exact(&mut json).ok()?;
        return Outline::parse(&json);
    }
    let mut rest = head[..n].to_vec();
    f.read_to_end(&mut rest).ok()?;
    outline_of(&rest)
}

fn read_up_to(f: &mut std::fs::File, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match f.read(&mut buf[n..])? {
            0 => break,
            k => n += k,
        }
    }
    Ok(n)
}

/// The external files (buffers and images, not data URIs) a glTF JSON refers to, as decoded
/// relative paths, in order.
pub fn external_uris(outline: &Outline) -> Vec<String> {
    let uris = outline.buffer_uris.iter().chain(&outline.image_uris).flatten();
    uris.filter(|uri| !uri.starts_with("data:")).map(|uri| percent_decode(uri)).collect()
}

/// sha256 over the file's bytes and every external file it refers to (name and bytes), and the
/// total size of those files. Only files the easing may read are read ([`limits::resolve`]
/// below `dir` or `roots`): a refused one is hashed as missing, and the easing says why.
pub fn hash_input(bytes: &[u8], outline: Option<&Outline>, dir: &Path, roots: &[PathBuf]) -> (String, u64) {
    let mut h = Sha256::new();
    h.update(bytes);
    let mut size = bytes.len() as u64;
    let allowed = limits::roots(dir, roots);
    let uris = outline.iter().flat_map(|o| o.buffer_uris.iter().chain(&o.image_uris)).flatten();
    for raw in uris.filter(|uri| !uri.starts_with("data:")) {
        let uri = percent_decode(raw);
        h.update(b"\0");
        h.update(uri.as_bytes());
        h.update(b"\0");
        let file = limits::resolve(dir, &allowed, raw).ok().and_then(|p| limits::open_regular(&p).ok());
        match file.ok_or(()) {
            Ok(mut f) => {
                let mut buf = vec![0u8; 1 << 20];
                loop {
                    match f.read(&mut buf) {
                        Ok(0) | Err(_) => break,
                        Ok(k) => {
                            h.update(&buf[..k]);
                            size += k as u64;
                        }
                    }
                }
            }
            Err(_) => h.update(b"missing"),
        }
    }
    (hex(&h.finalize()), size)
}

/// The stamp of an existing output, when it exists with every external file it refers to.
pub fn read_stamp(output: &Path) -> Option<Stamp> {
    let outline = read_outline(output)?;
    let dir = output.parent().unwrap_or(Path::new(""));
    if !external_uris(&outline).iter().all(|u| dir.join(u).is_file()) {
        return None;
    }
    Stamp::from_json(outline.stamp.as_ref()?)
}

/// The output file and the external files its JSON refers to, with their total size.
pub fn output_files(output: &Path) -> (Vec<PathBuf>, u64) {
    let mut files = vec![output.to_path_buf()];
    let is_gltf = output.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("gltf"));
    if is_gltf {
        let dir = output.parent().unwrap_or(Path::new(""));
        if let Some(outline) = read_outline(output) {
            files.extend(external_uris(&outline).into_iter().map(|u| dir.join(u)));
        }
    }
    let size = files.iter().filter_map(|f| std::fs::metadata(f).ok()).map(|m| m.len()).sum();
    (files, size)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_outline_of_a_glb_is_read_from_its_first_chunk() {
        let json = br#"{"asset":{"version":"2.0"},"nodes":[{"name":"n"}]}"#;
        let mut glb = b"glTF".to_vec();
        glb.extend(2u32.to_le_bytes());
        glb.extend(((20 + json.len()) as u32).to_le_bytes());
        glb.extend((json.len() as u32).to_le_bytes());
        glb.extend(0x4E4F_534Au32.to_le_bytes());
        glb.extend(json);
        assert_eq!(outline_of(&glb).unwrap().node_names, [Some("n".to_string())]);
        assert!(outline_of(&glb[..22]).is_none());
    }
}

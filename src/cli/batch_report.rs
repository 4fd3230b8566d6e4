//! `batch --report-html FILE [--previews DIR]`: one self-contained page of a library run.
//!
//! The page holds the run's outcomes as JSON (one row per file: its path below its library
//! root, status, error or reason, the Δ statistics of the JSON Lines report, its time, and the
//! relative link to the file's preview page when `--previews` wrote one) and a plain script
//! (`assets/batch/report.js`) that draws a table to sort (click a header) and filter (text,
//! status). Nothing is fetched: it works from `file://`.
//!
//! Paths are shown below the library roots (the texts too: errors, the summary), so that the
//! page tells nothing of the machine it was made on and reads the same wherever the library
//! is. Δ columns show min / median / max: a few short or nearly still subsequences can pull a
//! file's mean far from what most of its subsequences have, and the median is what they have;
//! the error column its largest |measured − requested| (the accuracy bound: a median would hide
//! the subsequence that missed). The time per file is skewed too (a few large files take most
//! of a run): under the summary, the median and the largest.

use ease_gltf::batch::FileOutcome;
use serde_json::{json, Value};
use std::path::{Component, Path, PathBuf};

const SCRIPT: &str = include_str!("../../assets/batch/report.js");
const STYLE: &str = include_str!("../../assets/batch/report.css");

/// One file of the page: its outcome, its path below its library root, and its preview (a
/// path relative to the page), or why there is none.
pub struct Row<'a> {
    pub outcome: &'a FileOutcome,
    pub file: &'a str,
    pub preview: Option<String>,
    pub preview_error: Option<String>,
}

/// `to` relative to the folder `from` (both made absolute against the current folder), with `/`
/// separators, for an `href`.
pub fn relative(from: &Path, to: &Path) -> String {
    let abs = |p: &Path| -> Vec<String> {
        let p = if p.is_absolute() { p.to_path_buf() } else { std::env::current_dir().unwrap_or_default().join(p) };
        let mut parts: Vec<String> = Vec::new();
        for c in p.components() {
            match c {
                Component::Normal(s) => parts.push(s.to_string_lossy().into_owned()),
                Component::ParentDir => {
                    parts.pop();
                }
                _ => {}
            }
        }
        parts
    };
    let (f, t) = (abs(from), abs(to));
    let common = f.iter().zip(&t).take_while(|(a, b)| a == b).count();
    let mut out: Vec<String> = vec!["..".into(); f.len() - common];
    out.extend(t[common..].iter().cloned());
    out.iter().map(|s| percent_encode(s)).collect::<Vec<_>>().join("/")
}

/// A path segment safe in an `href` (RFC 3986 unreserved characters kept).
fn percent_encode(s: &str) -> String {
    s.bytes()
        .map(|b| match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'.' | b'_' | b'~' => (b as char).to_string(),
            _ => format!("%{b:02X}"),
        })
        .collect()
}

/// Where the preview of a file at `rel` (below its library root) goes in `dir`.
pub fn preview_path(dir: &Path, rel: &str) -> PathBuf {
    dir.join(format!("{rel}.html"))
}

/// `text` with every path below one of `roots` written from that root down: each root, with a
/// separator after it, is removed where a path starts (at the start, or after a character
/// that cannot be part of a path: a space, a quote, a bracket). The longest roots go first.
fn below_roots(text: &str, roots: &[String]) -> String {
    let mut out = text.to_string();
    for root in roots {
        let prefix = format!("{root}{}", std::path::MAIN_SEPARATOR);
        let mut kept = String::with_capacity(out.len());
        let mut rest = out.as_str();
        while let Some(at) = rest.find(&prefix) {
            let starts_path =
                rest[..at].chars().next_back().is_none_or(|c| !c.is_alphanumeric() && !"._-~/\\".contains(c));
            kept.push_str(&rest[..at]);
            if !starts_path {
                kept.push_str(&prefix);
            }
            rest = &rest[at + prefix.len()..];
        }
        kept.push_str(rest);
        out = kept;
    }
    out
}

fn row_json(r: &Row, roots: &[String]) -> Value {
    let o = r.outcome;
    let rel = |t: &String| below_roots(t, roots);
    json!({
        "file": r.file,
        "status": o.status,
        "error": o.error.as_ref().or(o.reason.as_ref()).map(rel),
        "channels": o.channels,
        "subsequences": o.subsequences,
        "delta": o.delta,
        "warnings": o.warnings.iter().map(rel).collect::<Vec<_>>(),
        "seconds": o.seconds,
        "preview": r.preview,
        "preview_error": r.preview_error.as_ref().map(rel),
    })
}

/// The page; `roots`: the library roots (paths in texts are shown below them).
pub fn report_html(rows: &[Row], summary: &str, roots: &[&Path]) -> String {
    let mut roots: Vec<String> =
        roots.iter().map(|r| r.display().to_string()).filter(|r| !r.is_empty() && r != ".").collect();
    roots.sort_by(|a, b| b.len().cmp(&a.len()).then(a.cmp(b)));
    roots.dedup();
    let data = json!({
        "summary": below_roots(summary, &roots),
        "tool": format!("ease-gltf {}", env!("CARGO_PKG_VERSION")),
        "rows": rows.iter().map(|r| row_json(r, &roots)).collect::<Vec<_>>(),
    });
    let mut html = String::from("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n");
    html.push_str("<title>ease-gltf batch report</title>\n<style>\n");
    html.push_str(STYLE);
    html.push_str("</style>\n</head><body>\n<div id=\"app\"></div>\n<script type=\"application/json\" id=\"data\">");
    html.push_str(&data.to_string().replace("</", "<\\/"));
    html.push_str("</script>\n<script>\n");
    html.push_str(SCRIPT);
    html.push_str("\n</script>\n</body></html>\n");
    html
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn links_are_relative_to_the_page() {
        assert_eq!(relative(Path::new("/a/r"), Path::new("/a/p/x y.glb.html")), "../p/x%20y.glb.html");
        assert_eq!(relative(Path::new("/a"), Path::new("/a/b.html")), "b.html");
        assert_eq!(relative(Path::new("/a/./c/../r"), Path::new("/a/r/b.html")), "b.html");
    }

    #[test]
    fn texts_show_paths_below_the_library_roots() {
        let sep = std::path::MAIN_SEPARATOR;
        let roots = vec![format!("{sep}home{sep}me{sep}lib{sep}chars"), format!("{sep}home{sep}me{sep}lib")];
        let text = format!(
            "{sep}home{sep}me{sep}lib{sep}chars{sep}a.glb: cannot read '{sep}home{sep}me{sep}lib{sep}b.bin' (x{sep}home{sep}me{sep}lib{sep}c)"
        );
        let want = format!("a.glb: cannot read 'b.bin' (x{sep}home{sep}me{sep}lib{sep}c)");
        assert_eq!(below_roots(&text, &roots), want, "a root inside another path is left");
        assert_eq!(below_roots("no path here", &roots), "no path here");
    }

    #[test]
    fn the_script_does_not_close_its_element() {
        assert!(!SCRIPT.to_ascii_lowercase().contains("</script"));
    }
}

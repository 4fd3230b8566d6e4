//! `batch --report-html FILE [--previews DIR]`: one self-contained page of a library run.
//!
//! The page holds the run's outcomes as JSON (one row per file: status, error or reason, the Δ
//! statistics of the JSON Lines report, and the relative link to the file's preview page when
//! `--previews` wrote one) and a plain script (`assets/batch/report.js`) that draws a table to
//! sort (click a header) and filter (text, status). Nothing is fetched: it works from `file://`.

use ease_gltf::batch::FileOutcome;
use serde_json::{json, Value};
use std::path::{Component, Path, PathBuf};

const SCRIPT: &str = include_str!("../../assets/batch/report.js");
const STYLE: &str = include_str!("../../assets/batch/report.css");

/// One file of the page: its outcome and its preview (a path relative to the page), or why
/// there is none.
pub struct Row<'a> {
    pub outcome: &'a FileOutcome,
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

fn row_json(r: &Row) -> Value {
    let o = r.outcome;
    json!({
        "input": o.input,
        "output": o.output,
        "status": o.status,
        "error": o.error.clone().or_else(|| o.reason.clone()),
        "channels": o.channels,
        "subsequences": o.subsequences,
        "delta": o.delta,
        "warnings": o.warnings,
        "seconds": o.seconds,
        "preview": r.preview,
        "preview_error": r.preview_error,
    })
}

/// The page.
pub fn report_html(rows: &[Row], summary: &str) -> String {
    let data = json!({
        "summary": summary,
        "tool": format!("ease-gltf {}", env!("CARGO_PKG_VERSION")),
        "rows": rows.iter().map(row_json).collect::<Vec<_>>(),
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
    fn the_script_does_not_close_its_element() {
        assert!(!SCRIPT.to_ascii_lowercase().contains("</script"));
    }
}

//! Trajectories as CSV: one trajectory per file, one sample per row.
//!
//! ```text
//! t,x,y,z,key,label
//! 0.0000,0.00,0.00,0,1,ease-out
//! 0.0833,0.02,0.01,0,0,
//! ...
//! ```
//!
//! A header names the columns (any order, case ignored): `t` (seconds, strictly increasing),
//! `x`, `y`, optional `z`, `key` (1 on a key-frame row, 0 or empty elsewhere) and optional
//! `label` (on a key-frame row: the category an annotator gave the subsequence that starts
//! there, `ease-in`, `even` or `ease-out`, or empty). The first and last rows always bound a
//! subsequence. Lines that are empty or start with `#` are skipped. Arc length is the
//! cumulative distance between the positions. Every error is one line naming the file and its
//! row (line number, the header is row 1).

use super::data::Subsequence;
use crate::model::Category;
use crate::Error;
use std::path::Path;

/// The largest CSV read (bytes): checked before reading, so the rows are bounded too.
pub const MAX_CSV_BYTES: u64 = 256 << 20;

struct Columns {
    t: usize,
    xyz: Vec<usize>,
    key: Option<usize>,
    label: Option<usize>,
    count: usize,
}

fn columns(header: &str) -> Result<Columns, String> {
    let names: Vec<String> = header.split(',').map(|s| s.trim().to_ascii_lowercase()).collect();
    let find = |n: &str| names.iter().position(|c| c == n);
    let need =
        |n: &str| find(n).ok_or_else(|| format!("row 1: the header has no `{n}` column (t,x,y[,z],key[,label])"));
    let mut xyz = vec![need("x")?, need("y")?];
    xyz.extend(find("z"));
    Ok(Columns { t: need("t")?, xyz, key: find("key"), label: find("label"), count: names.len() })
}

fn number(field: &str, name: &str, row: usize) -> Result<f64, String> {
    let v: f64 = field.trim().parse().map_err(|_| format!("row {row}: {name} is not a number ({:?})", field.trim()))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("row {row}: {name} is {}, not a finite number", field.trim()))
    }
}

fn label(field: &str, row: usize) -> Result<Option<Category>, String> {
    match field.trim().to_ascii_lowercase().as_str() {
        "" => Ok(None),
        "ease-in" => Ok(Some(Category::EaseIn)),
        "even" => Ok(Some(Category::Even)),
        "ease-out" => Ok(Some(Category::EaseOut)),
        other => Err(format!("row {row}: label {other:?} is not ease-in, even or ease-out")),
    }
}

/// One data row.
struct Row {
    line: usize,
    t: f64,
    p: [f64; 3],
    key: bool,
    label: Option<Category>,
}

/// Parses CSV text (`parse` errors carry the row, not the file).
pub fn parse_csv(text: &str, origin: usize) -> Result<Vec<Subsequence>, String> {
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l)).filter(|(_, l)| {
        let l = l.trim();
        !l.is_empty() && !l.starts_with('#')
    });
    let (_, header) = lines.next().ok_or("no header row (t,x,y[,z],key[,label])")?;
    let cols = columns(header)?;
    let mut rows: Vec<Row> = Vec::new();
    for (line, text) in lines {
        let f: Vec<&str> = text.split(',').collect();
        if f.len() != cols.count {
            return Err(format!("row {line}: {} fields, the header has {}", f.len(), cols.count));
        }
        let t = number(f[cols.t], "t", line)?;
        let mut p = [0.0; 3];
        for (v, (&c, name)) in p.iter_mut().zip(cols.xyz.iter().zip(["x", "y", "z"])) {
            *v = number(f[c], name, line)?;
        }
        let key = match cols.key.map(|c| f[c].trim()) {
            None | Some("") | Some("0") => false,
            Some("1") => true,
            Some(other) => return Err(format!("row {line}: key is {other:?}, not 1 or 0")),
        };
        let label = cols.label.map_or(Ok(None), |c| label(f[c], line))?;
        if let Some(prev) = rows.last() {
            if t <= prev.t {
                return Err(format!("row {line}: time {t} is not after the previous row's {}", prev.t));
            }
        }
        rows.push(Row { line, t, p, key, label });
    }
    if rows.len() < 3 {
        return Err(format!("{} samples: a trajectory needs at least 3", rows.len()));
    }
    if !rows.iter().any(|r| r.key) {
        return Err("no key-frame marks: put 1 in a `key` column on the key-frame rows".into());
    }
    if let Some(r) = rows.iter().find(|r| r.label.is_some() && !r.key) {
        return Err(format!("row {}: a label on a row that is not a key-frame (key 1)", r.line));
    }
    let last = rows.len() - 1;
    let keys: Vec<usize> = (0..rows.len()).filter(|&i| i == 0 || i == last || rows[i].key).collect();
    let mut arclen = Vec::with_capacity(rows.len());
    let mut acc = 0.0;
    for (i, r) in rows.iter().enumerate() {
        if i > 0 {
            let q = rows[i - 1].p;
            acc += ((r.p[0] - q[0]).powi(2) + (r.p[1] - q[1]).powi(2) + (r.p[2] - q[2]).powi(2)).sqrt();
        }
        arclen.push(acc);
    }
    let mut out = Vec::new();
    for w in keys.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b < a + 2 {
            return Err(format!(
                "rows {}-{}: a subsequence needs at least 3 samples (key-frames on rows {} and {})",
                rows[a].line, rows[b].line, rows[a].line, rows[b].line
            ));
        }
        out.push(Subsequence {
            times: rows[a..=b].iter().map(|r| r.t).collect(),
            arclen: arclen[a..=b].to_vec(),
            label: rows[a].label,
            origin,
        });
    }
    Ok(out)
}

/// Reads the CSV file at `path` (at most [`MAX_CSV_BYTES`]); errors name the file and row.
pub fn read_csv(path: &Path, origin: usize) -> Result<Vec<Subsequence>, Error> {
    let fail = |m: String| Error::file(path, m);
    let meta = std::fs::metadata(path).map_err(|e| fail(crate::gltf::read::io_reason(&e)))?;
    if !meta.is_file() {
        return Err(fail("not a regular file".into()));
    }
    if meta.len() > MAX_CSV_BYTES {
        return Err(fail(format!("{} bytes, more than the {MAX_CSV_BYTES} a CSV may have", meta.len())));
    }
    let bytes = std::fs::read(path).map_err(|e| fail(crate::gltf::read::io_reason(&e)))?;
    let text = String::from_utf8(bytes).map_err(|_| fail("not UTF-8 text".into()))?;
    parse_csv(&text, origin).map_err(fail)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str =
        "t,x,y,key,label\n0,0,0,1,ease-out\n0.1,1,0,0,\n0.2,3,0,0,\n0.3,6,0,1,even\n0.4,9,0,0,\n0.5,12,0,1,\n";

    #[test]
    fn key_frames_cut_subsequences_with_their_labels() {
        let subs = parse_csv(GOOD, 0).unwrap();
        assert_eq!(subs.len(), 2);
        assert_eq!(subs[0].times, vec![0.0, 0.1, 0.2, 0.3]);
        assert_eq!(subs[0].arclen, vec![0.0, 1.0, 3.0, 6.0]);
        assert_eq!(subs[0].label, Some(Category::EaseOut));
        assert_eq!(subs[1].label, Some(Category::Even));
        assert_eq!(subs[1].times.len(), 3);
    }

    #[test]
    fn bad_rows_are_named() {
        let cases = [
            ("t,x,y,key\n0,0,0,1\n0.1,1,0,0\n", "2 samples: a trajectory needs at least 3"),
            ("t,x,y,key\n0,0,0,1\n0.1,1,0,0\n0.1,2,0,0\n", "row 4: time 0.1 is not after the previous row's 0.1"),
            ("t,x,y,key\n0,0,0,1\n0.1,NaN,0,0\n0.2,2,0,1\n", "row 3: x is NaN, not a finite number"),
            ("t,x,y,key\n0,0,0,0\n0.1,1,0,0\n0.2,2,0,0\n", "no key-frame marks"),
            ("t,x,y\n0,0,0\n0.1,1,0\n0.2,2,0\n", "no key-frame marks"),
            ("t,x,y,key\n0,0,0,1\n0.1,1,0,1\n0.2,2,0,0\n0.3,3,0,1\n", "rows 2-3: a subsequence needs at least 3"),
            ("t,x,key\n0,0,1\n", "row 1: the header has no `y` column"),
            ("t,x,y,key\n0,0,0,1\n0.1,a,0,0\n0.2,2,0,1\n", "row 3: x is not a number (\"a\")"),
            ("t,x,y,key\n0,0,0,1\n0.1,1,0\n", "row 3: 3 fields, the header has 4"),
            ("t,x,y,key,label\n0,0,0,1,\n0.1,1,0,0,even\n0.2,2,0,1,\n", "row 3: a label on a row"),
        ];
        for (text, want) in cases {
            let err = parse_csv(text, 0).unwrap_err();
            assert!(err.starts_with(want), "{text:?}: {err}");
            assert!(!err.contains('\n'));
        }
    }
}

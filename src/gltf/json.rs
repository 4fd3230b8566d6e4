//! Parsing and writing a glTF's JSON, the elements of its large top-level arrays in parallel.
//!
//! A large asset's JSON is mostly a few long arrays (`accessors`, `bufferViews`, `nodes`,
//! `animations`) whose elements are independent. A scan of the text finds the root object's
//! members and the element boundaries of the large arrays (strings and nesting tracked, nothing
//! decoded); serde_json then parses the pieces on the thread pool, and they are put together in
//! their order. The value is the one `serde_json::from_slice` gives, key order included (a
//! repeated root key keeps its first place and its last value, as serde_json does).
//!
//! Writing ([`to_vec`]) serializes the elements of the long arrays on the pool and joins them:
//! the compact text has no whitespace, so the bytes are serde_json's.
//!
//! Anything the scan does not expect (invalid or unusual text, nesting deeper than serde_json
//! allows, an error in a piece) falls back to the plain sequential parse, which then gives its
//! own result or error message.

use rayon::prelude::*;
use serde_json::{Map, Value};
use std::ops::Range;

/// JSON text shorter than this is parsed in one piece.
pub const PARALLEL_FROM: usize = 256 << 10;

/// Top-level arrays with at least this much text are split into pieces of elements.
const SPLIT_FROM: usize = 32 << 10;

/// Elements per piece of a split array.
const ELEMENTS_PER_PIECE: usize = 256;

/// Deepest nesting the scan accepts (serde_json stops at 128 levels).
const MAX_DEPTH: usize = 120;

/// `serde_json::from_slice`, faster for large texts.
pub fn parse(text: &[u8]) -> serde_json::Result<Value> {
    if text.len() < PARALLEL_FROM {
        return serde_json::from_slice(text);
    }
    match scan_root(text) {
        Some(members) => parse_members(text, &members).or_else(|_| serde_json::from_slice(text)),
        None => serde_json::from_slice(text),
    }
}

/// `serde_json::to_vec` (compact), the elements of the root's long arrays serialized on the
/// thread pool: the same bytes.
pub fn to_vec(json: &Value) -> serde_json::Result<Vec<u8>> {
    let Some(root) = json.as_object().filter(|r| r.values().any(long_array)) else {
        return serde_json::to_vec(json);
    };
    let mut out = Vec::new();
    out.push(b'{');
    for (i, (k, v)) in root.iter().enumerate() {
        if i > 0 {
            out.push(b',');
        }
        serde_json::to_writer(&mut out, k)?;
        out.push(b':');
        match v.as_array().filter(|_| long_array(v)) {
            Some(a) => {
                // each element but the array's first comes after a comma
                let pieces: Vec<Vec<u8>> = a
                    .par_chunks(ELEMENTS_PER_PIECE)
                    .enumerate()
                    .map(|(p, c)| {
                        let mut b = Vec::new();
                        for (j, e) in c.iter().enumerate() {
                            if p > 0 || j > 0 {
                                b.push(b',');
                            }
                            serde_json::to_writer(&mut b, e)?;
                        }
                        Ok(b)
                    })
                    .collect::<serde_json::Result<_>>()?;
                out.push(b'[');
                pieces.iter().for_each(|p| out.extend_from_slice(p));
                out.push(b']');
            }
            None => serde_json::to_writer(&mut out, v)?,
        }
    }
    out.push(b'}');
    Ok(out)
}

/// Arrays worth serializing in pieces.
fn long_array(v: &Value) -> bool {
    v.as_array().is_some_and(|a| a.len() >= 4 * ELEMENTS_PER_PIECE)
}

/// A root member: its key's text (quotes included) and its value's text, or the element texts
/// of a split array.
struct Member {
    key: Range<usize>,
    value: Span,
}

enum Span {
    Whole(Range<usize>),
    Elements(Vec<Range<usize>>),
}

/// One unit of parallel work: a whole member value, or a run of elements of a split array.
enum Piece<'a> {
    Whole(&'a Range<usize>),
    Elements(&'a [Range<usize>]),
}

fn parse_members(text: &[u8], members: &[Member]) -> serde_json::Result<Value> {
    let pieces: Vec<Piece> = members
        .iter()
        .flat_map(|m| match &m.value {
            Span::Whole(r) => vec![Piece::Whole(r)],
            Span::Elements(e) => e.chunks(ELEMENTS_PER_PIECE).map(Piece::Elements).collect(),
        })
        .collect();
    let parsed: Vec<Vec<Value>> = pieces
        .par_iter()
        .map(|p| match p {
            Piece::Whole(r) => Ok(vec![serde_json::from_slice(&text[(*r).clone()])?]),
            Piece::Elements(e) => e.iter().map(|r| serde_json::from_slice(&text[r.clone()])).collect(),
        })
        .collect::<serde_json::Result<_>>()?;
    let mut parsed = parsed.into_iter();
    let mut root = Map::with_capacity(members.len());
    for m in members {
        let key: String = serde_json::from_slice(&text[m.key.clone()])?;
        let value = match &m.value {
            Span::Whole(_) => parsed.next().and_then(|mut v| v.pop()).unwrap_or(Value::Null),
            Span::Elements(e) => {
                let mut all = Vec::with_capacity(e.len());
                for _ in 0..e.len().div_ceil(ELEMENTS_PER_PIECE) {
                    all.extend(parsed.next().unwrap_or_default());
                }
                Value::Array(all)
            }
        };
        root.insert(key, value);
    }
    Ok(Value::Object(root))
}

/// The root object's members, `None` where the text is not what the scan expects.
fn scan_root(text: &[u8]) -> Option<Vec<Member>> {
    let mut s = Scanner { text, at: 0, depth: 0 };
    s.ws();
    s.eat(b'{')?;
    let mut members = Vec::new();
    s.ws();
    if s.peek() == Some(b'}') {
        s.at += 1;
    } else {
        loop {
            s.ws();
            let key = s.string()?;
            s.ws();
            s.eat(b':')?;
            s.ws();
            let value = if s.peek() == Some(b'[') { s.array()? } else { Span::Whole(s.value()?) };
            members.push(Member { key, value });
            s.ws();
            match s.next()? {
                b',' => continue,
                b'}' => break,
                _ => return None,
            }
        }
    }
    s.ws();
    (s.at == text.len()).then_some(members)
}

struct Scanner<'a> {
    text: &'a [u8],
    at: usize,
    /// Nesting of the value being skipped, below the root object.
    depth: usize,
}

impl Scanner<'_> {
    fn peek(&self) -> Option<u8> {
        self.text.get(self.at).copied()
    }

    fn next(&mut self) -> Option<u8> {
        let c = self.peek()?;
        self.at += 1;
        Some(c)
    }

    fn eat(&mut self, c: u8) -> Option<()> {
        (self.next()? == c).then_some(())
    }

    /// JSON whitespace.
    fn ws(&mut self) {
        while let Some(b' ' | b'\t' | b'\n' | b'\r') = self.peek() {
            self.at += 1;
        }
    }

    /// A string's text, quotes included (escapes skipped, not checked: serde_json does that).
    fn string(&mut self) -> Option<Range<usize>> {
        let start = self.at;
        self.eat(b'"')?;
        loop {
            let rest = &self.text[self.at..];
            let k = rest.iter().position(|&c| c == b'"' || c == b'\\')?;
            self.at += k + 1;
            if rest[k] == b'"' {
                return Some(start..self.at);
            }
            self.next()?; // the escaped character
        }
    }

    /// A top-level array: split into its elements when it is long, else whole.
    fn array(&mut self) -> Option<Span> {
        let start = self.at;
        self.eat(b'[')?;
        let mut elements = Vec::new();
        self.ws();
        if self.peek() == Some(b']') {
            self.at += 1;
            return Some(Span::Whole(start..self.at));
        }
        loop {
            self.ws();
            elements.push(self.value()?);
            self.ws();
            match self.next()? {
                b',' => continue,
                b']' => break,
                _ => return None,
            }
        }
        Some(if self.at - start >= SPLIT_FROM { Span::Elements(elements) } else { Span::Whole(start..self.at) })
    }

    /// Any value's text, skipped over.
    fn value(&mut self) -> Option<Range<usize>> {
        let start = self.at;
        match self.peek()? {
            b'"' => {
                self.string()?;
            }
            b'{' | b'[' => self.nested()?,
            _ => {
                // a number, true, false or null: up to the next delimiter
                while let Some(c) = self.peek() {
                    if matches!(c, b',' | b'}' | b']' | b' ' | b'\t' | b'\n' | b'\r') {
                        break;
                    }
                    self.at += 1;
                }
                if self.at == start {
                    return None;
                }
            }
        }
        Some(start..self.at)
    }

    /// An object or array, to its matching close (brackets inside strings ignored).
    fn nested(&mut self) -> Option<()> {
        let base = self.depth;
        loop {
            match self.peek()? {
                b'"' => {
                    self.string()?;
                    continue;
                }
                b'{' | b'[' => {
                    self.depth += 1;
                    if self.depth > MAX_DEPTH {
                        return None;
                    }
                }
                b'}' | b']' => {
                    self.depth = self.depth.checked_sub(1)?;
                    if self.depth == base {
                        self.at += 1;
                        return Some(());
                    }
                }
                _ => {}
            }
            self.at += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A large glTF-like JSON with awkward strings in it.
    fn sample(n: usize) -> String {
        let mut s = String::from("{\n  \"asset\": {\"version\": \"2.0\"},\n  \"accessors\": [");
        for i in 0..n {
            if i > 0 {
                s.push(',');
            }
            s.push_str(&format!(
                "{{\"name\": \"a\\\"[{{{i}\\\\\", \"count\": {i}, \"min\": [-0.000010003828720073216, 1e-7, 12345678901234567890], \"extras\": {{\"x\": [[], {{}}, \"]}}\"]}}}}"
            ));
        }
        s.push_str("],\n  \"scene\": 0, \"nodes\": [], \"accessors\": [{\"count\": 1}], \"é\\u00e9\": null\n}\n");
        s
    }

    #[test]
    fn parallel_parse_equals_the_sequential_one() {
        let text = sample(6_000);
        assert!(text.len() > PARALLEL_FROM);
        assert!(scan_root(text.as_bytes()).is_some(), "the scan accepts it");
        let want: Value = serde_json::from_str(&text).unwrap();
        let got = parse(text.as_bytes()).unwrap();
        assert_eq!(got, want);
        // same key order (the repeated key keeps its first place and its last value)
        let keys = |v: &Value| v.as_object().unwrap().keys().cloned().collect::<Vec<_>>();
        assert_eq!(keys(&got), keys(&want));
        assert_eq!(serde_json::to_string(&got).unwrap(), serde_json::to_string(&want).unwrap());
    }

    #[test]
    fn parallel_serialization_gives_the_same_bytes() {
        let v: Value = serde_json::from_str(&sample(6_000)).unwrap();
        assert_eq!(to_vec(&v).unwrap(), serde_json::to_vec(&v).unwrap());
        let small = serde_json::json!({"a": [1, 2], "b": {"c": "d"}});
        assert_eq!(to_vec(&small).unwrap(), serde_json::to_vec(&small).unwrap());
    }

    #[test]
    fn bad_text_gets_the_sequential_error() {
        let good = sample(6_000);
        for bad in [
            good.replacen("\"count\": 17,", "\"count\": 17,,", 1),
            good.replacen("\"count\": 17", "\"count\": 1 7", 1),
            format!("{good} x"),
            good[..good.len() - 3].to_string(),
            good.replacen("\"scene\": 0", "\"scene\": 0x", 1),
        ] {
            let want = serde_json::from_str::<Value>(&bad).unwrap_err().to_string();
            let got = parse(bad.as_bytes()).unwrap_err().to_string();
            assert_eq!(got, want);
        }
    }

    #[test]
    fn deep_nesting_is_left_to_serde_json() {
        let deep =
            format!("{{\"a\": {}1{}, \"pad\": \"{}\"}}", "[".repeat(200), "]".repeat(200), " ".repeat(PARALLEL_FROM));
        assert!(scan_root(deep.as_bytes()).is_none());
        assert_eq!(parse(deep.as_bytes()).is_err(), serde_json::from_str::<Value>(&deep).is_err());
    }
}

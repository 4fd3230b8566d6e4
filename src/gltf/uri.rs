//! URIs in glTF: percent-encoded relative paths and `data:` URIs.

use base64::Engine;

/// Decodes `%XX` escapes (glTF URIs are RFC 3986; file names with spaces come as `%20`); an
/// invalid escape is kept as it is. Works on bytes: `%` before a multi-byte character is kept.
pub fn percent_decode(uri: &str) -> String {
    let b = uri.as_bytes();
    let digit = |c: u8| (c as char).to_digit(16);
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' && i + 2 < b.len() {
            if let (Some(hi), Some(lo)) = (digit(b[i + 1]), digit(b[i + 2])) {
                out.push((hi * 16 + lo) as u8);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Percent-encodes what may not stand in a relative URI path (space, %, #, ?, non-ASCII).
pub fn percent_encode(path: &str) -> String {
    let mut out = String::with_capacity(path.len());
    for b in path.bytes() {
        if b.is_ascii_alphanumeric() || b"-._~/!$&'()*+,;=:@".contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

/// The bytes and media type of a `data:` URI, `None` if `uri` is not one.
pub fn decode_data_uri(uri: &str) -> Option<Result<(String, Vec<u8>), String>> {
    let rest = uri.strip_prefix("data:")?;
    let Some((head, data)) = rest.split_once(',') else {
        return Some(Err("data URI without ','".into()));
    };
    let Some(mime) = head.strip_suffix(";base64") else {
        return Some(Err("data URI is not base64".into()));
    };
    Some(
        base64::engine::general_purpose::STANDARD
            .decode(data.trim())
            .map(|b| (mime.to_string(), b))
            .map_err(|e| format!("data URI is not valid base64: {e}")),
    )
}

/// A `data:` URI for `bytes`.
pub fn encode_data_uri(mime: &str, bytes: &[u8]) -> String {
    format!("data:{mime};base64,{}", base64::engine::general_purpose::STANDARD.encode(bytes))
}

/// Media type of an image file by its extension.
pub fn image_mime(path: &str) -> Option<&'static str> {
    let lower = path.to_ascii_lowercase();
    let ext = lower.rsplit('.').next()?;
    Some(match ext {
        "png" => "image/png",
        "jpg" | "jpeg" => "image/jpeg",
        "webp" => "image/webp",
        "ktx2" => "image/ktx2",
        "avif" => "image/avif",
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_round_trip() {
        assert_eq!(percent_decode("my%20buffer.bin"), "my buffer.bin");
        assert_eq!(percent_decode("100%"), "100%");
        assert_eq!(percent_encode("my buffer.bin"), "my%20buffer.bin");
        assert_eq!(percent_decode(&percent_encode("a b%c#d.bin")), "a b%c#d.bin");
        assert_eq!(percent_decode("a%zzb"), "a%zzb");
        assert_eq!(percent_decode("%41"), "A");
    }

    #[test]
    fn percent_before_a_multibyte_character_is_kept() {
        // issue 17: slicing the text after `%` cut `é` in two (a panic)
        assert_eq!(percent_decode("%aé.bin"), "%aé.bin");
        assert_eq!(percent_decode("%é"), "%é");
        assert_eq!(percent_decode("é%"), "é%");
    }

    #[test]
    fn data_uris() {
        let uri = encode_data_uri("application/octet-stream", &[1, 2, 3]);
        let (mime, bytes) = decode_data_uri(&uri).unwrap().unwrap();
        assert_eq!(mime, "application/octet-stream");
        assert_eq!(bytes, vec![1, 2, 3]);
        assert!(decode_data_uri("file.bin").is_none());
        assert!(decode_data_uri("data:text/plain,abc").unwrap().is_err());
    }
}

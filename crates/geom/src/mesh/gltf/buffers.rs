//! glTF binary data without the `gltf` crate's `import` feature: the GLB
//! container and buffer URIs (the GLB `BIN` chunk, `data:` base64 URIs, files
//! next to the `.gltf`). Reading accessors out of them is [`super::accessors`]'.

use std::path::{Path, PathBuf};

use ::gltf::buffer::Source;
use ::gltf::Document;

use crate::io::{Error, Result};

const GLB_MAGIC: &[u8; 4] = b"glTF";
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;

/// A glTF file's JSON and, for GLB, its `BIN` chunk.
pub(super) struct Container<'a> {
    pub json: &'a [u8],
    pub bin: Option<&'a [u8]>,
    pub glb: bool,
}

/// Splits a GLB file into its chunks, or takes a `.gltf` file as JSON.
pub(super) fn split<'a>(path: &Path, bytes: &'a [u8]) -> Result<Container<'a>> {
    if !bytes.starts_with(GLB_MAGIC) {
        return Ok(Container {
            json: bytes,
            bin: None,
            glb: false,
        });
    }
    let err = |what: String| Error::format(path, format!("GLB: {what}"));
    let u32_at = |o: usize| -> Option<u32> {
        bytes
            .get(o..o + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    let version = u32_at(4).ok_or_else(|| err("truncated 12-byte header".into()))?;
    if version != 2 {
        return Err(err(format!(
            "byte 4: version {version}, only glTF 2 is supported"
        )));
    }
    let length = u32_at(8).ok_or_else(|| err("truncated 12-byte header".into()))? as usize;
    if length > bytes.len() {
        return Err(err(format!(
            "byte 8: header says {length} bytes, the file has {} (truncated?)",
            bytes.len()
        )));
    }
    let body = &bytes[..length];
    let mut at = 12usize;
    let mut json = None;
    let mut bin = None;
    while at < body.len() {
        let (Some(len), Some(kind)) = (u32_at(at), u32_at(at + 4)) else {
            return Err(err(format!("byte {at}: truncated chunk header")));
        };
        let start = at + 8;
        let end = start
            .checked_add(len as usize)
            .filter(|&e| e <= body.len())
            .ok_or_else(|| {
                err(format!(
                    "byte {at}: chunk of {len} bytes runs past the end of the file ({} bytes)",
                    body.len()
                ))
            })?;
        match kind {
            CHUNK_JSON if json.is_none() => json = Some(&body[start..end]),
            CHUNK_BIN if bin.is_none() => bin = Some(&body[start..end]),
            // Unknown chunk types must be ignored, says the spec.
            _ => {}
        }
        // Chunks are 4-byte aligned.
        at = end.div_ceil(4) * 4;
    }
    let json = json.ok_or_else(|| err("no JSON chunk".into()))?;
    Ok(Container {
        json,
        bin,
        glb: true,
    })
}

/// The bytes of every buffer of the document, in buffer order.
pub(super) fn load_buffers(
    path: &Path,
    doc: &Document,
    bin: Option<&[u8]>,
) -> Result<Vec<Vec<u8>>> {
    let mut out = Vec::new();
    for buffer in doc.buffers() {
        let i = buffer.index();
        let data = match buffer.source() {
            Source::Bin => bin
                .ok_or_else(|| {
                    Error::format(
                        path,
                        format!("glTF: buffer {i} refers to the GLB BIN chunk, but there is none"),
                    )
                })?
                .to_vec(),
            Source::Uri(uri) => load_uri(path, i, uri)?,
        };
        if data.len() < buffer.length() {
            return Err(Error::format(
                path,
                format!(
                    "glTF: buffer {i} holds {} bytes, its byteLength says {}",
                    data.len(),
                    buffer.length()
                ),
            ));
        }
        out.push(data);
    }
    Ok(out)
}

fn load_uri(path: &Path, buffer: usize, uri: &str) -> Result<Vec<u8>> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (_, payload) = rest.split_once(";base64,").ok_or_else(|| {
            Error::format(
                path,
                format!("glTF: buffer {buffer}: data URI is not base64"),
            )
        })?;
        return base64_decode(payload).map_err(|at| {
            Error::format(
                path,
                format!("glTF: buffer {buffer}: invalid base64 at character {at} of the data URI"),
            )
        });
    }
    if uri.contains("://") || uri.starts_with('/') {
        return Err(Error::unsupported(
            path,
            format!("glTF: buffer {buffer}: URI {uri:?} is not relative to the file"),
        ));
    }
    let file = sibling(path, &percent_decode(uri));
    std::fs::read(&file).map_err(|e| {
        Error::format(
            path,
            format!("glTF: buffer {buffer}: cannot read {}: {e}", file.display()),
        )
    })
}

fn sibling(path: &Path, rel: &str) -> PathBuf {
    path.parent().unwrap_or(Path::new("")).join(rel)
}

/// `%20` → space; URIs in glTF are percent-encoded.
fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if b[i] == b'%' && i + 2 < b.len() {
            if let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2])) {
                out.push((h * 16 + l) as u8);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Decodes standard (and URL-safe) base64, padding optional. On failure, the
/// character position that is wrong.
pub(super) fn base64_decode(s: &str) -> std::result::Result<Vec<u8>, usize> {
    let mut out = Vec::with_capacity(s.len() / 4 * 3 + 3);
    let mut acc = 0u32;
    let mut bits = 0u32;
    let mut padding = false;
    for (i, c) in s.bytes().enumerate() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' => {
                padding = true;
                continue;
            }
            _ => return Err(i),
        };
        if padding {
            return Err(i);
        }
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trips_known_strings() {
        assert_eq!(base64_decode("TWFu").unwrap(), b"Man");
        assert_eq!(base64_decode("TWE=").unwrap(), b"Ma");
        assert_eq!(base64_decode("TQ==").unwrap(), b"M");
        assert_eq!(base64_decode("TQ").unwrap(), b"M");
        assert_eq!(base64_decode("").unwrap(), b"");
        assert_eq!(base64_decode("TW*u"), Err(2));
    }

    #[test]
    fn percent_decoding() {
        assert_eq!(percent_decode("my%20mesh.bin"), "my mesh.bin");
        assert_eq!(percent_decode("100%"), "100%");
    }
}

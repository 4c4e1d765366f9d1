//! glTF binary data without the `gltf` crate's `import` feature: the GLB
//! container, buffer URIs (the GLB `BIN` chunk, `data:` base64 URIs, files next
//! to the `.gltf`) and accessor reads.
//!
//! Accessors are read here rather than with `gltf`'s reader utilities because
//! those assume well-formed offsets (`count - 1` underflows, debug assertions on
//! strides); every range here is checked and a bad one is an error naming the
//! accessor.

use std::path::{Path, PathBuf};

use ::gltf::accessor::{DataType, Dimensions};
use ::gltf::buffer::Source;
use ::gltf::{Accessor, Document};

use crate::io::{Error, Result};

const GLB_MAGIC: &[u8; 4] = b"glTF";
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;
/// Largest element count accepted for an accessor without a buffer view.
const MAX_VIEWLESS_COUNT: usize = 1 << 24;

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

/// The bytes of one element of an accessor and how to step between elements.
struct Layout<'b> {
    data: &'b [u8],
    /// Offset of element 0.
    start: usize,
    stride: usize,
    element_size: usize,
}

fn component_size(t: DataType) -> usize {
    match t {
        DataType::I8 | DataType::U8 => 1,
        DataType::I16 | DataType::U16 => 2,
        DataType::U32 | DataType::F32 => 4,
    }
}

fn component(t: DataType, normalized: bool, b: &[u8]) -> f64 {
    // Normalized integers map to [0, 1] or [-1, 1] (KHR_mesh_quantization).
    match t {
        DataType::F32 => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        DataType::U32 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        DataType::U16 => {
            let v = f64::from(u16::from_le_bytes([b[0], b[1]]));
            if normalized {
                v / 65535.0
            } else {
                v
            }
        }
        DataType::I16 => {
            let v = f64::from(i16::from_le_bytes([b[0], b[1]]));
            if normalized {
                (v / 32767.0).max(-1.0)
            } else {
                v
            }
        }
        DataType::U8 => {
            let v = f64::from(b[0]);
            if normalized {
                v / 255.0
            } else {
                v
            }
        }
        DataType::I8 => {
            let v = f64::from(b[0] as i8);
            if normalized {
                (v / 127.0).max(-1.0)
            } else {
                v
            }
        }
    }
}

/// Checks that `count` elements fit in the buffer view and returns where they are.
fn layout<'b>(
    path: &Path,
    what: &str,
    buffers: &'b [Vec<u8>],
    view: ::gltf::buffer::View<'_>,
    offset: usize,
    count: usize,
    element_size: usize,
) -> Result<Layout<'b>> {
    let err = |detail: String| Error::format(path, format!("glTF: {what}: {detail}"));
    let buffer = buffers
        .get(view.buffer().index())
        .ok_or_else(|| err("buffer view names a missing buffer".into()))?;
    let view_end = view
        .offset()
        .checked_add(view.length())
        .filter(|&e| e <= buffer.len())
        .ok_or_else(|| {
            err(format!(
                "buffer view {} ({} + {} bytes) runs past its buffer ({} bytes)",
                view.index(),
                view.offset(),
                view.length(),
                buffer.len()
            ))
        })?;
    let data = &buffer[view.offset()..view_end];
    let stride = view.stride().unwrap_or(element_size);
    if stride < element_size {
        return Err(err(format!(
            "byteStride {stride} is smaller than one element ({element_size} bytes)"
        )));
    }
    if count > 0 {
        let need = (count - 1)
            .checked_mul(stride)
            .and_then(|n| n.checked_add(offset + element_size));
        if need.is_none_or(|n| n > data.len()) {
            return Err(err(format!(
                "{count} elements of {element_size} bytes (stride {stride}, offset {offset}) do not fit buffer view {} ({} bytes)",
                view.index(),
                data.len()
            )));
        }
    }
    Ok(Layout {
        data,
        start: offset,
        stride,
        element_size,
    })
}

/// Reads an accessor as `n`-component numbers (dense part, then sparse substitutions).
fn read_components(
    path: &Path,
    what: &str,
    a: &Accessor<'_>,
    buffers: &[Vec<u8>],
    n: usize,
) -> Result<Vec<f64>> {
    let t = a.data_type();
    let size = component_size(t);
    let count = a.count();
    // Check the ranges before allocating, so a lying count cannot ask for more
    // memory than the file justifies.
    let dense = match a.view() {
        Some(view) => Some(layout(
            path,
            what,
            buffers,
            view,
            a.offset(),
            count,
            n * size,
        )?),
        // A missing view means all zeros (then filled in by sparse values);
        // nothing bounds its count, so cap it.
        None if count > MAX_VIEWLESS_COUNT => {
            return Err(Error::format(
                path,
                format!("glTF: {what}: {count} elements without a buffer view"),
            ));
        }
        None => None,
    };
    let mut out = vec![0.0; count * n];
    if let Some(l) = dense {
        for (i, slot) in out.chunks_exact_mut(n).enumerate() {
            let at = l.start + i * l.stride;
            for (k, v) in slot.iter_mut().enumerate() {
                *v = component(t, a.normalized(), &l.data[at + k * size..]);
            }
        }
        debug_assert_eq!(l.element_size, n * size);
    }
    if let Some(sparse) = a.sparse() {
        let m = sparse.count();
        let idx = sparse.indices();
        let idx_type = match idx.index_type() {
            ::gltf::accessor::sparse::IndexType::U8 => DataType::U8,
            ::gltf::accessor::sparse::IndexType::U16 => DataType::U16,
            ::gltf::accessor::sparse::IndexType::U32 => DataType::U32,
        };
        let il = layout(
            path,
            what,
            buffers,
            idx.view(),
            idx.offset(),
            m,
            component_size(idx_type),
        )?;
        let vals = sparse.values();
        let vl = layout(path, what, buffers, vals.view(), vals.offset(), m, n * size)?;
        for j in 0..m {
            let target = component(idx_type, false, &il.data[il.start + j * il.stride..]) as usize;
            if target >= count {
                return Err(Error::format(
                    path,
                    format!("glTF: {what}: sparse index {target} ≥ count {count}"),
                ));
            }
            for k in 0..n {
                out[target * n + k] = component(
                    t,
                    a.normalized(),
                    &vl.data[vl.start + j * vl.stride + k * size..],
                );
            }
        }
    }
    Ok(out)
}

/// Positions: a `VEC3` accessor of floats (or quantized integers).
pub(super) fn read_positions(
    path: &Path,
    what: &str,
    a: &Accessor<'_>,
    buffers: &[Vec<u8>],
) -> Result<Vec<[f64; 3]>> {
    if a.dimensions() != Dimensions::Vec3 {
        return Err(Error::format(
            path,
            format!("glTF: {what}: POSITION accessor {} is not VEC3", a.index()),
        ));
    }
    let flat = read_components(path, what, a, buffers, 3)?;
    let out: Vec<[f64; 3]> = flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    if let Some(i) = out.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
        return Err(Error::format(
            path,
            format!("glTF: {what}: position {i} is not finite"),
        ));
    }
    Ok(out)
}

/// Indices: a `SCALAR` accessor of unsigned integers.
pub(super) fn read_indices(
    path: &Path,
    what: &str,
    a: &Accessor<'_>,
    buffers: &[Vec<u8>],
) -> Result<Vec<u32>> {
    let ok_type = matches!(a.data_type(), DataType::U8 | DataType::U16 | DataType::U32);
    if a.dimensions() != Dimensions::Scalar || !ok_type {
        return Err(Error::format(
            path,
            format!(
                "glTF: {what}: index accessor {} is not unsigned SCALAR",
                a.index()
            ),
        ));
    }
    Ok(read_components(path, what, a, buffers, 1)?
        .into_iter()
        .map(|v| v as u32)
        .collect())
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

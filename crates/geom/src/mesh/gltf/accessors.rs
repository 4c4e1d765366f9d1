//! glTF accessor reads: positions and indices out of the loaded buffers.
//!
//! Accessors are read here rather than with `gltf`'s reader utilities because
//! those assume well-formed offsets (`count - 1` underflows, debug assertions on
//! strides); every range here is checked and a bad one is an error naming the
//! accessor. The buffers themselves are [`super::buffers`]'.

use std::path::Path;

use ::gltf::accessor::{DataType, Dimensions};
use ::gltf::Accessor;

use crate::io::{Error, Result};

/// Largest element count accepted for an accessor without a buffer view.
const MAX_VIEWLESS_COUNT: usize = 1 << 24;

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

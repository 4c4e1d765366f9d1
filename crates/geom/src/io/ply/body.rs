//! Walking a binary PLY body element by element.
//!
//! Fixed-size elements are checked against the bytes left before anything is
//! read (a header claiming 10¹² vertices fails here at once) and then skipped
//! or handed out whole; elements with lists are walked record by record, each
//! record consuming at least one byte, so a lying count ends at the file's end.
//! This module finds the vertex records, faces and stations; it does not decode
//! vertices (see [`crate::io::records::points`]) or drop non-finite vertices.

use std::borrow::Cow;

use super::header::{Element, Property};
use crate::io::chunk::Station;
use crate::io::records::scalar::{read_f64, read_int, ScalarType};

/// The parts of the body scan2twin uses.
#[derive(Debug, Default)]
pub(crate) struct Parts<'a> {
    /// Vertex records, fixed size, lists cut out (see [`Element::scalar_offsets`]).
    pub vertex_records: Option<Cow<'a, [u8]>>,
    /// Triangles as the file indexes them (indices checked against the vertex count).
    pub faces: Option<Vec<[u32; 3]>>,
    pub stations: Vec<StationRecord>,
}

/// One `station` record: a scanner position and the vertices it produced.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct StationRecord {
    pub position: [f64; 3],
    pub first: u64,
    pub count: u64,
}

/// A binary body and where it sits in the file (for byte offsets in errors).
pub(crate) struct Body<'a> {
    pub bytes: &'a [u8],
    pub big_endian: bool,
    pub file_offset: usize,
}

/// A property value inside one record.
enum Value<'a> {
    Scalar(&'a [u8]),
    List { len: usize, items: &'a [u8] },
}

impl<'a> Body<'a> {
    /// Splits the body; `vertex_count` (from the header) bounds face indices.
    pub(crate) fn split(
        &self,
        elements: &[Element],
        vertex_count: u64,
    ) -> Result<Parts<'a>, String> {
        let mut parts = Parts::default();
        let mut pos = 0usize;
        for element in elements {
            match element.name.as_str() {
                "vertex" if parts.vertex_records.is_none() => {
                    parts.vertex_records = Some(self.vertex_records(element, &mut pos)?);
                }
                "face" if parts.faces.is_none() => {
                    parts.faces = Some(self.faces(element, vertex_count, &mut pos)?)
                }
                "station" => parts.stations.extend(self.stations(element, &mut pos)?),
                // Anything else (Stanford range_grid, edges, materials) is skipped.
                _ => self.skip(element, &mut pos)?,
            }
        }
        Ok(parts)
    }

    /// The whole of a fixed-size element, after checking it fits.
    fn fixed_block(
        &self,
        element: &Element,
        size: usize,
        pos: &mut usize,
    ) -> Result<&'a [u8], String> {
        let left = self.bytes.len() - *pos;
        let total = u128::from(element.count) * size as u128;
        if total > left as u128 {
            return Err(format!(
                "PLY body: element '{}' claims {} records of {size} bytes ({total} bytes) but only {left} bytes \
                 are left after byte offset {}",
                element.name,
                element.count,
                self.file_offset + *pos
            ));
        }
        let block = &self.bytes[*pos..*pos + total as usize];
        *pos += total as usize;
        Ok(block)
    }

    fn skip(&self, element: &Element, pos: &mut usize) -> Result<(), String> {
        match element.fixed_size() {
            Some(size) => self.fixed_block(element, size, pos).map(|_| ()),
            None => self.walk(element, pos, |_, _, _| Ok(())),
        }
    }

    fn vertex_records(&self, element: &Element, pos: &mut usize) -> Result<Cow<'a, [u8]>, String> {
        if let Some(size) = element.fixed_size() {
            return self.fixed_block(element, size, pos).map(Cow::Borrowed);
        }
        // Lists among the vertex properties: copy the scalars out into fixed
        // records, so vertices decode the same way (and in parallel) as ever.
        let (scalar_size, _) = element.scalar_offsets();
        let cap = (element.count as usize)
            .saturating_mul(scalar_size)
            .min(self.bytes.len() - *pos);
        let mut records = Vec::with_capacity(cap);
        self.walk(element, pos, |_, _, value| {
            if let Value::Scalar(bytes) = value {
                records.extend_from_slice(bytes);
            }
            Ok(())
        })?;
        Ok(Cow::Owned(records))
    }

    fn faces(
        &self,
        element: &Element,
        vertex_count: u64,
        pos: &mut usize,
    ) -> Result<Vec<[u32; 3]>, String> {
        let index_prop = element
            .properties
            .iter()
            .position(|p| matches!(p, Property::List { name, .. } if name == "vertex_indices" || name == "vertex_index"));
        let Some(index_prop) = index_prop else {
            self.skip(element, pos)?;
            return Ok(Vec::new());
        };
        let item_ty = match &element.properties[index_prop] {
            Property::List { item_ty, .. } if !item_ty.is_float() => *item_ty,
            _ => return Err("PLY header: face vertex_indices must be a list of integers".into()),
        };
        // Each face takes at least one byte: never reserve more than that allows.
        let cap = (element.count as usize).min(self.bytes.len() - *pos);
        let mut faces = Vec::with_capacity(cap);
        let mut polygon: Vec<u32> = Vec::new();
        let big_endian = self.big_endian;
        let offset = self.file_offset;
        self.walk(element, pos, |record, prop, value| {
            let Value::List { len, items } = value else { return Ok(()) };
            if prop != index_prop {
                return Ok(());
            }
            polygon.clear();
            for k in 0..len {
                let index = read_int(items, k * item_ty.size(), item_ty, big_endian).unwrap_or(-1);
                if index < 0 || index >= i128::from(vertex_count) {
                    return Err(format!(
                        "PLY body (from byte offset {offset}): face {record} has vertex index {index}, \
                         out of range for {vertex_count} vertices"
                    ));
                }
                // In range of a u64 count that fits the file: at most u32 for any real mesh,
                // and larger indices cannot be represented in the face list.
                let index = u32::try_from(index)
                    .map_err(|_| format!("PLY body: face {record} has vertex index {index}, above 2^32"))?;
                polygon.push(index);
            }
            // Fan triangulation; faces with fewer than 3 corners carry no area.
            for k in 1..polygon.len().saturating_sub(1) {
                faces.push([polygon[0], polygon[k], polygon[k + 1]]);
            }
            Ok(())
        })?;
        Ok(faces)
    }

    fn stations(&self, element: &Element, pos: &mut usize) -> Result<Vec<StationRecord>, String> {
        const NAMES: [&str; 5] = ["x", "y", "z", "first", "count"];
        let slots: Vec<Option<usize>> = element
            .properties
            .iter()
            .map(|p| NAMES.iter().position(|n| *n == p.name()))
            .collect();
        for (k, name) in NAMES.iter().enumerate() {
            if !slots.contains(&Some(k)) {
                return Err(format!(
                    "PLY header: element 'station' has no property '{name}'"
                ));
            }
        }
        let types: Vec<Option<ScalarType>> = element
            .properties
            .iter()
            .map(|p| match p {
                Property::Scalar { ty, .. } => Some(*ty),
                Property::List { .. } => None,
            })
            .collect();
        let mut stations = Vec::new();
        let mut values = [0f64; 5];
        let big_endian = self.big_endian;
        self.walk(element, pos, |record, prop, value| {
            if let (Value::Scalar(bytes), Some(slot), Some(ty)) = (value, slots[prop], types[prop])
            {
                values[slot] = read_f64(bytes, 0, ty, big_endian);
            }
            if prop + 1 == slots.len() {
                stations.push(station_from(values, record)?);
            }
            Ok(())
        })?;
        Ok(stations)
    }

    /// Visits every property of every record of `element` in file order.
    fn walk(
        &self,
        element: &Element,
        pos: &mut usize,
        mut visit: impl FnMut(u64, usize, Value<'a>) -> Result<(), String>,
    ) -> Result<(), String> {
        if element.properties.is_empty() {
            return Ok(());
        }
        for record in 0..element.count {
            for (k, property) in element.properties.iter().enumerate() {
                let value = match property {
                    Property::Scalar { ty, .. } => {
                        Value::Scalar(self.take(element, record, pos, ty.size())?)
                    }
                    Property::List {
                        count_ty, item_ty, ..
                    } => {
                        let len_bytes = self.take(element, record, pos, count_ty.size())?;
                        let len = read_int(len_bytes, 0, *count_ty, self.big_endian).unwrap_or(-1);
                        let len = usize::try_from(len).map_err(|_| {
                            format!(
                                "PLY body: element '{}' record {record}, byte offset {}: list length {len} is negative",
                                element.name,
                                self.file_offset + *pos - count_ty.size()
                            )
                        })?;
                        let items_len = len.saturating_mul(item_ty.size());
                        Value::List {
                            len,
                            items: self.take(element, record, pos, items_len)?,
                        }
                    }
                };
                visit(record, k, value)?;
            }
        }
        Ok(())
    }

    /// The next `len` bytes, or an error naming the record and offset.
    fn take(
        &self,
        element: &Element,
        record: u64,
        pos: &mut usize,
        len: usize,
    ) -> Result<&'a [u8], String> {
        let left = self.bytes.len() - *pos;
        if len > left {
            return Err(format!(
                "PLY body truncated: element '{}' record {record} of {} needs {len} bytes at byte offset {}, \
                 but the file ends {left} bytes later",
                element.name,
                element.count,
                self.file_offset + *pos
            ));
        }
        let bytes = &self.bytes[*pos..*pos + len];
        *pos += len;
        Ok(bytes)
    }
}

fn station_from(values: [f64; 5], record: u64) -> Result<StationRecord, String> {
    let index = |v: f64, name: &str| -> Result<u64, String> {
        if v.is_finite() && v >= 0.0 && v.fract() == 0.0 && v <= u64::MAX as f64 {
            Ok(v as u64)
        } else {
            Err(format!(
                "PLY body: station {record} has {name} = {v}, which is not a point index"
            ))
        }
    };
    Ok(StationRecord {
        position: [values[0], values[1], values[2]],
        first: index(values[3], "first")?,
        count: index(values[4], "count")?,
    })
}

/// Station records as a chunked read reports them.
pub(crate) fn stations(records: &[StationRecord]) -> Vec<Station> {
    records
        .iter()
        .map(|s| Station {
            position: s.position,
            world_from_sensor: None,
        })
        .collect()
}

//! The body of an IFC element as triangles: a model's mesh, welded and, above
//! `[export] ifc_max_triangles`, decimated by vertex clustering; or, without a
//! mesh, the box of its footprint and height.
//!
//! Vertex clustering (Rossignac & Borrel 1993): vertices in one cell of a cubic
//! grid become one vertex, triangles that collapse disappear. The cell is the
//! smallest (bisected) that brings the mesh under the limit. A cell's vertex is
//! its members' mean, except that on each axis a member lying on the mesh's
//! bounding box pins it there, so the decimated body keeps the model's extent.

use std::collections::{HashMap, HashSet};

use scan2twin_geom::mesh::Mesh;

use super::geometry::Rect;

/// Triangles with 0-based indices into `vertices`, model frame, metres.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Body {
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[usize; 3]>,
}

/// Bisection steps of the cell size: the cell ends within 2⁻²⁴ of the diagonal
/// of the smallest that fits.
const CELL_STEPS: usize = 24;

/// The mesh welded (exact duplicates merged, degenerate and repeated triangles
/// dropped), decimated to at most `max_triangles` when it has more. `None` when
/// nothing is left (an empty or fully degenerate mesh, or a limit below one).
pub(crate) fn mesh_body(mesh: &Mesh, max_triangles: usize) -> Option<Body> {
    let vertices: Vec<[f64; 3]> = mesh.vertices.iter().map(|v| v.map(f64::from)).collect();
    let (lo, hi) = bounds(&vertices)?;
    let welded = cluster(&vertices, &mesh.triangles, None, (lo, hi));
    if welded.triangles.len() <= max_triangles {
        return (!welded.triangles.is_empty()).then_some(welded);
    }
    let diagonal = (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f64>().sqrt();
    let (mut small, mut large) = (0.0, diagonal.max(f64::MIN_POSITIVE));
    let mut best = cluster(&vertices, &mesh.triangles, Some(large), (lo, hi));
    for _ in 0..CELL_STEPS {
        let mid = 0.5 * (small + large);
        let body = cluster(&vertices, &mesh.triangles, Some(mid), (lo, hi));
        if body.triangles.len() <= max_triangles {
            large = mid;
            best = body;
        } else {
            small = mid;
        }
    }
    (!best.triangles.is_empty() && best.triangles.len() <= max_triangles).then_some(best)
}

/// The closed box over `rect` (model frame) from `z_m[0]` to `z_m[1]`.
pub(crate) fn box_body(rect: &Rect, z_m: [f64; 2]) -> Body {
    let (vertices, triangles) = rect.closed_box(z_m);
    Body {
        vertices,
        triangles,
    }
}

fn bounds(vertices: &[[f64; 3]]) -> Option<([f64; 3], [f64; 3])> {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for v in vertices {
        for k in 0..3 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    lo[0].is_finite().then_some((lo, hi))
}

/// One clustering pass; `cell_m: None` merges exact duplicates only.
fn cluster(
    vertices: &[[f64; 3]],
    triangles: &[[u32; 3]],
    cell_m: Option<f64>,
    (lo, hi): ([f64; 3], [f64; 3]),
) -> Body {
    let key = |v: &[f64; 3]| -> [i64; 3] {
        match cell_m {
            Some(c) => [0, 1, 2].map(|k| ((v[k] - lo[k]) / c).floor() as i64),
            None => v.map(f64::to_bits).map(|b| b as i64),
        }
    };
    let mut cell_of: HashMap<[i64; 3], usize> = HashMap::new();
    let mut members: Vec<Vec<usize>> = Vec::new();
    let mut out_index = vec![usize::MAX; vertices.len()];
    let mut kept = Vec::new();
    let mut seen = HashSet::new();
    for t in triangles {
        let idx = t.map(|i| i as usize);
        if idx.iter().any(|&i| i >= vertices.len()) {
            continue;
        }
        let mapped = idx.map(|i| {
            if out_index[i] == usize::MAX {
                let next = cell_of.len();
                let c = *cell_of.entry(key(&vertices[i])).or_insert(next);
                if c == members.len() {
                    members.push(Vec::new());
                }
                members[c].push(i);
                out_index[i] = c;
            }
            out_index[i]
        });
        let [a, b, c] = mapped;
        if a == b || b == c || a == c {
            continue;
        }
        let mut sorted = mapped;
        sorted.sort_unstable();
        if seen.insert(sorted) {
            kept.push(mapped);
        }
    }
    let centres = members
        .iter()
        .map(|m| representative(vertices, m, lo, hi))
        .collect();
    compact(centres, kept)
}

/// A cell's vertex: the mean of its members, pinned to the bounding box on every
/// axis where a member lies on it.
fn representative(
    vertices: &[[f64; 3]],
    members: &[usize],
    lo: [f64; 3],
    hi: [f64; 3],
) -> [f64; 3] {
    let mut mean = [0.0; 3];
    for &i in members {
        for k in 0..3 {
            mean[k] += vertices[i][k];
        }
    }
    let n = members.len().max(1) as f64;
    let mut out = mean.map(|s| s / n);
    for k in 0..3 {
        if members.iter().any(|&i| vertices[i][k] == lo[k]) {
            out[k] = lo[k];
        } else if members.iter().any(|&i| vertices[i][k] == hi[k]) {
            out[k] = hi[k];
        }
    }
    out
}

/// Drops the vertices no kept triangle uses, renumbering in order of first use.
fn compact(centres: Vec<[f64; 3]>, triangles: Vec<[usize; 3]>) -> Body {
    let mut new_index = vec![usize::MAX; centres.len()];
    let mut vertices = Vec::new();
    let triangles = triangles
        .into_iter()
        .map(|t| {
            t.map(|i| {
                if new_index[i] == usize::MAX {
                    new_index[i] = vertices.len();
                    vertices.push(centres[i]);
                }
                new_index[i]
            })
        })
        .collect();
    Body {
        vertices,
        triangles,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use scan2twin_geom::mesh::primitives;

    /// A finely divided box with a drum on top: about 5 000 triangles.
    fn machine() -> Mesh {
        primitives::union(&[
            primitives::subdivided_box([0.0, 0.0, 0.0], [2.0, 1.0, 1.5], 20),
            primitives::cylinder([1.0, 0.5], 0.4, 1.5, 2.1, 96),
        ])
    }

    #[test]
    fn a_mesh_under_the_limit_is_only_welded() {
        let m = machine();
        let body = mesh_body(&m, usize::MAX).unwrap();
        assert!(body.triangles.len() <= m.triangles.len());
        assert!(body.triangles.len() > m.triangles.len() * 9 / 10);
    }

    #[test]
    fn decimation_meets_the_limit_and_keeps_the_extent() {
        let m = machine();
        let (lo, hi) = bounds(
            &m.vertices
                .iter()
                .map(|v| v.map(f64::from))
                .collect::<Vec<_>>(),
        )
        .unwrap();
        for limit in [2000, 500, 100] {
            let body = mesh_body(&m, limit).unwrap();
            assert!(
                body.triangles.len() <= limit,
                "{} > {limit}",
                body.triangles.len()
            );
            assert!(
                body.triangles.len() > limit / 4,
                "{} for {limit}",
                body.triangles.len()
            );
            let (blo, bhi) = bounds(&body.vertices).unwrap();
            for k in 0..3 {
                assert!(
                    (blo[k] - lo[k]).abs() < 1e-9 && (bhi[k] - hi[k]).abs() < 1e-9,
                    "{limit}: {blo:?} {bhi:?}"
                );
            }
        }
    }

    #[test]
    fn an_empty_mesh_has_no_body_and_a_box_has_twelve_triangles() {
        assert!(mesh_body(&Mesh::default(), 100).is_none());
        let b = box_body(&Rect::new([1.0, 0.0], 0.0, 2.0, 1.0), [0.0, 1.5]);
        assert_eq!((b.vertices.len(), b.triangles.len()), (8, 12));
    }
}

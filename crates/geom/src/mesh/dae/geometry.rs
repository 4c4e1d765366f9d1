//! COLLADA `<geometry>` elements: position sources, `<vertices>` and the
//! primitives that make triangles (`<triangles>`, `<polylist>`, `<polygons>`,
//! `<tristrips>`, `<trifans>`).
//!
//! Only positions are read. Every primitive's `<p>` interleaves one index per
//! `<input>` offset, so a corner is `max offset + 1` indices wide and its
//! position index sits at the offset of the `VERTEX` input. Polygons are fanned
//! into triangles, as pycollada/trimesh and most importers do. `<lines>` and
//! `<linestrips>` carry no surface and are skipped; `<ph>` polygons keep their
//! outer `<p>` and drop the holes (`<h>`), which no importer scan2twin compares
//! with fills either.

use roxmltree::Node;

use super::{child, children_named, local, Ctx};
use crate::io::Result;
use crate::mesh::Mesh;

/// The triangles of one `<geometry>`, in the geometry's own frame. Vertices no
/// triangle uses are dropped. A geometry that is not a `<mesh>` (splines, B-reps)
/// gives an empty mesh.
pub(super) fn read_geometry(ctx: &Ctx<'_, '_>, geometry: Node<'_, '_>) -> Result<Mesh> {
    let Some(mesh) = child(geometry, "mesh") else {
        tracing::warn!(file = %ctx.path.display(), line = ctx.line(geometry), "COLLADA: <geometry> without <mesh> skipped");
        return Ok(Mesh::default());
    };
    let vertices_el =
        child(mesh, "vertices").ok_or_else(|| ctx.err(mesh, "<mesh> has no <vertices>"))?;
    let position_input = children_named(vertices_el, "input")
        .find(|i| i.attribute("semantic") == Some("POSITION"))
        .ok_or_else(|| {
            ctx.err(
                vertices_el,
                "<vertices> has no <input semantic=\"POSITION\">",
            )
        })?;
    let source = ctx.resolve(position_input, "source")?;
    let positions = read_positions(ctx, source)?;
    let vertices_id = vertices_el.attribute("id").unwrap_or("");

    let mut triangles: Vec<[u32; 3]> = Vec::new();
    for prim in mesh.children().filter(Node::is_element) {
        let name = local(prim);
        if !matches!(
            name,
            "triangles" | "polylist" | "polygons" | "tristrips" | "trifans"
        ) {
            continue;
        }
        let read = Primitive {
            ctx,
            prim,
            layout: CornerLayout::of(ctx, prim, vertices_id)?,
            positions: positions.len(),
        };
        match name {
            "triangles" => read.triangles(&mut triangles)?,
            "polylist" => read.polylist(&mut triangles)?,
            "polygons" | "trifans" => read.polygons(false, &mut triangles)?,
            "tristrips" => read.polygons(true, &mut triangles)?,
            _ => {}
        }
    }
    let mut out = Mesh {
        vertices: positions,
        triangles,
    };
    out.remove_unused_vertices();
    Ok(out)
}

/// One primitive element (`<triangles>`, `<polylist>`, …) of a mesh with
/// `positions` positions, read into triangles.
struct Primitive<'c, 'a, 'input, 'n, 'ni> {
    ctx: &'c Ctx<'a, 'input>,
    prim: Node<'n, 'ni>,
    layout: CornerLayout,
    positions: usize,
}

impl Primitive<'_, '_, '_, '_, '_> {
    /// Position index `i`, or an error at `at` when it is out of range.
    fn check(&self, i: u32, at: Node<'_, '_>) -> Result<u32> {
        if (i as usize) < self.positions {
            Ok(i)
        } else {
            Err(self.ctx.err(
                at,
                format!(
                    "position index {i} out of range ({} positions)",
                    self.positions
                ),
            ))
        }
    }

    /// `<triangles>`: three corners each, at most `count` of them.
    fn triangles(&self, triangles: &mut Vec<[u32; 3]>) -> Result<()> {
        let (ctx, prim) = (self.ctx, self.prim);
        let corners = self.layout.corners(ctx, prim)?;
        let declared = declared_count(ctx, prim)?;
        let available = corners.len() / 3;
        let n = declared.map_or(available, |c| c.min(available));
        if declared.is_some_and(|c| c > available) {
            return Err(ctx.err(
                prim,
                format!(
                    "count=\"{}\" triangles but <p> holds {available}",
                    declared.unwrap_or(0)
                ),
            ));
        }
        for t in corners[..3 * n].chunks_exact(3) {
            triangles.push([
                self.check(t[0], prim)?,
                self.check(t[1], prim)?,
                self.check(t[2], prim)?,
            ]);
        }
        Ok(())
    }

    /// `<polylist>`: polygons of `<vcount>` corners each, fanned.
    fn polylist(&self, triangles: &mut Vec<[u32; 3]>) -> Result<()> {
        let (ctx, prim) = (self.ctx, self.prim);
        let corners = self.layout.corners(ctx, prim)?;
        let vcount_el =
            child(prim, "vcount").ok_or_else(|| ctx.err(prim, "<polylist> has no <vcount>"))?;
        let vcounts = ctx.ints(vcount_el)?;
        let mut at = 0usize;
        for (k, &n) in vcounts.iter().enumerate() {
            let n = n as usize;
            let polygon = corners.get(at..at + n).ok_or_else(|| {
                ctx.err(
                    prim,
                    format!(
                        "<vcount> polygon {k} needs corners {at}..{} but <p> holds {}",
                        at + n,
                        corners.len()
                    ),
                )
            })?;
            fan(polygon, triangles, |i| self.check(i, prim))?;
            at += n;
        }
        Ok(())
    }

    /// `<polygons>`, `<trifans>` (fanned) and `<tristrips>` (`strips`): one
    /// polygon per `<p>` (or `<ph>`'s outer `<p>`).
    fn polygons(&self, strips: bool, triangles: &mut Vec<[u32; 3]>) -> Result<()> {
        for p in self.prim.children().filter(Node::is_element) {
            // <ph> holds the outer boundary in its own <p>.
            let p = match local(p) {
                "p" => p,
                "ph" => match child(p, "p") {
                    Some(outer) => outer,
                    None => continue,
                },
                _ => continue,
            };
            let corners = self.layout.corners(self.ctx, p)?;
            if strips {
                strip(&corners, triangles, |i| self.check(i, p))?;
            } else {
                fan(&corners, triangles, |i| self.check(i, p))?;
            }
        }
        Ok(())
    }
}

/// Where the position index sits in a primitive's interleaved `<p>`.
struct CornerLayout {
    /// Indices per corner: the largest input offset + 1.
    stride: usize,
    /// Offset of the `VERTEX` input within a corner.
    vertex_offset: usize,
}

impl CornerLayout {
    fn of(ctx: &Ctx<'_, '_>, prim: Node<'_, '_>, vertices_id: &str) -> Result<Self> {
        let mut stride = 0usize;
        let mut vertex_offset = None;
        for input in children_named(prim, "input") {
            let offset: usize = match input.attribute("offset") {
                Some(s) => s.trim().parse().map_err(|_| {
                    ctx.err(
                        input,
                        format!("offset=\"{s}\" is not a non-negative integer"),
                    )
                })?,
                None => return Err(ctx.err(input, "<input> in a primitive has no offset")),
            };
            stride = stride.max(offset + 1);
            if input.attribute("semantic") == Some("VERTEX") {
                let target = input
                    .attribute("source")
                    .unwrap_or("")
                    .trim_start_matches('#');
                if !vertices_id.is_empty() && target != vertices_id {
                    return Err(ctx.err(
                        input,
                        format!("VERTEX input names #{target}, not this mesh's <vertices id=\"{vertices_id}\">"),
                    ));
                }
                vertex_offset = Some(offset);
            }
        }
        let vertex_offset = vertex_offset
            .ok_or_else(|| ctx.err(prim, "primitive has no <input semantic=\"VERTEX\">"))?;
        Ok(CornerLayout {
            stride,
            vertex_offset,
        })
    }

    /// The position index of every corner in `p` (the `<p>` element or, for
    /// one-`<p>` primitives, its parent).
    fn corners(&self, ctx: &Ctx<'_, '_>, p_or_prim: Node<'_, '_>) -> Result<Vec<u32>> {
        let p = if local(p_or_prim) == "p" {
            Some(p_or_prim)
        } else {
            child(p_or_prim, "p")
        };
        let Some(p) = p else { return Ok(Vec::new()) };
        let indices = ctx.ints(p)?;
        if indices.len() % self.stride != 0 {
            return Err(ctx.err(
                p,
                format!(
                    "<p> holds {} indices, not a multiple of the {} inputs per corner",
                    indices.len(),
                    self.stride
                ),
            ));
        }
        Ok(indices
            .chunks_exact(self.stride)
            .map(|c| c[self.vertex_offset])
            .collect())
    }
}

fn declared_count(ctx: &Ctx<'_, '_>, prim: Node<'_, '_>) -> Result<Option<usize>> {
    match prim.attribute("count") {
        None => Ok(None),
        Some(s) => s
            .trim()
            .parse()
            .map(Some)
            .map_err(|_| ctx.err(prim, format!("count=\"{s}\" is not an integer"))),
    }
}

/// Fans a polygon (corners in order) into triangles; fewer than 3 corners make none.
fn fan(polygon: &[u32], out: &mut Vec<[u32; 3]>, check: impl Fn(u32) -> Result<u32>) -> Result<()> {
    for k in 1..polygon.len().saturating_sub(1) {
        out.push([
            check(polygon[0])?,
            check(polygon[k])?,
            check(polygon[k + 1])?,
        ]);
    }
    Ok(())
}

/// Turns a triangle strip into triangles, flipping every second one so all keep
/// the strip's winding.
fn strip(
    corners: &[u32],
    out: &mut Vec<[u32; 3]>,
    check: impl Fn(u32) -> Result<u32>,
) -> Result<()> {
    for k in 0..corners.len().saturating_sub(2) {
        let (a, b, c) = (
            check(corners[k])?,
            check(corners[k + 1])?,
            check(corners[k + 2])?,
        );
        out.push(if k % 2 == 0 { [a, b, c] } else { [b, a, c] });
    }
    Ok(())
}

/// Reads the xyz positions of a `<source>` through its accessor (stride,
/// offset and the X/Y/Z params' places).
fn read_positions(ctx: &Ctx<'_, '_>, source: Node<'_, '_>) -> Result<Vec<[f32; 3]>> {
    if local(source) != "source" {
        return Err(ctx.err(source, "POSITION input must name a <source>"));
    }
    let accessor = child(source, "technique_common").and_then(|t| child(t, "accessor"));
    let array = match accessor.and_then(|a| a.attribute("source")) {
        Some(_) => ctx.resolve(accessor.unwrap_or(source), "source")?,
        None => child(source, "float_array")
            .ok_or_else(|| ctx.err(source, "<source> has no <float_array>"))?,
    };
    let floats = ctx.floats(array)?;
    let Some(accessor) = accessor else {
        // Without an accessor the array is plain xyz triples.
        return Ok(floats
            .chunks_exact(3)
            .map(|c| [c[0] as f32, c[1] as f32, c[2] as f32])
            .collect());
    };
    let attr = |name: &str, default: usize| -> Result<usize> {
        match accessor.attribute(name) {
            None => Ok(default),
            Some(s) => s
                .trim()
                .parse()
                .map_err(|_| ctx.err(accessor, format!("{name}=\"{s}\" is not an integer"))),
        }
    };
    let stride = attr("stride", 1)?;
    let offset = attr("offset", 0)?;
    let count = attr("count", 0)?;
    // Params without a name are placeholders the spec says to skip.
    let params: Vec<Node<'_, '_>> = children_named(accessor, "param").collect();
    let named: Vec<usize> = params
        .iter()
        .enumerate()
        .filter(|(_, p)| p.attribute("name").is_some())
        .map(|(i, _)| i)
        .collect();
    let places: [usize; 3] = if named.len() >= 3 {
        [named[0], named[1], named[2]]
    } else {
        [0, 1, 2]
    };
    if stride < places[2] + 1 {
        return Err(ctx.err(
            accessor,
            format!("stride {stride} is too small for xyz positions"),
        ));
    }
    if count > 0 {
        let last = offset + (count - 1) * stride + places[2];
        if last >= floats.len() {
            return Err(ctx.err(
                accessor,
                format!(
                    "accessor reads {count} positions (stride {stride}, offset {offset}) but the array holds {} values",
                    floats.len()
                ),
            ));
        }
    }
    Ok((0..count)
        .map(|i| {
            let base = offset + i * stride;
            places.map(|k| floats[base + k] as f32)
        })
        .collect())
}

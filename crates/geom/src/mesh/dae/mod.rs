//! COLLADA (`.dae`) reader: the default visual scene's node tree, flattened into one mesh.
//!
//! The scene graph is walked from `<scene><instance_visual_scene>` (or the first
//! `<visual_scene>` when there is none) and every `<instance_geometry>`,
//! `<instance_node>` (usually into `<library_nodes>`) and `<instance_controller>`
//! (the skin's source mesh, at its bind shape) is placed with the product of the
//! node transforms above it (`<matrix>`, `<translate>`, `<rotate>`, `<scale>`, in
//! document order). A file without a visual scene gives all its geometries unplaced.
//!
//! Units and axes stay the file's own: `<asset><unit meter>` becomes
//! `declared_unit_m` and `<up_axis>` becomes `declared_up` for
//! [`super::read_model`] to apply. The spec's default up axis is Y_UP, so a file
//! without `<up_axis>` is read as y-up. scan2twin's [`UpAxis`] knows only z and y,
//! so an X_UP file is turned here into the y-up frame (`(x, y, z) → (−y, x, z)`,
//! as Assimp does) and declared y-up; an explicit `--up` then applies to that frame.
//!
//! Gazebo SDF `<scale>` lives in the `.sdf`, not in the `.dae`, and is not applied.

mod geometry;

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Matrix4, Rotation3, Unit, Vector3};
use roxmltree::{Document, Node};

use super::{Mesh, RawMesh};
use crate::io::{Error, Result};
use crate::units::UpAxis;

/// Deeper node nesting than this is taken as an `<instance_node>` cycle.
const MAX_DEPTH: usize = 256;

/// Reads a COLLADA file in its own units and axes.
pub fn read(path: &Path) -> Result<RawMesh> {
    super::read_with(path, parse)
}

/// Parses COLLADA bytes; `path` only names the file in errors.
pub fn parse(path: &Path, bytes: &[u8]) -> Result<RawMesh> {
    super::refuse_empty(path, bytes, "COLLADA")?;
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let text = std::str::from_utf8(bytes).map_err(|e| {
        Error::format(
            path,
            format!("COLLADA: not UTF-8 text (byte offset {})", e.valid_up_to()),
        )
    })?;
    let doc = Document::parse(text)
        .map_err(|e| Error::format(path, format!("COLLADA: not valid XML: {e}")))?;
    let root = doc.root_element();
    if local(root) != "COLLADA" {
        return Err(Error::format(
            path,
            format!("COLLADA: root element is <{}>, not <COLLADA>", local(root)),
        ));
    }
    let mut ids = HashMap::new();
    for n in doc.descendants().filter(Node::is_element) {
        if let Some(id) = n.attribute("id") {
            // The first of duplicated ids wins, as in most importers.
            ids.entry(id).or_insert(n);
        }
    }
    let ctx = Ctx { path, ids };
    let (declared_unit_m, up) = read_asset(&ctx, root)?;
    let mut walker = Walker {
        ctx: &ctx,
        geometries: HashMap::new(),
        out: Mesh::default(),
    };

    let scene = match child(root, "scene").and_then(|s| child(s, "instance_visual_scene")) {
        Some(instance) => Some(ctx.resolve(instance, "url")?),
        None => child(root, "library_visual_scenes").and_then(|l| child(l, "visual_scene")),
    };
    match scene {
        Some(scene) => {
            for node in children_named(scene, "node") {
                walker.node(node, &Matrix4::identity(), 0)?;
            }
        }
        None => {
            for lib in children_named(root, "library_geometries") {
                for g in children_named(lib, "geometry") {
                    walker.geometry(g, &Matrix4::identity())?;
                }
            }
        }
    }
    let mut mesh = walker.out;
    let declared_up = match up {
        Up::Y => Some(UpAxis::Y),
        Up::Z => Some(UpAxis::Z),
        Up::X => {
            mesh.map_vertices(|p| [-p[1], p[0], p[2]]);
            Some(UpAxis::Y)
        }
    };
    let version = root.attribute("version").unwrap_or("?");
    Ok(RawMesh {
        mesh,
        format: format!("COLLADA {version}"),
        declared_unit_m,
        declared_up,
    })
}

enum Up {
    X,
    Y,
    Z,
}

fn read_asset(ctx: &Ctx<'_, '_>, root: Node<'_, '_>) -> Result<(Option<f64>, Up)> {
    let Some(asset) = child(root, "asset") else {
        return Ok((None, Up::Y));
    };
    let unit_m = match child(asset, "unit").and_then(|u| u.attribute("meter").map(|m| (u, m))) {
        None => None,
        Some((unit, m)) => match m.trim().parse::<f64>() {
            Ok(v) if v.is_finite() && v > 0.0 => Some(v),
            _ => return Err(ctx.err(unit, format!("meter=\"{m}\" is not a positive number"))),
        },
    };
    let up = match child(asset, "up_axis") {
        None => Up::Y,
        Some(el) => match el.text().unwrap_or("").trim() {
            "Z_UP" => Up::Z,
            "Y_UP" => Up::Y,
            "X_UP" => Up::X,
            other => {
                return Err(ctx.err(
                    el,
                    format!("unknown up axis {other:?} (expected X_UP, Y_UP or Z_UP)"),
                ))
            }
        },
    };
    Ok((unit_m, up))
}

/// Walks the node tree, appending placed geometry to `out`.
struct Walker<'c, 'a, 'input> {
    ctx: &'c Ctx<'a, 'input>,
    /// Each geometry is read once, however often it is instanced.
    geometries: HashMap<&'a str, Mesh>,
    out: Mesh,
}

impl<'a, 'input> Walker<'_, 'a, 'input> {
    fn node(
        &mut self,
        node: Node<'a, 'input>,
        parent_from_node: &Matrix4<f64>,
        depth: usize,
    ) -> Result<()> {
        if depth > MAX_DEPTH {
            return Err(self.ctx.err(
                node,
                format!("nodes nested deeper than {MAX_DEPTH} (an <instance_node> cycle?)"),
            ));
        }
        let world_from_node = parent_from_node * local_transform(self.ctx, node)?;
        for c in node.children().filter(Node::is_element) {
            match local(c) {
                "node" => self.node(c, &world_from_node, depth + 1)?,
                "instance_node" => {
                    let target = self.ctx.resolve(c, "url")?;
                    self.node(target, &world_from_node, depth + 1)?;
                }
                "instance_geometry" => {
                    let g = self.ctx.resolve(c, "url")?;
                    self.geometry(g, &world_from_node)?;
                }
                "instance_controller" => {
                    // A skinned mesh: its <skin source> geometry at the bind shape.
                    let controller = self.ctx.resolve(c, "url")?;
                    let Some(skin) = child(controller, "skin") else {
                        continue;
                    };
                    let g = self.ctx.resolve(skin, "source")?;
                    let bind = match child(skin, "bind_shape_matrix") {
                        Some(m) => matrix(self.ctx, m)?,
                        None => Matrix4::identity(),
                    };
                    self.geometry(g, &(world_from_node * bind))?;
                }
                _ => {}
            }
        }
        Ok(())
    }

    fn geometry(&mut self, g: Node<'a, 'input>, world_from_geometry: &Matrix4<f64>) -> Result<()> {
        if local(g) != "geometry" {
            return Err(self.ctx.err(g, "instance_geometry must name a <geometry>"));
        }
        let key = g.attribute("id").unwrap_or("");
        if !self.geometries.contains_key(key) {
            let mesh = geometry::read_geometry(self.ctx, g)?;
            self.geometries.insert(key, mesh);
        }
        let Some(mesh) = self.geometries.get(key) else {
            return Ok(());
        };
        let mut placed = mesh.clone();
        let m = world_from_geometry;
        placed.map_vertices(|p| {
            let q = m * nalgebra::Vector4::new(p[0], p[1], p[2], 1.0);
            [q.x, q.y, q.z]
        });
        // A mirroring transform turns the surface inside out; flip the
        // winding so normals still point outwards.
        if m.fixed_view::<3, 3>(0, 0).determinant() < 0.0 {
            for t in &mut placed.triangles {
                t.swap(1, 2);
            }
        }
        self.out.append(&placed);
        Ok(())
    }
}

/// The product of a node's transform elements, in document order.
fn local_transform(ctx: &Ctx<'_, '_>, node: Node<'_, '_>) -> Result<Matrix4<f64>> {
    let mut m = Matrix4::identity();
    for c in node.children().filter(Node::is_element) {
        let step = match local(c) {
            "matrix" => matrix(ctx, c)?,
            "translate" => {
                let v = fixed::<3>(ctx, c)?;
                Matrix4::new_translation(&Vector3::from(v))
            }
            "scale" => {
                let v = fixed::<3>(ctx, c)?;
                Matrix4::new_nonuniform_scaling(&Vector3::from(v))
            }
            "rotate" => {
                let [x, y, z, angle_deg] = fixed::<4>(ctx, c)?;
                match Unit::try_new(Vector3::new(x, y, z), 1e-12) {
                    Some(axis) => {
                        Rotation3::from_axis_angle(&axis, angle_deg.to_radians()).to_homogeneous()
                    }
                    // A zero axis rotates nothing; exporters write `0 0 0 0`.
                    None => Matrix4::identity(),
                }
            }
            "lookat" | "skew" => {
                tracing::warn!(file = %ctx.path.display(), line = ctx.line(c), "COLLADA: <{}> transform ignored", local(c));
                continue;
            }
            _ => continue,
        };
        m *= step;
    }
    Ok(m)
}

/// A `<matrix>` (16 numbers, row-major).
fn matrix(ctx: &Ctx<'_, '_>, el: Node<'_, '_>) -> Result<Matrix4<f64>> {
    let v = fixed::<16>(ctx, el)?;
    Ok(Matrix4::from_row_slice(&v))
}

fn fixed<const N: usize>(ctx: &Ctx<'_, '_>, el: Node<'_, '_>) -> Result<[f64; N]> {
    let v = ctx.floats(el)?;
    <[f64; N]>::try_from(v.as_slice())
        .map_err(|_| ctx.err(el, format!("holds {} numbers, expected {N}", v.len())))
}

/// The file being read and its elements by id, for errors and `#id` links.
pub(super) struct Ctx<'a, 'input> {
    path: &'a Path,
    ids: HashMap<&'a str, Node<'a, 'input>>,
}

impl<'a, 'input> Ctx<'a, 'input> {
    /// The 1-based line an element starts on.
    fn line(&self, node: Node<'_, '_>) -> u32 {
        node.document().text_pos_at(node.range().start).row
    }

    /// An error naming the file, the line and the element.
    fn err(&self, node: Node<'_, '_>, what: impl std::fmt::Display) -> Error {
        Error::format(
            self.path,
            format!(
                "COLLADA: line {}: <{}>: {what}",
                self.line(node),
                local(node)
            ),
        )
    }

    /// The element a `#id` link in attribute `attr` of `node` points to.
    fn resolve(&self, node: Node<'_, '_>, attr: &str) -> Result<Node<'a, 'input>> {
        let url = node
            .attribute(attr)
            .ok_or_else(|| self.err(node, format!("has no {attr}=\"#…\" link")))?;
        let id = url.strip_prefix('#').ok_or_else(|| {
            self.err(
                node,
                format!("{attr}=\"{url}\" links outside the file, which scan2twin does not follow"),
            )
        })?;
        self.ids.get(id).copied().ok_or_else(|| {
            self.err(
                node,
                format!("{attr}=\"{url}\": no element has id \"{id}\""),
            )
        })
    }

    /// The whitespace-separated finite numbers an element holds.
    fn floats(&self, el: Node<'_, '_>) -> Result<Vec<f64>> {
        let text = el.text().unwrap_or("");
        let mut out = Vec::with_capacity(text.len() / 8);
        for (k, word) in text.split_ascii_whitespace().enumerate() {
            match word.parse::<f64>() {
                Ok(v) if v.is_finite() => out.push(v),
                _ => {
                    return Err(self.err(el, format!("value {k} ({word:?}) is not a finite number")))
                }
            }
        }
        Ok(out)
    }

    /// The whitespace-separated non-negative integers an element holds.
    fn ints(&self, el: Node<'_, '_>) -> Result<Vec<u32>> {
        let text = el.text().unwrap_or("");
        let mut out = Vec::with_capacity(text.len() / 4);
        for (k, word) in text.split_ascii_whitespace().enumerate() {
            let v = word.parse::<u32>().map_err(|_| {
                self.err(
                    el,
                    format!("value {k} ({word:?}) is not a non-negative integer"),
                )
            })?;
            out.push(v);
        }
        Ok(out)
    }
}

/// An element's name without its namespace.
fn local<'a>(node: Node<'a, '_>) -> &'a str {
    node.tag_name().name()
}

fn child<'a, 'input>(node: Node<'a, 'input>, name: &str) -> Option<Node<'a, 'input>> {
    node.children()
        .find(|c| c.is_element() && local(*c) == name)
}

fn children_named<'a, 'input>(
    node: Node<'a, 'input>,
    name: &'static str,
) -> impl Iterator<Item = Node<'a, 'input>> {
    node.children()
        .filter(move |c| c.is_element() && local(*c) == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = r#"<?xml version="1.0"?><COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">"#;

    fn quad_geometry(id: &str) -> String {
        format!(
            r##"<geometry id="{id}"><mesh>
              <source id="{id}-pos"><float_array id="{id}-arr" count="12">0 0 0 1 0 0 1 1 0 0 1 0</float_array>
                <technique_common><accessor source="#{id}-arr" count="4" stride="3">
                  <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/></accessor></technique_common></source>
              <vertices id="{id}-v"><input semantic="POSITION" source="#{id}-pos"/></vertices>
              <polylist count="1"><input semantic="VERTEX" source="#{id}-v" offset="0"/><input semantic="NORMAL" source="#n" offset="1"/>
                <vcount>4</vcount><p>0 0 1 0 2 0 3 0</p></polylist>
            </mesh></geometry>"##
        )
    }

    fn doc(asset: &str, scene_nodes: &str) -> String {
        format!(
            r##"{HEADER}<asset>{asset}</asset>
            <library_geometries>{}</library_geometries>
            <library_nodes><node id="lib-node"><translate>0 0 5</translate><instance_geometry url="#quad"/></node></library_nodes>
            <library_visual_scenes><visual_scene id="s">{scene_nodes}</visual_scene></library_visual_scenes>
            <scene><instance_visual_scene url="#s"/></scene></COLLADA>"##,
            quad_geometry("quad")
        )
    }

    #[test]
    fn polylist_node_transforms_and_instance_node() {
        let text = doc(
            r#"<unit meter="0.0254" name="inch"/><up_axis>Z_UP</up_axis>"#,
            r##"<node><translate>10 0 0</translate><rotate>0 0 1 90</rotate><scale>2 2 2</scale>
                   <instance_geometry url="#quad"/>
                   <node><matrix>1 0 0 0 0 1 0 0 0 0 1 -1 0 0 0 1</matrix><instance_node url="#lib-node"/></node></node>"##,
        );
        let raw = parse(Path::new("t.dae"), text.as_bytes()).unwrap();
        assert_eq!(raw.declared_unit_m, Some(0.0254));
        assert_eq!(raw.declared_up, Some(UpAxis::Z));
        assert_eq!(raw.mesh.triangles.len(), 4);
        let b = raw.mesh.bounds().unwrap();
        // scale 2, then 90° about z: x ∈ [-2, 0] + 10, y ∈ [0, 2]; the library node sits at z = 2·(5 − 1) = 8.
        for (got, want) in b
            .min
            .iter()
            .zip([8.0, 0.0, 0.0])
            .chain(b.max.iter().zip([10.0, 2.0, 8.0]))
        {
            assert!((got - want).abs() < 1e-5, "{b:?}");
        }
    }

    #[test]
    fn missing_up_axis_is_y_up_by_spec() {
        let text = doc("", r##"<node><instance_geometry url="#quad"/></node>"##);
        let raw = parse(Path::new("t.dae"), text.as_bytes()).unwrap();
        assert_eq!(raw.declared_up, Some(UpAxis::Y));
        assert_eq!(raw.declared_unit_m, None);
    }

    #[test]
    fn mirrored_instance_flips_winding() {
        let text = doc(
            "<up_axis>Z_UP</up_axis>",
            r##"<node><scale>1 -1 1</scale><instance_geometry url="#quad"/></node>"##,
        );
        let raw = parse(Path::new("t.dae"), text.as_bytes()).unwrap();
        assert_eq!(raw.mesh.triangles[0], [0, 2, 1]);
    }

    #[test]
    fn garbage_and_broken_links_name_file_and_line() {
        let e = parse(Path::new("junk.dae"), b"<COLLADA><asset>")
            .unwrap_err()
            .to_string();
        assert!(e.contains("junk.dae") && e.contains("XML"), "{e}");
        let e = parse(Path::new("html.dae"), b"<html></html>")
            .unwrap_err()
            .to_string();
        assert!(e.contains("html.dae") && e.contains("<COLLADA>"), "{e}");
        let text = doc("", "<node>\n<instance_geometry url=\"#nope\"/></node>");
        let e = parse(Path::new("link.dae"), text.as_bytes())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("link.dae") && e.contains("line") && e.contains("\"nope\""),
            "{e}"
        );
        let text = doc("", r##"<node><instance_geometry url="#quad"/></node>"##)
            .replace("0 0 1 0 2 0 3 0", "0 0 1 0 2 0 9 0");
        let e = parse(Path::new("idx.dae"), text.as_bytes())
            .unwrap_err()
            .to_string();
        assert!(e.contains("index 9 out of range"), "{e}");
    }

    #[test]
    fn instance_node_cycle_is_an_error() {
        let text = doc(
            "",
            r##"<node id="loop"><instance_node url="#loop"/></node>"##,
        );
        let e = parse(Path::new("cycle.dae"), text.as_bytes())
            .unwrap_err()
            .to_string();
        assert!(e.contains("cycle"), "{e}");
    }
}

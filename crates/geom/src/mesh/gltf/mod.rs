//! glTF 2.0 reader (`.gltf` with its buffers, and `.glb`): the default scene's
//! triangles, placed by the node transforms.
//!
//! The `gltf` crate (without its `import` feature, which would pull in image
//! decoders) parses and validates the JSON; [`buffers`] finds the bytes (GLB
//! `BIN` chunk, `data:` URIs, files beside the `.gltf`) and [`accessors`] reads
//! accessors with checked ranges. The default scene (or the first, or, with no scenes,
//! every root node) is walked applying each node's matrix or TRS. Only
//! triangle primitives are kept: strips and fans become triangles, points and
//! lines carry no surface. Mirroring transforms flip the winding, as the spec
//! requires. Compressed meshes (Draco, meshopt) are an error that says so.
//!
//! glTF is metres and y-up by spec, so the reader declares both and
//! [`super::read_model`] turns the model z-up.

mod accessors;
mod buffers;

use std::path::Path;

use ::gltf::mesh::Mode;
use ::gltf::{Document, Gltf, Node, Semantic};
use nalgebra::{Matrix4, Quaternion, UnitQuaternion, Vector3, Vector4};

use super::{Mesh, RawMesh};
use crate::io::{Error, Result};
use crate::units::UpAxis;

/// Deeper node nesting than this is taken as a cycle (which validation does not catch).
const MAX_DEPTH: usize = 256;

/// Reads a glTF or GLB file in its own units and axes.
pub fn read(path: &Path) -> Result<RawMesh> {
    super::read_with(path, parse)
}

/// Parses glTF JSON or GLB bytes; external buffers are looked up beside `path`.
pub fn parse(path: &Path, bytes: &[u8]) -> Result<RawMesh> {
    super::refuse_empty(path, bytes, "glTF")?;
    // The `gltf` crate indexes its JSON with unchecked `unwrap`s that
    // validation should make safe; catch a panic anyway so no input brings
    // the daemon down.
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| parse_inner(path, bytes))) {
        Ok(result) => result,
        Err(_) => Err(Error::format(
            path,
            "glTF: the gltf crate panicked on this file (malformed document)",
        )),
    }
}

fn parse_inner(path: &Path, bytes: &[u8]) -> Result<RawMesh> {
    let container = buffers::split(path, bytes)?;
    let gltf = Gltf::from_slice(container.json)
        .map_err(|e| Error::format(path, format!("glTF: invalid JSON document: {e}")))?;
    let doc = &gltf.document;
    for ext in doc.extensions_required() {
        if matches!(
            ext,
            "KHR_draco_mesh_compression" | "EXT_meshopt_compression" | "KHR_meshopt_compression"
        ) {
            return Err(Error::unsupported(
                path,
                format!("glTF: compressed meshes ({ext}) are not supported; export uncompressed"),
            ));
        }
    }
    let data = buffers::load_buffers(path, doc, container.bin)?;
    let mut out = Mesh::default();
    for node in root_nodes(doc) {
        walk(path, &data, node, &Matrix4::identity(), 0, &mut out)?;
    }
    let format = if container.glb {
        "glTF 2.0 binary (GLB)"
    } else {
        "glTF 2.0"
    };
    Ok(RawMesh {
        mesh: out,
        format: format.into(),
        declared_unit_m: Some(1.0),
        declared_up: Some(UpAxis::Y),
    })
}

/// The default scene's nodes, else the first scene's, else all nodes no other node lists as a child.
fn root_nodes(doc: &Document) -> Vec<Node<'_>> {
    if let Some(scene) = doc.default_scene().or_else(|| doc.scenes().next()) {
        return scene.nodes().collect();
    }
    let mut is_child = vec![false; doc.nodes().len()];
    for n in doc.nodes() {
        for c in n.children() {
            is_child[c.index()] = true;
        }
    }
    doc.nodes().filter(|n| !is_child[n.index()]).collect()
}

fn local_transform(node: &Node<'_>) -> Matrix4<f64> {
    match node.transform() {
        ::gltf::scene::Transform::Matrix { matrix } => {
            // glTF matrices are column-major: matrix[column][row].
            let flat: Vec<f64> = matrix.iter().flatten().map(|&v| f64::from(v)).collect();
            Matrix4::from_column_slice(&flat)
        }
        ::gltf::scene::Transform::Decomposed {
            translation: t,
            rotation: r,
            scale: s,
        } => {
            let [t, r, s] = [
                t.map(f64::from).to_vec(),
                r.map(f64::from).to_vec(),
                s.map(f64::from).to_vec(),
            ];
            // glTF stores quaternions as x, y, z, w; normalise in case the writer did not.
            let q = UnitQuaternion::from_quaternion(Quaternion::new(r[3], r[0], r[1], r[2]));
            Matrix4::new_translation(&Vector3::new(t[0], t[1], t[2]))
                * q.to_homogeneous()
                * Matrix4::new_nonuniform_scaling(&Vector3::new(s[0], s[1], s[2]))
        }
    }
}

fn walk(
    path: &Path,
    data: &[Vec<u8>],
    node: Node<'_>,
    parent: &Matrix4<f64>,
    depth: usize,
    out: &mut Mesh,
) -> Result<()> {
    if depth > MAX_DEPTH {
        return Err(Error::format(
            path,
            format!(
                "glTF: node {} nested deeper than {MAX_DEPTH} (a cycle?)",
                node.index()
            ),
        ));
    }
    let world_from_node = parent * local_transform(&node);
    if let Some(mesh) = node.mesh() {
        let flip = world_from_node.fixed_view::<3, 3>(0, 0).determinant() < 0.0;
        for prim in mesh.primitives() {
            let what = format!("mesh {} primitive {}", mesh.index(), prim.index());
            let Some(tris) = primitive_triangles(path, data, &prim, &what, &world_from_node, flip)?
            else {
                continue;
            };
            out.append(&tris);
        }
    }
    for child in node.children() {
        walk(path, data, child, &world_from_node, depth + 1, out)?;
    }
    Ok(())
}

/// A primitive's triangles in world coordinates; `None` for points and lines.
fn primitive_triangles(
    path: &Path,
    data: &[Vec<u8>],
    prim: &::gltf::Primitive<'_>,
    what: &str,
    world_from_mesh: &Matrix4<f64>,
    flip: bool,
) -> Result<Option<Mesh>> {
    let mode = prim.mode();
    if !matches!(
        mode,
        Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
    ) {
        return Ok(None);
    }
    let Some(pos) = prim.get(&Semantic::Positions) else {
        return Err(Error::format(
            path,
            format!("glTF: {what} has no POSITION attribute"),
        ));
    };
    let positions = accessors::read_positions(path, what, &pos, data)?;
    let corners: Vec<u32> = match prim.indices() {
        Some(a) => accessors::read_indices(path, what, &a, data)?,
        None => (0..positions.len() as u32).collect(),
    };
    if let Some(&bad) = corners.iter().find(|&&i| i as usize >= positions.len()) {
        return Err(Error::format(
            path,
            format!(
                "glTF: {what}: index {bad} out of range ({} positions)",
                positions.len()
            ),
        ));
    }
    let mut triangles: Vec<[u32; 3]> = match mode {
        Mode::TriangleStrip => (0..corners.len().saturating_sub(2))
            .map(|k| {
                let (a, b, c) = (corners[k], corners[k + 1], corners[k + 2]);
                // Every second strip triangle is wound the other way round.
                if k % 2 == 0 {
                    [a, b, c]
                } else {
                    [b, a, c]
                }
            })
            .collect(),
        Mode::TriangleFan => (1..corners.len().saturating_sub(1))
            .map(|k| [corners[0], corners[k], corners[k + 1]])
            .collect(),
        _ => corners
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect(),
    };
    if flip {
        for t in &mut triangles {
            t.swap(1, 2);
        }
    }
    let vertices = positions
        .iter()
        .map(|p| {
            let q = world_from_mesh * Vector4::new(p[0], p[1], p[2], 1.0);
            [q.x as f32, q.y as f32, q.z as f32]
        })
        .collect();
    let mut mesh = Mesh {
        vertices,
        triangles,
    };
    mesh.remove_unused_vertices();
    Ok(Some(mesh))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two triangles (a unit quad in the xy plane) as glTF JSON with a base64
    /// buffer: 4 float positions then 6 u16 indices.
    pub(crate) fn quad_gltf(node: &str, mode: u32) -> String {
        let mut bin = Vec::new();
        for p in [[0f32, 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]] {
            for v in p {
                bin.extend_from_slice(&v.to_le_bytes());
            }
        }
        for i in [0u16, 1, 2, 0, 2, 3] {
            bin.extend_from_slice(&i.to_le_bytes());
        }
        let b64 = encode(&bin);
        format!(
            r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
            "nodes":[{node}],
            "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1,"mode":{mode}}}]}}],
            "buffers":[{{"byteLength":{len},"uri":"data:application/octet-stream;base64,{b64}"}}],
            "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":48}},{{"buffer":0,"byteOffset":48,"byteLength":12}}],
            "accessors":[{{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
                         {{"bufferView":1,"componentType":5123,"count":6,"type":"SCALAR"}}]}}"#,
            len = bin.len()
        )
    }

    fn encode(b: &[u8]) -> String {
        const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let mut s = String::new();
        for c in b.chunks(3) {
            let n = (u32::from(c[0]) << 16)
                | (u32::from(*c.get(1).unwrap_or(&0)) << 8)
                | u32::from(*c.get(2).unwrap_or(&0));
            for k in 0..=c.len() {
                s.push(A[((n >> (18 - 6 * k)) & 63) as usize] as char);
            }
        }
        s
    }

    #[test]
    fn trs_node_and_data_uri() {
        // Scale 2, then 90° about z, then move by (10, 0, 0).
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let node = format!(
            r#"{{"mesh":0,"translation":[10,0,0],"rotation":[0,0,{h},{h}],"scale":[2,2,2]}}"#
        );
        let raw = parse(Path::new("q.gltf"), quad_gltf(&node, 4).as_bytes()).unwrap();
        assert_eq!(raw.declared_up, Some(UpAxis::Y));
        assert_eq!(raw.mesh.triangles.len(), 2);
        let b = raw.mesh.bounds().unwrap();
        assert!(
            (b.min[0] - 8.0).abs() < 1e-5
                && (b.max[0] - 10.0).abs() < 1e-5
                && (b.max[1] - 2.0).abs() < 1e-5,
            "{b:?}"
        );
    }

    #[test]
    fn matrix_child_nodes_and_strips() {
        let node = r#"{"children":[1]},{"mesh":0,"matrix":[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,5,1]}"#;
        let raw = parse(Path::new("q.gltf"), quad_gltf(node, 5).as_bytes()).unwrap();
        // Strip 0 1 2 0 2 3 makes four triangles.
        assert_eq!(raw.mesh.triangles.len(), 4);
        assert!((raw.mesh.bounds().unwrap().min[2] - 5.0).abs() < 1e-6);
        let raw = parse(
            Path::new("q.gltf"),
            quad_gltf(r#"{"mesh":0}"#, 1).as_bytes(),
        )
        .unwrap();
        assert!(raw.mesh.triangles.is_empty(), "lines carry no triangles");
    }

    #[test]
    fn glb_container_and_errors() {
        let json = quad_gltf(r#"{"mesh":0}"#, 4);
        let mut padded = json.into_bytes();
        while !padded.len().is_multiple_of(4) {
            padded.push(b' ');
        }
        let mut glb = b"glTF".to_vec();
        glb.extend_from_slice(&2u32.to_le_bytes());
        glb.extend_from_slice(&((20 + padded.len()) as u32).to_le_bytes());
        glb.extend_from_slice(&(padded.len() as u32).to_le_bytes());
        glb.extend_from_slice(&0x4E4F_534Au32.to_le_bytes());
        glb.extend_from_slice(&padded);
        let raw = parse(Path::new("q.glb"), &glb).unwrap();
        assert_eq!(raw.format, "glTF 2.0 binary (GLB)");
        assert_eq!(raw.mesh.triangles.len(), 2);

        let e = parse(Path::new("cut.glb"), &glb[..glb.len() - 10])
            .unwrap_err()
            .to_string();
        assert!(e.contains("cut.glb") && e.contains("truncated"), "{e}");
        let e = parse(Path::new("junk.gltf"), b"{\"asset\": ")
            .unwrap_err()
            .to_string();
        assert!(e.contains("junk.gltf") && e.contains("JSON"), "{e}");
        let short = quad_gltf(r#"{"mesh":0}"#, 4).replace(r#""count":6"#, r#""count":60"#);
        let e = parse(Path::new("short.gltf"), short.as_bytes())
            .unwrap_err()
            .to_string();
        assert!(e.contains("short.gltf") && e.contains("do not fit"), "{e}");
    }
}

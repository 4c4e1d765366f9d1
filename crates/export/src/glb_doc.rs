//! The glTF document of a GLB export and its container: buffers, accessors,
//! meshes, nodes and materials built from `gltf-json`'s types (the glTF schema as
//! Rust, so every field has the schema's name and type), and the GLB framing (a
//! 12-byte header, the JSON chunk, the binary chunk). Like the format, the JSON
//! stores matrices, rotations and colours as 32-bit floats. What goes in is
//! decided by `glb`; this module knows nothing of layouts.

use std::collections::BTreeMap;

use gltf_json as json;
use json::accessor::{ComponentType, Type};
use json::buffer::Target;
use json::material::{AlphaMode, PbrBaseColorFactor, StrengthFactor};
use json::mesh::{Mode, Semantic};
use json::validation::{Checked, USize64};

/// A node of the document.
pub(crate) type NodeIndex = json::Index<json::Node>;

/// Triangles of one shape, model frame.
pub(crate) struct Shape {
    pub(crate) vertices: Vec<[f32; 3]>,
    pub(crate) triangles: Vec<[u32; 3]>,
}

/// Positions and indices of one shape.
pub(crate) type Accessors = (json::Index<json::Accessor>, json::Index<json::Accessor>);

/// Why the GLB could not be assembled.
#[derive(Debug, thiserror::Error)]
pub(crate) enum GlbError {
    #[error("{0} bytes is more than GLB can hold")]
    TooLarge(usize),
    #[error(transparent)]
    Json(#[from] serde_json::Error),
}

/// The glTF document being built (through `gltf-json`'s types) and its binary chunk.
#[derive(Default)]
pub(crate) struct Builder {
    root: json::Root,
    bin: Vec<u8>,
    /// Shape key → accessor pair (positions, indices).
    pub(crate) shapes: BTreeMap<String, Accessors>,
    /// (position accessor, material) → mesh.
    mesh_of: BTreeMap<(usize, usize), json::Index<json::Mesh>>,
}

impl Builder {
    fn add_view(&mut self, bytes: &[u8], target: Target) -> json::Index<json::buffer::View> {
        pad_to_four(&mut self.bin, 0);
        let view = json::buffer::View {
            buffer: json::Index::new(0),
            byte_length: USize64::from(bytes.len()),
            byte_offset: Some(USize64::from(self.bin.len())),
            byte_stride: None,
            name: None,
            target: Some(Checked::Valid(target)),
            extensions: None,
            extras: None,
        };
        self.bin.extend_from_slice(bytes);
        self.root.push(view)
    }

    pub(crate) fn add_accessors(&mut self, s: &Shape) -> Accessors {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        let mut pos = Vec::with_capacity(12 * s.vertices.len());
        for v in &s.vertices {
            for k in 0..3 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
                pos.extend_from_slice(&v[k].to_le_bytes());
            }
        }
        let idx: Vec<u8> = s
            .triangles
            .iter()
            .flatten()
            .flat_map(|i| i.to_le_bytes())
            .collect();
        let pv = self.add_view(&pos, Target::ArrayBuffer);
        let positions = self.root.push(accessor(
            pv,
            s.vertices.len(),
            ComponentType::F32,
            Type::Vec3,
            Some((lo, hi)),
        ));
        let iv = self.add_view(&idx, Target::ElementArrayBuffer);
        let indices = self.root.push(accessor(
            iv,
            3 * s.triangles.len(),
            ComponentType::U32,
            Type::Scalar,
            None,
        ));
        (positions, indices)
    }

    pub(crate) fn add_shape(&mut self, key: String, s: &Shape) -> Accessors {
        let a = self.add_accessors(s);
        self.shapes.insert(key, a);
        a
    }

    /// A node of the site: `world_from_model` as its matrix, `extras` beside it and,
    /// with a shape, its mesh in material `(…, material)` (one mesh per shape and material).
    pub(crate) fn add_node(
        &mut self,
        name: &str,
        mesh_name: &str,
        world_from_model: &[[f64; 4]; 4],
        extras: &serde_json::Value,
        shape: Option<(Accessors, usize)>,
    ) -> Result<NodeIndex, serde_json::Error> {
        let extras = serde_json::value::to_raw_value(extras)?;
        let mesh = shape.map(|(a, material)| {
            let key = (a.0.value(), material);
            match self.mesh_of.get(&key) {
                Some(&m) => m,
                None => {
                    let m = self.root.push(mesh_of(mesh_name, a, material));
                    self.mesh_of.insert(key, m);
                    m
                }
            }
        });
        Ok(self.root.push(json::Node {
            name: Some(name.to_string()),
            matrix: Some(column_major(world_from_model).map(|v| v as f32)),
            mesh,
            extras: Some(extras),
            ..json::Node::default()
        }))
    }

    /// The `floor` node with its own mesh in `material`.
    pub(crate) fn add_floor(&mut self, accessors: Accessors, material: usize) -> NodeIndex {
        let mesh = self.root.push(mesh_of("floor", accessors, material));
        self.root.push(json::Node {
            name: Some("floor".into()),
            mesh: Some(mesh),
            ..json::Node::default()
        })
    }

    /// The GLB bytes: the `site` root over `children` (z-up turned y-up), and the
    /// `materials` (name, sRGB hex, opacity) in order.
    pub(crate) fn finish(
        mut self,
        children: Vec<NodeIndex>,
        materials: &[(&str, &str, f64)],
    ) -> Result<Vec<u8>, GlbError> {
        let h = std::f32::consts::FRAC_1_SQRT_2;
        let site = self.root.push(json::Node {
            name: Some("site".into()),
            rotation: Some(json::scene::UnitQuaternion([-h, 0.0, 0.0, h])),
            children: Some(children),
            ..json::Node::default()
        });
        let scene = self.root.push(json::Scene {
            name: Some("layout".into()),
            nodes: vec![site],
            extensions: None,
            extras: None,
        });
        self.root.scene = Some(scene);
        self.root.asset = json::Asset {
            generator: Some(concat!("scan2twin ", env!("CARGO_PKG_VERSION")).into()),
            ..json::Asset::default()
        };
        for &(name, hex, alpha) in materials {
            self.root.push(material(name, hex, alpha));
        }
        pad_to_four(&mut self.bin, 0);
        if self.bin.is_empty() {
            self.root.meshes.clear();
        } else {
            self.root.push(json::Buffer {
                byte_length: USize64::from(self.bin.len()),
                name: None,
                uri: None,
                extensions: None,
                extras: None,
            });
        }
        let mut text = json::serialize::to_vec(&self.root)?;
        pad_to_four(&mut text, b' ');
        container(&text, &self.bin)
    }
}

/// Appends `fill` until `bytes` is a whole number of 4-byte words (GLB chunks are aligned).
fn pad_to_four(bytes: &mut Vec<u8>, fill: u8) {
    while !bytes.len().is_multiple_of(4) {
        bytes.push(fill);
    }
}

/// The GLB container: a 12-byte header, the JSON chunk and (when there is one) the binary chunk.
fn container(text: &[u8], bin: &[u8]) -> Result<Vec<u8>, GlbError> {
    let bin_chunk = if bin.is_empty() { 0 } else { 8 + bin.len() };
    let total = 12 + 8 + text.len() + bin_chunk;
    let total = u32::try_from(total).map_err(|_| GlbError::TooLarge(total))?;
    let mut out = Vec::with_capacity(total as usize);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total.to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(text);
    if !bin.is_empty() {
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(bin);
    }
    Ok(out)
}

/// An accessor of `count` elements in `view`, with the bounds glTF requires of positions.
fn accessor(
    view: json::Index<json::buffer::View>,
    count: usize,
    component: ComponentType,
    kind: Type,
    bounds: Option<([f32; 3], [f32; 3])>,
) -> json::Accessor {
    json::Accessor {
        buffer_view: Some(view),
        byte_offset: None,
        count: USize64::from(count),
        component_type: Checked::Valid(json::accessor::GenericComponentType(component)),
        extensions: None,
        extras: None,
        type_: Checked::Valid(kind),
        min: bounds.map(|(lo, _)| serde_json::json!(lo)),
        max: bounds.map(|(_, hi)| serde_json::json!(hi)),
        name: None,
        normalized: false,
        sparse: None,
    }
}

/// A mesh of one triangle primitive.
fn mesh_of(name: &str, (positions, indices): Accessors, material: usize) -> json::Mesh {
    json::Mesh {
        extensions: None,
        extras: None,
        name: Some(name.to_string()),
        primitives: vec![json::mesh::Primitive {
            attributes: BTreeMap::from([(Checked::Valid(Semantic::Positions), positions)]),
            extensions: None,
            extras: None,
            indices: Some(indices),
            material: Some(json::Index::new(material as u32)),
            mode: Checked::Valid(Mode::Triangles),
            targets: None,
        }],
        weights: None,
    }
}

fn material(name: &str, hex: &str, alpha: f64) -> json::Material {
    let [r, g, b] = super::svg_draw::rgb(hex).map(|c| srgb_to_linear(c as f64 / 255.0) as f32);
    json::Material {
        name: Some(name.to_string()),
        double_sided: true,
        alpha_mode: Checked::Valid(if alpha < 1.0 {
            AlphaMode::Blend
        } else {
            AlphaMode::Opaque
        }),
        pbr_metallic_roughness: json::material::PbrMetallicRoughness {
            base_color_factor: PbrBaseColorFactor([r, g, b, alpha as f32]),
            metallic_factor: StrengthFactor(0.0),
            roughness_factor: StrengthFactor(0.8),
            ..Default::default()
        },
        ..Default::default()
    }
}

fn srgb_to_linear(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// glTF matrices are column-major.
pub(crate) fn column_major(rows: &[[f64; 4]; 4]) -> [f64; 16] {
    let mut m = [0.0; 16];
    for (c, col) in m.chunks_mut(4).enumerate() {
        for (r, v) in col.iter_mut().enumerate() {
            *v = rows[r][c];
        }
    }
    m
}

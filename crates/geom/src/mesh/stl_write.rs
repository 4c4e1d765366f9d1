//! A binary STL writer, for generated models and exports.

use std::io::Write;
use std::path::Path;

use super::Mesh;
use crate::io::{Error, Result};

/// Writes `mesh` as binary STL (facet normals from the winding). Deterministic bytes.
pub fn write_stl(path: &Path, mesh: &Mesh) -> Result<()> {
    let buf = stl_bytes(mesh, "scan2twin binary STL");
    let mut file = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
    file.write_all(&buf).map_err(|e| Error::io(path, e))
}

/// Binary STL bytes: an 80-byte header starting with `header`, the count, 50
/// bytes per triangle (facet normal from the winding, 3 vertices, 0). Triangles
/// whose indices point past the vertices are left out.
pub fn stl_bytes(mesh: &Mesh, header: &str) -> Vec<u8> {
    let mut out = Vec::with_capacity(84 + 50 * mesh.triangles.len());
    let mut head = [0u8; 80];
    let text = header.as_bytes();
    let n = text.len().min(80);
    head[..n].copy_from_slice(&text[..n]);
    out.extend_from_slice(&head);
    let valid: Vec<&[u32; 3]> = mesh
        .triangles
        .iter()
        .filter(|t| t.iter().all(|&i| (i as usize) < mesh.vertices.len()))
        .collect();
    out.extend_from_slice(&(valid.len() as u32).to_le_bytes());
    for t in valid {
        let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let n = if len > 0.0 {
            n.map(|x| x / len)
        } else {
            [0.0; 3]
        };
        for x in n.iter().chain(&a).chain(&b).chain(&c) {
            out.extend_from_slice(&x.to_le_bytes());
        }
        out.extend_from_slice(&[0, 0]);
    }
    out
}

//! A thumbnail per model: a real render of its mesh, made at import.
//!
//! A small software rasteriser: an orthographic view from the front right and
//! above (azimuth −50°, elevation 30°, z up), the model fitted into the picture,
//! triangles filled through a z-buffer and shaded two-sided Lambert (a key light
//! from the upper left plus ambient), depth edges drawn dark so parts stand out,
//! rendered at twice the size and averaged down (anti-aliasing). Point-cloud
//! models are drawn as depth-tested dots coloured by height. The result is a
//! [`THUMBNAIL_PX`]² opaque PNG; the same model gives the same bytes.

use resvg::tiny_skia;

use scan2twin_geom::mesh::{Mesh, ModelShape};

/// Width and height of a thumbnail, pixels.
pub const THUMBNAIL_PX: u32 = 256;
/// Supersampling factor per axis.
const SUPERSAMPLE: u32 = 2;
const BACKGROUND: [f32; 3] = [0.957, 0.965, 0.973];
const BASE: [f32; 3] = [0.30, 0.47, 0.66];
const AZIMUTH_DEG: f64 = -50.0;
const ELEVATION_DEG: f64 = 30.0;
/// Share of the picture left free around the model.
const MARGIN: f64 = 0.08;

/// Why no thumbnail could be made.
#[derive(Debug, thiserror::Error)]
pub enum ThumbnailError {
    #[error("the model has no finite geometry to draw")]
    Empty,
    #[error("encoding the PNG failed: {0}")]
    Encode(String),
}

/// The view: an orthonormal camera frame.
struct View {
    right: [f64; 3],
    up: [f64; 3],
    /// From the camera into the scene.
    forward: [f64; 3],
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn normalise(a: [f64; 3]) -> [f64; 3] {
    let n = dot(a, a).sqrt();
    if n > 0.0 {
        a.map(|c| c / n)
    } else {
        a
    }
}

impl View {
    fn new() -> View {
        let (az, el) = (AZIMUTH_DEG.to_radians(), ELEVATION_DEG.to_radians());
        let eye = [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()];
        let forward = eye.map(|c| -c);
        let right = normalise(cross(forward, [0.0, 0.0, 1.0]));
        let up = cross(right, forward);
        View { right, up, forward }
    }

    /// (u, v, depth) of a point.
    fn project(&self, p: [f64; 3]) -> [f64; 3] {
        [dot(p, self.right), dot(p, self.up), dot(p, self.forward)]
    }
}

/// An image being drawn: colour and depth per pixel.
struct Canvas {
    size: usize,
    colour: Vec<[f32; 3]>,
    depth: Vec<f64>,
}

impl Canvas {
    fn new(size: usize) -> Canvas {
        Canvas {
            size,
            colour: vec![BACKGROUND; size * size],
            depth: vec![f64::INFINITY; size * size],
        }
    }

    fn plot(&mut self, x: usize, y: usize, depth: f64, colour: [f32; 3]) {
        let i = y * self.size + x;
        if depth < self.depth[i] {
            self.depth[i] = depth;
            self.colour[i] = colour;
        }
    }
}

/// Maps projected (u, v) into pixel coordinates (y down), fitting `points`.
struct Fit {
    min: [f64; 2],
    scale: f64,
    offset: [f64; 2],
}

impl Fit {
    fn of(projected: &[[f64; 3]], size: f64) -> Option<Fit> {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for p in projected.iter().filter(|p| p.iter().all(|c| c.is_finite())) {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        if !(lo[0].is_finite() && lo[1].is_finite()) {
            return None;
        }
        let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-9);
        let scale = size * (1.0 - 2.0 * MARGIN) / span;
        let offset = [
            0.5 * (size - (hi[0] - lo[0]) * scale),
            0.5 * (size - (hi[1] - lo[1]) * scale),
        ];
        Some(Fit {
            min: lo,
            scale,
            offset,
        })
    }

    fn pixel(&self, p: [f64; 3], size: f64) -> [f64; 3] {
        let x = self.offset[0] + (p[0] - self.min[0]) * self.scale;
        let y = size - (self.offset[1] + (p[1] - self.min[1]) * self.scale);
        [x, y, p[2]]
    }
}

/// The thumbnail of a model shape, PNG bytes.
pub fn render_png(shape: &ModelShape) -> Result<Vec<u8>, ThumbnailError> {
    let size = (THUMBNAIL_PX * SUPERSAMPLE) as usize;
    let view = View::new();
    let mut canvas = Canvas::new(size);
    match shape {
        ModelShape::Mesh(mesh) => draw_mesh(&mut canvas, &view, mesh)?,
        ModelShape::Points(cloud) => {
            let pts: Vec<[f64; 3]> = cloud
                .points
                .iter()
                .map(|p| [p[0] as f64, p[1] as f64, p[2] as f64])
                .collect();
            draw_points(&mut canvas, &view, &pts)?
        }
    }
    outline(&mut canvas);
    encode(&downsample(&canvas))
}

fn draw_mesh(canvas: &mut Canvas, view: &View, mesh: &Mesh) -> Result<(), ThumbnailError> {
    let world: Vec<[f64; 3]> = mesh
        .vertices
        .iter()
        .map(|v| [v[0] as f64, v[1] as f64, v[2] as f64])
        .collect();
    let projected: Vec<[f64; 3]> = world.iter().map(|p| view.project(*p)).collect();
    let sizef = canvas.size as f64;
    let fit = Fit::of(&projected, sizef).ok_or(ThumbnailError::Empty)?;
    let px: Vec<[f64; 3]> = projected.iter().map(|p| fit.pixel(*p, sizef)).collect();
    let light = normalise([
        -0.45 * view.right[0] + 0.6 * view.up[0] - 0.65 * view.forward[0],
        -0.45 * view.right[1] + 0.6 * view.up[1] - 0.65 * view.forward[1],
        -0.45 * view.right[2] + 0.6 * view.up[2] - 0.65 * view.forward[2],
    ]);
    let mut drawn = 0usize;
    for t in &mesh.triangles {
        let Some(idx) = t
            .iter()
            .all(|&i| (i as usize) < world.len())
            .then(|| t.map(|i| i as usize))
        else {
            continue;
        };
        let [a, b, c] = idx.map(|i| world[i]);
        let n = normalise(cross(
            [b[0] - a[0], b[1] - a[1], b[2] - a[2]],
            [c[0] - a[0], c[1] - a[1], c[2] - a[2]],
        ));
        if !n.iter().all(|v| v.is_finite()) || dot(n, n) < 0.5 {
            continue; // degenerate
        }
        let lambert = dot(n, light).abs() as f32;
        // Faces seen edge-on get a little darker, so silhouettes read.
        let facing = dot(n, view.forward).abs() as f32;
        let shade = 0.28 + 0.62 * lambert + 0.10 * facing;
        let colour = BASE.map(|c| (c * shade + 0.12 * shade * shade).min(1.0));
        fill_triangle(canvas, idx.map(|i| px[i]), colour);
        drawn += 1;
    }
    if drawn == 0 {
        return Err(ThumbnailError::Empty);
    }
    Ok(())
}

/// Fills one triangle (pixel coordinates, depth) through the z-buffer.
fn fill_triangle(canvas: &mut Canvas, p: [[f64; 3]; 3], colour: [f32; 3]) {
    let area =
        (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]);
    if !area.is_finite() || area.abs() < 1e-12 {
        return;
    }
    let max = (canvas.size - 1) as f64;
    let x0 = p
        .iter()
        .map(|q| q[0])
        .fold(f64::INFINITY, f64::min)
        .floor()
        .clamp(0.0, max) as usize;
    let x1 = p
        .iter()
        .map(|q| q[0])
        .fold(f64::NEG_INFINITY, f64::max)
        .ceil()
        .clamp(0.0, max) as usize;
    let y0 = p
        .iter()
        .map(|q| q[1])
        .fold(f64::INFINITY, f64::min)
        .floor()
        .clamp(0.0, max) as usize;
    let y1 = p
        .iter()
        .map(|q| q[1])
        .fold(f64::NEG_INFINITY, f64::max)
        .ceil()
        .clamp(0.0, max) as usize;
    let edge = |a: [f64; 3], b: [f64; 3], x: f64, y: f64| {
        (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0])
    };
    for y in y0..=y1 {
        for x in x0..=x1 {
            let (fx, fy) = (x as f64 + 0.5, y as f64 + 0.5);
            let w0 = edge(p[1], p[2], fx, fy) / area;
            let w1 = edge(p[2], p[0], fx, fy) / area;
            let w2 = edge(p[0], p[1], fx, fy) / area;
            if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                continue;
            }
            let depth = w0 * p[0][2] + w1 * p[1][2] + w2 * p[2][2];
            canvas.plot(x, y, depth, colour);
        }
    }
}

fn draw_points(canvas: &mut Canvas, view: &View, pts: &[[f64; 3]]) -> Result<(), ThumbnailError> {
    let projected: Vec<[f64; 3]> = pts.iter().map(|p| view.project(*p)).collect();
    let sizef = canvas.size as f64;
    let fit = Fit::of(&projected, sizef).ok_or(ThumbnailError::Empty)?;
    let (zlo, zhi) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p[2]), hi.max(p[2]))
        });
    let span = (zhi - zlo).max(1e-9);
    let max = canvas.size as i64 - 1;
    for (p, q) in pts.iter().zip(&projected) {
        if !q.iter().all(|c| c.is_finite()) {
            continue;
        }
        let [x, y, d] = fit.pixel(*q, sizef);
        let h = ((p[2] - zlo) / span) as f32;
        let colour = [0.20 + 0.6 * h, 0.45, 0.75 - 0.5 * h];
        for dy in 0..2 {
            for dx in 0..2 {
                let (xi, yi) = (x as i64 + dx, y as i64 + dy);
                if (0..=max).contains(&xi) && (0..=max).contains(&yi) {
                    canvas.plot(xi as usize, yi as usize, d, colour);
                }
            }
        }
    }
    Ok(())
}

/// Darkens pixels at depth jumps (silhouettes and creases between parts).
fn outline(canvas: &mut Canvas) {
    let finite: Vec<f64> = canvas
        .depth
        .iter()
        .copied()
        .filter(|d| d.is_finite())
        .collect();
    let (lo, hi) = finite
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), d| {
            (a.min(*d), b.max(*d))
        });
    let jump = 0.04 * (hi - lo).max(1e-9);
    let n = canvas.size;
    let depth = canvas.depth.clone();
    for y in 1..n - 1 {
        for x in 1..n - 1 {
            let d = depth[y * n + x];
            if !d.is_finite() {
                continue;
            }
            let edge = [(x - 1, y), (x + 1, y), (x, y - 1), (x, y + 1)]
                .iter()
                .any(|&(u, v)| {
                    let e = depth[v * n + u];
                    !e.is_finite() || e - d > jump
                });
            if edge {
                let c = &mut canvas.colour[y * n + x];
                *c = c.map(|v| v * 0.35);
            }
        }
    }
}

/// Averages SUPERSAMPLE² blocks into the final RGBA picture.
fn downsample(canvas: &Canvas) -> Vec<u8> {
    let out = THUMBNAIL_PX as usize;
    let k = SUPERSAMPLE as usize;
    let mut rgba = Vec::with_capacity(out * out * 4);
    for y in 0..out {
        for x in 0..out {
            let mut sum = [0f32; 3];
            for dy in 0..k {
                for dx in 0..k {
                    let c = canvas.colour[(y * k + dy) * canvas.size + x * k + dx];
                    for i in 0..3 {
                        sum[i] += c[i];
                    }
                }
            }
            for s in sum {
                rgba.push((s / (k * k) as f32 * 255.0).round().clamp(0.0, 255.0) as u8);
            }
            rgba.push(255);
        }
    }
    rgba
}

fn encode(rgba: &[u8]) -> Result<Vec<u8>, ThumbnailError> {
    let size = tiny_skia::IntSize::from_wh(THUMBNAIL_PX, THUMBNAIL_PX)
        .ok_or_else(|| ThumbnailError::Encode("bad picture size".into()))?;
    let pixmap = tiny_skia::Pixmap::from_vec(rgba.to_vec(), size)
        .ok_or_else(|| ThumbnailError::Encode("pixel buffer of the wrong length".into()))?;
    pixmap
        .encode_png()
        .map_err(|e| ThumbnailError::Encode(e.to_string()))
}

impl super::Library {
    /// The stored thumbnail (PNG) of a model; `None` when none was rendered.
    pub fn thumbnail<'a>(
        &self,
        key: impl Into<super::ModelKey<'a>>,
    ) -> super::Result<Option<Vec<u8>>> {
        let id = self.get(key)?.id;
        let row = self.read(|c| {
            Ok(c.query_opt(
                "SELECT png FROM thumbnails WHERE model_id = ?1",
                crate::sql::args![id],
            )?)
        })?;
        Ok(row.map(|r| r.opt_blob(0)).transpose()?.flatten())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_renders_as_a_shaded_shape_on_the_background() {
        let mesh = scan2twin_geom::mesh::primitives::corner_box([2.0, 1.0, 1.0]);
        let png = render_png(&ModelShape::Mesh(mesh.clone())).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        assert_eq!(
            render_png(&ModelShape::Mesh(mesh)).unwrap(),
            png,
            "deterministic"
        );
        let pixmap = tiny_skia::Pixmap::decode_png(&png).unwrap();
        assert_eq!(
            (pixmap.width(), pixmap.height()),
            (THUMBNAIL_PX, THUMBNAIL_PX)
        );
        let px = pixmap.pixels();
        let centre = px[(128 * 256 + 128) as usize];
        let corner = px[0];
        assert_eq!(corner.red(), (BACKGROUND[0] * 255.0).round() as u8);
        assert!(
            centre.blue() > centre.red(),
            "the model is drawn in blue at the centre"
        );
        // Three visible faces: more than two distinct shades in the picture.
        let mut shades: Vec<u8> = px.iter().map(|p| p.blue()).collect();
        shades.sort();
        shades.dedup();
        assert!(shades.len() > 3, "{shades:?}");
        assert!(matches!(
            render_png(&ModelShape::Mesh(Mesh::default())),
            Err(ThumbnailError::Empty)
        ));
    }
}

//! `scan2twin info FILE [--json]`: what a scan or model file holds.

use std::path::{Path, PathBuf};

use anyhow::Result;
use serde::Serialize;

use scan2twin::cloud::Aabb;
use scan2twin::io::{self, CloudFormat};
use scan2twin::mesh::{self, ImportOptions, ModelShape};
use scan2twin::units::LengthUnit;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A scan (PLY, PCD, XYZ/PTS/TXT/CSV, LAS/LAZ, E57) or model (STL, OBJ, PLY, glTF/GLB, STEP, DAE).
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// What `info` reports, in a fixed field order.
#[derive(Debug, Serialize)]
struct Report {
    file: String,
    kind: &'static str,
    format: String,
    /// The unit of every length reported (always metres: models are converted).
    units: &'static str,
    /// A model's own length unit, as declared by the file (else metres).
    #[serde(skip_serializing_if = "Option::is_none")]
    file_unit: Option<String>,
    /// Points kept (finite, valid).
    points: usize,
    /// Records in the file, including invalid ones that were dropped.
    #[serde(skip_serializing_if = "Option::is_none")]
    records: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    triangles: Option<usize>,
    fields: Vec<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    bounds: Option<Aabb>,
    #[serde(skip_serializing_if = "Option::is_none")]
    extent: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    sensor_origins: Vec<[f64; 3]>,
}

fn is_mesh_extension(path: &Path) -> bool {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    matches!(
        ext.as_str(),
        "stl" | "obj" | "gltf" | "glb" | "step" | "stp" | "dae"
    )
}

fn report(path: &Path) -> Result<Report> {
    io::check_input_file(path)?;
    let file = std::fs::canonicalize(path)
        .unwrap_or_else(|_| path.to_path_buf())
        .display()
        .to_string();
    if is_mesh_extension(path) {
        let model = mesh::read_model(path, &ImportOptions::default())?;
        return Ok(match model.shape {
            ModelShape::Mesh(m) => Report {
                file,
                kind: "model",
                format: model.format.clone(),
                units: "m",
                file_unit: Some(LengthUnit::label(model.unit_m)),
                points: m.vertices.len(),
                records: None,
                triangles: Some(m.triangles.len()),
                fields: vec!["x".into(), "y".into(), "z".into()],
                bounds: m.bounds(),
                extent: m.bounds().map(|b| b.extent()),
                sensor_origins: vec![],
            },
            ModelShape::Points(c) => Report {
                file,
                kind: "model",
                format: model.format.clone(),
                units: "m",
                file_unit: Some(LengthUnit::label(model.unit_m)),
                points: c.len(),
                records: None,
                triangles: None,
                fields: c.attribute_names().iter().map(|s| s.to_string()).collect(),
                bounds: c.bounds(),
                extent: c.bounds().map(|b| b.extent()),
                sensor_origins: vec![],
            },
        });
    }
    let (loaded, triangles) = if CloudFormat::from_extension(path) == Some(CloudFormat::Ply) {
        let ply = io::ply::read(path)?;
        (ply.file, ply.faces.map(|f| f.len()))
    } else {
        (io::read_cloud(path)?, None)
    };
    let bounds = loaded.cloud.bounds();
    Ok(Report {
        file,
        kind: if triangles.is_some() { "model" } else { "scan" },
        format: loaded.format,
        units: "m",
        file_unit: None,
        points: loaded.cloud.len(),
        records: Some(loaded.records),
        triangles,
        fields: loaded.fields,
        bounds,
        extent: bounds.map(|b| b.extent()),
        sensor_origins: loaded
            .cloud
            .sensor_origins
            .iter()
            .map(|s| s.position)
            .collect(),
    })
}

pub fn run(args: &Args) -> Result<()> {
    let r = report(&args.file)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
        return Ok(());
    }
    println!("file:       {}", r.file);
    println!("kind:       {}", r.kind);
    println!("format:     {}", r.format);
    match &r.file_unit {
        Some(u) if u != r.units => println!("units:      {} (the file's {u}, converted)", r.units),
        Some(_) => println!("units:      {}", r.units),
        // Scans are read as they are: their numbers are taken as metres.
        None if r.format.starts_with("LAS") || r.format.starts_with("LAZ") => println!(
            "units:      {} (the file's CRS units, taken as metres; scans are not converted)",
            r.units
        ),
        None => println!(
            "units:      {} (the file's numbers, taken as metres; scans are not converted)",
            r.units
        ),
    }
    match r.records {
        Some(n) if n != r.points as u64 => println!(
            "points:     {} ({} records, {} invalid dropped)",
            r.points,
            n,
            n - r.points as u64
        ),
        _ => println!("points:     {}", r.points),
    }
    if let Some(t) = r.triangles {
        println!("triangles:  {t}");
    }
    println!("fields:     {}", r.fields.join(" "));
    if let (Some(b), Some(e)) = (r.bounds, r.extent) {
        println!(
            "extent:     {:.4} × {:.4} × {:.4} {}",
            e[0], e[1], e[2], r.units
        );
        println!(
            "bounds:     [{:.4}, {:.4}, {:.4}] – [{:.4}, {:.4}, {:.4}]",
            b.min[0], b.min[1], b.min[2], b.max[0], b.max[1], b.max[2]
        );
    } else {
        println!("extent:     (no points)");
    }
    for (i, s) in r.sensor_origins.iter().enumerate() {
        println!(
            "station {}:  [{:.4}, {:.4}, {:.4}]",
            i + 1,
            s[0],
            s[1],
            s[2]
        );
    }
    Ok(())
}

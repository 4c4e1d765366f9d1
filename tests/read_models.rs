//! Every model file in `tests/data/MANIFEST.md` reads through
//! `scan2twin::mesh::read_model` with the listed triangle count and extents.
//!
//! The expected figures are copied from MANIFEST.md's Models table. Its DAE
//! extents are the object as Gazebo simulates it, i.e. including the SDF
//! `<scale>` of the model's `.sdf`, which is not part of the `.dae`. For the
//! three models with such a scale (box_pallet 0.01, dumpster 1.5, euro_pallet
//! 0.1) the test multiplies the scale into the extents read from the DAE; the
//! reader itself must not (and does not) know about SDF files.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::Path;

use scan2twin::mesh::{read_model, ImportOptions, Mesh, ModelFile, ModelShape};
use scan2twin::units::{LengthUnit, UpAxis};

/// (path under `models/`, triangles, extents in metres, Gazebo SDF scale not in the file).
const MODELS: &[(&str, usize, [f64; 3], f64)] = &[
    ("ariac/conveyor_belt.dae", 1532, [0.795, 9.0, 0.922], 1.0),
    ("ariac/conveyor_belt.stl", 1532, [0.795, 9.0, 0.922], 1.0),
    ("ariac/disposal_bin.stl", 1376, [0.733, 0.871, 0.482], 1.0),
    ("ariac/kit_tray_table.stl", 774, [1.36, 0.925, 0.73], 1.0),
    ("ariac/assembly_table.stl", 204, [1.0, 1.16, 1.0], 1.0),
    ("ariac/parts_bin.stl", 196, [0.668, 0.668, 0.791], 1.0),
    ("ariac/workcell_shelf.dae", 312, [4.02, 2.53, 2.88], 1.0),
    ("ariac/workcell_shelf.stl", 312, [4.02, 2.53, 2.88], 1.0),
    ("ariac/box_pallet.dae", 25320, [2.1, 1.51, 1.33], 0.01),
    ("ariac/box_pallet.stl", 25320, [2.1, 1.51, 1.33], 1.0),
    ("ariac/agv.dae", 624, [0.673, 1.17, 1.21], 1.0),
    ("ariac/agv.stl", 624, [0.673, 1.17, 1.21], 1.0),
    ("gazebo/control_console.dae", 1576, [1.84, 1.0, 2.63], 1.0),
    ("gazebo/control_console.stl", 1576, [1.84, 1.0, 2.63], 1.0),
    ("gazebo/dumpster.dae", 382, [2.51, 1.54, 1.77], 1.5),
    ("gazebo/dumpster.stl", 382, [2.51, 1.54, 1.77], 1.0),
    ("gazebo/euro_pallet.dae", 260, [0.795, 1.2, 0.144], 0.1),
    ("gazebo/euro_pallet.stl", 260, [0.795, 1.2, 0.144], 1.0),
    ("gazebo/grey_tote.dae", 4972, [0.679, 0.413, 0.311], 1.0),
    ("gazebo/grey_tote.stl", 4972, [0.679, 0.413, 0.311], 1.0),
    ("gazebo/trash_can.dae", 5764, [0.565, 0.638, 0.737], 1.0),
    ("gazebo/trash_can.stl", 5764, [0.565, 0.638, 0.737], 1.0),
    ("gazebo/warehouse_robot.dae", 624, [0.673, 1.17, 1.41], 1.0),
    ("gazebo/warehouse_robot.stl", 624, [0.673, 1.17, 1.41], 1.0),
    (
        "gazebo/bin_4_dropping_task.dae",
        1666,
        [0.9, 0.609, 0.566],
        1.0,
    ),
    (
        "gazebo/bin_4_dropping_task.stl",
        1666,
        [0.9, 0.609, 0.566],
        1.0,
    ),
    ("gazebo/jersey_barrier.dae", 432, [4.07, 0.813, 1.14], 1.0),
    ("gazebo/jersey_barrier.stl", 432, [4.07, 0.813, 1.14], 1.0),
    ("gazebo/cafe_table.dae", 68, [0.914, 0.914, 0.775], 1.0),
    ("gazebo/cafe_table.stl", 68, [0.914, 0.914, 0.775], 1.0),
    ("aws_warehouse/Bucket_01.DAE", 144, [0.941, 1.22, 1.4], 1.0),
    ("aws_warehouse/Bucket_01.stl", 144, [0.941, 1.22, 1.4], 1.0),
    (
        "aws_warehouse/ClutteringA_01.DAE",
        292,
        [2.15, 1.98, 1.06],
        1.0,
    ),
    (
        "aws_warehouse/ClutteringA_01.stl",
        292,
        [2.15, 1.98, 1.06],
        1.0,
    ),
    (
        "aws_warehouse/ClutteringD_01.DAE",
        224,
        [0.996, 1.5, 1.47],
        1.0,
    ),
    (
        "aws_warehouse/ClutteringD_01.stl",
        224,
        [0.996, 1.5, 1.47],
        1.0,
    ),
    ("aws_warehouse/DeskC_01.DAE", 677, [0.882, 1.56, 1.44], 1.0),
    ("aws_warehouse/DeskC_01.stl", 677, [0.882, 1.56, 1.44], 1.0),
    (
        "aws_warehouse/PalletJackB_01.DAE",
        1883,
        [1.15, 0.532, 0.964],
        1.0,
    ),
    (
        "aws_warehouse/PalletJackB_01.stl",
        1883,
        [1.15, 0.532, 0.964],
        1.0,
    ),
    ("aws_warehouse/ShelfD_01.DAE", 657, [3.92, 0.88, 2.61], 1.0),
    ("aws_warehouse/ShelfD_01.stl", 657, [3.92, 0.88, 2.61], 1.0),
    ("aws_warehouse/ShelfE_01.DAE", 632, [3.92, 0.88, 2.61], 1.0),
    ("aws_warehouse/ShelfE_01.stl", 632, [3.92, 0.88, 2.61], 1.0),
    (
        "aws_warehouse/TrashCanC_01.DAE",
        1031,
        [1.45, 0.892, 1.27],
        1.0,
    ),
    (
        "aws_warehouse/TrashCanC_01.stl",
        1031,
        [1.45, 0.892, 1.27],
        1.0,
    ),
    (
        "robots/kuka_kr16_2_zero_pose.stl",
        3332,
        [2.17, 0.546, 0.846],
        1.0,
    ),
    (
        "robots/kuka_kr16_2_links/base_link.stl",
        406,
        [0.684, 0.536, 0.397],
        1.0,
    ),
    (
        "robots/kuka_kr16_2_links/link_1.stl",
        604,
        [0.663, 0.54, 0.462],
        1.0,
    ),
    (
        "robots/kuka_kr16_2_links/link_2.stl",
        642,
        [0.864, 0.2, 0.219],
        1.0,
    ),
    (
        "robots/kuka_kr16_2_links/link_3.stl",
        440,
        [0.759, 0.33, 0.287],
        1.0,
    ),
    (
        "robots/kuka_kr16_2_links/link_4.stl",
        628,
        [0.331, 0.154, 0.154],
        1.0,
    ),
    (
        "robots/kuka_kr16_2_links/link_5.stl",
        304,
        [0.207, 0.2, 0.12],
        1.0,
    ),
    (
        "robots/kuka_kr16_2_links/link_6.stl",
        308,
        [0.012, 0.0778, 0.078],
        1.0,
    ),
    (
        "robots/kuka_kr210l150_zero_pose.stl",
        4412,
        [2.77, 0.999, 2.21],
        1.0,
    ),
    (
        "robots/kuka_kr210l150_links/base_link.stl",
        332,
        [1.19, 0.331, 0.999],
        1.0,
    ),
    (
        "robots/kuka_kr210l150_links/link_1.stl",
        604,
        [1.14, 0.919, 0.664],
        1.0,
    ),
    (
        "robots/kuka_kr210l150_links/link_2.stl",
        1248,
        [0.477, 0.492, 1.66],
        1.0,
    ),
    (
        "robots/kuka_kr210l150_links/link_3.stl",
        398,
        [1.36, 0.477, 0.534],
        1.0,
    ),
    (
        "robots/kuka_kr210l150_links/link_4.stl",
        332,
        [0.647, 0.337, 0.242],
        1.0,
    ),
    (
        "robots/kuka_kr210l150_links/link_5.stl",
        1310,
        [0.313, 0.24, 0.24],
        1.0,
    ),
    (
        "robots/kuka_kr210l150_links/link_6.stl",
        188,
        [0.0375, 0.198, 0.198],
        1.0,
    ),
];

fn read(rel: &str, opts: &ImportOptions) -> ModelFile {
    let path = common::data(&format!("models/{rel}"));
    match read_model(&path, opts) {
        Ok(m) => m,
        Err(e) => panic!("{e}"),
    }
}

fn mesh(model: &ModelFile) -> &Mesh {
    match &model.shape {
        ModelShape::Mesh(m) => m,
        ModelShape::Points(_) => panic!("expected a mesh, got points ({})", model.format),
    }
}

fn extent(mesh: &Mesh) -> [f64; 3] {
    mesh.bounds().map(|b| b.extent()).unwrap_or([0.0; 3])
}

/// MANIFEST figures have three significant digits: allow 1 % or 2 mm.
fn close(got: f64, want: f64) -> bool {
    (got - want).abs() <= (0.01 * want.abs()).max(0.002)
}

/// Enclosed volume by the divergence theorem (file units cubed).
fn volume(mesh: &Mesh) -> f64 {
    let v = |i: u32| mesh.vertices[i as usize].map(f64::from);
    mesh.triangles
        .iter()
        .map(|t| {
            let (a, b, c) = (v(t[0]), v(t[1]), v(t[2]));
            let cross = [
                b[1] * c[2] - b[2] * c[1],
                b[2] * c[0] - b[0] * c[2],
                b[0] * c[1] - b[1] * c[0],
            ];
            (a[0] * cross[0] + a[1] * cross[1] + a[2] * cross[2]) / 6.0
        })
        .sum()
}

/// Undirected edges not shared by exactly two triangles (0 for a closed surface).
fn open_edges(mesh: &Mesh) -> usize {
    let mut edges = std::collections::BTreeMap::new();
    for t in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *edges.entry((a.min(b), a.max(b))).or_insert(0u32) += 1;
        }
    }
    edges.values().filter(|&&n| n != 2).count()
}

fn is_closed(mesh: &Mesh) -> bool {
    !mesh.triangles.is_empty() && open_edges(mesh) == 0
}

#[test]
fn every_manifest_model_has_the_listed_triangles_and_extents() {
    let mut failures = Vec::new();
    for &(rel, triangles, want, sdf_scale) in MODELS {
        let model = read(rel, &ImportOptions::default());
        let m = mesh(&model);
        let got = extent(m).map(|e| e * sdf_scale);
        if m.triangles.len() != triangles {
            failures.push(format!(
                "{rel}: {} triangles, MANIFEST says {triangles}",
                m.triangles.len()
            ));
        }
        if !(0..3).all(|k| close(got[k], want[k])) {
            failures.push(format!(
                "{rel}: extents {got:.4?} m, MANIFEST says {want:?} ({})",
                model.format
            ));
        }
        if m.triangles
            .iter()
            .flatten()
            .any(|&i| i as usize >= m.vertices.len())
        {
            failures.push(format!("{rel}: triangle index out of range"));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} models differ:\n{}",
        failures.len(),
        MODELS.len(),
        failures.join("\n")
    );
}

#[test]
fn every_dae_matches_its_converted_stl() {
    let pairs: Vec<&str> = MODELS
        .iter()
        .map(|m| m.0)
        .filter(|p| p.to_ascii_lowercase().ends_with(".dae"))
        .collect();
    assert_eq!(pairs.len(), 21);
    for dae in pairs {
        let stl = format!("{}.stl", &dae[..dae.len() - 4]);
        let sdf_scale = MODELS.iter().find(|m| m.0 == dae).map_or(1.0, |m| m.3);
        let a = read(dae, &ImportOptions::default());
        let b = read(&stl, &ImportOptions::default());
        let (ma, mb) = (mesh(&a), mesh(&b));
        assert_eq!(ma.triangles.len(), mb.triangles.len(), "{dae} vs {stl}");
        let (ba, bb) = (ma.bounds().unwrap(), mb.bounds().unwrap());
        for k in 0..3 {
            // Same box, not just the same size: the STL kept the DAE's placement.
            for (ga, gb) in [(ba.min[k], bb.min[k]), (ba.max[k], bb.max[k])] {
                assert!(
                    (ga * sdf_scale - gb).abs() < 1e-3,
                    "{dae} {ba:?} ×{sdf_scale} vs {stl} {bb:?}"
                );
            }
        }
    }
}

#[test]
fn stl_formats_and_welding() {
    let model = read("ariac/parts_bin.stl", &ImportOptions::default());
    assert_eq!(model.format, "STL binary");
    assert_eq!(model.unit_m, 1.0);
    let m = mesh(&model);
    // Welded: a closed triangle mesh has far fewer vertices than 3 per triangle.
    assert!(
        m.vertices.len() < m.triangles.len(),
        "{} vertices for {} triangles",
        m.vertices.len(),
        m.triangles.len()
    );
}

#[test]
fn dae_units_come_from_the_file() {
    // cafe_table is drawn in inches, Bucket_01 in centimetres: the reader applies <unit meter>.
    assert_eq!(
        read("gazebo/cafe_table.dae", &ImportOptions::default()).unit_m,
        0.0254
    );
    assert_eq!(
        read("aws_warehouse/Bucket_01.DAE", &ImportOptions::default()).unit_m,
        0.01
    );
    assert_eq!(
        read("gazebo/control_console.dae", &ImportOptions::default()).unit_m,
        0.001
    );
}

#[test]
fn unit_option_overrides_and_scales() {
    let rel = "ariac/kit_tray_table.stl";
    let m = read(rel, &ImportOptions::default());
    let mm = read(
        rel,
        &ImportOptions {
            unit: Some(LengthUnit::Mm),
            up: None,
        },
    );
    assert_eq!(mm.unit_m, 0.001);
    let (e, emm) = (extent(mesh(&m)), extent(mesh(&mm)));
    for k in 0..3 {
        assert!((e[k] / 1000.0 - emm[k]).abs() < 1e-9, "{e:?} vs {emm:?}");
    }
    // --unit also overrides what a DAE declares.
    let dae = read(
        "gazebo/cafe_table.dae",
        &ImportOptions {
            unit: Some(LengthUnit::M),
            up: None,
        },
    );
    assert_eq!(dae.unit_m, 1.0);
    assert!((extent(mesh(&dae))[2] - 0.775 / 0.0254).abs() < 0.2);
}

#[test]
fn up_option_turns_y_up_into_z_up() {
    let rel = "ariac/kit_tray_table.stl";
    let z = extent(mesh(&read(rel, &ImportOptions::default())));
    let y = extent(mesh(&read(
        rel,
        &ImportOptions {
            unit: None,
            up: Some(UpAxis::Y),
        },
    )));
    // (x, y, z) → (x, −z, y): the file's y becomes the height.
    assert!(
        (y[0] - z[0]).abs() < 1e-6 && (y[1] - z[2]).abs() < 1e-6 && (y[2] - z[1]).abs() < 1e-6,
        "{z:?} {y:?}"
    );
}

#[test]
fn bad_input_gives_errors_naming_the_file() {
    let dir = std::env::temp_dir().join(format!("scan2twin-read-models-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let parts_bin = std::fs::read(common::data("models/ariac/parts_bin.stl")).unwrap();
    let mut lying = parts_bin.clone();
    lying[80..84].copy_from_slice(&1_000_000u32.to_le_bytes());
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("empty.stl", vec![], "empty"),
        (
            "truncated.stl",
            parts_bin[..parts_bin.len() - 30].to_vec(),
            "truncated",
        ),
        ("lying.stl", lying, "1000000 triangles"),
        (
            "garbage.dae",
            b"<COLLADA><library_geometries></COLLADA>".to_vec(),
            "XML",
        ),
        ("binary.dae", vec![0xff, 0xfe, 0x00, 0x01], "UTF-8"),
        (
            "faceless.obj",
            b"v 0 0 0\nv 1 0 0\n".to_vec(),
            "no triangles",
        ),
        ("bad-index.obj", b"v 0 0 0\nf 1 2 3\n".to_vec(), "line 2"),
    ];
    for (name, bytes, what) in cases {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        let e = read_model(&path, &ImportOptions::default()).unwrap_err();
        assert_eq!(e.path(), path.as_path());
        let msg = e.to_string();
        assert!(msg.contains(name) && msg.contains(what), "{name}: {msg}");
    }
    std::fs::remove_dir_all(&dir).ok();
    let missing = read_model(
        Path::new("/nonexistent/model.stl"),
        &ImportOptions::default(),
    )
    .unwrap_err();
    assert!(missing.to_string().contains("model.stl"));
}

/// The STEP test parts (truck's test resources). The OCCT primitives are
/// millimetre solids with known volumes in mm³ (a tessellation is inscribed,
/// so it comes out slightly smaller); the ABC parts declare metres.
const STEP: &[(&str, f64, Option<f64>)] = &[
    ("occt-cube", 0.001, Some(1000.0)),
    (
        "occt-cylinder",
        0.001,
        Some(std::f64::consts::PI * 4.0 * 10.0),
    ),
    // A frustum, radii 4 and 2 mm, 10 mm high.
    (
        "occt-cone",
        0.001,
        Some(std::f64::consts::PI * 10.0 / 3.0 * (16.0 + 8.0 + 4.0)),
    ),
    (
        "occt-sphere",
        0.001,
        Some(4.0 / 3.0 * std::f64::consts::PI * 125.0),
    ),
    // Major radius 10 mm, minor 2 mm.
    (
        "occt-torus",
        0.001,
        Some(2.0 * std::f64::consts::PI * std::f64::consts::PI * 10.0 * 4.0),
    ),
    ("abc-0000", 1.0, None),
    ("abc-0006", 1.0, None),
    ("abc-0008", 1.0, None),
    ("abc-0035", 1.0, None),
];

#[test]
fn step_solids_mesh_closed_in_their_declared_unit() {
    for &(name, unit_m, volume_mm3) in STEP {
        let rel = format!("step/{name}.step");
        let model = read(&rel, &ImportOptions::default());
        let m = mesh(&model);
        assert_eq!(model.unit_m, unit_m, "{rel}: declared unit");
        assert!(
            model.format.starts_with("STEP AP214"),
            "{rel}: {}",
            model.format
        );
        assert_eq!(
            open_edges(m),
            0,
            "{rel}: every solid must mesh to a closed surface"
        );
        let v = volume(m);
        assert!(
            v > 0.0,
            "{rel}: volume {v} (outward normals give a positive volume)"
        );
        if let Some(want) = volume_mm3 {
            let got = v * 1e9;
            assert!(
                (got - want).abs() <= 0.02 * want,
                "{rel}: volume {got:.2} mm³, expected {want:.2}"
            );
        }
        // Tolerance is relative to the part, so no part ends up with a silly count.
        assert!(
            (12..20_000).contains(&m.triangles.len()),
            "{rel}: {} triangles",
            m.triangles.len()
        );
    }
}

#[test]
fn occt_cube_is_12_triangles_and_1000_cubic_mm() {
    let model = read("step/occt-cube.step", &ImportOptions::default());
    let m = mesh(&model);
    assert_eq!(m.triangles.len(), 12);
    assert_eq!(m.vertices.len(), 8);
    assert!(is_closed(m));
    assert!(
        (volume(m) * 1e9 - 1000.0).abs() < 1e-3,
        "{}",
        volume(m) * 1e9
    );
    for e in extent(m) {
        assert!((e - 0.010).abs() < 1e-6);
    }
    // --unit m overrides the file's millimetres: 1000× larger.
    let as_m = read(
        "step/occt-cube.step",
        &ImportOptions {
            unit: Some(LengthUnit::M),
            up: None,
        },
    );
    assert!((extent(mesh(&as_m))[0] - 10.0).abs() < 1e-4);
}

/// A unit quad (two triangles) in glTF's y-up frame lying in the xz plane with
/// its "height" along y: 4 float positions, then 6 u16 indices.
fn quad_bin() -> Vec<u8> {
    let mut bin = Vec::new();
    for p in [[0f32, 0., 0.], [2., 0., 0.], [2., 3., 0.], [0., 3., 0.]] {
        for v in p {
            bin.extend_from_slice(&v.to_le_bytes());
        }
    }
    for i in [0u16, 1, 2, 0, 2, 3] {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    bin
}

fn quad_json(buffer: &str) -> String {
    format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
        "nodes":[{{"children":[1],"translation":[0,0,5]}},{{"mesh":0,"scale":[1,1,1]}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],
        "buffers":[{{"byteLength":60{buffer}}}],
        "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":48}},{{"buffer":0,"byteOffset":48,"byteLength":12}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[2,3,0]}},
                     {{"bufferView":1,"componentType":5123,"count":6,"type":"SCALAR"}}]}}"#
    )
}

#[test]
fn gltf_and_glb_are_y_up_metres() {
    let dir = std::env::temp_dir().join(format!("scan2twin-gltf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // .gltf with an external .bin beside it (the name needs percent-decoding).
    std::fs::write(dir.join("quad data.bin"), quad_bin()).unwrap();
    let gltf = dir.join("quad.gltf");
    std::fs::write(&gltf, quad_json(r#","uri":"quad%20data.bin""#)).unwrap();
    // .glb with the same JSON and the buffer in its BIN chunk.
    let mut json = quad_json("").into_bytes();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let bin = quad_bin();
    let mut glb = b"glTF".to_vec();
    glb.extend_from_slice(&2u32.to_le_bytes());
    glb.extend_from_slice(&((12 + 8 + json.len() + 8 + bin.len()) as u32).to_le_bytes());
    glb.extend_from_slice(&(json.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"JSON");
    glb.extend_from_slice(&json);
    glb.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"BIN\0");
    glb.extend_from_slice(&bin);
    let glb_path = dir.join("quad.glb");
    std::fs::write(&glb_path, &glb).unwrap();

    for path in [&gltf, &glb_path] {
        let model = read_model(path, &ImportOptions::default()).unwrap();
        assert_eq!(model.unit_m, 1.0);
        let m = mesh(&model);
        assert_eq!(m.triangles.len(), 2, "{}", path.display());
        // y-up (x, y, z) → z-up (x, −z, y): the quad, 3 m along glTF's y, stands 3 m tall;
        // the node's z = 5 becomes y = −5.
        let b = m.bounds().unwrap();
        let want_min = [0.0, -5.0, 0.0];
        let want_max = [2.0, -5.0, 3.0];
        for k in 0..3 {
            assert!(
                (b.min[k] - want_min[k]).abs() < 1e-6 && (b.max[k] - want_max[k]).abs() < 1e-6,
                "{}: {b:?}",
                path.display()
            );
        }
    }
    // --up z keeps the file's axes.
    let kept = read_model(
        &gltf,
        &ImportOptions {
            unit: None,
            up: Some(UpAxis::Z),
        },
    )
    .unwrap();
    assert!((extent(mesh(&kept))[1] - 3.0).abs() < 1e-6);

    // A missing external buffer and a truncated GLB name the file.
    std::fs::remove_file(dir.join("quad data.bin")).unwrap();
    let e = read_model(&gltf, &ImportOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("quad.gltf") && e.contains("quad data.bin"),
        "{e}"
    );
    std::fs::write(&glb_path, &glb[..glb.len() - 8]).unwrap();
    let e = read_model(&glb_path, &ImportOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("quad.glb") && e.contains("truncated"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_step_and_obj_give_errors_not_panics() {
    let dir = std::env::temp_dir().join(format!("scan2twin-bad-step-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cube = std::fs::read_to_string(common::data("models/step/occt-cube.step")).unwrap();
    let cases: Vec<(&str, String, &str)> = vec![
        ("garbage.step", "hello, I am not a STEP file".into(), "ISO-10303-21"),
        ("truncated.step", cube[..cube.len() / 2].to_string(), "STEP"),
        ("no-shell.step", "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('x'),'2;1');\nFILE_NAME('x','',(''),(''),'','','');\nFILE_SCHEMA(('AUTOMOTIVE_DESIGN'));\nENDSEC;\nDATA;\n#1 = CARTESIAN_POINT('',(0.,0.,0.));\nENDSEC;\nEND-ISO-10303-21;\n".into(), "no CLOSED_SHELL"),
        ("short-vertex.obj", "v 0 0 0\nv 1 0\n".into(), "line 2"),
    ];
    for (name, text, what) in cases {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        let e = read_model(&path, &ImportOptions::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains(name) && e.contains(what), "{name}: {e}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

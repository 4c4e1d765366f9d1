//! Unit tests of the PLY reader and writer on files built in memory.

use super::*;

/// One vertex: x y z as double, a uchar colour, float intensity, a list to skip.
const VERTICES: [([f64; 3], [u8; 3], f32); 4] = [
    ([0.0, 0.0, 0.0], [255, 0, 0], 1.0),
    ([1.0, 0.0, 0.0], [0, 255, 0], 2.0),
    ([1.0, 1.0, 0.5], [0, 0, 255], 3.0),
    ([0.0, 1.0, 0.25], [10, 20, 30], 4.0),
];

fn header(format: &str) -> String {
    format!(
        "ply\nformat {format} 1.0\ncomment test\nelement vertex 4\nproperty double x\nproperty float y\n\
         property short extra\nproperty float z\nproperty list uchar int tags\nproperty uchar red\n\
         property uchar green\nproperty uchar blue\nproperty float scalar_Intensity\n\
         element face 1\nproperty list uchar uint vertex_indices\nproperty uchar flags\n\
         element range_grid 2\nproperty list uchar int vertex_indices\n\
         element station 1\nproperty double x\nproperty double y\nproperty double z\n\
         property uint first\nproperty uint count\nend_header\n"
    )
}

fn ascii_file() -> Vec<u8> {
    let mut text = header("ascii");
    for (k, (p, c, i)) in VERTICES.iter().enumerate() {
        let tags = if k == 0 { "0" } else { "3 1 2 3" };
        text.push_str(&format!(
            "{} {} 7 {} {tags} {} {} {} {i}\n",
            p[0], p[1], p[2], c[0], c[1], c[2]
        ));
    }
    text.push_str("4 0 1 2 3 9\n1 0\n0\n10 20 30 0 4\n");
    text.into_bytes()
}

fn binary_file(big_endian: bool) -> Vec<u8> {
    let mut out = header(if big_endian {
        "binary_big_endian"
    } else {
        "binary_little_endian"
    })
    .into_bytes();
    macro_rules! put {
        ($v:expr) => {
            if big_endian {
                out.extend_from_slice(&$v.to_be_bytes())
            } else {
                out.extend_from_slice(&$v.to_le_bytes())
            }
        };
    }
    for (k, (p, c, i)) in VERTICES.iter().enumerate() {
        put!(p[0]);
        put!(p[1] as f32);
        put!(7i16);
        put!(p[2] as f32);
        let tags: &[i32] = if k == 0 { &[] } else { &[1, 2, 3] };
        put!(tags.len() as u8);
        for t in tags {
            put!(*t);
        }
        out.extend_from_slice(c);
        put!(*i);
    }
    put!(4u8);
    for v in [0u32, 1, 2, 3] {
        put!(v);
    }
    put!(9u8);
    put!(1u8);
    put!(0i32);
    put!(0u8);
    for v in [10.0f64, 20.0, 30.0] {
        put!(v);
    }
    put!(0u32);
    put!(4u32);
    out
}

fn check_example(ply: &PlyFile) {
    let cloud = &ply.file.cloud;
    assert_eq!(cloud.len(), 4);
    assert_eq!(ply.file.records, 4);
    for (k, (p, c, i)) in VERTICES.iter().enumerate() {
        let w = cloud.world(k);
        for a in 0..3 {
            assert!((w[a] - p[a]).abs() < 1e-6, "vertex {k}: {w:?} vs {p:?}");
        }
        assert_eq!(cloud.colors.as_ref().unwrap()[k], *c);
        assert_eq!(cloud.intensity.as_ref().unwrap()[k], *i);
    }
    assert!(cloud.normals.is_none());
    assert_eq!(ply.faces.as_deref(), Some(&[[0, 1, 2], [0, 2, 3]][..]));
    assert_eq!(cloud.sensor_origins.len(), 1);
    assert_eq!(cloud.sensor_origins[0].position, [10.0, 20.0, 30.0]);
    assert_eq!(cloud.sensor_origins[0].points, 0..4);
    assert_eq!(ply.file.fields[4], "tags");
}

#[test]
fn ascii_and_both_binary_encodings_read_the_same() {
    let ascii = from_bytes(&ascii_file()).unwrap();
    assert_eq!(ascii.file.format, "PLY ascii 1.0");
    check_example(&ascii);
    let le = from_bytes(&binary_file(false)).unwrap();
    assert_eq!(le.file.format, "PLY binary_little_endian 1.0");
    check_example(&le);
    let be = from_bytes(&binary_file(true)).unwrap();
    check_example(&be);
}

#[test]
fn a_lying_vertex_count_fails_fast() {
    let text =
        "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\n\
                property float y\nproperty float z\nend_header\n";
    let mut bytes = text.as_bytes().to_vec();
    bytes.extend_from_slice(&[0u8; 36]);
    let start = std::time::Instant::now();
    let err = from_bytes(&bytes).unwrap_err();
    assert!(
        err.contains("1000000000000 records") && err.contains("36 bytes"),
        "{err}"
    );
    // Ascii cannot be checked up front; it must still stop at the end of the text.
    let text = "ply\nformat ascii 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\n\
                property float z\nelement face 1000000000000\nproperty list uchar int vertex_indices\nend_header\n1 2 3\n";
    let err = from_bytes(text.as_bytes()).unwrap_err();
    assert!(
        err.contains("line 10") && err.contains("record 1 of 1000000000000"),
        "{err}"
    );
    // And a list-length claim in a binary face.
    let mut bytes = b"ply\nformat binary_little_endian 1.0\nelement vertex 0\nproperty float x\nproperty float y\n\
property float z\nelement face 1000000000000\nproperty list uint int vertex_indices\nend_header\n"
        .to_vec();
    bytes.extend_from_slice(&u32::MAX.to_le_bytes());
    let err = from_bytes(&bytes).unwrap_err();
    assert!(err.contains("truncated"), "{err}");
    assert!(start.elapsed().as_secs_f64() < 1.0);
}

#[test]
fn a_truncated_body_names_the_byte_offset() {
    let bytes = binary_file(false);
    let header_len = header("binary_little_endian").len();
    let err = from_bytes(&bytes[..header_len + 30]).unwrap_err();
    assert!(
        err.contains(&format!("byte offset {}", header_len + 26)),
        "{err}"
    );
    assert!(err.contains("'vertex' record 1"), "{err}");
}

#[test]
fn empty_and_garbage_files_are_errors() {
    assert!(from_bytes(b"").unwrap_err().contains("empty"));
    assert!(from_bytes(b"\x00\x01\x02")
        .unwrap_err()
        .contains("not a PLY"));
    let no_xyz = b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n";
    assert!(from_bytes(no_xyz).unwrap_err().contains("x, y, z"));
}

#[test]
fn out_of_range_face_indices_are_errors() {
    let text = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
                element face 1\nproperty list uchar int vertex_index\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n";
    let err = from_bytes(text.as_bytes()).unwrap_err();
    assert!(err.contains("face 0") && err.contains("index 3"), "{err}");
    let negative = text.replace("3 0 1 3", "3 0 1 -1");
    assert!(from_bytes(negative.as_bytes())
        .unwrap_err()
        .contains("index -1"));
}

#[test]
fn non_finite_vertices_are_dropped_and_faces_stations_renumbered() {
    let text = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
                element face 2\nproperty list uchar int vertex_indices\nelement station 1\nproperty double x\n\
                property double y\nproperty double z\nproperty uint first\nproperty uint count\nend_header\n\
                0 0 0\nnan 0 0\n1 0 0\n0 inf 1\n3 0 2 3\n3 0 1 2\n0 0 0 2 2\n";
    let ply = from_bytes(text.as_bytes()).unwrap();
    assert_eq!(ply.file.records, 4);
    assert_eq!(
        ply.file.cloud.points,
        vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]
    );
    assert_eq!(ply.faces, Some(vec![]));
    assert_eq!(ply.file.cloud.sensor_origins[0].points, 1..2);
}

#[test]
fn station_ranges_are_validated() {
    let text = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n\
                element station 1\nproperty double x\nproperty double y\nproperty double z\nproperty uint first\n\
                property uint count\nend_header\n0 0 0\n0 0 0 0 2\n";
    assert!(from_bytes(text.as_bytes())
        .unwrap_err()
        .contains("station 0"));
}

#[test]
fn colours_of_other_types_are_scaled() {
    let text = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n\
                property ushort r\nproperty float g\nproperty uchar b\nproperty float nx\nproperty float ny\n\
                property float nz\nend_header\n0 0 0 65535 0.5 7 0 0 1\n";
    let cloud = from_bytes(text.as_bytes()).unwrap().file.cloud;
    assert_eq!(cloud.colors, Some(vec![[255, 128, 7]]));
    assert_eq!(cloud.normals, Some(vec![[0.0, 0.0, 1.0]]));
}

#[test]
fn written_clouds_read_back_the_same() {
    let dir = std::env::temp_dir().join(format!("scan2twin-ply-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut rng = crate::rng::Rng::new(3);
    let n = 1000;
    let points: Vec<[f32; 3]> = (0..n)
        .map(|_| {
            [
                rng.range(-50.0, 50.0) as f32,
                rng.range(-50.0, 50.0) as f32,
                rng.range(0.0, 7.0) as f32,
            ]
        })
        .collect();
    let mut cloud = PointCloud::from_points([0.0; 3], points);
    cloud.normals = Some((0..n).map(|i| [0.0, (i % 2) as f32, 1.0]).collect());
    cloud.colors = Some((0..n).map(|i| [i as u8, (i / 7) as u8, 3]).collect());
    cloud.intensity = Some((0..n).map(|i| i as f32 * 0.5).collect());
    cloud.sensor_origins = vec![
        SensorOrigin {
            position: [1.0, 2.0, 1.5],
            world_from_sensor: None,
            points: 0..600,
        },
        SensorOrigin {
            position: [-3.0, 2.0, 1.5],
            world_from_sensor: None,
            points: 600..1000,
        },
    ];
    let path = dir.join("near.ply");
    write(&path, &cloud).unwrap();
    let back = read(&path).unwrap().file;
    assert_eq!(back.cloud, cloud, "a zero-origin cloud round-trips exactly");
    assert!(back.format.contains("binary_little_endian"));
    let first = std::fs::read(&path).unwrap();
    write(&path, &cloud).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), first, "deterministic bytes");

    // Far from zero: written as double world coordinates, read back with an origin.
    let mut far = cloud.clone();
    far.origin = [512_345.0, 5_401_234.0, 250.0];
    far.sensor_origins[0].position = [512_346.0, 5_401_236.0, 251.5];
    let path = dir.join("far.ply");
    write(&path, &far).unwrap();
    let back = read(&path).unwrap().file.cloud;
    assert_eq!(back.len(), n);
    for i in 0..n {
        let (a, b) = (back.world(i), far.world(i));
        for k in 0..3 {
            assert!((a[k] - b[k]).abs() < 1e-4, "point {i}: {a:?} vs {b:?}");
        }
    }
    assert_eq!(back.sensor_origins, far.sensor_origins);
    assert_eq!(back.colors, far.colors);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn every_truncation_and_corruption_is_an_error_or_a_cloud_never_a_panic() {
    let mut rng = crate::rng::Rng::new(11);
    for file in [ascii_file(), binary_file(false), binary_file(true)] {
        for len in 0..file.len() {
            let _ = from_bytes(&file[..len]);
        }
        for _ in 0..2000 {
            let mut bad = file.clone();
            for _ in 0..1 + rng.below(4) {
                let at = rng.below(bad.len());
                bad[at] = rng.next_u64() as u8;
            }
            let _ = from_bytes(&bad);
        }
    }
}

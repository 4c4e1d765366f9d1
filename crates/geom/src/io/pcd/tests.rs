//! Unit tests of the PCD reader on files built in memory.

use super::*;

const POINTS: [([f32; 3], u32, f32); 3] = [
    ([0.5, -1.0, 2.0], 0x00ff_8000, 7.0),
    ([f32::NAN, f32::NAN, f32::NAN], 0, 0.0),
    ([1.5, 2.5, -3.5], 0x0001_0203, 9.5),
];

fn header(data: &str) -> String {
    format!(
        "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z rgb hist intensity\nSIZE 4 4 4 4 2 4\nTYPE F F F F U F\n\
         COUNT 1 1 1 1 3 1\nWIDTH 3\nHEIGHT 1\nVIEWPOINT 1 2 3 0 1 0 0\nPOINTS 3\nDATA {data}\n"
    )
}

/// Interleaved little-endian records of [`POINTS`].
fn records() -> Vec<u8> {
    let mut out = Vec::new();
    for (p, rgb, i) in POINTS {
        for v in p {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&f32::from_bits(rgb).to_le_bytes());
        for h in [1u16, 2, 3] {
            out.extend_from_slice(&h.to_le_bytes());
        }
        out.extend_from_slice(&i.to_le_bytes());
    }
    out
}

/// The same records field-major, LZF-"compressed" as literal runs only (valid LZF).
fn compressed_body() -> Vec<u8> {
    let rec = records();
    let step = 26;
    let mut soa = Vec::new();
    let mut before = 0;
    for size in [4, 4, 4, 4, 6, 4] {
        for p in 0..3 {
            soa.extend_from_slice(&rec[p * step + before..p * step + before + size]);
        }
        before += size;
    }
    let mut lzf = Vec::new();
    for chunk in soa.chunks(32) {
        lzf.push((chunk.len() - 1) as u8);
        lzf.extend_from_slice(chunk);
    }
    let mut out = (lzf.len() as u32).to_le_bytes().to_vec();
    out.extend_from_slice(&(soa.len() as u32).to_le_bytes());
    out.extend_from_slice(&lzf);
    out
}

fn check(file: &CloudFile) {
    let c = &file.cloud;
    assert_eq!(file.records, 3);
    assert_eq!(c.points, vec![POINTS[0].0, POINTS[2].0]);
    assert_eq!(c.colors, Some(vec![[255, 128, 0], [1, 2, 3]]));
    assert_eq!(c.intensity, Some(vec![7.0, 9.5]));
    assert_eq!(file.fields, ["x", "y", "z", "rgb", "hist", "intensity"]);
    let s = &c.sensor_origins[0];
    assert_eq!((s.position, s.points.clone()), ([1.0, 2.0, 3.0], 0..2));
    // qw=0, qx=1: half a turn about x.
    let m = s.world_from_sensor.unwrap();
    assert_eq!(m[1][1], -1.0);
    assert_eq!(m[2][2], -1.0);
    assert_eq!(m[0][3], 1.0);
}

#[test]
fn ascii_binary_and_compressed_read_the_same() {
    let mut ascii = header("ascii");
    for (p, rgb, i) in POINTS {
        ascii.push_str(&format!(
            "{} {} {} {:e} 1 2 3 {i}\n",
            p[0],
            p[1],
            p[2],
            f32::from_bits(rgb)
        ));
    }
    let file = from_bytes(ascii.as_bytes()).unwrap();
    assert_eq!(file.format, "PCD 0.7 ascii");
    check(&file);

    let mut binary = header("binary").into_bytes();
    binary.extend_from_slice(&records());
    check(&from_bytes(&binary).unwrap());

    let mut compressed = header("binary_compressed").into_bytes();
    compressed.extend_from_slice(&compressed_body());
    let file = from_bytes(&compressed).unwrap();
    assert_eq!(file.format, "PCD 0.7 binary_compressed");
    check(&file);
}

#[test]
fn lying_sizes_fail_fast() {
    let lie = header("binary").replace("POINTS 3", "POINTS 1000000000000");
    let mut bytes = lie.into_bytes();
    bytes.extend_from_slice(&records());
    assert!(from_bytes(&bytes)
        .unwrap_err()
        .contains("POINTS 1000000000000"));

    let lie = header("ascii").replace("POINTS 3", "POINTS 1000000000000");
    let err = from_bytes(format!("{lie}1 2 3 0 1 2 3 4\n").as_bytes()).unwrap_err();
    assert!(
        err.contains("line 12") && err.contains("point 1 of 1000000000000"),
        "{err}"
    );

    let mut bytes = header("binary_compressed").into_bytes();
    let mut body = compressed_body();
    body[0] = 0xff; // compressed size larger than the file
    bytes.extend_from_slice(&body);
    assert!(from_bytes(&bytes).unwrap_err().contains("compressed bytes"));
}

#[test]
fn truncated_binary_is_an_error() {
    let mut bytes = header("binary").into_bytes();
    let offset = bytes.len();
    bytes.extend_from_slice(&records()[..40]);
    let err = from_bytes(&bytes).unwrap_err();
    assert!(
        err.contains(&format!("byte offset {offset}")) && err.contains("78 bytes"),
        "{err}"
    );
    assert!(from_bytes(b"").unwrap_err().contains("empty"));
}

#[test]
fn bad_ascii_values_name_line_and_field() {
    let text = format!("{}1 2 3 0 1 2 3 4\n1 2 x 0 1 2 3 4\n", header("ascii"));
    let err = from_bytes(text.as_bytes()).unwrap_err();
    assert!(
        err.contains("line 13") && err.contains("field 'z'"),
        "{err}"
    );
}

#[test]
fn every_truncation_and_corruption_is_an_error_or_a_cloud_never_a_panic() {
    let mut rng = crate::rng::Rng::new(5);
    let mut compressed = header("binary_compressed").into_bytes();
    compressed.extend_from_slice(&compressed_body());
    let mut binary = header("binary").into_bytes();
    binary.extend_from_slice(&records());
    for file in [compressed, binary] {
        for len in 0..file.len() {
            let _ = from_bytes(&file[..len]);
        }
        for _ in 0..2000 {
            let mut bad = file.clone();
            let at = rng.below(bad.len());
            bad[at] = rng.next_u64() as u8;
            let _ = from_bytes(&bad);
        }
    }
}

//! Unit tests of the text reader on small files.

use super::*;

fn read_str(text: &str, ext: &str) -> std::result::Result<CloudFile, String> {
    let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
    let path = dir.path().join(format!("t.{ext}"));
    std::fs::write(&path, text).map_err(|e| e.to_string())?;
    read(&path).map_err(|e| e.to_string())
}

#[test]
fn plain_xyz_with_comments_and_separators() {
    let f = read_str(
        "# a comment\n// another\n1 2 3\n4,5,6\n\n7;8;9 # trailing note\r\n",
        "xyz",
    )
    .unwrap();
    assert_eq!(
        f.cloud.points,
        vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]]
    );
    assert_eq!(f.records, 3);
    assert_eq!(f.fields, ["x", "y", "z"]);
}

#[test]
fn six_columns_are_colour_or_normals_by_their_values() {
    let colour = read_str("0 0 0 255 0 10\n1 1 1 0 128 7\n", "txt")
        .unwrap()
        .cloud;
    assert_eq!(colour.colors, Some(vec![[255, 0, 10], [0, 128, 7]]));
    assert!(colour.normals.is_none());
    let normal = read_str("0 0 0 0 0 1\n1 1 1 0.6 0.8 0\n", "txt")
        .unwrap()
        .cloud;
    assert_eq!(normal.normals, Some(vec![[0.0, 0.0, 1.0], [0.6, 0.8, 0.0]]));
    let seven = read_str("0 0 0 1 2 3 0.5\n", "asc").unwrap();
    assert_eq!(
        seven.fields,
        ["x", "y", "z", "red", "green", "blue", "intensity"]
    );
    assert_eq!(seven.cloud.intensity, Some(vec![0.5]));
    let four = read_str("0 0 0 -12\n", "xyz").unwrap().cloud;
    assert_eq!(four.intensity, Some(vec![-12.0]));
}

#[test]
fn pts_has_a_count_line_and_intensity_before_colour() {
    let f = read_str("2\n1 2 3 -100 10 20 30\n4 5 6 200 40 50 60\n", "pts").unwrap();
    assert_eq!(f.cloud.intensity, Some(vec![-100.0, 200.0]));
    assert_eq!(f.cloud.colors, Some(vec![[10, 20, 30], [40, 50, 60]]));
}

#[test]
fn csv_header_names_the_columns() {
    let f = read_str(
        "Intensity,X,Y,Z,Red,Green,Blue,label\n5,1,2,3,0.5,1,0,9\n",
        "csv",
    )
    .unwrap();
    assert_eq!(f.cloud.points, vec![[1.0, 2.0, 3.0]]);
    assert_eq!(f.cloud.intensity, Some(vec![5.0]));
    assert_eq!(
        f.cloud.colors,
        Some(vec![[128, 255, 0]]),
        "unit floats are scaled"
    );
    assert_eq!(f.fields[7], "label");
    let cc = read_str("//X,Y,Z,Nx,Ny,Nz\n1,2,3,0,0,1\n", "txt")
        .unwrap()
        .cloud;
    assert_eq!(cc.normals, Some(vec![[0.0, 0.0, 1.0]]));
}

#[test]
fn far_coordinates_keep_millimetres() {
    let f = read_str(
        "512345.1234 5401234.5678 250.001\n512355.0 5401244.0 251.0\n",
        "xyz",
    )
    .unwrap();
    let w = f.cloud.world(0);
    assert!(f.cloud.origin != [0.0; 3]);
    assert!((w[0] - 512345.1234).abs() < 1e-4 && (w[1] - 5401234.5678).abs() < 1e-4);
}

#[test]
fn errors_give_the_line() {
    let err = read_str("1 2 3\n4 5\n", "xyz").unwrap_err();
    assert!(
        err.contains("line 2") && err.contains("expected 3"),
        "{err}"
    );
    let err = read_str("1 2 3\n4 5 abc\n", "xyz").unwrap_err();
    assert!(
        err.contains("line 2 column 3") && err.contains("abc"),
        "{err}"
    );
    assert!(read_str("# nothing\n", "xyz")
        .unwrap_err()
        .contains("no data rows"));
    assert!(read_str("1 2\n", "xyz").unwrap_err().contains("line 1"));
    let nan = read_str("1 2 3\nnan 0 0\n", "xyz").unwrap();
    assert_eq!((nan.records, nan.cloud.len()), (2, 1));
}

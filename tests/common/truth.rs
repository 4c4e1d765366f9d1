//! A layout checked against the simulator's truth (`…gt.json`): the same
//! machines, each on the right model and standing where the truth stands;
//! and rough regions drawn around the truth's boxes.
#![allow(dead_code)]

use std::path::Path;

use serde_json::Value;

/// How far a placed machine's centre may be from the true one (m): a right
/// placement is registered to millimetres, a wrong one misses by a machine.
pub const RIGHT_WITHIN_M: f64 = 0.1;

/// The truth placement `p`'s world box grown by `margin_m` on every side:
/// its lower and its upper corner (m).
pub fn grown_corners(p: &Value, margin_m: f64) -> [Vec<f64>; 2] {
    let grow = |k: &str, d: f64| -> Vec<f64> {
        p[k].as_array()
            .expect("corner")
            .iter()
            .map(|v| v.as_f64().expect("num") + d)
            .collect()
    };
    [
        grow("world_min_m", -margin_m),
        grow("world_max_m", margin_m),
    ]
}

/// Rough regions around every placement of the truth `gt`, each box grown by
/// `margin_m`: the `{"regions": […]}` that `register --regions` reads.
/// `swapped` gives every region its corners the other way round (the
/// contract allows either order).
pub fn rough_regions(gt: &Value, margin_m: f64, swapped: bool) -> Value {
    let regions: Vec<Value> = gt["placements"]
        .as_array()
        .expect("placements")
        .iter()
        .map(|p| {
            let [lo, hi] = grown_corners(p, margin_m);
            let (min, max) = if swapped { (hi, lo) } else { (lo, hi) };
            serde_json::json!({"id": p["facility"], "min": min, "max": max})
        })
        .collect();
    serde_json::json!({ "regions": regions })
}

/// A row-major 4 × 4 pose as JSON (`world_from_model`).
fn pose(m: &Value) -> [[f64; 4]; 3] {
    let at = |r: usize, c: usize| m[r][c].as_f64().unwrap_or(f64::NAN);
    [0, 1, 2].map(|r| [at(r, 0), at(r, 1), at(r, 2), at(r, 3)])
}

fn apply(p: &[[f64; 4]; 3], v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|r| p[r][0] * v[0] + p[r][1] * v[1] + p[r][2] * v[2] + p[r][3])
}

/// The model-frame point that the truth's world box centre is.
fn model_centre(truth: &Value) -> [f64; 3] {
    let p = pose(&truth["world_from_model"]);
    let (lo, hi) = (&truth["world_min_m"], &truth["world_max_m"]);
    let c: [f64; 3] =
        [0, 1, 2].map(|k| (lo[k].as_f64().unwrap_or(0.0) + hi[k].as_f64().unwrap_or(0.0)) / 2.0);
    let d = [0, 1, 2].map(|k| c[k] - p[k][3]);
    // The inverse rotation is the transpose.
    [0, 1, 2].map(|col| (0..3).map(|r| p[r][col] * d[r]).sum())
}

/// How far (xy, m) `placed`'s centre stands from `truth`'s, when both are
/// the same model; the centre is the truth's box centre carried by each pose,
/// so a symmetric model turned by 180° about it is not counted wrong.
fn miss_m(truth: &Value, placed: &Value) -> Option<f64> {
    if placed["model"] != truth["model"] {
        return None;
    }
    let c = model_centre(truth);
    let t = apply(&pose(&truth["world_from_model"]), c);
    let e = apply(&pose(&placed["world_from_model"]), c);
    Some(((t[0] - e[0]).powi(2) + (t[1] - e[1]).powi(2)).sqrt())
}

/// The true placements in `gt` (a `…gt.json` file) that `placements` (a
/// layout's, as the API answers it) does not hold right, described; and the
/// placements no true machine matches. Both empty: the layout is right.
pub fn wrong_in(placements: &[Value], gt: &Path) -> (Vec<String>, Vec<String>) {
    let text = std::fs::read_to_string(gt).unwrap_or_else(|e| panic!("{}: {e}", gt.display()));
    let truth: Value = serde_json::from_str(&text).unwrap();
    let truth = truth["placements"].as_array().cloned().unwrap_or_default();
    let mut free: Vec<&Value> = placements.iter().collect();
    let mut missed = Vec::new();
    for t in &truth {
        let best = free
            .iter()
            .enumerate()
            .filter_map(|(k, p)| miss_m(t, p).map(|d| (d, k)))
            .min_by(|a, b| a.0.total_cmp(&b.0));
        match best {
            Some((d, k)) if d <= RIGHT_WITHIN_M => {
                free.remove(k);
            }
            Some((d, _)) => missed.push(format!(
                "{} {}: nearest placed {d:.3} m off",
                t["facility"], t["model"]
            )),
            None => missed.push(format!("{} {}: not placed", t["facility"], t["model"])),
        }
    }
    let extra = free
        .iter()
        .map(|p| format!("{} {}", p["facility"], p["model"]))
        .collect();
    (missed, extra)
}

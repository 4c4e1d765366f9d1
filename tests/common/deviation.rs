//! How far a reported compare deviation is from the edit a test made to the
//! plan (compare's round-trip tests: the CLI and the daemon's plans API).

use serde_json::Value;

/// The error of `deviation` (a compare entry's `deviation`: `offset_mm`,
/// `yaw_deg`) against the edit `d` = [dx mm, dy mm, dyaw °] made to the plan:
/// the plan moved by d, so the as-is stands at −d from it. (mm, °).
pub fn edit_error(deviation: &Value, d: [f64; 3]) -> (f64, f64) {
    let off = [
        deviation["offset_mm"][0].as_f64().unwrap(),
        deviation["offset_mm"][1].as_f64().unwrap(),
    ];
    let err_mm = (off[0] + d[0]).hypot(off[1] + d[1]);
    let err_deg = (deviation["yaw_deg"].as_f64().unwrap() + d[2]).abs();
    (err_mm, err_deg)
}

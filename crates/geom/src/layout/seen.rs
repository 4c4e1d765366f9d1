//! What a scan saw of a facility: the box of its points in the model's frame,
//! and what two such boxes say about a move.
//!
//! A model that only resembles the machine (a catalogue model, another
//! variant, 5–10 % shorter or with a part the machine lacks) fits it equally
//! well anywhere along the difference, so two scans place it a few
//! centimetres apart where nothing moved, and a real creep of a few
//! centimetres can stay inside that slack. The points themselves do not have
//! this freedom: the machine's seen ends are where they are. So each
//! placement records the box of the points it explains, in its model's frame
//! ([`SeenBox`]), and the next scan's box, taken in the same frame (the last
//! pose), says per axis whether the machine is still there ([`AxisShift::Still`]),
//! crept ([`AxisShift::Shifted`]: both ends of the axis moved alike, its
//! length kept), or whether the views differ too much to tell
//! ([`AxisShift::Unclear`]: other sides seen at both ends).

use serde::{Deserialize, Serialize};

/// The box of a facility's points in its model's frame (m): robust bounds,
/// a small share of the points left out at each end.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SeenBox {
    pub min_m: [f64; 3],
    pub max_m: [f64; 3],
    /// How many points the box was taken over.
    pub points: usize,
}

/// What the points' boxes of two scans, in one model frame, say along one
/// horizontal axis of the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AxisShift {
    /// Both bounds within the tolerance, or one of them while the other moved
    /// (that end seen otherwise now: a side hidden, or more of it in view —
    /// a machine that moved moves both its ends).
    Still,
    /// Both bounds moved alike (by more than the tolerance, the length kept
    /// within it): the machine moved by this along the axis (m).
    Shifted(f64),
    /// Both bounds moved, not alike (views of other sides): no evidence of
    /// its own; the move of the bounds' middle (m) is all it says.
    Unclear(f64),
}

impl SeenBox {
    /// The robust box of `points` (model frame): per axis the values at the
    /// shares `trim` and `1 − trim` of the sorted coordinates. `None` for
    /// fewer than `min_points` points.
    pub fn of(points: &[[f64; 3]], trim: f64, min_points: usize) -> Option<SeenBox> {
        if points.len() < min_points.max(1) {
            return None;
        }
        let mut min_m = [0.0; 3];
        let mut max_m = [0.0; 3];
        for axis in 0..3 {
            let mut v: Vec<f64> = points.iter().map(|p| p[axis]).collect();
            v.sort_by(f64::total_cmp);
            let last = v.len() - 1;
            let at = |share: f64| v[((share * last as f64).round() as usize).min(last)];
            min_m[axis] = at(trim.clamp(0.0, 0.5));
            max_m[axis] = at(1.0 - trim.clamp(0.0, 0.5));
        }
        Some(SeenBox {
            min_m,
            max_m,
            points: points.len(),
        })
    }

    /// What `now` (the new scan's box in this box's frame) says against this
    /// one along the model's x and y, bounds compared within `tolerance_m`.
    pub fn shift_to(&self, now: &SeenBox, tolerance_m: f64) -> [AxisShift; 2] {
        [0, 1].map(|axis| {
            let low = now.min_m[axis] - self.min_m[axis];
            let high = now.max_m[axis] - self.max_m[axis];
            let still = |d: f64| d.abs() <= tolerance_m;
            if still(low) || still(high) {
                AxisShift::Still
            } else if low.signum() == high.signum() && (low - high).abs() <= tolerance_m {
                AxisShift::Shifted(0.5 * (low + high))
            } else {
                AxisShift::Unclear(0.5 * (low + high))
            }
        })
    }

    /// The box's length along the model's `axis` (m).
    pub fn length_m(&self, axis: usize) -> f64 {
        self.max_m[axis] - self.min_m[axis]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points every 2 cm on the outline of `[x0, x1] × [y0, y1]` at two heights.
    fn outline(x0: f64, x1: f64, y0: f64, y1: f64) -> Vec<[f64; 3]> {
        let mut out = Vec::new();
        for z in [0.2, 0.8] {
            let nx = ((x1 - x0) / 0.02).round() as usize;
            let ny = ((y1 - y0) / 0.02).round() as usize;
            for k in 0..=nx {
                let x = x0 + (x1 - x0) * k as f64 / nx as f64;
                out.push([x, y0, z]);
                out.push([x, y1, z]);
            }
            for k in 0..=ny {
                let y = y0 + (y1 - y0) * k as f64 / ny as f64;
                out.push([x0, y, z]);
                out.push([x1, y, z]);
            }
        }
        out
    }

    #[test]
    fn the_same_points_are_still_and_a_creep_is_measured() {
        let before = SeenBox::of(&outline(-0.6, 0.6, -0.4, 0.4), 0.0, 10).unwrap();
        let still = [AxisShift::Still; 2];
        assert_eq!(before.shift_to(&before, 0.015), still);
        let crept = SeenBox::of(&outline(-0.53, 0.67, -0.4, 0.4), 0.0, 10).unwrap();
        match before.shift_to(&crept, 0.015) {
            [AxisShift::Shifted(dx), AxisShift::Still] => {
                assert!((dx - 0.07).abs() < 1e-9, "{dx}");
            }
            other => panic!("a 7 cm creep: {other:?}"),
        }
        assert!((crept.length_m(0) - 1.2).abs() < 1e-9);
    }

    #[test]
    fn one_end_seen_otherwise_is_still_and_ends_apart_no_evidence() {
        let before = SeenBox::of(&outline(-0.6, 0.6, -0.4, 0.4), 0.0, 10).unwrap();
        // The near end hidden now: the box is shorter at one end only.
        let hidden = SeenBox::of(&outline(-0.45, 0.6, -0.4, 0.4), 0.0, 10).unwrap();
        assert_eq!(before.shift_to(&hidden, 0.015), [AxisShift::Still; 2]);
        // Both ends moving apart is not a move.
        let longer = SeenBox::of(&outline(-0.65, 0.65, -0.4, 0.4), 0.0, 10).unwrap();
        assert_eq!(
            before.shift_to(&longer, 0.015),
            [AxisShift::Unclear(0.0), AxisShift::Still]
        );
    }

    #[test]
    fn trimmed_bounds_ignore_a_few_strays_and_few_points_give_none() {
        let mut pts = outline(-0.6, 0.6, -0.4, 0.4);
        let clean = SeenBox::of(&pts, 0.01, 10).unwrap();
        pts.push([3.0, 0.0, 0.5]);
        pts.push([-3.0, 0.0, 0.5]);
        let strays = SeenBox::of(&pts, 0.01, 10).unwrap();
        assert_eq!(clean.shift_to(&strays, 0.015), [AxisShift::Still; 2]);
        assert!(SeenBox::of(&pts[..5], 0.01, 10).is_none());
    }
}

//! Upright footprints of xy point sets: convex hull and minimum-area rectangle.
//!
//! Shared by the model library (a model's length and width), segmentation
//! (components inside another's outline) and registration (a region's descriptor).

/// The upright minimum-area rectangle around a set of xy points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    /// The longer side.
    pub length_m: f64,
    /// The shorter side.
    pub width_m: f64,
    /// Direction of the length side from +x, degrees in (−90, 90].
    pub yaw_deg: f64,
}

/// Convex hull (Andrew's monotone chain), counter-clockwise, no collinear points.
pub fn convex_hull(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut pts: Vec<[f64; 2]> = points.to_vec();
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop(); // the last point of each chain starts the other
    }
    hull
}

/// The minimum-area enclosing rectangle of xy points, by rotating calipers.
///
/// Degenerate inputs give degenerate rectangles: one point → 0 × 0, collinear
/// points → the segment's length × 0.
pub fn min_area_footprint(points: &[[f64; 2]]) -> Footprint {
    const NONE: Footprint = Footprint {
        length_m: 0.0,
        width_m: 0.0,
        yaw_deg: 0.0,
    };
    if points.is_empty() {
        return NONE;
    }
    // Centre first: hull arithmetic on coordinates far from zero loses digits.
    let n = points.len() as f64;
    let c = points
        .iter()
        .fold([0.0, 0.0], |s, p| [s[0] + p[0] / n, s[1] + p[1] / n]);
    let centred: Vec<[f64; 2]> = points.iter().map(|p| [p[0] - c[0], p[1] - c[1]]).collect();
    let hull = convex_hull(&centred);
    match hull.len() {
        0 | 1 => NONE,
        2 => {
            let d = [hull[1][0] - hull[0][0], hull[1][1] - hull[0][1]];
            Footprint {
                length_m: d[0].hypot(d[1]),
                width_m: 0.0,
                yaw_deg: normalise_yaw_deg(d[1].atan2(d[0])),
            }
        }
        _ => calipers(&hull).unwrap_or(NONE),
    }
}

/// The smallest rectangle with a side on an edge of a counter-clockwise
/// `hull` of three or more vertices (`None` when every edge has zero length).
fn calipers(hull: &[[f64; 2]]) -> Option<Footprint> {
    let h = hull.len();
    let at = |i: usize| hull[i % h];
    let dot = |p: [f64; 2], d: [f64; 2]| p[0] * d[0] + p[1] * d[1];
    // Calipers: for edge i, `far` is the vertex furthest along the edge, `top`
    // furthest from it, `near` furthest against it. All three only move forward
    // as the edge turns counter-clockwise, so the sweep is O(h).
    let (mut far, mut top, mut near) = (1usize, 1usize, 1usize);
    let mut best: Option<(f64, Footprint)> = None;
    for i in 0..h {
        let (a, b) = (at(i), at(i + 1));
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        if len == 0.0 {
            continue;
        }
        let u = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
        let v = [-u[1], u[0]]; // inward normal of a counter-clockwise hull
        far = far.max(i + 1);
        advance(&mut far, h, |k| dot(at(k + 1), u) > dot(at(k), u));
        top = top.max(far);
        advance(&mut top, h, |k| dot(at(k + 1), v) > dot(at(k), v));
        near = near.max(top);
        advance(&mut near, h, |k| dot(at(k + 1), u) < dot(at(k), u));
        let side_u = dot(at(far), u) - dot(at(near), u);
        let side_v = dot(at(top), v) - dot(a, v);
        let area = side_u * side_v;
        let rect = rectangle(side_u, side_v, u, v);
        if is_better(area, &rect, best) {
            best = Some((area, rect));
        }
    }
    best.map(|(_, r)| r)
}

/// The rectangle of sides `side_u` along `u` and `side_v` along `v`, its
/// length the longer side and its yaw that side's direction.
fn rectangle(side_u: f64, side_v: f64, u: [f64; 2], v: [f64; 2]) -> Footprint {
    if side_u >= side_v {
        Footprint {
            length_m: side_u,
            width_m: side_v,
            yaw_deg: normalise_yaw_deg(u[1].atan2(u[0])),
        }
    } else {
        Footprint {
            length_m: side_v,
            width_m: side_u,
            yaw_deg: normalise_yaw_deg(v[1].atan2(v[0])),
        }
    }
}

/// Whether `rect` of `area` beats the best so far. Equal areas (a box has two
/// edges that give it): the smaller |yaw| wins, so the answer does not depend
/// on where the hull starts.
fn is_better(area: f64, rect: &Footprint, best: Option<(f64, Footprint)>) -> bool {
    match best {
        None => true,
        Some((best_area, b)) => {
            let tol = 1e-12 * best_area.abs().max(f64::MIN_POSITIVE);
            area < best_area - tol
                || (area <= best_area + tol && rect.yaw_deg.abs() < b.yaw_deg.abs())
        }
    }
}

/// Moves a caliper forward while `improves(k)` holds, at most once round the hull.
fn advance(k: &mut usize, h: usize, improves: impl Fn(usize) -> bool) {
    for _ in 0..h {
        if !improves(*k) {
            break;
        }
        *k += 1;
    }
}

/// An axis direction in radians as degrees in (−90, 90] (a side has no sign).
fn normalise_yaw_deg(rad: f64) -> f64 {
    let mut d = rad.to_degrees();
    while d > 90.0 {
        d -= 180.0;
    }
    while d <= -90.0 {
        d += 180.0;
    }
    // Round off float noise so an axis-aligned box reports exactly 0 or 90.
    let r = (d * 1e9).round() / 1e9;
    if r == -0.0 {
        0.0
    } else {
        r
    }
}

//! Specks: tiny groups of points floating apart from a region's object.
//!
//! The stray filter drops points without neighbours, but a few strays close
//! together (mixed pixels in the air beside a scanner, a cluster of dust) keep
//! each other and survive; four such points 0.7 m beside a 0.8 m wide bench
//! make the view 1.5 m wide and set every right model aside. A speck is a
//! connected group (cells of `cell_m`, touching in 3D) with far fewer points
//! than the object: it is dropped. A real part seen apart (a fence's far panel,
//! a robot arm) has hundreds of points and stays.

use std::collections::HashMap;

/// Drops the connected groups of fewer than `min_points` points (module doc).
/// Nothing is dropped when only one group exists.
pub fn drop_specks(pts: &mut Vec<[f32; 3]>, cell_m: f32, min_points: usize) {
    if pts.is_empty() || cell_m <= 0.0 {
        return;
    }
    let key = |p: &[f32; 3]| p.map(|v| (v / cell_m).floor() as i32);
    let mut cells: HashMap<[i32; 3], usize> = HashMap::new();
    let mut cell_of = Vec::with_capacity(pts.len());
    let mut counts: Vec<usize> = Vec::new();
    for p in pts.iter() {
        let next = cells.len();
        let c = *cells.entry(key(p)).or_insert(next);
        if c == counts.len() {
            counts.push(0);
        }
        counts[c] += 1;
        cell_of.push(c);
    }
    let keys: Vec<[i32; 3]> = {
        let mut k = vec![[0; 3]; cells.len()];
        for (key, &c) in &cells {
            k[c] = *key;
        }
        k
    };
    // Connected groups of occupied cells (26-neighbourhood), breadth first.
    let mut group = vec![usize::MAX; keys.len()];
    let mut sizes: Vec<usize> = Vec::new();
    for start in 0..keys.len() {
        if group[start] != usize::MAX {
            continue;
        }
        let g = sizes.len();
        sizes.push(0);
        group[start] = g;
        let mut queue = vec![start];
        while let Some(c) = queue.pop() {
            sizes[g] += counts[c];
            let k = keys[c];
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        if let Some(&n) = cells.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                            if group[n] == usize::MAX {
                                group[n] = g;
                                queue.push(n);
                            }
                        }
                    }
                }
            }
        }
    }
    if sizes.len() < 2 {
        return;
    }
    let mut i = 0;
    pts.retain(|_| {
        let keep = sizes[group[cell_of[i]]] >= min_points;
        i += 1;
        keep
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_few_strays_together_go_and_a_far_panel_stays() {
        let mut pts = Vec::new();
        for i in 0..100 {
            for j in 0..40 {
                pts.push([0.02 * i as f32, 0.02 * j as f32, 0.9]); // a bench top
            }
        }
        for k in 0..300 {
            pts.push([3.0, 0.01 * k as f32, 0.5]); // a panel 1 m away
        }
        let object = pts.len();
        for k in 0..4 {
            pts.push([1.0, 1.5 + 0.02 * k as f32, 1.2]); // four strays together
        }
        drop_specks(&mut pts, 0.1, 20);
        assert_eq!(pts.len(), object);
    }
}

//! Partial coverage: a rescan whose stations stand in one half of the hall, as
//! when a crew scans only the part of a plant that was rebuilt.
//!
//! This module owns the half's geometry: which floor it spans, and whether an
//! outline lies wholly in it. The rescan keeps its changes in the covered half
//! and lists every facility outside it as unseen (`changes.json` `unseen`).

use super::footprint::Footprint;

/// One half of the hall's floor, split across `axis` at its middle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Half {
    /// 0: split across x (the halves are x < X/2 and x > X/2); 1: across y.
    pub axis: usize,
    /// The lower half (x < X/2) when true, else the upper one.
    pub low: bool,
}

impl Half {
    /// The half's floor rectangle `(lo, hi)` in a hall of `size_m`.
    pub fn rect(&self, size_m: [f64; 3]) -> ([f64; 2], [f64; 2]) {
        let a = self.axis.min(1);
        let (mut lo, mut hi) = ([0.0, 0.0], [size_m[0], size_m[1]]);
        let mid = 0.5 * size_m[a];
        if self.low {
            hi[a] = mid;
        } else {
            lo[a] = mid;
        }
        (lo, hi)
    }

    /// Does `outline` lie wholly in the half?
    pub fn holds(&self, size_m: [f64; 3], outline: &Footprint) -> bool {
        let (lo, hi) = self.rect(size_m);
        outline
            .bounds()
            .is_some_and(|(a, b)| (0..2).all(|k| a[k] >= lo[k] && b[k] <= hi[k]))
    }
}

/// With no half, everything is covered.
pub fn covered(half: Option<Half>, size_m: [f64; 3], outline: &Footprint) -> bool {
    half.is_none_or(|h| h.holds(size_m, outline))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn halves_split_the_floor_at_its_middle() {
        let size = [30.0, 20.0, 7.0];
        let low_x = Half { axis: 0, low: true };
        assert_eq!(low_x.rect(size), ([0.0, 0.0], [15.0, 20.0]));
        let high_y = Half {
            axis: 1,
            low: false,
        };
        assert_eq!(high_y.rect(size), ([0.0, 10.0], [30.0, 20.0]));
        assert!(low_x.holds(size, &Footprint::square([7.0, 5.0], 2.0)));
        assert!(!low_x.holds(size, &Footprint::square([14.5, 5.0], 2.0)));
        assert!(covered(None, size, &Footprint::square([14.5, 5.0], 2.0)));
    }

    #[test]
    fn a_half_rescan_keeps_stations_and_changes_in_its_half() {
        use crate::layout::{random_scene, Candidate, RandomSceneParams};
        use crate::rescan::{rescan, RescanParams};
        use crate::shapes::machine_mesh;
        let cands: Vec<Candidate> = (0..5)
            .map(|i| Candidate::new(format!("m{i}"), machine_mesh(i, [2.0, 1.2, 1.5])))
            .collect();
        let scene = random_scene(&cands, &RandomSceneParams::default(), 11).unwrap();
        let size = scene.hall.size_m;
        for low in [true, false] {
            let half = Half { axis: 0, low };
            let p = RescanParams {
                half: Some(half),
                ..Default::default()
            };
            let re = rescan(&scene, &cands, 12, &p).unwrap();
            let (lo, hi) = half.rect(size);
            assert_eq!(re.scene.stations.len(), scene.stations.len());
            for s in &re.scene.stations {
                assert!(
                    s[0] >= lo[0] && s[0] <= hi[0],
                    "{s:?} outside {lo:?}–{hi:?}"
                );
            }
            // Roles go to the machines wholly in the half, then the arrival.
            let inside = scene
                .objects
                .iter()
                .filter(|o| half.holds(size, &o.footprint()))
                .count();
            assert_eq!(re.changes.changes.len(), inside.min(4) + 1);
            for c in &re.changes.changes {
                assert!(!re.changes.unseen.contains(&c.facility), "{}", c.facility);
                for o in [&scene, &re.scene]
                    .iter()
                    .flat_map(|s| s.objects.iter().filter(|o| o.facility == c.facility))
                {
                    assert!(
                        half.holds(size, &o.footprint()),
                        "{} leaves the half",
                        c.facility
                    );
                }
            }
            let outside: Vec<&String> = re
                .scene
                .objects
                .iter()
                .filter(|o| !half.holds(size, &o.footprint()))
                .map(|o| &o.facility)
                .collect();
            assert!(!outside.is_empty());
            assert_eq!(re.changes.unseen.iter().collect::<Vec<_>>(), outside);
        }
    }
}

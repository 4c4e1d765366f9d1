//! Automatic regions on a real piped plant: libE57's terrestrial scan of a pump
//! area (`pumpAVisualReferenceImage.e57`, tests/data/MANIFEST.md). Two pumps on
//! the floor; risers climb from them into pipework and trays that run overhead,
//! 3–3.5 m above the floor, and join the units. The pipework is no facility:
//! no region reaches into it, and each pump is a region of its own
//! (docs/img/pump_room_regions.png shows the regions before and after), with
//! `[segment] overhead_from_m = 2.0` (the pipework step is off by default).

use std::path::Path;

use scan2twin::ingest::ingest;
use scan2twin::segment::{segment, LABEL_CLUTTER, LABEL_STRUCTURE};
use scan2twin::Settings;

const SCAN: &str = "tests/data/scans/e57/pumpAVisualReferenceImage.e57";

/// Points of the two pumps, in the scan's frame (read off its picture).
const PUMP_A_XY: [f64; 2] = [-1.0, -2.0];
const PUMP_B_XY: [f64; 2] = [0.6, -3.9];

#[test]
fn pumps_are_regions_of_their_own_without_the_pipework_overhead() {
    let mut settings = Settings::default();
    // The pipework step is off by default (crates/engine/src/segment/params.rs).
    settings.segment.overhead_from_m = 2.0;
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(SCAN);
    let scan = ingest(&path, &settings.ingest, None).unwrap_or_else(|e| panic!("{SCAN}: {e}"));
    let seg = segment(&scan.cloud, &settings.segment);
    let cloud = &scan.cloud;
    let floor_z = |x: f64, y: f64| {
        let local = [x - cloud.origin[0], y - cloud.origin[1]];
        seg.structure.floor_z(local[0], local[1]) + cloud.origin[2]
    };
    // No point of a region is up in the pipework (before: regions 3.4 and 3.8 m high).
    for (i, &label) in seg.labels.iter().enumerate() {
        if label != LABEL_STRUCTURE && label != LABEL_CLUTTER {
            let w = cloud.world(i);
            let above_m = w[2] - floor_z(w[0], w[1]);
            assert!(
                above_m < 2.2,
                "a point of R{label} is {above_m:.2} m above the floor"
            );
        }
    }
    let holding = |[x, y]: [f64; 2]| {
        let at: Vec<_> = seg
            .regions
            .iter()
            .filter(|r| r.min[0] <= x && x <= r.max[0] && r.min[1] <= y && y <= r.max[1])
            .collect();
        assert_eq!(
            at.len(),
            1,
            "({x}, {y}) is in {} regions: {:?}",
            at.len(),
            seg.regions
        );
        at[0]
    };
    let (a, b) = (holding(PUMP_A_XY), holding(PUMP_B_XY));
    assert_ne!(a.id, b.id, "the two pumps are one region: {a:?}");
    assert!(seg.regions.len() <= 3, "{:?}", seg.regions);
    for r in &seg.regions {
        let [dx, dy, dz] = [0, 1, 2].map(|k| r.max[k] - r.min[k]);
        // Pump B's skid lies diagonally: its box is 2.7 × 2.6 m. Pump A's holds a
        // pipe along the floor as well (3.3 m); before, 3.4 × 2.8 and 2.3 × 3.5 m.
        assert!(dx < 3.0 && dy < 3.4 && dz < 2.3, "{r:?}");
    }
}

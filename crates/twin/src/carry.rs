//! What carries over from the previous layout into the next: facility ids are
//! never issued twice, and what people said through the API (names, confirmed
//! models) outlives the rescan.

use scan2twin_engine::track::FacilityTrack;
use scan2twin_geom::layout::{FacilityId, Layout};

/// Gives new facilities ids from `floor` on, so an id a removed facility had
/// is never issued again (its history stays its own).
pub(super) fn renumber_new(
    layout: &mut Layout,
    facilities: &mut [FacilityTrack],
    floor: FacilityId,
) {
    let mut next = floor;
    for f in facilities.iter_mut() {
        if !matches!(
            f.resolution,
            scan2twin_engine::track::Resolution::Added { .. }
        ) {
            continue;
        }
        let Some(id) = FacilityId::parse(&f.facility) else {
            continue;
        };
        if id >= next {
            next = FacilityId(id.0 + 1);
            continue;
        }
        let fresh = next.to_string();
        next.0 += 1;
        if let Some(p) = layout
            .placements
            .iter_mut()
            .find(|p| p.facility == f.facility)
        {
            p.facility = fresh.clone();
        }
        f.facility = fresh;
    }
    layout
        .placements
        .sort_by(|a, b| a.facility.cmp(&b.facility));
}

/// What people said through the API outlives the rescan: names carry over, and a
/// confirmed facility keeps its model (a different model proposed by tracking is
/// refused: the confirmed placement stays, `uncertain`, with the proposal logged).
pub(super) fn keep_manual(previous: &Layout, layout: &mut Layout) {
    for p in &mut layout.placements {
        let Some(q) = previous
            .placements
            .iter()
            .find(|q| q.facility == p.facility)
        else {
            continue;
        };
        if p.name.is_none() {
            p.name = q.name.clone();
        }
        if !q.confirmed {
            continue;
        }
        if p.model != q.model && p.status != scan2twin_geom::layout::Status::NotObserved {
            tracing::warn!(facility = %p.facility, confirmed = %q.model, proposed = %p.model, "tracking proposed another model for a confirmed facility; the confirmed one is kept");
            let mut kept = q.clone();
            kept.status = scan2twin_geom::layout::Status::Uncertain;
            *p = kept;
        }
        p.confirmed = true;
    }
}

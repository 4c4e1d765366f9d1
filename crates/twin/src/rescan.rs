//! A rescan's part of [`Twin::process_cloud`]: the aligned scan tracked and
//! confirmed (or the next hypothesis tried), then settled on the facilities
//! that stayed.

use std::path::Path;

use super::{Error, Twin};
use scan2twin_engine::align::{
    into_site, is_small, settle, settle_locally, settle_stations, SiteAlignment,
};
use scan2twin_engine::track::{count_tracked, track, Resolution, TrackOutcome};
use scan2twin_geom::cloud::PointCloud;
use scan2twin_geom::layout::{AlignStatus, Layout, Placement};

impl Twin {
    /// Moves `cloud` into the site frame and tracks `previous` on it. An aligned
    /// (not identity) scan must be confirmed by tracking: step 1 re-registers
    /// at least `confirm_share` of the facilities. When it does not, the next
    /// distinct hypotheses are tried; when none is confirmed, the scan is refused
    /// rather than given a wrong layout.
    pub(super) fn track_aligned(
        &self,
        cloud: &mut PointCloud,
        previous: &Layout,
        site: SiteAlignment,
        path: &Path,
    ) -> Result<(SiteAlignment, TrackOutcome), Error> {
        let params = &self.params.align;
        let eligible = previous
            .placements
            .iter()
            .filter(|p| self.bank.entries().iter().any(|e| e.name == p.model))
            .count();
        let needed = (params.confirm_share * eligible as f64).ceil().max(2.0) as usize;
        let needed = needed.min(eligible);
        if site.alignment.status != AlignStatus::Aligned {
            into_site(cloud, &site.site_from_scan);
            settle_stations(cloud, previous, &self.bank, params);
            let out = track(cloud, previous, &self.bank, &self.params.track);
            tracing::debug!(searched = ?out.searched, facilities = ?out.facilities, "tracked");
            return Ok((site, out));
        }
        let mut tries = vec![site.clone()];
        tries.extend(site.alternatives.iter().cloned());
        let mut best_tracked = 0;
        for (k, attempt) in tries.into_iter().enumerate() {
            let mut moved = cloud.clone();
            into_site(&mut moved, &attempt.site_from_scan);
            let tracked = count_tracked(&moved, previous, &self.bank, &self.params.track);
            if tracked >= needed {
                if k > 0 {
                    tracing::warn!(
                        hypothesis = k,
                        tracked,
                        needed,
                        "the best alignment was not confirmed by tracking; a distinct one was"
                    );
                }
                settle_stations(&mut moved, previous, &self.bank, params);
                let out = track(&moved, previous, &self.bank, &self.params.track);
                tracing::debug!(searched = ?out.searched, facilities = ?out.facilities, "tracked");
                *cloud = moved;
                return Ok((attempt, out));
            }
            tracing::warn!(
                hypothesis = k,
                tracked,
                needed,
                "alignment not confirmed: too few facilities re-registered from their poses"
            );
            best_tracked = best_tracked.max(tracked);
        }
        Err(Error::NotAligned {
            file: path.to_path_buf(),
            tracked: best_tracked,
            facilities: eligible,
        })
    }

    /// Settles the alignment on the facilities step 1 tracked ([`settle`]). A
    /// scan taken as in the site frame is corrected only when they say it is off
    /// by more than the identity tolerances. The evidence is ICP's poses: a
    /// facility the hold step put back to its last pose (`held`, as ICP had
    /// placed it) shows the residual there, and keeps its last pose afterwards.
    pub(super) fn settle(
        &self,
        previous: &Layout,
        layout: &mut Layout,
        out: &TrackOutcome,
        site: &mut SiteAlignment,
        cloud: &mut PointCloud,
    ) {
        let tracked: Vec<&str> = out
            .facilities
            .iter()
            .filter(|f| f.resolution == Resolution::Tracked)
            .map(|f| f.facility.as_str())
            .collect();
        let params = &self.params.align;
        let mut work = with_placements(layout, &out.held);
        let mut settled = work.clone();
        if let Some(s) = settle(previous, &mut settled, &tracked, &self.bank, &params.settle) {
            if site.alignment.status != AlignStatus::Identity || !is_small(&s.correction, params) {
                tracing::info!(agreeing = s.agreeing, shift_m = ?s.correction.translation(), yaw_deg = s.correction.yaw_deg(), "alignment settled on the facilities that stayed");
                into_site(cloud, &s.correction);
                site.site_from_scan = s.correction.compose(&site.site_from_scan);
                site.alignment.status = AlignStatus::Aligned;
                work = settled;
            }
        }
        let corrected = settle_locally(
            previous,
            &mut work,
            &tracked,
            &self.bank,
            &params.settle,
            &params.local,
        );
        if corrected > 0 {
            tracing::info!(
                corrected,
                "facilities corrected by their neighbourhoods (local alignment)"
            );
        }
        poses_from(&mut work, layout, &out.held);
        *layout = work;
    }
}

/// `layout` with each of `placements` in place of its facility's.
fn with_placements(layout: &Layout, placements: &[Placement]) -> Layout {
    let mut out = layout.clone();
    for q in placements {
        if let Some(p) = out.placements.iter_mut().find(|p| p.facility == q.facility) {
            *p = q.clone();
        }
    }
    out
}

/// The poses (exactly as written) and fit figures `decided` gave the facilities of `held`, back
/// in `work` (their status, reason and local shift stay as settling left them).
fn poses_from(work: &mut Layout, decided: &Layout, held: &[Placement]) {
    for h in held {
        let (Some(p), Some(d)) = (
            work.placements
                .iter_mut()
                .find(|p| p.facility == h.facility),
            decided.facility(&h.facility),
        ) else {
            continue;
        };
        p.world_from_model = d.world_from_model;
        p.position_mm = d.position_mm;
        p.yaw_deg = d.yaw_deg;
        p.rmse_m = d.rmse_m;
        p.fitness = d.fitness;
        p.coverage = d.coverage;
    }
}

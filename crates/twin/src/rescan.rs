//! A rescan's part of [`Twin::process_cloud`]: the aligned scan tracked and
//! confirmed (or the next hypothesis tried), then settled on the facilities
//! that stayed.

use std::path::Path;

use super::{Error, Twin};
use scan2twin_engine::align::{
    into_site, is_small, settle, settle_locally, settle_stations, SiteAlignment,
};
use scan2twin_engine::track::{count_tracked, track, FacilityTrack, Resolution, TrackOutcome};
use scan2twin_geom::cloud::PointCloud;
use scan2twin_geom::layout::{AlignStatus, Layout};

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
    /// by more than the identity tolerances.
    pub(super) fn settle(
        &self,
        previous: &Layout,
        layout: &mut Layout,
        facilities: &[FacilityTrack],
        site: &mut SiteAlignment,
        cloud: &mut PointCloud,
    ) {
        let tracked: Vec<&str> = facilities
            .iter()
            .filter(|f| f.resolution == Resolution::Tracked)
            .map(|f| f.facility.as_str())
            .collect();
        let params = &self.params.align;
        let mut settled = layout.clone();
        if let Some(s) = settle(previous, &mut settled, &tracked, &self.bank, &params.settle) {
            if site.alignment.status != AlignStatus::Identity || !is_small(&s.correction, params) {
                tracing::info!(agreeing = s.agreeing, shift_m = ?s.correction.translation(), yaw_deg = s.correction.yaw_deg(), "alignment settled on the facilities that stayed");
                into_site(cloud, &s.correction);
                site.site_from_scan = s.correction.compose(&site.site_from_scan);
                site.alignment.status = AlignStatus::Aligned;
                *layout = settled;
            }
        }
        let corrected = settle_locally(
            previous,
            layout,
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
    }
}

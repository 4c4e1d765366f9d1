//! Planned against as-is: does the hall still match the layout that was
//! planned, and where not?
//!
//! [`read_plan`] reads a planner's file into a [`Plan`] (`plan`: scan2twin's
//! `layout.json`, the visTABLE XLSX and Plant Simulation CSV/JSON it writes,
//! a DXF whose inserts name library models); [`compare`] pairs its facilities
//! with an as-is layout's (`matching`), measures each pair against
//! `[compare] tolerance_mm, tolerance_deg` and puts the KPIs of both side by
//! side (`report`, with the KPI code of [`super::kpis`] on the same floor);
//! `overlay` draws it (plan dashed, as-is filled, deviations as arrows).
//!
//! It lives in the export crate because it reads back what the exports write
//! and reuses their footprints ([`super::plan`]) and KPIs; like them it reads
//! the library and never writes anywhere.

pub mod matching;
pub mod overlay;
pub mod plan;
mod read;
mod read_csv;
mod read_dxf;
mod read_xlsx;
pub mod report;
pub mod settings;
mod table;

pub use matching::MatchedBy;
pub use plan::{read_block_map, Plan, PlanError, PlanFormat, PlanOptions, PlannedFacility};
pub use read::read_plan;
pub use report::{Entry, EntryKind, Report};
pub use settings::CompareSettings;

use scan2twin_geom::layout::Layout;
use scan2twin_library::Library;

use super::plan::{resolve, Facility, Resolved};
use super::{kpis, Error, ExportSettings, Floor};
use report::{deviation, KpiComparison, PlacedAt, Summary};

/// A comparison: the report and what the overlay draws from.
pub struct Comparison {
    pub report: Report,
    pub planned: Resolved,
    pub as_is: Resolved,
    pub floor: Floor,
}

/// What a comparison reads besides the plan and the layout.
#[derive(Clone, Copy)]
pub struct CompareInput<'a> {
    /// Footprints of the models (without: boxes of the extents).
    pub library: Option<&'a Library>,
    /// The hall floor (the as-is scan's); `None`: the extent of both layouts.
    pub floor: Option<&'a Floor>,
    /// The as-is layout's file name, for the report.
    pub as_is_file: &'a str,
}

/// Compares `plan` with the as-is `layout`.
pub fn compare(
    plan: &Plan,
    layout: &Layout,
    input: &CompareInput<'_>,
    settings: &CompareSettings,
    export: &ExportSettings,
) -> Result<Comparison, Error> {
    let _span = tracing::info_span!("compare", plan = %plan.file.display()).entered();
    let as_is = resolve(layout, input.library, export)?;
    let extent_of = |model: &str| {
        layout
            .placements
            .iter()
            .find(|p| p.model == model)
            .map(|p| p.extent_m)
            .or_else(|| {
                let m = as_is.models.get(model)?;
                Some([m.record.length_m, m.record.width_m, m.record.height_m])
            })
    };
    let planned = resolve(&plan.to_layout(extent_of), input.library, export)?;
    let ids: Vec<Option<String>> = plan.facilities.iter().map(|f| f.facility.clone()).collect();
    let m = matching::match_facilities(
        &planned.facilities,
        &ids,
        &as_is.facilities,
        settings.match_radius_m,
    );
    let mut entries = Vec::new();
    for i in 0..plan.facilities.len() {
        match m.pairs.iter().find(|p| p.planned == i) {
            Some(pair) => entries.push(paired(
                plan,
                i,
                &planned.facilities[i],
                &as_is.facilities[pair.as_is],
                pair.by,
                settings,
            )),
            None => entries.push(missing(plan, i, &planned.facilities[i])),
        }
    }
    entries.extend(m.unplanned.iter().map(|&j| unplanned(&as_is.facilities[j])));
    let floor = match input.floor {
        Some(f) => f.clone(),
        None => {
            let rects: Vec<_> = as_is
                .facilities
                .iter()
                .chain(&planned.facilities)
                .map(|f| f.footprint)
                .collect();
            Floor::from_extent(&rects, export.min_clearance_m)
        }
    };
    let kpis = KpiComparison::new(
        kpis::compute(&planned.facilities, &floor, export.min_clearance_m),
        kpis::compute(&as_is.facilities, &floor, export.min_clearance_m),
    );
    let report = Report {
        planned: plan.file.display().to_string(),
        plan_format: plan.format,
        plan_unit: plan.unit.as_str().into(),
        as_is: input.as_is_file.into(),
        tolerance_mm: settings.tolerance_mm,
        tolerance_deg: settings.tolerance_deg,
        summary: summary(&entries),
        facilities: entries,
        kpis,
    };
    Ok(Comparison {
        report,
        planned,
        as_is,
        floor,
    })
}

fn summary(entries: &[Entry]) -> Summary {
    let mut s = Summary::default();
    for e in entries {
        *match e.kind {
            EntryKind::Matched => &mut s.matched,
            EntryKind::Deviates => &mut s.deviates,
            EntryKind::Missing => &mut s.missing,
            EntryKind::Unplanned => &mut s.unplanned,
            EntryKind::OtherModel => &mut s.other_model,
        } += 1;
    }
    s
}

fn paired(
    plan: &Plan,
    i: usize,
    planned: &Facility,
    as_is: &Facility,
    by: MatchedBy,
    settings: &CompareSettings,
) -> Entry {
    let p = &plan.facilities[i];
    let a = &as_is.placement;
    let same_model = p.model == a.model;
    let d = same_model.then(|| deviation(&p.pose, a));
    let kind = match d {
        None => EntryKind::OtherModel,
        Some(d)
            if d.translation_mm > settings.tolerance_mm
                || d.rotation_deg > settings.tolerance_deg =>
        {
            EntryKind::Deviates
        }
        Some(_) => EntryKind::Matched,
    };
    Entry {
        kind,
        facility: Some(a.facility.clone()),
        planned_facility: p.facility.clone(),
        model: Some(a.model.clone()),
        planned_model: Some(p.model.clone()),
        matched_by: Some(by),
        source: Some(p.source.clone()),
        planned: Some(PlacedAt::of(&planned.pose)),
        as_is: Some(PlacedAt::of(&as_is.pose)),
        deviation: d,
    }
}

fn missing(plan: &Plan, i: usize, planned: &Facility) -> Entry {
    let p = &plan.facilities[i];
    Entry {
        kind: EntryKind::Missing,
        facility: p.facility.clone(),
        planned_facility: p.facility.clone(),
        model: None,
        planned_model: Some(p.model.clone()),
        matched_by: None,
        source: Some(p.source.clone()),
        planned: Some(PlacedAt::of(&planned.pose)),
        as_is: None,
        deviation: None,
    }
}

fn unplanned(as_is: &Facility) -> Entry {
    let a = &as_is.placement;
    Entry {
        kind: EntryKind::Unplanned,
        facility: Some(a.facility.clone()),
        planned_facility: None,
        model: Some(a.model.clone()),
        planned_model: None,
        matched_by: None,
        source: None,
        planned: None,
        as_is: Some(PlacedAt::of(&as_is.pose)),
        deviation: None,
    }
}

//! One rescan judged as a service receives it, for the rescan and dense-hall
//! benches: the registered first layout ([`Seed`]), then a rescan's report —
//! from a cloud in memory or from a file read as the daemon reads it —
//! scored against the simulator's true changes and transients (`sim::score`),
//! with what is wrong printed.

use std::path::PathBuf;

use scan2twin::cloud::PointCloud;
use scan2twin::layout::{Change, Layout, Placement, Pose, ScanRef};
use scan2twin::sim::scene::Scene;
use scan2twin::sim::score::{score_rescan_with_transients, IdMap, RescanScore};
use scan2twin::sim::truth::Changes;
use scan2twin::sim::{self, GroundTruth};
use scan2twin::twin::{ScanInput, ScanReport, Twin};

/// One seed's registered first layout and its ids mapped to the truth.
pub struct Seed<'a> {
    pub twin: &'a Twin,
    pub seed: u64,
    pub previous: Layout,
    pub ids: IdMap,
}

/// The rescan arrives as a cloud in memory or as a file (the daemon's path:
/// `Twin::process` reads and downsamples it).
pub enum Input {
    Cloud(PointCloud),
    File(PathBuf),
}

/// What one rescan gave.
pub struct Verdict {
    pub ok: bool,
    pub site: Option<Pose>,
    /// The reported changes, `kind facility model`, sorted: what must be the
    /// same whatever the file format.
    pub changes: Vec<String>,
    pub score: RescanScore,
    pub total_secs: f64,
}

impl<'a> Seed<'a> {
    /// Registers `scene`'s first scan automatically (as the daemon does) and
    /// maps its facilities to the truth by footprint centre; prints a line.
    pub fn first(twin: &'a Twin, seed: u64, scene: &Scene) -> Seed<'a> {
        let scan = sim::simulate(scene).expect("simulate");
        Seed::from_cloud(twin, seed, scene, scan.cloud)
    }

    /// [`Seed::first`] of a scan already simulated.
    pub fn from_cloud(twin: &'a Twin, seed: u64, scene: &Scene, cloud: PointCloud) -> Seed<'a> {
        let report = twin
            .process_cloud(cloud, ScanRef::default(), &ScanInput::default(), None)
            .expect("first scan");
        let centre = |p: &Placement| twin.footprint_centre(p);
        let truth = GroundTruth::of_scene(scene, None);
        let ids = IdMap::by_footprint(&report.layout, &truth, &centre, 1.0);
        let case = Seed {
            twin,
            seed,
            previous: report.layout,
            ids,
        };
        let wrong = case.wrong_first(scene);
        println!(
            "seed {seed}: first scan placements from the truth (box centre, turn): {}",
            case.first_errors(&truth).join("; ")
        );
        println!(
            "seed {seed}: first scan {} placements, {} mapped to the truth{}",
            case.previous.placements.len(),
            case.ids.0.len(),
            if wrong.is_empty() {
                String::new()
            } else {
                format!(", not matching a true machine: {wrong:?}")
            }
        );
        case
    }

    /// Per first-scan placement mapped to a true machine of its model: how far
    /// its model's box centre lies from the true one (mm) and how far it is
    /// turned (degrees, modulo 180: a symmetric box found turned is right) —
    /// the site frame a rescan is aligned to.
    fn first_errors(&self, truth: &GroundTruth) -> Vec<String> {
        let mut out = Vec::new();
        for p in &self.previous.placements {
            let Some(t) = self
                .ids
                .truth_of(&p.facility)
                .and_then(|f| truth.placements.iter().find(|t| t.facility == f))
                .filter(|t| t.model == p.model)
            else {
                continue;
            };
            let mut at_truth = p.clone();
            at_truth.world_from_model = t.world_from_model;
            let (c, w) = (
                self.twin.footprint_centre(p),
                self.twin.footprint_centre(&at_truth),
            );
            let mm = ((c[0] - w[0]).powi(2) + (c[1] - w[1]).powi(2)).sqrt() * 1000.0;
            let deg = p
                .pose()
                .rotation_to_deg(&Pose::from_rows(&t.world_from_model));
            let deg = deg.min((180.0 - deg).abs());
            out.push(format!(
                "{} {} at ({:.1}, {:.1}): {mm:.1} mm, {deg:.3}°",
                p.facility, p.model, c[0], c[1]
            ));
        }
        out
    }

    /// First-scan placements that map to no true machine or to one of another model.
    pub fn wrong_first(&self, scene: &Scene) -> Vec<String> {
        self.previous
            .placements
            .iter()
            .filter(|p| {
                self.ids.truth_of(&p.facility).is_none_or(|t| {
                    scene
                        .objects
                        .iter()
                        .find(|o| o.facility == t)
                        .map(|o| &o.model)
                        != Some(&p.model)
                })
            })
            .map(|p| format!("{} {} ({:?})", p.facility, p.model, p.status))
            .collect()
    }

    fn report(&self, input: Input) -> Result<ScanReport, String> {
        let r = match input {
            Input::Cloud(cloud) => self.twin.process_cloud(
                cloud,
                ScanRef::default(),
                &ScanInput::default(),
                Some(&self.previous),
            ),
            Input::File(path) => self.twin.process(
                &ScanInput {
                    path,
                    ..Default::default()
                },
                Some(&self.previous),
            ),
        };
        r.map_err(|e| e.to_string())
    }

    /// Checks one rescan's report against `truth` (`changed` is the changed
    /// scene); prints what is wrong.
    pub fn judge(&self, kind: &str, truth: &Changes, changed: &Scene, input: Input) -> Verdict {
        let seed = self.seed;
        let report = match self.report(input) {
            Ok(r) => r,
            Err(e) => {
                println!("{kind} seed {seed}: failed: {e}");
                return Verdict {
                    ok: false,
                    site: None,
                    changes: vec![format!("failed: {e}")],
                    score: RescanScore::default(),
                    total_secs: 0.0,
                };
            }
        };
        let d = report.diff.clone().unwrap_or_default();
        let twin = self.twin;
        let centre = |p: &Placement| twin.footprint_centre(p);
        let after = GroundTruth::of_scene(changed, None);
        let score = score_rescan_with_transients(
            &d,
            &report.layout,
            &self.ids,
            &truth.changes,
            &truth.transients,
            &after,
            &centre,
            0.5,
        );
        let a = report.layout.alignment;
        let t = report.timings;
        println!(
            "{kind} seed {seed}: {} true, {} reported, {} points, align {:?} ({:.2} s), total {:.1} s (read {:.1}, segment {:.1}, register {:.1}){}{}",
            truth.changes.len(),
            d.changes.len(),
            report.points.cloud.len(),
            a.map(|a| (a.status, (a.explained * 100.0).round())),
            t.align_secs,
            t.total_secs,
            t.read_secs,
            t.segment_secs,
            t.register_secs,
            transient_note(truth, &score),
            if score.all_right() { "" } else { "  ← not all right" }
        );
        self.explain(&report, &d.changes, &score);
        let mut changes: Vec<String> = d.changes.iter().map(change_key).collect();
        changes.sort();
        Verdict {
            ok: score.all_right(),
            site: report.layout.site_from_scan.map(|r| Pose::from_rows(&r)),
            changes,
            score,
            total_secs: t.total_secs,
        }
    }

    /// Prints the missed changes, the small moves reported and the false ones.
    fn explain(&self, report: &ScanReport, reported: &[Change], score: &RescanScore) {
        for c in &score.missed {
            let how = self
                .ids
                .0
                .iter()
                .find(|(_, t)| **t == c.facility)
                .and_then(|(f, _)| report.facilities.iter().find(|r| &r.facility == f))
                .map(|r| (&r.facility, &r.resolution));
            println!(
                "   missed {:?} {} {} ({how:?})",
                c.kind, c.facility, c.model
            );
        }
        let rmse_mm = |l: &Layout, facility: &str| {
            l.placements
                .iter()
                .find(|p| p.facility == facility)
                .map(|p| (p.rmse_m * 1000.0).round())
        };
        for g in reported
            .iter()
            .filter(|g| g.translation_m.is_some_and(|t| t < 0.2))
        {
            println!(
                "   small {:?} {} {}: {:.3} m, {:.1}°, rmse {:?} → {:?} mm",
                g.kind,
                g.facility,
                g.model,
                g.translation_m.unwrap_or(0.0),
                g.rotation_deg.unwrap_or(0.0),
                rmse_mm(&self.previous, &g.facility),
                rmse_mm(&report.layout, &g.facility),
            );
        }
        for g in &score.false_changes {
            println!(
                "   false {:?} {} {} ({:?} m, {:?}°; rmse {:?} → {:?} mm; truth {:?})",
                g.kind,
                g.facility,
                g.model,
                g.translation_m.map(|v| (v * 1000.0).round() / 1000.0),
                g.rotation_deg.map(|v| (v * 10.0).round() / 10.0),
                rmse_mm(&self.previous, &g.facility),
                rmse_mm(&report.layout, &g.facility),
                self.ids.truth_of(&g.facility)
            );
            if let Some(r) = report.facilities.iter().find(|r| r.facility == g.facility) {
                println!(
                    "     {:?}; step 1 fitness {:.2}, coverage {:.2}, moved {:?} m",
                    r.resolution, r.step1_fitness, r.step1_coverage, r.step1_translation_m
                );
            }
        }
    }
}

/// `; transients: 4, 1 appeared, 0 became facilities` when there are any.
fn transient_note(truth: &Changes, score: &RescanScore) -> String {
    if truth.transients.is_empty() {
        return String::new();
    }
    format!(
        "; transients {}: {} appeared, {} became facilities",
        truth.transients.len(),
        score.transients_appeared,
        score.transients_as_facilities
    )
}

/// A reported change as the format comparison holds it.
fn change_key(c: &Change) -> String {
    format!(
        "{:?} {} {}{}",
        c.kind,
        c.facility,
        c.model,
        c.model_before
            .as_deref()
            .map(|m| format!(" (was {m})"))
            .unwrap_or_default()
    )
}

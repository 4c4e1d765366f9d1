//! The viewer's layout, which a viewer opens on: the 3-D hall beside a
//! top-down plan of the same width, the change log small below the plan, the
//! side panels folded away so the views get the screen.
//!
//! The 3-D view leaves out `world/scan/ceiling` (the structure above the
//! tallest machine): from outside, the ceiling and upper walls are a grey box
//! that hides every machine. It is in the recording; a person adds it back in
//! the viewer's blueprint panel. Labels are kept for facilities only (regions
//! and stations are logged with theirs hidden), so they do not pile up.

use rerun::blueprint::components::PanelState;
use rerun::blueprint::{
    Blueprint, BlueprintActivation, BlueprintPanel, Horizontal, SelectionPanel, Spatial2DView,
    Spatial3DView, TextLogView, TimePanel, Vertical,
};
use rerun::RecordingStream;

/// The 3-D view's contents: the world without the ceiling.
const HALL_CONTENTS: [&str; 2] = ["+ $origin/**", "- /world/scan/ceiling/**"];

/// Sends the layout; a failure only costs the layout (the viewer picks its own).
pub fn send(stream: &RecordingStream) {
    let layout = Horizontal::new([
        Spatial3DView::new("Hall (3-D, ceiling hidden)")
            .with_origin("/world")
            .with_contents(HALL_CONTENTS)
            .into(),
        Vertical::new([
            Spatial2DView::new("Plan (top-down, north up)")
                .with_origin("/plan")
                .into(),
            TextLogView::new("Changes").with_origin("/log").into(),
        ])
        .with_row_shares([4.0, 1.0])
        .into(),
    ])
    .with_column_shares([1.0, 1.0]);
    let activation = BlueprintActivation {
        make_active: true,
        make_default: true,
    };
    let blueprint = Blueprint::new(layout)
        .with_blueprint_panel(BlueprintPanel::from_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::from_state(PanelState::Collapsed))
        .with_time_panel(TimePanel::new().with_state(PanelState::Collapsed));
    if let Err(e) = blueprint.send(stream, activation) {
        tracing::warn!(error = %e, "viz: the viewer layout was not sent");
    }
}

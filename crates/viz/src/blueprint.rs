//! The viewer's layout: the 3-D view beside a top-down plan, the change log below it.

use rerun::blueprint::{
    Blueprint, BlueprintActivation, Horizontal, Spatial2DView, Spatial3DView, TextLogView, Vertical,
};
use rerun::RecordingStream;

/// Sends the layout; a failure only costs the layout (the viewer picks its own).
pub fn send(stream: &RecordingStream) {
    let layout = Horizontal::new([
        Spatial3DView::new("Hall (3-D)")
            .with_origin("/world")
            .into(),
        Vertical::new([
            Spatial2DView::new("Plan (top-down, north up)")
                .with_origin("/plan")
                .into(),
            TextLogView::new("Changes").with_origin("/log").into(),
        ])
        .with_row_shares([2.0, 1.0])
        .into(),
    ])
    .with_column_shares([3.0, 2.0]);
    let activation = BlueprintActivation {
        make_active: true,
        make_default: true,
    };
    if let Err(e) = Blueprint::new(layout).send(stream, activation) {
        tracing::warn!(error = %e, "viz: the viewer layout was not sent");
    }
}

//! Progress bars for long CLI work, on stderr and only when stderr is a terminal.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A bar of `len` steps (0 when the length is learnt later) labelled `what`.
pub fn bar(len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    if let Ok(style) =
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {elapsed} {wide_msg}")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_prefix(what.to_string());
    bar
}

/// A bar for reading a scan, fed by the ingest (hidden when stderr is not a
/// terminal; the ingest then logs a tracing event per 10 %). Finishes itself
/// when the read is done.
pub fn read_observer(what: &str) -> scan2twin::ingest::ProgressObserver {
    let bar = bar(0, what);
    scan2twin::ingest::ProgressObserver::new(move |p| {
        show_read(&bar, p);
    })
}

/// Shows one read-progress report on `bar`; true (and the bar cleared) when the read is done.
pub fn show_read(bar: &ProgressBar, p: &scan2twin::ingest::ReadProgress) -> bool {
    if let Some(n) = p.points_expected {
        bar.set_length(n);
    }
    bar.set_position(p.points_read);
    bar.set_message(format!("{} voxels", p.voxels));
    if p.done {
        bar.finish_and_clear();
    }
    p.done
}

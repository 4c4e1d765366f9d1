//! The disk guard's hold on the inbox: below `[server] min_free_disk_gb` a
//! complete scan is left where it is (the next sweep offers it again, so it is
//! taken once there is room); the figure and its logging are `state::disk`.
//! Scans already taken are processed: the guard stops new data coming in,
//! never work on what is there.

use crate::state::Hub;

/// Whether the inbox may take a scan now.
pub(super) fn admits(hub: &Hub) -> bool {
    hub.disk
        .check(&hub.dirs.data, hub.settings.server.min_free_disk_gb)
        .admits()
}

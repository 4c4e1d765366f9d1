//! How long the oldest scan in the queue has waited, for `/metrics`
//! (`scan2twin_queue_oldest_age_seconds`): a queue that grows old is a worker
//! that is stuck or a library that is missing.

use crate::{Result, Store};

impl Store {
    /// When the oldest scan not yet done or failed arrived (the store's RFC 3339 text); `None`: none waits.
    pub fn oldest_queued_at(&mut self) -> Result<Option<String>> {
        self.with_conn(|c| {
            Ok(c.query_one(
                "SELECT MIN(received_at) FROM scans WHERE status IN ('receiving', 'queued', 'processing')",
                &[],
            )?
            .opt_text(0)?)
        })
    }
}

#[cfg(test)]
mod tests {
    use crate::Store;

    #[test]
    fn the_oldest_waiting_scan_is_the_first_not_finished() {
        let mut store = Store::open_in_memory().unwrap();
        let mut store = store.site(crate::DEFAULT_SITE);
        assert_eq!(store.oldest_queued_at().unwrap(), None);
        let first = store
            .insert_scan("a.ply", "inbox", 1, |id| id.into())
            .unwrap();
        store.mark_queued(&first.id).unwrap();
        let second = store
            .insert_scan("b.ply", "inbox", 1, |id| id.into())
            .unwrap();
        store.mark_queued(&second.id).unwrap();
        assert_eq!(
            store.oldest_queued_at().unwrap(),
            Some(first.received_at.clone())
        );
        let claimed = store.claim_next().unwrap().unwrap();
        store
            .fail_scan(&claimed.id, "unreadable", "q/a.ply")
            .unwrap();
        assert_eq!(store.oldest_queued_at().unwrap(), Some(second.received_at));
    }
}

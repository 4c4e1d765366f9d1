//! The daemon's live recording as a web viewer needs to find it: where its
//! gRPC server listens, and which instance of `world/facilities` each facility
//! is in the scan logged last (so a link can select one). The recorder of a
//! `serve` sink publishes it; the daemon's `/viewer` reads it. One served
//! recording per process (a daemon has one).

use std::net::SocketAddr;
use std::sync::{Mutex, MutexGuard, OnceLock};

/// A recording served over gRPC.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Served {
    /// Where the gRPC server listens.
    pub addr: SocketAddr,
    pub recording_id: String,
}

impl Served {
    /// The proxy URL a viewer connects to: `host` stands in for an unspecified
    /// listening address (`0.0.0.0`), so a browser elsewhere reaches it by the
    /// name it reached the daemon by.
    pub fn proxy_url(&self, host: &str) -> String {
        let port = self.addr.port();
        if self.addr.ip().is_unspecified() {
            format!("rerun+http://{host}:{port}/proxy")
        } else {
            format!("rerun+http://{}/proxy", self.addr)
        }
    }
}

#[derive(Default)]
struct State {
    served: Option<Served>,
    /// Facility ids in the order of the last scan's `world/facilities` batch.
    facilities: Vec<String>,
}

fn state() -> MutexGuard<'static, State> {
    static STATE: OnceLock<Mutex<State>> = OnceLock::new();
    STATE
        .get_or_init(Mutex::default)
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// The recording this process serves, if any.
pub fn served() -> Option<Served> {
    state().served.clone()
}

/// The instance of facility `id` in `world/facilities` (and `plan/facilities`)
/// of the scan logged last.
pub fn facility_instance(id: &str) -> Option<usize> {
    state().facilities.iter().position(|f| f == id)
}

#[cfg(feature = "rerun")]
pub(crate) fn publish(served: Served) {
    let mut s = state();
    s.served = Some(served);
    s.facilities.clear();
}

#[cfg(feature = "rerun")]
pub(crate) fn withdraw() {
    *state() = State::default();
}

#[cfg(feature = "rerun")]
pub(crate) fn set_facilities(ids: Vec<String>) {
    state().facilities = ids;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_proxy_url_names_the_host_only_for_an_unspecified_address() {
        let on = |addr: &str| Served {
            addr: addr.parse().unwrap(),
            recording_id: "r".into(),
        };
        assert_eq!(
            on("127.0.0.1:9877").proxy_url("hall-pc"),
            "rerun+http://127.0.0.1:9877/proxy"
        );
        assert_eq!(
            on("0.0.0.0:9877").proxy_url("hall-pc"),
            "rerun+http://hall-pc:9877/proxy"
        );
    }
}

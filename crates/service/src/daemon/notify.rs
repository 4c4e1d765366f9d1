//! systemd's service notifications (`sd_notify(3)`), for a unit with
//! `Type=notify` and `WatchdogSec=`: `READY=1` once the daemon runs (listener
//! bound, recovery and warm-up done), `WATCHDOG=1` every half of
//! `$WATCHDOG_USEC` while the runtime answers, `STOPPING=1` when it begins to
//! stop, and `STATUS=` lines `systemctl status` shows.
//!
//! The protocol is one datagram per message to the Unix socket named by
//! `$NOTIFY_SOCKET` (a path, or `@name` in the abstract namespace). Without
//! that variable — not under systemd, or `Type=simple` — every call does
//! nothing. The socket does not block: a datagram queue the supervisor does
//! not read (it holds ten by default) drops the message instead of stalling
//! the runtime or the shutdown. A message that cannot be sent is logged once
//! at debug level: the daemon never fails because its supervisor is not
//! listening.

use std::os::unix::net::UnixDatagram;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Where notifications go; a no-op without `$NOTIFY_SOCKET`.
#[derive(Debug)]
pub struct Notifier {
    target: Option<(UnixDatagram, std::os::unix::net::SocketAddr)>,
    warned: AtomicBool,
}

impl Notifier {
    /// The notifier `$NOTIFY_SOCKET` names (none when it is unset or unusable).
    pub fn from_env() -> Notifier {
        let addr = std::env::var_os("NOTIFY_SOCKET").and_then(|n| socket_addr(n.to_str()?));
        Notifier::to(addr)
    }

    /// The notifier of one socket address (none: a no-op); its socket never blocks.
    fn to(addr: Option<std::os::unix::net::SocketAddr>) -> Notifier {
        let target = addr.and_then(|addr| {
            let socket = UnixDatagram::unbound().ok()?;
            socket.set_nonblocking(true).ok()?;
            Some((socket, addr))
        });
        Notifier {
            target,
            warned: AtomicBool::new(false),
        }
    }

    /// Sends one message (`KEY=value` lines).
    pub fn send(&self, message: &str) {
        let Some((socket, addr)) = &self.target else {
            return;
        };
        if let Err(e) = socket.send_to_addr(message.as_bytes(), addr) {
            if !self.warned.swap(true, Ordering::Relaxed) {
                tracing::debug!(error = %e, "systemd notification not sent");
            }
        }
    }

    /// The daemon runs: `READY=1` with its status line.
    pub fn ready(&self) {
        self.send("READY=1\nSTATUS=running: watching the inbox, serving the API");
    }

    /// What the daemon is doing now, for `systemctl status`.
    pub fn status(&self, text: &str) {
        self.send(&format!("STATUS={}", text.replace('\n', " ")));
    }

    /// Shutdown began: `STOPPING=1`.
    pub fn stopping(&self) {
        self.send("STOPPING=1\nSTATUS=stopping: finishing the scan in progress");
    }

    /// Pings `WATCHDOG=1` every half of `$WATCHDOG_USEC` (for this process:
    /// `$WATCHDOG_PID`, when set, must be ours) until the runtime ends; the
    /// pings come from a task on the daemon's runtime, so a wedged runtime
    /// misses them and systemd restarts the daemon.
    pub fn start_watchdog(self: &Arc<Self>) {
        let Some(interval) = watchdog_interval() else {
            return;
        };
        if self.target.is_none() {
            return;
        }
        let me = self.clone();
        let every = interval / 2;
        tracing::info!(
            every_secs = every.as_secs_f64(),
            "systemd watchdog: pinging"
        );
        tokio::spawn(async move {
            let mut tick = tokio::time::interval(every);
            loop {
                tick.tick().await;
                me.send("WATCHDOG=1");
            }
        });
    }
}

/// The watchdog's timeout from `$WATCHDOG_USEC`, when it is meant for this process.
fn watchdog_interval() -> Option<Duration> {
    if let Some(pid) = std::env::var_os("WATCHDOG_PID") {
        if pid.to_str()?.parse::<u32>().ok()? != std::process::id() {
            return None;
        }
    }
    let usec: u64 = std::env::var("WATCHDOG_USEC").ok()?.parse().ok()?;
    (usec > 0).then(|| Duration::from_micros(usec))
}

/// `$NOTIFY_SOCKET` as an address: a path, or `@name` (Linux's abstract namespace).
fn socket_addr(name: &str) -> Option<std::os::unix::net::SocketAddr> {
    if let Some(abstract_name) = name.strip_prefix('@') {
        #[cfg(target_os = "linux")]
        {
            use std::os::linux::net::SocketAddrExt;
            return std::os::unix::net::SocketAddr::from_abstract_name(abstract_name).ok();
        }
        #[cfg(not(target_os = "linux"))]
        {
            let _ = abstract_name;
            return None;
        }
    }
    std::os::unix::net::SocketAddr::from_pathname(name).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_reach_the_socket_named_by_a_path_and_by_an_abstract_name() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("notify.sock");
        let listener = UnixDatagram::bind(&path).unwrap();
        let name = format!("@scan2twin-notify-test-{}", std::process::id());
        let abstract_listener = UnixDatagram::bind_addr(&socket_addr(&name).unwrap()).unwrap();
        for (target, socket) in [
            (path.to_str().unwrap(), &listener),
            (name.as_str(), &abstract_listener),
        ] {
            Notifier::to(socket_addr(target)).ready();
            let mut buf = [0u8; 256];
            let len = socket.recv(&mut buf).unwrap();
            let text = std::str::from_utf8(&buf[..len]).unwrap();
            assert!(text.starts_with("READY=1\nSTATUS=running"), "{text}");
        }
        Notifier::to(None).ready(); // nothing to send to: no effect, no panic
    }

    /// A supervisor that does not read must not stall the daemon: once its
    /// queue is full, messages are dropped, not waited on.
    #[test]
    fn a_full_queue_drops_messages_instead_of_blocking() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("notify.sock");
        let _unread = UnixDatagram::bind(&path).unwrap();
        let n = Notifier::to(socket_addr(path.to_str().unwrap()));
        let start = std::time::Instant::now();
        for _ in 0..1000 {
            n.send("WATCHDOG=1");
        }
        assert!(
            start.elapsed() < Duration::from_secs(5),
            "{:?}",
            start.elapsed()
        );
        assert!(n.warned.load(Ordering::Relaxed), "the drop was noted");
    }
}

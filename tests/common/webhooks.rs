//! A local webhook receiver for tests of several daemons: it listens on
//! 127.0.0.1 port 0, answers every POST 200 after a short hold (so two
//! senders of one delivery would overlap), and records each request's
//! `X-Scan2twin-Event` id and whether another request of the same id was
//! in flight meanwhile. [`read_request`] reads one request off a connection
//! for the other test receivers too.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// What the receiver saw, shared with its connection threads.
#[derive(Debug, Default)]
struct Seen {
    /// Event ids in the order their requests arrived.
    ids: Vec<String>,
    /// Requests in flight now, by event id.
    in_flight: BTreeMap<String, usize>,
    /// Event ids that arrived while a request of the same id was in flight.
    overlapping: Vec<String>,
}

/// The receiver; its threads stop with the test process.
pub struct Receiver {
    pub url: String,
    seen: Arc<Mutex<Seen>>,
}

impl Receiver {
    /// Starts it; each POST is answered after `hold`.
    pub fn start(hold: Duration) -> Receiver {
        let listener = TcpListener::bind("127.0.0.1:0").expect("bind a receiver port");
        let url = format!("http://{}/hook", listener.local_addr().unwrap());
        let seen = Arc::new(Mutex::new(Seen::default()));
        let shared = seen.clone();
        std::thread::spawn(move || {
            for stream in listener.incoming().map_while(Result::ok) {
                let shared = shared.clone();
                std::thread::spawn(move || serve(stream, &shared, hold));
            }
        });
        Receiver { url, seen }
    }

    /// Every request's event id, in arrival order.
    pub fn ids(&self) -> Vec<String> {
        self.seen.lock().unwrap().ids.clone()
    }

    /// Event ids that were sent twice at the same time.
    pub fn overlapping(&self) -> Vec<String> {
        self.seen.lock().unwrap().overlapping.clone()
    }
}

/// One request's head: the lowercased headers (None when the peer closed).
fn read_head(reader: &mut BufReader<TcpStream>) -> Option<BTreeMap<String, String>> {
    let mut line = String::new();
    if reader.read_line(&mut line).ok()? == 0 {
        return None;
    }
    let mut headers = BTreeMap::new();
    for _ in 0..100 {
        let mut h = String::new();
        if reader.read_line(&mut h).ok()? == 0 {
            return None;
        }
        let h = h.trim_end();
        if h.is_empty() {
            return Some(headers);
        }
        if let Some((k, v)) = h.split_once(':') {
            headers.insert(k.trim().to_ascii_lowercase(), v.trim().to_string());
        }
    }
    None
}

/// One whole request off `reader`: its lowercased headers and its body (None
/// when the peer closed or the body was cut short).
pub fn read_request(
    reader: &mut BufReader<TcpStream>,
) -> Option<(BTreeMap<String, String>, Vec<u8>)> {
    let headers = read_head(reader)?;
    let len: usize = headers
        .get("content-length")
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    let mut body = vec![0; len];
    reader.read_exact(&mut body).ok()?;
    Some((headers, body))
}

/// Answers the requests of one connection.
fn serve(stream: TcpStream, seen: &Mutex<Seen>, hold: Duration) {
    let _ = stream.set_read_timeout(Some(Duration::from_secs(30)));
    let Ok(mut writer) = stream.try_clone() else {
        return;
    };
    let mut reader = BufReader::new(stream);
    while let Some((headers, _body)) = read_request(&mut reader) {
        let id = headers
            .get("x-scan2twin-event")
            .cloned()
            .unwrap_or_default();
        {
            let mut s = seen.lock().unwrap();
            s.ids.push(id.clone());
            let n = s.in_flight.entry(id.clone()).or_default();
            *n += 1;
            if *n > 1 {
                s.overlapping.push(id.clone());
            }
        }
        std::thread::sleep(hold);
        if let Some(n) = seen.lock().unwrap().in_flight.get_mut(&id) {
            *n -= 1;
        }
        if writer
            .write_all(b"HTTP/1.1 200 OK\r\ncontent-length: 0\r\n\r\n")
            .is_err()
        {
            return;
        }
    }
}

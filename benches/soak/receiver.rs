//! The soak's webhook receiver: a small HTTP/1.1 server on 127.0.0.1 that is
//! down half the time. Time is cut into windows of `window`: up, answering
//! 503, up, refusing connections (the listener is closed, open connections
//! are cut) — over and over until [`Receiver::stay_up`]. It records every
//! request: the `X-Scan2twin-Event` id and what it answered.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// What the receiver does at a moment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    Up,
    Unavailable,
    Refusing,
}

/// What one request got.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Answer {
    /// 200: the event counts as delivered.
    Ok,
    /// 503.
    Unavailable,
    /// The connection was cut without an answer (a refusing window began).
    Cut,
}

/// The running receiver.
pub struct Receiver {
    pub addr: SocketAddr,
    schedule: Arc<Schedule>,
    log: Arc<Mutex<Vec<(String, Answer)>>>,
}

/// The windows, from the receiver's start; `up_for_good` ends them.
struct Schedule {
    start: Instant,
    window: Duration,
    up_for_good: AtomicBool,
}

impl Schedule {
    fn mode(&self) -> Mode {
        if self.up_for_good.load(Ordering::Relaxed) {
            return Mode::Up;
        }
        let k = (self.start.elapsed().as_secs_f64() / self.window.as_secs_f64()) as u64;
        match k % 4 {
            1 => Mode::Unavailable,
            3 => Mode::Refusing,
            _ => Mode::Up,
        }
    }
}

impl Receiver {
    /// Binds a free port and serves on a thread of its own.
    pub fn start(window: Duration) -> Receiver {
        let listener = TcpListener::bind("127.0.0.1:0").expect("bind the receiver");
        let addr = listener.local_addr().expect("receiver address");
        let schedule = Arc::new(Schedule {
            start: Instant::now(),
            window,
            up_for_good: AtomicBool::new(false),
        });
        let log = Arc::new(Mutex::new(Vec::new()));
        let (s, l) = (schedule.clone(), log.clone());
        std::thread::spawn(move || accept_loop(Some(listener), addr, &s, &l));
        Receiver {
            addr,
            schedule,
            log,
        }
    }

    /// From now on every request is answered 200.
    pub fn stay_up(&self) {
        self.schedule.up_for_good.store(true, Ordering::Relaxed);
    }

    /// Every request so far: event id and answer, in arrival order.
    pub fn log(&self) -> Vec<(String, Answer)> {
        self.log.lock().map(|l| l.clone()).unwrap_or_default()
    }

    /// Event id → number of 200 answers.
    pub fn delivered(&self) -> BTreeMap<String, usize> {
        let mut out = BTreeMap::new();
        for (id, answer) in self.log() {
            if answer == Answer::Ok {
                *out.entry(id).or_insert(0) += 1;
            }
        }
        out
    }
}

/// Accepts while not refusing; closes the listener for a refusing window and
/// binds the same port again after it.
fn accept_loop(
    mut listener: Option<TcpListener>,
    addr: SocketAddr,
    schedule: &Arc<Schedule>,
    log: &Arc<Mutex<Vec<(String, Answer)>>>,
) {
    loop {
        let refusing = schedule.mode() == Mode::Refusing;
        if refusing {
            listener = None;
        } else if listener.is_none() {
            // The port was ours a moment ago; SO_REUSEADDR (std sets it) lets it be bound again.
            listener = TcpListener::bind(addr).ok();
        }
        let Some(l) = listener.as_ref() else {
            std::thread::sleep(Duration::from_millis(20));
            continue;
        };
        let _ = l.set_nonblocking(true);
        match l.accept() {
            Ok((stream, _)) => {
                let (s, lg) = (schedule.clone(), log.clone());
                std::thread::spawn(move || serve(stream, &s, &lg));
            }
            Err(_) => std::thread::sleep(Duration::from_millis(5)),
        }
    }
}

/// Answers the requests of one connection until it closes, a read stalls for
/// 10 s, or a refusing window cuts it.
fn serve(stream: TcpStream, schedule: &Schedule, log: &Mutex<Vec<(String, Answer)>>) {
    let _ = stream.set_nonblocking(false);
    let _ = stream.set_read_timeout(Some(Duration::from_secs(10)));
    let Ok(mut writer) = stream.try_clone() else {
        return;
    };
    let mut reader = BufReader::new(stream);
    // Bounded: a keep-alive connection carries at most this many requests.
    for _ in 0..100_000 {
        let Some(event_id) = read_request(&mut reader) else {
            return;
        };
        let (answer, reply): (Answer, &[u8]) = match schedule.mode() {
            Mode::Up => (Answer::Ok, b"HTTP/1.1 200 OK\r\ncontent-length: 0\r\n\r\n"),
            Mode::Unavailable => (
                Answer::Unavailable,
                b"HTTP/1.1 503 Service Unavailable\r\ncontent-length: 0\r\n\r\n",
            ),
            Mode::Refusing => (Answer::Cut, b""),
        };
        if let Ok(mut l) = log.lock() {
            l.push((event_id, answer));
        }
        if answer == Answer::Cut || writer.write_all(reply).is_err() {
            return;
        }
    }
}

/// Reads one request (line, headers, body); its event id, or `None` at the end.
fn read_request(reader: &mut BufReader<TcpStream>) -> Option<String> {
    let mut line = String::new();
    if reader.read_line(&mut line).ok()? == 0 {
        return None;
    }
    let (mut event_id, mut length) = (String::new(), 0usize);
    loop {
        let mut h = String::new();
        if reader.read_line(&mut h).ok()? == 0 {
            return None;
        }
        let h = h.trim_end();
        if h.is_empty() {
            break;
        }
        if let Some((k, v)) = h.split_once(':') {
            match k.trim().to_ascii_lowercase().as_str() {
                "x-scan2twin-event" => event_id = v.trim().to_string(),
                "content-length" => length = v.trim().parse().unwrap_or(0),
                _ => {}
            }
        }
    }
    let mut body = vec![0; length];
    reader.read_exact(&mut body).ok()?;
    Some(event_id)
}

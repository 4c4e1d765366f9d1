//! A `scan2twin serve` a benchmark runs: the release binary on port 0 in a
//! data folder, its address read from the line it prints, killed when dropped.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// A running daemon.
pub struct Serve {
    pub child: Child,
    /// `http://127.0.0.1:PORT`, without a path.
    pub base: String,
    pub data: PathBuf,
}

impl Serve {
    /// Starts `serve` with `data` as its data folder, the inbox's `stable_ms`
    /// at 200 and `env` besides; returns once it says where it listens.
    pub fn start(data: &Path, env: &[(&str, String)]) -> Serve {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_scan2twin"));
        cmd.args(["-q", "serve", "--listen", "127.0.0.1:0"])
            .env("SCAN2TWIN_DATA_DIR", data)
            .env("SCAN2TWIN_INBOX_STABLE_MS", "200")
            .stdout(Stdio::piped());
        for (k, v) in env {
            cmd.env(k, v);
        }
        let mut child = cmd.spawn().expect("serve");
        let mut lines = BufReader::new(child.stdout.take().expect("stdout")).lines();
        let base = loop {
            let line = lines.next().expect("daemon output").expect("line");
            if let Some(rest) = line.strip_prefix("scan2twin serving http://") {
                break format!("http://{}", rest.split('/').next().unwrap_or(""));
            }
        };
        std::thread::spawn(move || for _ in lines {});
        Serve {
            child,
            base,
            data: data.to_path_buf(),
        }
    }
}

impl Drop for Serve {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

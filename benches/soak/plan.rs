//! What the soak feeds: a library of three real models, a small simulated
//! hall and its rescans (the simulator, through the real binary), corrupt
//! files, and the order they go into the inbox.

use std::path::{Path, PathBuf};

use super::Args;

/// What one fed file is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A scan the daemon should process.
    Good,
    /// A byte-identical copy of the last good one, under a new name.
    Duplicate,
    /// A file it must quarantine.
    Corrupt,
}

/// One file fed into the inbox.
#[derive(Debug, Clone)]
pub struct Drop {
    pub name: String,
    pub source: PathBuf,
    pub kind: Kind,
    /// `NAME.part` then rename (else copied in place, seen by its close).
    pub rename: bool,
}

impl Drop {
    /// Puts the file into `inbox`.
    pub fn put(&self, inbox: &Path) {
        let to = inbox.join(&self.name);
        if self.rename {
            let part = inbox.join(format!("{}.part", self.name));
            std::fs::copy(&self.source, &part).expect("copy into the inbox");
            std::fs::rename(&part, &to).expect("rename in the inbox");
        } else {
            std::fs::copy(&self.source, &to).expect("copy into the inbox");
        }
    }
}

/// The files the drops are copied from.
pub struct Inputs {
    pub hall: PathBuf,
    pub rescans: Vec<PathBuf>,
    pub corrupt: Vec<PathBuf>,
}

fn run(args: &[&std::ffi::OsStr]) {
    super::common::run_scan2twin(args);
}

impl Inputs {
    /// The library in `<dir>/var/library.sqlite` (where the daemon looks), the
    /// hall (seed 5, two stations at 0.6°), `args.rescans` rescans (seeds 23…)
    /// and the corrupt files.
    pub fn build(dir: &Path, args: &Args) -> Inputs {
        let var = dir.join("var");
        std::fs::create_dir_all(&var).expect("data folder");
        let lib = var.join("library.sqlite");
        let mut import: Vec<std::ffi::OsString> = vec![
            "library".into(),
            "import".into(),
            "--db".into(),
            lib.clone().into(),
        ];
        for m in [
            "ariac/assembly_table.stl",
            "gazebo/dumpster.stl",
            "gazebo/control_console.stl",
        ] {
            import.push(super::common::data_file(&format!("models/{m}")).into());
        }
        run(&import.iter().map(|s| s.as_os_str()).collect::<Vec<_>>());
        let hall = dir.join("hall.ply");
        let o = |s: &str| std::ffi::OsString::from(s);
        let sim: Vec<std::ffi::OsString> = vec![
            o("simulate"),
            o("--random"),
            o("2"),
            o("--library"),
            lib.into(),
            o("--seed"),
            o("5"),
            o("--hall-m"),
            o("10"),
            o("8"),
            o("4"),
            o("--stations"),
            o("2"),
            o("--step-deg"),
            o("0.6"),
            o("--out"),
            hall.clone().into(),
        ];
        run(&sim.iter().map(|s| s.as_os_str()).collect::<Vec<_>>());
        let scene = dir.join("hall.scene.json");
        let rescans = (0..args.rescans)
            .map(|k| {
                let out = dir.join(format!("rescan-{}.ply", 23 + k));
                let seed = (23 + k).to_string();
                run(&[
                    "simulate".as_ref(),
                    scene.as_os_str(),
                    "--rescan".as_ref(),
                    "--seed".as_ref(),
                    seed.as_ref(),
                    "--out".as_ref(),
                    out.as_os_str(),
                ]);
                out
            })
            .collect();
        Inputs {
            corrupt: corrupt_files(dir, &hall),
            hall,
            rescans,
        }
    }

    /// The order of the feed: the hall first, then rescans in turn, every
    /// `corrupt_every`-th a corrupt file and every `duplicate_every`-th a
    /// duplicate of the last good one; every third copied in place.
    pub fn drops(&self, args: &Args) -> Vec<Drop> {
        let mut out = Vec::with_capacity(args.scans);
        let mut last_good = self.hall.clone();
        for i in 1..=args.scans {
            let (kind, source) = if i == 1 {
                (Kind::Good, self.hall.clone())
            } else if i % args.corrupt_every == 0 {
                let k = (i / args.corrupt_every) % self.corrupt.len();
                (Kind::Corrupt, self.corrupt[k].clone())
            } else if i % args.duplicate_every == 0 {
                (Kind::Duplicate, last_good.clone())
            } else {
                let s = self.rescans[i % self.rescans.len()].clone();
                last_good = s.clone();
                (Kind::Good, s)
            };
            let ext = source.extension().and_then(|e| e.to_str()).unwrap_or("ply");
            let tag = match kind {
                Kind::Good => "scan",
                Kind::Duplicate => "dup",
                Kind::Corrupt => "bad",
            };
            out.push(Drop {
                name: format!("soak-{i:04}-{tag}.{ext}"),
                source,
                kind,
                rename: i % 3 != 0,
            });
        }
        out
    }
}

/// A truncated PLY (its header and 40 % of the body), random bytes named
/// `.ply`, an empty `.pcd` and a text cloud that holds no numbers.
fn corrupt_files(dir: &Path, hall: &Path) -> Vec<PathBuf> {
    let bytes = std::fs::read(hall).expect("hall");
    let truncated = dir.join("truncated.ply");
    std::fs::write(&truncated, &bytes[..bytes.len() * 2 / 5]).expect("write");
    let random = dir.join("random.ply");
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    let noise: Vec<u8> = (0..65_536)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 24) as u8
        })
        .collect();
    std::fs::write(&random, noise).expect("write");
    let empty = dir.join("empty.pcd");
    std::fs::write(&empty, b"").expect("write");
    let words = dir.join("words.xyz");
    std::fs::write(&words, "x y z\nnot a point\nstill none\n").expect("write");
    vec![truncated, random, empty, words]
}

//! `scan2twin simulate`: a simulated terrestrial laser scan of a scene, or of a
//! random factory hall drawn from the model library, or a rescan of a scene with
//! known changes. Writes the scan, `…gt.json`, `…changes.json` (rescans) and
//! `…scene.json` (the scene that was scanned, so it can be rescanned later).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};

use scan2twin::config::Settings;
use scan2twin::library::{shape::read_shape, Library};
use scan2twin::mesh::{Mesh, ModelShape};
use scan2twin::sim::{
    self, Candidate, GroundTruth, RandomSceneParams, RescanParams, Scene, SceneFile,
};

use super::exit::UsageError;

#[derive(Debug, clap::Args)]
#[command(after_help = super::FORMATS_HELP)]
pub struct Args {
    /// The scene to scan (SCENE.json, see docs/formats.md). Not with --random.
    #[arg(value_name = "SCENE.json")]
    pub scene: Option<PathBuf>,
    /// The scan to write (.ply or .e57); its folder must exist.
    #[arg(long, value_name = "SCAN")]
    pub out: PathBuf,
    /// Seed for noise and random layouts (default: the scene's seed, else 1).
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    /// A random hall with this many machines from the library.
    #[arg(long, value_name = "N")]
    pub random: Option<usize>,
    /// The model library (default: the scene's "library", relative to the scene file, else var/library.sqlite).
    #[arg(long, value_name = "FILE")]
    pub library: Option<PathBuf>,
    /// Scanner stations of a random hall or a rescan.
    #[arg(long, value_name = "K")]
    pub stations: Option<usize>,
    /// Angular step of a random hall's scanner, degrees.
    #[arg(long, value_name = "DEG")]
    pub step_deg: Option<f64>,
    /// Hall size of a random hall, metres (x y z).
    #[arg(long, num_args = 3, value_names = ["X", "Y", "Z"])]
    pub hall_m: Option<Vec<f64>>,
    /// Scan a changed copy of SCENE: one large move, a turn, a creep, a removal, an arrival.
    #[arg(long)]
    pub rescan: bool,
    /// With --rescan: stations along an AGV's path at varying heights.
    #[arg(long)]
    pub agv: bool,
    /// With --random: this share of the machines (0–1) is scanned as a variant
    /// of its model — stretched 5–10 % along one or two axes, or 15–30 % of its
    /// length cut off at one end — while the truth and the library keep the
    /// model (approximate CAD; the scene file's `scan_variant`).
    #[arg(long, value_name = "SHARE")]
    pub variants: Option<f64>,
    /// With --rescan: people standing or walking in the aisles (transients:
    /// scanned, no changes; listed in …changes.json `transients`).
    #[arg(long, value_name = "N")]
    pub people: Option<usize>,
    /// With --rescan: carts and pallet stacks in the aisles (transients).
    #[arg(long, value_name = "N")]
    pub carts: Option<usize>,
    /// With --rescan: tripod stations and changes in one half of the hall only
    /// (x-low, x-high, y-low, y-high); the other half's facilities are listed
    /// as `unseen` in …changes.json.
    #[arg(long, value_name = "HALF")]
    pub half: Option<String>,
    /// SLAM drift of the stations' poses, growing along their path (in
    /// station order): the position error at the last station, metres.
    #[arg(long, value_name = "M")]
    pub drift_m: Option<f64>,
    /// SLAM drift: the heading error at the last station, degrees.
    #[arg(long, value_name = "DEG")]
    pub drift_deg: Option<f64>,
}

/// `--half`'s value as a half of the hall.
fn parse_half(text: &str) -> Result<sim::coverage::Half> {
    let (axis, low) = match text {
        "x-low" => (0, true),
        "x-high" => (0, false),
        "y-low" => (1, true),
        "y-high" => (1, false),
        _ => {
            return Err(UsageError(format!(
                "--half {text}: expected x-low, x-high, y-low or y-high"
            ))
            .into())
        }
    };
    Ok(sim::coverage::Half { axis, low })
}

/// Options that only make sense with another one, refused with a message.
fn check_combinations(args: &Args) -> Result<()> {
    let rescan_only = [
        ("--people", args.people.is_some()),
        ("--carts", args.carts.is_some()),
        ("--half", args.half.is_some()),
    ];
    if let Some((name, _)) = rescan_only.iter().find(|(_, given)| *given && !args.rescan) {
        return Err(UsageError(format!("{name} needs --rescan")).into());
    }
    if args.variants.is_some() && args.random.is_none() {
        return Err(UsageError(
            "--variants needs --random (a scene file names each placement's scan_variant)".into(),
        )
        .into());
    }
    if let Some(v) = args.variants.filter(|v| !(0.0..=1.0).contains(v)) {
        return Err(UsageError(format!("--variants {v}: a share in [0, 1]")).into());
    }
    Ok(())
}

/// The mesh of a library model, for the simulator.
fn library_mesh(lib: &Library, name: &str) -> Result<Mesh> {
    let record = lib.get(name)?;
    match read_shape(&record)? {
        ModelShape::Mesh(m) => Ok(m),
        ModelShape::Points(_) => {
            anyhow::bail!("model {name:?} is a point cloud; the simulator needs a mesh")
        }
    }
}

/// Machine-like library models: meshes between 0.3 m and 12 m long.
fn candidates(lib: &Library) -> Result<Vec<Candidate>> {
    let mut out = Vec::new();
    for r in lib.list()? {
        if r.triangles == 0 || r.length_m < 0.3 || r.length_m > 12.0 || r.height_m < 0.1 {
            continue;
        }
        out.push(Candidate::new(r.name.clone(), library_mesh(lib, &r.name)?));
    }
    Ok(out)
}

fn sidecar(out: &Path, suffix: &str) -> PathBuf {
    let stem = out.file_stem().and_then(|s| s.to_str()).unwrap_or("scan");
    out.with_file_name(format!("{stem}.{suffix}"))
}

/// `library` as a scene file at `scene` names it: relative to the scene's
/// folder when both are on one tree, else absolute.
fn library_from(scene: &Path, library: &Path) -> String {
    let absolute = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let library = absolute(library);
    let folder = absolute(
        scene
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new(".")),
    );
    relative(&library, &folder)
        .unwrap_or(library)
        .display()
        .to_string()
}

/// `path` relative to `base` (both absolute), `None` when they share no root.
fn relative(path: &Path, base: &Path) -> Option<PathBuf> {
    let (p, b): (Vec<_>, Vec<_>) = (path.components().collect(), base.components().collect());
    let common = p.iter().zip(&b).take_while(|(x, y)| x == y).count();
    if common == 0 {
        return None;
    }
    let mut out: PathBuf = b[common..].iter().map(|_| "..").collect();
    out.extend(&p[common..]);
    Some(out)
}

/// The files a run writes, so that a failed run leaves none of them behind
/// (only the ones it created: a file that was there before is the user's).
struct Outputs {
    new: Vec<PathBuf>,
}

impl Outputs {
    fn before_writing(scan: &Path, scene: &Path) -> Self {
        let (gt, changes) = sim::sidecar_paths(scan);
        let new = [scan.to_path_buf(), gt, changes, scene.to_path_buf()]
            .into_iter()
            .filter(|p| !p.exists())
            .collect();
        Self { new }
    }

    fn or_remove<T>(&self, write: impl FnOnce() -> Result<T>) -> Result<T> {
        let result = write();
        if result.is_err() {
            for p in &self.new {
                let _ = std::fs::remove_file(p);
            }
        }
        result
    }
}

/// An existing library (simulate never creates one).
fn open_library(path: &Path) -> Result<Library> {
    if !path.is_file() {
        return Err(super::exit::BadInput(format!(
            "{}: no model library there (create one with `scan2twin library import`)",
            path.display()
        ))
        .into());
    }
    Ok(Library::open(path)?)
}

pub fn run(args: &Args, settings: &Settings) -> Result<()> {
    super::files::check_out_dir(&args.out)?;
    let ext = args
        .out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if !matches!(ext.as_deref(), Some("ply" | "e57")) {
        return Err(UsageError(format!(
            "--out {}: a simulated scan is written as .ply or .e57",
            args.out.display()
        ))
        .into());
    }
    check_combinations(args)?;
    let started = Instant::now();
    let (mut scene, lib_path) = match (&args.scene, args.random) {
        (Some(_), Some(_)) => {
            return Err(UsageError("give a SCENE.json or --random N, not both".into()).into())
        }
        (None, None) => return Err(UsageError("give a SCENE.json or --random N".into()).into()),
        (None, Some(n)) => random_hall(args, settings, n)?,
        (Some(path), None) => scene_from_file(args, settings, path)?,
    };
    if let Some(seed) = args.seed {
        scene.seed = seed;
    }
    let changes = if args.rescan {
        let r = rescan_of(args, &scene, &lib_path)?;
        scene = r.scene;
        Some(r.changes)
    } else {
        None
    };
    if let Some(m) = args.drift_m {
        scene.scanner.drift.end_m = m;
    }
    if let Some(deg) = args.drift_deg {
        scene.scanner.drift.end_yaw_deg = deg;
    }
    let drawn_secs = started.elapsed().as_secs_f64();
    let scan = sim::simulate(&scene).context("ray casting the scene")?;
    let scan_secs = started.elapsed().as_secs_f64() - drawn_secs;
    let written = write_all(args, &mut scene, &lib_path, &scan, changes.as_ref())?;
    eprintln!(
        "simulated {} points from {} stations ({} machines) in {:.2} s",
        scan.cloud.len(),
        scene.stations.len(),
        scene.objects.len(),
        scan_secs
    );
    for p in written {
        println!("{}", p.display());
    }
    Ok(())
}

/// A random hall of `n` machines drawn from the library, and the library's path.
fn random_hall(args: &Args, settings: &Settings, n: usize) -> Result<(Scene, PathBuf)> {
    let lib_path = args
        .library
        .clone()
        .unwrap_or_else(|| settings.library_db());
    let lib = open_library(&lib_path)?;
    let cands = candidates(&lib)?;
    if cands.is_empty() {
        anyhow::bail!(
            "model library {} has no machine-sized meshes to place",
            lib_path.display()
        );
    }
    let mut params = RandomSceneParams {
        machines: n,
        library: lib_path.display().to_string(),
        ..Default::default()
    };
    if let Some(k) = args.stations {
        params.stations = k;
    }
    if let Some(step) = args.step_deg {
        params.scanner.step_deg = step;
    }
    if let Some(h) = &args.hall_m {
        params.hall = sim::scene::Hall::new([h[0], h[1], h[2]]);
    }
    if let Some(share) = args.variants {
        params.variants.share = share;
    }
    let scene = sim::random_scene(&cands, &params, args.seed.unwrap_or(1))
        .context("drawing a random hall")?;
    Ok((scene, lib_path))
}

/// The scene of a SCENE.json with its models from the library it names (or
/// `--library`), and the library's path.
fn scene_from_file(args: &Args, settings: &Settings, path: &Path) -> Result<(Scene, PathBuf)> {
    let text = std::fs::read_to_string(path).map_err(|e| scan2twin::io::Error::io(path, e))?;
    let file = SceneFile::from_json(&text)
        .map_err(|e| scan2twin::io::Error::format(path, e.to_string()))?;
    let lib_path = match (&args.library, file.library.is_empty()) {
        (Some(l), _) => l.clone(),
        (None, false) => path.parent().unwrap_or(Path::new(".")).join(&file.library),
        (None, true) => settings.library_db(),
    };
    let lib = open_library(&lib_path)?;
    let scene = Scene::resolve(&file, |name| {
        library_mesh(&lib, name).map_err(|e| format!("{e:#}"))
    })
    .map_err(|e| scan2twin::io::Error::format(path, e.to_string()))?;
    Ok((scene, lib_path))
}

/// `--rescan`: the scene changed, arrivals drawn from the library.
fn rescan_of(args: &Args, scene: &Scene, lib_path: &Path) -> Result<sim::Rescan> {
    let lib = open_library(lib_path)?;
    let arrivals = candidates(&lib)?;
    let mut params = RescanParams {
        stations: args.stations,
        agv: args.agv,
        half: args.half.as_deref().map(parse_half).transpose()?,
        ..Default::default()
    };
    params.transients.people = args.people.unwrap_or(0);
    params.transients.carts = args.carts.unwrap_or(0);
    sim::rescan(scene, &arrivals, scene.seed, &params).context("generating the rescan")
}

/// Writes the scan, its truth, the changes and the scene beside it (none of
/// them left behind on a failure); returns the paths written.
fn write_all(
    args: &Args,
    scene: &mut Scene,
    lib_path: &Path,
    scan: &sim::SimScan,
    changes: Option<&sim::Changes>,
) -> Result<Vec<PathBuf>> {
    let gt = GroundTruth::of_scene(scene, Some(scan));
    let scene_path = sidecar(&args.out, "scene.json");
    // The scene written beside the scan names its library relative to itself,
    // as a scene's library is read (`simulate NAME.scene.json --rescan` works
    // from any working directory and after the folder is moved with its library).
    scene.library = library_from(&scene_path, lib_path);
    let outputs = Outputs::before_writing(&args.out, &scene_path);
    outputs.or_remove(|| {
        let mut written = sim::write_outputs(&args.out, scan, &gt, changes)?;
        std::fs::write(&scene_path, scene.to_file().to_json())
            .map_err(|e| scan2twin::io::Error::io(&scene_path, e))?;
        written.push(scene_path.clone());
        Ok(written)
    })
}

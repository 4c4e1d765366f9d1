//! Where the tests find the independent readers they check the outputs with:
//! the Python virtual environment `scripts/test` creates under `target/pyenv`
//! (openpyxl, trimesh, numpy, IfcOpenShell, ezdxf and the Rerun CLI), else
//! whatever `python3` / `rerun` is first on `PATH`.

use std::path::PathBuf;

/// The virtual environment `scripts/test` creates (`$SCAN2TWIN_PYENV` overrides it).
pub fn pyenv_dir() -> PathBuf {
    if let Ok(dir) = std::env::var("SCAN2TWIN_PYENV") {
        return PathBuf::from(dir);
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/pyenv")
}

/// A program of the virtual environment when it has one, else `name` (looked up on `PATH`).
pub fn venv_tool(name: &str) -> PathBuf {
    let inside = pyenv_dir().join("bin").join(name);
    if inside.is_file() {
        inside
    } else {
        PathBuf::from(name)
    }
}

/// The Python that has the readers: `target/pyenv/bin/python3`, else `python3`.
pub fn python() -> PathBuf {
    venv_tool("python3")
}

/// The Rerun CLI of the pinned SDK version: `target/pyenv/bin/rerun`, else `rerun`.
pub fn rerun() -> PathBuf {
    venv_tool("rerun")
}

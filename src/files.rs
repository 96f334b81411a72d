//! Output files as every command writes them: the parent folders are created
//! first and every error names the path; paths a written file stores (a scene
//! file's meshes, a trace's scene) are kept relative to its own folder, so a
//! folder moved or copied as a whole keeps working.

use std::fs::File;
use std::path::{Component, Path, PathBuf};

use crate::{Error, Result};

/// Creates the folders `path` is to be written in (nothing when it has no
/// parent or the parent exists). An error names the folder.
pub fn create_parent_dirs(path: &Path) -> Result<()> {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e)),
        _ => Ok(()),
    }
}

/// Writes `contents` to `path`, creating its folders; errors name `path`.
pub fn write(path: &Path, contents: impl AsRef<[u8]>) -> Result<()> {
    create_parent_dirs(path)?;
    std::fs::write(path, contents).map_err(|e| Error::io(path, e))
}

/// Creates (or truncates) the file `path`, creating its folders; errors name `path`.
pub fn create(path: &Path) -> Result<File> {
    create_parent_dirs(path)?;
    File::create(path).map_err(|e| Error::io(path, e))
}

/// `path` as an absolute path without `.` and `..` components, the
/// filesystem not consulted (symbolic links stay as they are).
pub fn absolute(path: &Path) -> Result<PathBuf> {
    // An empty path (the folder of a bare file name) is the working folder.
    let path = if path.as_os_str().is_empty() { Path::new(".") } else { path };
    let joined = std::path::absolute(path).map_err(|e| Error::io(path, e))?;
    let mut out = PathBuf::new();
    for c in joined.components() {
        match c {
            Component::ParentDir => {
                out.pop();
            }
            Component::CurDir => {}
            other => out.push(other),
        }
    }
    Ok(out)
}

/// `target` as a path relative to the folder `base`, e.g.
/// `/data/meshes/mug.obj` from `/data/scenes` is `../meshes/mug.obj`. Both
/// are resolved first (symbolic links followed where they exist, since the
/// `..` of the result is followed on the disk, not cut off the text). When
/// the two share no root (other drives on Windows) the resolved `target` is
/// returned.
pub fn relative_to(target: &Path, base: &Path) -> Result<PathBuf> {
    let resolved = |p: &Path| match std::fs::canonicalize(if p.as_os_str().is_empty() { Path::new(".") } else { p }) {
        Ok(c) => Ok(c),
        Err(_) => absolute(p),
    };
    let (target, base) = (resolved(target)?, resolved(base)?);
    let (t, b): (Vec<Component>, Vec<Component>) = (target.components().collect(), base.components().collect());
    if t.first() != b.first() {
        return Ok(target);
    }
    let shared = t.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let mut out = PathBuf::new();
    for _ in shared..b.len() {
        out.push("..");
    }
    for c in &t[shared..] {
        out.push(c);
    }
    if out.as_os_str().is_empty() {
        out.push(".");
    }
    Ok(out)
}

/// The folder `path` is in, as a base for the paths it stores (`""` for a
/// bare file name: the working folder).
pub fn folder_of(path: &Path) -> PathBuf {
    path.parent().map(Path::to_path_buf).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths_climb_to_the_shared_folder() {
        let r = |t: &str, b: &str| relative_to(Path::new(t), Path::new(b)).unwrap();
        assert_eq!(r("/data/meshes/mug.obj", "/data/scenes"), Path::new("../meshes/mug.obj"));
        assert_eq!(r("/data/scenes/mug.obj", "/data/scenes"), Path::new("mug.obj"));
        assert_eq!(r("/data/scenes/a/../mug.obj", "/data/./scenes"), Path::new("mug.obj"));
        assert_eq!(r("/data", "/data"), Path::new("."));
        assert_eq!(r("/m.obj", "/a/b"), Path::new("../../m.obj"));
        let here = std::env::current_dir().unwrap();
        assert_eq!(r(here.join("m.obj").to_str().unwrap(), ""), Path::new("m.obj"));
    }

    #[test]
    fn parents_are_created_and_errors_name_the_path() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("new/deeper/file.txt");
        write(&path, "x").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "x");
        // A file where a folder must go: the error names the path.
        let blocked = path.join("below.txt");
        let e = write(&blocked, "y").unwrap_err().to_string();
        assert!(e.contains("file.txt"), "{e}");
    }
}

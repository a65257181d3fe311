//! File output that never leaves a half-written file behind: everything the trainer writes
//! goes through [`create_atomically`], a temporary file in the target's folder renamed over
//! the target once complete.

use std::fs;
use std::io::{self, BufWriter, Write};
use std::path::Path;

/// A temporary file beside `path` whose name ends in `suffix` (permissions as for a plain
/// new file, 0666 less the umask, where the platform has them).
fn staged(path: &Path, suffix: &str) -> io::Result<tempfile::NamedTempFile> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    fs::create_dir_all(dir)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let prefix = format!(".{name}.");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(suffix);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(fs::Permissions::from_mode(0o666));
    }
    builder.tempfile_in(dir)
}

/// Create `path` atomically: `fill` writes a temporary file beside it (its path ends in
/// `suffix`, for writers that pick the format from the extension), which then replaces
/// `path`; on any error the temporary file is removed. `io_error` turns the helper's own I/O
/// errors into `E`.
pub fn create_atomically<E>(
    path: &Path,
    suffix: &str,
    fill: impl FnOnce(&Path) -> Result<(), E>,
    io_error: impl Fn(io::Error) -> E,
) -> Result<(), E> {
    let tmp = staged(path, suffix).map_err(&io_error)?;
    fill(tmp.path())?;
    tmp.persist(path).map_err(|e| io_error(e.error))?;
    Ok(())
}

/// Write `path` atomically through `write`, synced to disk before the rename.
pub fn write_atomically<F>(path: &Path, write: F) -> io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    create_atomically(
        path,
        ".tmp",
        |tmp| {
            let mut w = BufWriter::new(fs::File::create(tmp)?);
            write(&mut w)?;
            w.flush()?;
            w.into_inner().map_err(|e| e.into_error())?.sync_all()
        },
        |e| e,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_write_leaves_the_old_file_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub").join("a.txt");
        write_atomically(&path, |w| w.write_all(b"one")).unwrap();
        let err = write_atomically(&path, |w| {
            w.write_all(b"two")?;
            Err(io::Error::other("disk full"))
        });
        assert!(err.is_err());
        assert_eq!(fs::read_to_string(&path).unwrap(), "one");
        assert_eq!(fs::read_dir(path.parent().unwrap()).unwrap().count(), 1);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = fs::metadata(&path).unwrap().permissions().mode();
            assert_ne!(mode & 0o044, 0, "not readable by others: {mode:o}");
        }
    }
}

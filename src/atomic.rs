//! Atomic file writes. Every file epuckd writes (seeds, GA checkpoints, learned state, PNGs)
//! goes through [`write()`]: the bytes go to a temporary file in the target's directory, which
//! is flushed to disk and then renamed over the target, and the directory is synced, so a
//! reader (or a crash) sees either the old file or the new one, never half of one.
//!
//! * A symlink is followed: its target is written (the link stays a link).
//! * The new file keeps the mode of the file it replaces; a new file gets `0666` minus the
//!   process umask, like any file the process creates.
//! * Temporary files are named `.NAME.XXXXXX.epuckd-tmp` beside the target; a write first
//!   removes such files for the same target that are older than [`STALE_AFTER`] (left by
//!   a process killed mid-write). Nothing else in the directory is touched.

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Suffix of the temporary files.
const TMP_SUFFIX: &str = ".epuckd-tmp";
/// Prefix of the temporary files of [`check_writable`].
const TMP_PREFIX: &str = ".epuckd-check.";
/// Age after which a temporary file of ours counts as left over by a killed writer.
pub const STALE_AFTER: Duration = Duration::from_secs(60);

/// Write `bytes` to `path` atomically (temp file in the same directory, fsync, rename,
/// fsync of the directory).
pub fn write(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_with(path, |w| w.write_all(bytes))
}

/// `path`, or the file a symlink at `path` finally points to (at most 32 hops; relative
/// links resolve against the link's directory).
fn resolve(path: &Path) -> PathBuf {
    let mut p = path.to_path_buf();
    for _ in 0..32 {
        match fs::read_link(&p) {
            Ok(t) if t.is_absolute() => p = t,
            Ok(t) => p = parent(&p).join(t),
            Err(_) => break,
        }
    }
    p
}

fn parent(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

fn tmp_prefix(target: &Path) -> String {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    format!(".{name}.")
}

/// Remove our own temporary files for `target` older than [`STALE_AFTER`].
fn clean_stale(dir: &Path, target: &Path) {
    let prefix = tmp_prefix(target);
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name();
        let name = name.to_string_lossy();
        if !(name.starts_with(&prefix) && name.ends_with(TMP_SUFFIX)) {
            continue;
        }
        let old = e
            .metadata()
            .and_then(|m| m.modified())
            .ok()
            .and_then(|t| t.elapsed().ok())
            .is_some_and(|age| age >= STALE_AFTER);
        if old && e.file_type().is_ok_and(|t| t.is_file()) {
            match fs::remove_file(e.path()) {
                Ok(()) => tracing::info!("removed a stale temporary file {}", e.path().display()),
                Err(err) => tracing::debug!("{}: {err}", e.path().display()),
            }
        }
    }
}

/// Like [`write()`], with the content produced by `fill` writing into the temporary file.
pub fn write_with(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> io::Result<()> {
    let target = resolve(path);
    let dir = parent(&target);
    clean_stale(&dir, &target);
    let old = fs::metadata(&target).ok().map(|m| m.permissions());
    let prefix = tmp_prefix(&target);
    let mut b = tempfile::Builder::new();
    b.prefix(&prefix).suffix(TMP_SUFFIX);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        // Created with 0666 & !umask, as `File::create` would.
        b.permissions(fs::Permissions::from_mode(0o666));
    }
    let mut tmp = b.tempfile_in(&dir)?;
    {
        let mut w = io::BufWriter::new(tmp.as_file_mut());
        fill(&mut w)?;
        w.flush()?;
    }
    if let Some(perms) = old {
        tmp.as_file().set_permissions(perms)?;
    }
    tmp.as_file().sync_all()?;
    tmp.persist(&target).map_err(|e| e.error)?;
    // The rename itself is durable only once the directory is synced.
    #[cfg(unix)]
    fs::File::open(&dir)?.sync_all()?;
    Ok(())
}

/// Check now that [`write()`] to `path` can succeed later: its directory accepts a new
/// file (the temporary file) and an existing `path` is a writable regular file (or a
/// symlink to one). Nothing is changed.
pub fn check_writable(path: &Path) -> io::Result<()> {
    let target = resolve(path);
    match fs::metadata(&target) {
        Ok(m) if !m.is_file() => {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "not a regular file",
            ));
        }
        Ok(_) => {
            fs::OpenOptions::new().append(true).open(&target)?;
        }
        Err(e) if e.kind() == io::ErrorKind::NotFound => {}
        Err(e) => return Err(e),
    }
    tempfile::Builder::new()
        .prefix(TMP_PREFIX)
        .tempfile_in(parent(&target))
        .map(drop)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_whole_file_and_keeps_no_temp() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("f.json");
        write(&p, b"old contents, longer").unwrap();
        write(&p, b"new").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"new");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[cfg(unix)]
    #[test]
    fn new_files_follow_the_umask_and_existing_modes_are_kept() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        // What the umask makes of a plain new file.
        let plain = dir.path().join("plain");
        fs::File::create(&plain).unwrap();
        let umasked = fs::metadata(&plain).unwrap().permissions().mode() & 0o777;
        let p = dir.path().join("seeds.json");
        write(&p, b"{}").unwrap();
        assert_eq!(
            fs::metadata(&p).unwrap().permissions().mode() & 0o777,
            umasked
        );
        fs::set_permissions(&p, fs::Permissions::from_mode(0o640)).unwrap();
        write(&p, b"{}").unwrap();
        assert_eq!(
            fs::metadata(&p).unwrap().permissions().mode() & 0o777,
            0o640
        );
    }

    #[cfg(unix)]
    #[test]
    fn a_symlinked_file_is_written_through_the_link() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("real")).unwrap();
        let target = dir.path().join("real/state.json");
        write(&target, b"old").unwrap();
        let link = dir.path().join("state.json");
        std::os::unix::fs::symlink("real/state.json", &link).unwrap();
        write(&link, b"new").unwrap();
        assert!(
            fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(fs::read(&target).unwrap(), b"new");
        // A dangling link gets its target created.
        let dangling = dir.path().join("dangling.json");
        std::os::unix::fs::symlink("real/new.json", &dangling).unwrap();
        write(&dangling, b"x").unwrap();
        assert_eq!(fs::read(dir.path().join("real/new.json")).unwrap(), b"x");
        assert!(
            fs::symlink_metadata(&dangling)
                .unwrap()
                .file_type()
                .is_symlink()
        );
    }

    #[test]
    fn own_stale_temp_files_are_cleaned_and_nothing_else() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("state.json");
        let old = std::time::SystemTime::now() - STALE_AFTER * 2;
        let mk = |name: &str, t: std::time::SystemTime| {
            let f = fs::File::create(dir.path().join(name)).unwrap();
            f.set_modified(t).unwrap();
        };
        mk(".state.json.a1b2c3.epuckd-tmp", old); // ours, left by a kill
        mk(
            ".state.json.d4e5f6.epuckd-tmp",
            std::time::SystemTime::now(),
        ); // ours, in use?
        mk(".other.json.a1b2c3.epuckd-tmp", old); // another file's
        mk(".tmpXYZ", old); // not ours at all
        write(&p, b"{}").unwrap();
        let mut names: Vec<String> = fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(
            names,
            [
                ".other.json.a1b2c3.epuckd-tmp",
                ".state.json.d4e5f6.epuckd-tmp",
                ".tmpXYZ",
                "state.json"
            ]
        );
    }

    #[test]
    fn writability_is_checked_without_changing_anything() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("state.json");
        check_writable(&p).unwrap();
        assert!(!p.exists());
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 0);
        assert!(check_writable(&dir.path().join("no/such/dir/state.json")).is_err());
        assert!(
            check_writable(dir.path()).is_err(),
            "a directory is not a state file"
        );
    }

    #[test]
    fn failing_fill_leaves_the_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("f");
        write(&p, b"keep").unwrap();
        let r = write_with(&p, |_| Err(io::Error::other("boom")));
        assert!(r.is_err());
        assert_eq!(fs::read(&p).unwrap(), b"keep");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}

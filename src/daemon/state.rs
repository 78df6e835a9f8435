//! The learned-state file: what the network has learned (P, N, idiotope, counters — the
//! controller's snapshot) plus the run counter and totals, so a restarted daemon continues
//! where it stopped. Written atomically (temp file in the same directory + rename).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::config::daemon::SystemKind;
use crate::runs::Totals;

/// The `format` tag of a state file.
pub const STATE_FORMAT: &str = "epuckd-state";
/// The current state-file version.
pub const STATE_VERSION: u32 = 1;

/// The contents of a state file (JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearnedState {
    /// Always [`STATE_FORMAT`].
    pub format: String,
    /// Always [`STATE_VERSION`].
    pub version: u32,
    /// The system that learned it; loading it into another system is refused.
    pub system: SystemKind,
    /// Runs finished so far (the next run is numbered one more).
    pub runs_completed: u32,
    /// Totals over the finished runs.
    pub totals: Totals,
    /// The controller's own snapshot (its serde form), `null` for stateless controllers.
    pub controller: serde_json::Value,
}

impl LearnedState {
    /// A state for `system` with the given snapshot.
    pub fn new(
        system: SystemKind,
        runs_completed: u32,
        totals: Totals,
        controller: serde_json::Value,
    ) -> Self {
        LearnedState {
            format: STATE_FORMAT.to_owned(),
            version: STATE_VERSION,
            system,
            runs_completed,
            totals,
            controller,
        }
    }
}

/// A state file that cannot be read, parsed or written.
#[derive(Debug, thiserror::Error)]
pub enum StateError {
    /// The state holds a non-finite number: not written, the previous file is kept.
    #[error("{path}: not saved (the previous file is kept): {message} is not a finite number")]
    NotFinite {
        /// The file.
        path: PathBuf,
        /// Which value.
        message: String,
    },
    /// I/O on the file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Not valid JSON for a state file.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What is wrong, with line and column.
        message: String,
    },
    /// A field holds a value this daemon cannot use.
    #[error("{path}: {field}: {message}")]
    Field {
        /// The file.
        path: PathBuf,
        /// The field.
        field: &'static str,
        /// What is wrong.
        message: String,
    },
}

/// Load a state file; `Ok(None)` when it does not exist yet.
pub fn load(path: &Path, system: SystemKind) -> Result<Option<LearnedState>, StateError> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => {
            return Err(StateError::Io {
                path: path.to_owned(),
                source,
            });
        }
    };
    let state: LearnedState = serde_json::from_str(&text).map_err(|e| StateError::Parse {
        path: path.to_owned(),
        message: e.to_string(),
    })?;
    let field = |field, message: String| StateError::Field {
        path: path.to_owned(),
        field,
        message,
    };
    if state.format != STATE_FORMAT {
        return Err(field(
            "format",
            format!("{:?} is not {STATE_FORMAT:?}", state.format),
        ));
    }
    if state.version != STATE_VERSION {
        return Err(field(
            "version",
            format!(
                "{} is not supported (this epuckd reads {STATE_VERSION})",
                state.version
            ),
        ));
    }
    if state.system != system {
        return Err(field(
            "system",
            format!(
                "the state was learned by {} but this daemon runs {}; use another --state file",
                state.system.name(),
                system.name()
            ),
        ));
    }
    Ok(Some(state))
}

/// Save a state file atomically: a temp file in the same directory, fsync'd, renamed over.
pub fn save(path: &Path, state: &LearnedState) -> Result<(), StateError> {
    let io = |source| StateError::Io {
        path: path.to_owned(),
        source,
    };
    crate::atomic::write_with(path, |w| {
        serde_json::to_writer_pretty(&mut *w, state).map_err(std::io::Error::other)?;
        w.write_all(b"\n")
    })
    .map_err(io)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_missing_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("state.json");
        assert!(load(&path, SystemKind::Sie).unwrap().is_none());
        let s = LearnedState::new(
            SystemKind::Sie,
            3,
            Totals::default(),
            serde_json::json!({"p": [[0.5]]}),
        );
        save(&path, &s).unwrap();
        assert_eq!(load(&path, SystemKind::Sie).unwrap(), Some(s.clone()));
        // Overwrite in place.
        let s2 = LearnedState {
            runs_completed: 4,
            ..s
        };
        save(&path, &s2).unwrap();
        assert_eq!(load(&path, SystemKind::Sie).unwrap(), Some(s2));
        // Only the state file is left in the directory (the temp file was renamed).
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn bad_files_name_the_problem() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("state.json");
        std::fs::write(&path, "{\"format\": \"epuckd-state\", \"version\": 1").unwrap();
        let e = load(&path, SystemKind::Sie).unwrap_err().to_string();
        assert!(e.contains("state.json") && e.contains("line 1"), "{e}");

        let s = LearnedState::new(
            SystemKind::Srl,
            0,
            Totals::default(),
            serde_json::Value::Null,
        );
        save(&path, &s).unwrap();
        let e = load(&path, SystemKind::Sie).unwrap_err().to_string();
        assert!(e.contains(": system: "), "{e}");

        let s = LearnedState { version: 9, ..s };
        save(&path, &s).unwrap();
        let e = load(&path, SystemKind::Srl).unwrap_err().to_string();
        assert!(e.contains(": version: 9"), "{e}");
    }
}

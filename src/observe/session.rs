//! The observers' session: the monotonic session clock, the session header every sink
//! writes first, and the time and digest formats they share.

use serde::Serialize;
use std::time::{SystemTime, UNIX_EPOCH};

/// Session time: the wall clock read once at the start, advanced by the loop's (tokio)
/// clock. Stamps are therefore monotonic even when NTP steps the system clock, and follow
/// virtual time under `--fast`.
#[derive(Debug, Clone, Copy)]
pub struct SessionClock {
    wall0_ns: u64,
    t0: tokio::time::Instant,
}

impl SessionClock {
    /// Start the clock now.
    pub fn start() -> Self {
        let wall0_ns = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX));
        SessionClock {
            wall0_ns,
            t0: tokio::time::Instant::now(),
        }
    }

    /// ns since the Unix epoch, now.
    pub fn now_ns(&self) -> u64 {
        let dt = u64::try_from(self.t0.elapsed().as_nanos()).unwrap_or(u64::MAX);
        self.wall0_ns.saturating_add(dt)
    }

    /// Session start, ns since the Unix epoch.
    pub fn start_ns(&self) -> u64 {
        self.wall0_ns
    }
}

/// The telemetry schema version (the first line of every session, `docs/telemetry.md`).
/// Bump it when a field changes meaning or disappears; adding a field keeps it.
pub const TELEMETRY_SCHEMA: u32 = 2;

/// Who and what a session is: the first telemetry line (`"kind":"session"`), the
/// recording's `/session` channel and its `epuckd.session` metadata.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SessionHeader {
    /// [`TELEMETRY_SCHEMA`].
    pub schema: u32,
    /// epuckd's version.
    pub epuckd: &'static str,
    /// Session start, RFC 3339 UTC.
    pub start: String,
    /// Session start, ns since the Unix epoch.
    pub start_ns: u64,
    /// `epuck1` | `epuck2`.
    pub robot: String,
    /// `serial:PATH`, `tcp:HOST:PORT` or `sim:WORLD`.
    pub link: String,
    /// The firmware's banner, when the robot sent one.
    pub firmware: Option<String>,
    /// The controller: `sie` | `srl` | `uie` | `url` | `hdc`.
    pub system: String,
    /// The seeds file (seeded systems).
    pub seeds: Option<String>,
    /// [`digest`] of the seeds file's bytes.
    pub seeds_digest: Option<String>,
    /// [`digest`] of the effective configuration (defaults, file and command line, as JSON).
    pub config_digest: String,
    /// The `--seed`.
    pub seed: u64,
    /// The first run number of this session.
    pub first_run: u32,
}

/// A 64-bit FNV-1a fingerprint as 16 hex digits: tells two seeds files or configurations
/// apart in a log (not a cryptographic hash).
pub fn digest(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// RFC 3339 UTC (`2026-12-15T17:45:00.123Z`) for ns since the Unix epoch, without a date
/// crate (civil-from-days, Howard Hinnant's algorithm).
pub fn rfc3339(ns: u64) -> String {
    let secs = ns / 1_000_000_000;
    let ms = (ns / 1_000_000) % 1000;
    let days = (secs / 86_400) as i64;
    let sod = secs % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = if m <= 2 { y + 1 } else { y };
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}.{ms:03}Z",
        sod / 3600,
        (sod / 60) % 60,
        sod % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rfc3339_known_instants() {
        assert_eq!(rfc3339(0), "1970-01-01T00:00:00.000Z");
        // 2000-02-29 12:34:56.789 UTC = 951827696.789 s.
        assert_eq!(rfc3339(951_827_696_789_000_000), "2000-02-29T12:34:56.789Z");
        // 2026-12-15 00:00:00 UTC = 1797292800 s.
        assert_eq!(
            rfc3339(1_797_292_800_000_000_000),
            "2026-12-15T00:00:00.000Z"
        );
    }

    #[test]
    fn fnv1a_reference_values() {
        // The FNV-1a 64 test vectors: "" and "a".
        assert_eq!(digest(b""), "cbf29ce484222325");
        assert_eq!(digest(b"a"), "af63dc4c8601ec8c");
    }
}

//! systemd notifications (Type=notify): READY once the robot answers, WATCHDOG pings from
//! the loop, STATUS lines, STOPPING on shutdown. Harmless without systemd (no
//! `NOTIFY_SOCKET`: nothing is sent).

use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

use sd_notify::NotifyState;
use tokio::time::Instant;

/// Sends sd_notify messages; watchdog pings are rate-limited to a quarter of `WatchdogSec`.
/// Clones share the rate limiter.
#[derive(Debug, Clone)]
pub struct Notifier {
    enabled: bool,
    watchdog: Option<Duration>,
    last_ping: Arc<Mutex<Option<Instant>>>,
}

impl Notifier {
    /// Read `NOTIFY_SOCKET` / `WATCHDOG_USEC` from the environment.
    pub fn from_env() -> Self {
        Notifier {
            enabled: std::env::var_os("NOTIFY_SOCKET").is_some(),
            watchdog: sd_notify::watchdog_enabled(),
            last_ping: Arc::default(),
        }
    }

    /// A notifier that never sends (tests, `bench`).
    pub fn disabled() -> Self {
        Notifier {
            enabled: false,
            watchdog: None,
            last_ping: Arc::default(),
        }
    }

    fn send(&self, states: &[NotifyState<'_>]) {
        if self.enabled
            && let Err(e) = sd_notify::notify(states)
        {
            tracing::debug!("sd_notify failed: {e}");
        }
    }

    /// READY=1 with a status line.
    pub fn ready(&self, status: &str) {
        self.send(&[NotifyState::Ready, NotifyState::Status(status)]);
    }

    /// STATUS=...
    pub fn status(&self, status: &str) {
        self.send(&[NotifyState::Status(status)]);
    }

    /// WATCHDOG=1, at most every quarter of the watchdog timeout.
    pub fn watchdog(&self) {
        let Some(timeout) = self.watchdog else {
            return;
        };
        let now = Instant::now();
        let mut last = self
            .last_ping
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        if last.is_none_or(|t| now.duration_since(t) >= timeout / 4) {
            *last = Some(now);
            drop(last);
            self.send(&[NotifyState::Watchdog]);
        }
    }

    /// STOPPING=1.
    pub fn stopping(&self) {
        self.send(&[NotifyState::Stopping, NotifyState::Status("stopping")]);
    }
}

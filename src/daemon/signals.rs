//! Unix signals → [`Control`] requests: SIGTERM and SIGINT stop the daemon (robot stopped,
//! state saved, telemetry flushed, exit 0); SIGUSR1 starts the next run.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use tokio::signal::unix::{SignalKind, signal};
use tokio::sync::mpsc;

use super::engine::Control;

/// Install the handlers and forward each signal to `tx` from a background task.
///
/// Must be called inside a tokio runtime. A second SIGINT/SIGTERM while shutting down is
/// forwarded as well (the loop ignores it; the stop is already on its way).
pub fn forward_signals(tx: mpsc::UnboundedSender<Control>) -> std::io::Result<()> {
    let mut term = signal(SignalKind::terminate())?;
    let mut int = signal(SignalKind::interrupt())?;
    let mut usr1 = signal(SignalKind::user_defined1())?;
    tokio::spawn(async move {
        loop {
            let c = tokio::select! {
                Some(()) = term.recv() => { tracing::info!("SIGTERM: stopping"); Control::Shutdown }
                Some(()) = int.recv() => { tracing::info!("SIGINT: stopping"); Control::Shutdown }
                Some(()) = usr1.recv() => { tracing::info!("SIGUSR1: next run"); Control::NextRun }
                else => break,
            };
            if tx.send(c).is_err() {
                break;
            }
        }
    });
    Ok(())
}

/// SIGHUP sets `flag` (the telemetry reopens its file at the next line: logrotate's
/// `postrotate` sends SIGHUP after moving the file away).
pub fn reopen_on_sighup(flag: Arc<AtomicBool>) -> std::io::Result<()> {
    let mut hup = signal(SignalKind::hangup())?;
    tokio::spawn(async move {
        while hup.recv().await.is_some() {
            tracing::info!("SIGHUP: reopening the telemetry file");
            flag.store(true, Ordering::Relaxed);
        }
    });
    Ok(())
}

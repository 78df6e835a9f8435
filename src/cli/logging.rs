//! Logging set-up shared by the commands: tracing to stderr, one line per event.
//!
//! Under systemd (`JOURNAL_STREAM` set: stderr is connected to the journal) each line starts
//! with its syslog priority, `<3>` error, `<4>` warning, `<6>` info, `<7>` debug and trace,
//! which journald parses by default (`SyslogLevelPrefix=yes`), so `journalctl -p warning`
//! finds the link faults; the journal adds its own timestamps and unit name. This keeps one
//! ordered stream (stdout run summaries and stderr logs both go to the journal) and needs no
//! journal socket: a direct journald client would lose the lines whenever that socket is not
//! there. Elsewhere the usual tracing format (time, level, message) is used.
//!
//! Either way an event is exactly one line: newlines inside a message or a field are
//! replaced by spaces.

use std::fmt::Write as _;

use tracing::{Event, Level, Subscriber};
use tracing_subscriber::filter::Targets;
use tracing_subscriber::fmt::format::{self, FormatEvent, FormatFields};
use tracing_subscriber::fmt::{FmtContext, FormattedFields};
use tracing_subscriber::layer::SubscriberExt;
use tracing_subscriber::registry::LookupSpan;
use tracing_subscriber::util::SubscriberInitExt;

/// The syslog priority of a tracing level (sd-daemon(3)).
pub fn priority(level: &Level) -> u8 {
    match *level {
        Level::ERROR => 3,
        Level::WARN => 4,
        Level::INFO => 6,
        _ => 7,
    }
}

/// `<N>message field=value ...`, one line.
#[derive(Debug, Clone, Copy, Default)]
pub struct JournalFormat;

impl<S, N> FormatEvent<S, N> for JournalFormat
where
    S: Subscriber + for<'a> LookupSpan<'a>,
    N: for<'a> FormatFields<'a> + 'static,
{
    fn format_event(
        &self,
        ctx: &FmtContext<'_, S, N>,
        mut writer: format::Writer<'_>,
        event: &Event<'_>,
    ) -> std::fmt::Result {
        let mut line = String::new();
        if let Some(scope) = ctx.event_scope() {
            for span in scope.from_root() {
                line.push_str(span.name());
                if let Some(f) = span.extensions().get::<FormattedFields<N>>()
                    && !f.is_empty()
                {
                    let _ = write!(line, "{{{f}}}");
                }
                line.push_str(": ");
            }
        }
        ctx.format_fields(format::Writer::new(&mut line), event)?;
        let one_line: String = line
            .chars()
            .map(|c| if c == '\n' || c == '\r' { ' ' } else { c })
            .collect();
        writeln!(
            writer,
            "<{}>{}",
            priority(event.metadata().level()),
            one_line.trim_end()
        )
    }
}

/// The filter directives for `RUST_LOG` (default `info`): the DDS stack of the ROS 2 node
/// (`rustdds`, `ros2_client`) logs every discovery event at INFO, so it is held to WARN
/// unless `RUST_LOG` names it.
pub fn directives(rust_log: Option<&str>) -> String {
    let mut d = rust_log
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .unwrap_or("info")
        .to_owned();
    for quiet in ["rustdds", "ros2_client"] {
        if !d.contains(quiet) {
            d.push_str(&format!(",{quiet}=warn"));
        }
    }
    d
}

/// The filter for `RUST_LOG` (see [`directives`]): a default level and `target=level` pairs,
/// comma-separated (`debug`, `info,epuckd::link=debug`). A value that does not parse is
/// reported once on stderr and the default (`info`) is used.
pub fn filter(rust_log: Option<&str>) -> Targets {
    match directives(rust_log).parse::<Targets>() {
        Ok(t) => t,
        Err(e) => {
            eprintln!(
                "epuckd: RUST_LOG={:?} is not a filter ({e}); using info",
                rust_log.unwrap_or("")
            );
            directives(None)
                .parse()
                .unwrap_or_else(|_| Targets::new().with_default(Level::INFO))
        }
    }
}

/// Install the subscriber: `RUST_LOG` filter (see [`filter`]), stderr, journal priorities
/// when `JOURNAL_STREAM` is set.
pub fn init() {
    let rust_log = std::env::var("RUST_LOG").ok();
    let layer = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        .with_target(false);
    let registry = tracing_subscriber::registry().with(filter(rust_log.as_deref()));
    let _ = if std::env::var_os("JOURNAL_STREAM").is_some() {
        registry
            .with(layer.with_ansi(false).event_format(JournalFormat))
            .try_init()
    } else {
        registry
            .with(layer.with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr())))
            .try_init()
    };
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Mutex};

    #[derive(Clone, Default)]
    struct Buf(Arc<Mutex<Vec<u8>>>);
    impl std::io::Write for Buf {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn one_prefixed_line_per_event() {
        let buf = Buf::default();
        let w = buf.clone();
        let sub = tracing_subscriber::fmt()
            .with_writer(move || w.clone())
            .with_ansi(false)
            .with_max_level(Level::DEBUG)
            .event_format(JournalFormat)
            .finish();
        tracing::subscriber::with_default(sub, || {
            tracing::error!("saving: disk full");
            tracing::warn!(target_dev = "/dev/rfcomm0", "link fault:\nEOF");
            tracing::info!("run 1 starts");
            tracing::debug!("drained");
        });
        let text = String::from_utf8(buf.0.lock().unwrap().clone()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines,
            [
                "<3>saving: disk full",
                "<4>link fault: EOF target_dev=\"/dev/rfcomm0\"",
                "<6>run 1 starts",
                "<7>drained",
            ],
            "{text}"
        );
    }

    #[test]
    fn rust_log_filters_by_target_and_level() {
        let f = filter(None);
        assert!(f.would_enable("epuckd::link", &Level::INFO));
        assert!(!f.would_enable("epuckd::link", &Level::DEBUG));
        assert!(!f.would_enable("rustdds::discovery", &Level::INFO));
        let f = filter(Some("info,epuckd::link=debug"));
        assert!(f.would_enable("epuckd::link::session", &Level::DEBUG));
        assert!(!f.would_enable("epuckd::daemon", &Level::DEBUG));
        let f = filter(Some("rustdds=debug"));
        assert!(f.would_enable("rustdds::x", &Level::DEBUG));
        assert!(
            !f.would_enable("epuckd", &Level::INFO),
            "only what RUST_LOG names"
        );
        // Not a filter: the default.
        let f = filter(Some("epuckd=loud"));
        assert!(f.would_enable("epuckd", &Level::INFO));
        assert!(!f.would_enable("epuckd", &Level::DEBUG));
    }
}

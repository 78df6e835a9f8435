//! A stream wrapper that records every byte written through it and read from it (for tests,
//! the bench and link debugging).

use std::io;
use std::pin::Pin;
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};

use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};

/// The bytes seen by a [`Tap`].
#[derive(Debug, Default)]
pub struct TapLog {
    /// Bytes written through the tap (by its holder), in order.
    pub written: Vec<u8>,
    /// Bytes read through the tap, in order.
    pub read: Vec<u8>,
}

/// Shared handle on a tap's log.
pub type TapHandle = Arc<Mutex<TapLog>>;

/// Records the traffic of `S`.
#[derive(Debug)]
pub struct Tap<S> {
    inner: S,
    log: TapHandle,
}

impl<S> Tap<S> {
    /// Wrap `inner`; the returned handle reads the log.
    pub fn new(inner: S) -> (Tap<S>, TapHandle) {
        let log = TapHandle::default();
        (
            Tap {
                inner,
                log: log.clone(),
            },
            log,
        )
    }
}

fn lock(h: &TapHandle) -> std::sync::MutexGuard<'_, TapLog> {
    h.lock().unwrap_or_else(|e| e.into_inner())
}

impl<S: AsyncRead + Unpin> AsyncRead for Tap<S> {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        let before = buf.filled().len();
        let r = Pin::new(&mut self.inner).poll_read(cx, buf);
        if let Poll::Ready(Ok(())) = r {
            lock(&self.log)
                .read
                .extend_from_slice(&buf.filled()[before..]);
        }
        r
    }
}

impl<S: AsyncWrite + Unpin> AsyncWrite for Tap<S> {
    fn poll_write(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        let r = Pin::new(&mut self.inner).poll_write(cx, buf);
        if let Poll::Ready(Ok(n)) = r {
            lock(&self.log).written.extend_from_slice(&buf[..n]);
        }
        r
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.inner).poll_flush(cx)
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.inner).poll_shutdown(cx)
    }
}

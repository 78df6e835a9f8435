//! Link impairment: Bluetooth-like throttling and latency, and fault injection (dropped and
//! corrupted bytes, disconnects), as a wrapper around any byte stream.
//!
//! [`impair`] puts pump tasks between the wrapped stream and a fresh `tokio::io::duplex`, one
//! delay line per direction: each chunk read is given a delivery time
//! (`max(now, previous) + len / rate + latency + jitter`), faults are applied byte by byte,
//! and a writer task delivers it on time. A disconnect drops both streams, so both ends see
//! EOF. Randomness comes from a seeded `ChaCha8Rng`, so a fault run can be replayed.
//!
//! "Down" is the direction from the wrapped stream to the holder of the returned stream: when
//! a session wraps its connection to a robot, down = robot → PC.

use std::io;
use std::time::Duration;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::sync::{mpsc, watch};
use tokio::time::Instant;

use super::connect::{BoxStream, Connector};

/// What to do to the bytes of a link (every field defaults to "nothing").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Impairment {
    /// Throughput limit per direction, bytes/s (Bluetooth SPP behind a 115200-baud UART:
    /// 11 520).
    pub rate_bytes_per_s: Option<u32>,
    /// One-way latency added to every chunk.
    pub latency: Duration,
    /// Extra uniform random latency 0..jitter per chunk.
    pub jitter: Duration,
    /// Probability that a byte is dropped (both directions).
    pub drop_rate: f64,
    /// Probability that a byte is corrupted (XOR with a random non-zero value; both
    /// directions).
    pub corrupt_rate: f64,
    /// Down-stream byte offsets to corrupt deterministically (XOR 0xFF).
    pub corrupt_down_at: Vec<u64>,
    /// Disconnect after this many down-stream bytes (lets a test cut a reply mid-frame).
    pub disconnect_after_down_bytes: Option<u64>,
    /// Disconnect this long after the connection was made.
    pub disconnect_every: Option<Duration>,
    /// Seed of the fault RNG.
    pub seed: u64,
}

impl Impairment {
    /// Bluetooth SPP to an e-puck: 11 520 B/s, 15 ms latency with 10 ms jitter.
    pub fn bluetooth() -> Impairment {
        Impairment {
            rate_bytes_per_s: Some(11_520),
            latency: Duration::from_millis(15),
            jitter: Duration::from_millis(10),
            ..Impairment::default()
        }
    }

    /// True when this changes nothing.
    pub fn is_none(&self) -> bool {
        *self == Impairment::default()
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Dir {
    Up,
    Down,
}

/// Wrap `inner` (see the module doc). Must be called inside a tokio runtime.
pub fn impair(inner: BoxStream, cfg: Impairment) -> BoxStream {
    if cfg.is_none() {
        return inner;
    }
    let (near, far) = tokio::io::duplex(64 * 1024);
    let (inner_r, inner_w) = tokio::io::split(inner);
    let (far_r, far_w) = tokio::io::split(far);
    let (kill_tx, kill_rx) = watch::channel(false);
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let seed_up = rng.random::<u64>();
    let seed_down = rng.random::<u64>();
    spawn_direction(
        Dir::Down,
        inner_r,
        far_w,
        cfg.clone(),
        seed_down,
        kill_tx.clone(),
        kill_rx.clone(),
    );
    spawn_direction(
        Dir::Up,
        far_r,
        inner_w,
        cfg.clone(),
        seed_up,
        kill_tx.clone(),
        kill_rx,
    );
    if let Some(every) = cfg.disconnect_every {
        tokio::spawn(async move {
            tokio::select! {
                _ = tokio::time::sleep(every) => { let _ = kill_tx.send(true); }
                _ = kill_tx.closed() => {}
            }
        });
    }
    Box::new(near)
}

fn spawn_direction<R, W>(
    dir: Dir,
    mut from: R,
    mut to: W,
    cfg: Impairment,
    seed: u64,
    kill_tx: watch::Sender<bool>,
    mut kill_rx: watch::Receiver<bool>,
) where
    R: tokio::io::AsyncRead + Unpin + Send + 'static,
    W: tokio::io::AsyncWrite + Unpin + Send + 'static,
{
    let (tx, mut rx) = mpsc::channel::<(Instant, Vec<u8>)>(256);
    let mut kill_rx2 = kill_rx.clone();
    // Reader: timestamp and damage each chunk.
    tokio::spawn(async move {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut buf = vec![0u8; 4096];
        let mut offset = 0u64;
        let mut free_at = Instant::now();
        loop {
            let n = tokio::select! {
                r = from.read(&mut buf) => r.unwrap_or(0),
                _ = kill_rx.changed() => break,
            };
            if n == 0 {
                break;
            }
            let mut out = Vec::with_capacity(n);
            let mut cut = false;
            for &b in &buf[..n] {
                if dir == Dir::Down
                    && cfg
                        .disconnect_after_down_bytes
                        .is_some_and(|limit| offset >= limit)
                {
                    cut = true;
                    break;
                }
                let mut b = b;
                if dir == Dir::Down && cfg.corrupt_down_at.contains(&offset) {
                    b ^= 0xFF;
                }
                offset += 1;
                if cfg.drop_rate > 0.0 && rng.random::<f64>() < cfg.drop_rate {
                    continue;
                }
                if cfg.corrupt_rate > 0.0 && rng.random::<f64>() < cfg.corrupt_rate {
                    b ^= rng.random_range(1..=255u8);
                }
                out.push(b);
            }
            let now = Instant::now();
            let mut at = now.max(free_at);
            if let Some(rate) = cfg.rate_bytes_per_s.filter(|r| *r > 0) {
                at += Duration::from_secs_f64(out.len() as f64 / f64::from(rate));
            }
            free_at = at;
            let mut deliver = at + cfg.latency;
            if !cfg.jitter.is_zero() {
                deliver += cfg.jitter.mul_f64(rng.random::<f64>());
            }
            if !out.is_empty() && tx.send((deliver, out)).await.is_err() {
                break;
            }
            if cut {
                // Let the prefix go out, then drop everything.
                let _ = tx.send((deliver, Vec::new())).await;
                break;
            }
        }
        drop(tx);
        let _ = kill_rx.changed().await;
    });
    // Writer: deliver on time; an empty chunk (or the end of the reader) means disconnect.
    tokio::spawn(async move {
        loop {
            let item = tokio::select! {
                x = rx.recv() => x,
                _ = kill_rx2.changed() => None,
            };
            let Some((at, bytes)) = item else { break };
            tokio::time::sleep_until(at).await;
            if bytes.is_empty() {
                break;
            }
            if to.write_all(&bytes).await.is_err() || to.flush().await.is_err() {
                break;
            }
        }
        let _ = to.shutdown().await;
        let _ = kill_tx.send(true);
    });
}

/// A connector whose every stream is impaired; the seed advances with each connection.
#[derive(Debug)]
pub struct Impaired<C> {
    /// The wrapped connector.
    pub inner: C,
    /// The impairment.
    pub cfg: Impairment,
    connections: u64,
}

impl<C> Impaired<C> {
    /// Wrap `inner`.
    pub fn new(inner: C, cfg: Impairment) -> Impaired<C> {
        Impaired {
            inner,
            cfg,
            connections: 0,
        }
    }
}

impl<C: Connector> Connector for Impaired<C> {
    fn connect(&mut self) -> futures::future::BoxFuture<'_, io::Result<BoxStream>> {
        Box::pin(async move {
            let s = self.inner.connect().await?;
            let mut cfg = self.cfg.clone();
            cfg.seed = cfg.seed.wrapping_add(self.connections);
            self.connections += 1;
            Ok(impair(s, cfg))
        })
    }

    fn describe(&self) -> String {
        format!("{} (impaired)", self.inner.describe())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test(start_paused = true)]
    async fn throttles_and_delays() {
        let (a, mut b) = tokio::io::duplex(1 << 16);
        let mut s = impair(Box::new(a), Impairment::bluetooth());
        let t0 = Instant::now();
        b.write_all(&[7u8; 1152]).await.unwrap();
        let mut got = vec![0u8; 1152];
        s.read_exact(&mut got).await.unwrap();
        let dt = t0.elapsed();
        assert!(dt >= Duration::from_millis(115), "{dt:?}");
        assert!(got.iter().all(|&x| x == 7));
    }

    #[tokio::test(start_paused = true)]
    async fn corrupts_and_cuts_down_stream() {
        let (a, mut b) = tokio::io::duplex(1 << 16);
        let cfg = Impairment {
            corrupt_down_at: vec![1],
            disconnect_after_down_bytes: Some(3),
            ..Impairment::default()
        };
        let mut s = impair(Box::new(a), cfg);
        b.write_all(&[1, 2, 3, 4, 5]).await.unwrap();
        let mut got = Vec::new();
        s.read_to_end(&mut got).await.unwrap();
        assert_eq!(got, vec![1, 2 ^ 0xFF, 3]);
        // The far side sees the disconnect too.
        let mut rest = Vec::new();
        let _ = b.read_to_end(&mut rest).await;
    }
}

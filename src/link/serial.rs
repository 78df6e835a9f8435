//! Serial ports as async byte streams, and pseudo-terminals for the virtual robot.
//!
//! **Why a blocking reader thread and not tokio-serial.** tokio-serial is not on the team's
//! crate list, and serialport (with `default-features = false`, so no libudev) already does
//! everything else: raw 8N1 at 115200, the exclusive lock, pty pairs. A serial link carries
//! ~11.5 kB/s, so two plain threads per port cost nothing. [`bridge`] joins a
//! [`serialport::TTYPort`] to a [`SerialStream`]: a reader thread (20 ms read timeout, so it
//! notices shutdown) copies port → stream and a writer thread copies stream → port. The
//! session sees an ordinary `AsyncRead + AsyncWrite` stream. Any read error other than a
//! timeout (BrokenPipe, EIO when the far end of a pty closes) ends the stream with EOF,
//! which the session treats as "link lost → reconnect".
//!
//! **A write counts as sent only when it is on the device.** The writer thread counts the
//! bytes it has written to the port *and* drained (`tcdrain`, via `flush`); the stream's
//! `poll_flush` completes only when that count has caught up with every byte written to
//! the stream. So `write_all(stop).await; flush().await` returns once the stop has left the
//! process, and a flush that fails to drain reports the writer's error (callers bound it
//! with a timeout). Without this, a stop handed to the in-memory pipe could be lost when the
//! process exits first.

use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};
use std::pin::Pin;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::task::{Context, Poll};
use std::time::Duration;

use futures::task::AtomicWaker;
use serialport::{DataBits, FlowControl, Parity, SerialPort, StopBits, TTYPort};
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt, DuplexStream, ReadBuf};

/// Baud rate of every e-puck serial link (docs/protocols.md §1.1).
pub const BAUD: u32 = 115_200;
/// Read timeout of the bridge's reader thread.
const POLL: Duration = Duration::from_millis(20);
/// How long an open waits for an exclusive lock held by a stream just dropped.
const LOCK_WAIT: Duration = Duration::from_millis(250);
/// Size of the in-memory pipe behind a bridged port.
const PIPE: usize = 64 * 1024;

/// What the writer thread reports back to the stream.
#[derive(Debug, Default)]
struct Drained {
    /// Bytes written to the port and drained (`tcdrain`) so far.
    bytes: AtomicU64,
    /// The writer thread has ended (write error, or the stream was dropped).
    ended: AtomicBool,
    /// Woken on every progress of `bytes` and when the writer ends.
    waker: AtomicWaker,
}

/// A bridged serial port (see the module doc): reads what the port receives; writes go to
/// the port through the writer thread, and `flush` waits until they are drained.
#[derive(Debug)]
pub struct SerialStream {
    pipe: DuplexStream,
    /// Bytes accepted by `poll_write` so far.
    queued: u64,
    drained: Arc<Drained>,
}

impl SerialStream {
    /// Bytes written to the stream that the port has not drained yet.
    pub fn pending(&self) -> u64 {
        self.queued
            .saturating_sub(self.drained.bytes.load(Ordering::Acquire))
    }
}

impl AsyncRead for SerialStream {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        Pin::new(&mut self.pipe).poll_read(cx, buf)
    }
}

impl AsyncWrite for SerialStream {
    fn poll_write(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        if self.drained.ended.load(Ordering::Acquire) {
            return Poll::Ready(Err(io::Error::new(
                io::ErrorKind::BrokenPipe,
                "the serial writer has ended",
            )));
        }
        let r = Pin::new(&mut self.pipe).poll_write(cx, buf);
        if let Poll::Ready(Ok(n)) = r {
            self.queued += n as u64;
        }
        r
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        if let Poll::Ready(Err(e)) = Pin::new(&mut self.pipe).poll_flush(cx) {
            return Poll::Ready(Err(e));
        }
        let d = self.drained.clone();
        // Register first, then check, so that no progress is missed.
        d.waker.register(cx.waker());
        if d.bytes.load(Ordering::Acquire) >= self.queued {
            return Poll::Ready(Ok(()));
        }
        if d.ended.load(Ordering::Acquire) {
            return Poll::Ready(Err(io::Error::new(
                io::ErrorKind::BrokenPipe,
                format!(
                    "the serial writer ended with {} byte(s) not on the wire",
                    self.pending()
                ),
            )));
        }
        Poll::Pending
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        match self.as_mut().poll_flush(cx) {
            Poll::Ready(Ok(())) => Pin::new(&mut self.pipe).poll_shutdown(cx),
            other => other,
        }
    }
}

/// Open `path` raw 8N1 at `baud`, without flow control, exclusively, and bridge it.
/// The open runs on a blocking thread (an RFCOMM open can take seconds).
pub async fn open(path: PathBuf, baud: u32) -> io::Result<SerialStream> {
    let port = tokio::task::spawn_blocking(move || {
        let t0 = std::time::Instant::now();
        loop {
            let r = serialport::new(path.to_string_lossy(), baud)
                .data_bits(DataBits::Eight)
                .parity(Parity::None)
                .stop_bits(StopBits::One)
                .flow_control(FlowControl::None)
                .timeout(POLL)
                .open_native();
            // The exclusive lock of a stream this process just dropped lasts until its
            // bridge threads have ended (one read poll): wait that out, briefly, rather
            // than fail a reconnect or the final stop on our own lock.
            match r {
                Err(e)
                    if e.kind() == serialport::ErrorKind::NoDevice
                        && e.description.contains("exclusive lock")
                        && t0.elapsed() < LOCK_WAIT =>
                {
                    std::thread::sleep(POLL / 4);
                }
                r => break r,
            }
        }
        .map_err(|e| {
            let kind = serial_error_kind(&e);
            let hint = if kind == io::ErrorKind::InvalidInput {
                " (not a terminal: give the robot's serial device, e.g. /dev/rfcomm0)"
            } else {
                ""
            };
            io::Error::new(kind, format!("{}: {e}{hint}", path.display()))
        })
    })
    .await
    .map_err(io::Error::other)??;
    bridge(port, false)
}

/// The I/O kind of a serialport error; ENOTTY ("Not a typewriter": `/dev/null`, a regular
/// file) becomes `InvalidInput`, which the session treats as permanent.
fn serial_error_kind(e: &serialport::Error) -> io::ErrorKind {
    match e.kind() {
        serialport::ErrorKind::Io(k) => k,
        serialport::ErrorKind::Unknown if e.description == "Not a typewriter" => {
            io::ErrorKind::InvalidInput
        }
        _ => io::ErrorKind::Other,
    }
}

/// Check at start that `path` can be a serial device: it exists (a missing
/// `/dev/rfcomm0` usually means the Bluetooth device was never bound) and is a character
/// device. Errors are one line naming the path, with what to do.
pub fn check_device(path: &Path) -> Result<(), String> {
    use std::os::unix::fs::FileTypeExt;
    match std::fs::metadata(path) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => Err(format!(
            "{}: no such device. A Bluetooth e-puck needs its RFCOMM device bound first \
             (`sudo rfcomm bind {} <robot MAC> 1`); a USB e-puck2 shows up as /dev/ttyACM*",
            path.display(),
            path.display()
        )),
        Err(e) => Err(format!("{}: {e}", path.display())),
        Ok(m) if !m.file_type().is_char_device() => Err(format!(
            "{}: not a serial device (a {}): give the robot's tty, e.g. /dev/rfcomm0",
            path.display(),
            if m.is_dir() {
                "directory"
            } else {
                "regular file"
            }
        )),
        Ok(_) => Ok(()),
    }
}

/// Join `port` to an async stream (see the module doc). With `tolerate_hangup` (the master
/// side of a pty, whose client comes and goes), EIO and EOF on read mean "no client yet"
/// and are retried instead of ending the stream, and write errors drop the bytes (nobody is
/// listening) but count them as drained. Must be called inside a tokio runtime.
pub fn bridge(port: TTYPort, tolerate_hangup: bool) -> io::Result<SerialStream> {
    let handle = tokio::runtime::Handle::current();
    let (near, far) = tokio::io::duplex(PIPE);
    let (mut far_r, mut far_w) = tokio::io::split(far);
    let mut rport = port.try_clone_native().map_err(io::Error::other)?;
    rport.set_timeout(POLL).map_err(io::Error::other)?;
    let mut wport = port;
    wport
        .set_timeout(Duration::from_secs(2))
        .map_err(io::Error::other)?;
    let stop = Arc::new(AtomicBool::new(false));
    let drained = Arc::new(Drained::default());

    let stop_r = stop.clone();
    let h = handle.clone();
    std::thread::Builder::new()
        .name("serial-reader".into())
        .spawn(move || {
            let mut buf = [0u8; 4096];
            while !stop_r.load(Ordering::Relaxed) {
                match rport.read(&mut buf) {
                    Ok(0) if tolerate_hangup => std::thread::sleep(POLL),
                    Ok(0) => break,
                    Ok(n) => {
                        if h.block_on(far_w.write_all(&buf[..n])).is_err() {
                            break;
                        }
                    }
                    Err(e) if e.kind() == io::ErrorKind::TimedOut => {}
                    Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                    Err(_) if tolerate_hangup => std::thread::sleep(POLL),
                    Err(e) => {
                        tracing::debug!("serial read ended: {e}");
                        break;
                    }
                }
            }
            stop_r.store(true, Ordering::Relaxed);
            let _ = h.block_on(far_w.shutdown());
        })?;

    let d = drained.clone();
    std::thread::Builder::new()
        .name("serial-writer".into())
        .spawn(move || {
            let mut buf = [0u8; 4096];
            loop {
                match handle.block_on(far_r.read(&mut buf)) {
                    Ok(0) | Err(_) => break,
                    Ok(n) => {
                        // `flush` on a TTYPort is tcdrain: the bytes have left the UART
                        // (or, on a pty or RFCOMM tty, the tty layer).
                        match wport.write_all(&buf[..n]).and_then(|()| wport.flush()) {
                            Ok(()) => {}
                            Err(_) if tolerate_hangup => {}
                            Err(e) => {
                                tracing::debug!("serial write ended: {e}");
                                break;
                            }
                        }
                        d.bytes.fetch_add(n as u64, Ordering::AcqRel);
                        d.waker.wake();
                    }
                }
                if stop.load(Ordering::Relaxed) && !tolerate_hangup {
                    break;
                }
            }
            stop.store(true, Ordering::Relaxed);
            d.ended.store(true, Ordering::Release);
            d.waker.wake();
        })?;
    Ok(SerialStream {
        pipe: near,
        queued: 0,
        drained,
    })
}

/// A pseudo-terminal standing in for a robot's serial port: the robot side is an async
/// stream (returned by [`Pty::create`]), the client side is reachable at `path` (a symlink to
/// `/dev/pts/N`, like socat's `link=`). The slave stays open while this guard lives, so reads
/// on the master never see a hang-up while clients come and go — the way a Bluetooth robot
/// outlives its PC connections. Dropping the guard (and the stream) closes the pty, and a
/// client holding it open gets EIO; the guard removes the symlink it created, and only if
/// it still points at this pty.
#[derive(Debug)]
pub struct Pty {
    /// The symlink clients open.
    pub path: PathBuf,
    /// The real device (`/dev/pts/N`).
    pub device: String,
    _slave: std::os::fd::OwnedFd,
}

/// The same descriptor, re-opened close-on-exec (`dup` with `F_DUPFD_CLOEXEC`), so that a
/// child process does not inherit it (serialport opens pty pairs without `O_CLOEXEC`; a
/// child holding the master would keep the pty alive after this process closes it).
fn cloexec(fd: std::os::fd::RawFd) -> io::Result<std::os::fd::OwnedFd> {
    use std::os::fd::FromRawFd;
    // SAFETY: `fd` was just taken out of its owner with `into_raw_fd`; nothing else owns it.
    let owned = unsafe { std::os::fd::OwnedFd::from_raw_fd(fd) };
    owned.try_clone()
}

impl Pty {
    /// Create a pty pair, point `path` at its slave (replacing an old symlink there, never a
    /// regular file), and bridge the master. Returns the guard and the robot-side stream.
    /// Must be called inside a tokio runtime.
    pub fn create(path: &Path) -> io::Result<(Pty, SerialStream)> {
        use std::os::fd::{FromRawFd, IntoRawFd};
        let (master, slave) = TTYPort::pair().map_err(io::Error::other)?;
        let device = slave
            .name()
            .ok_or_else(|| io::Error::other("pty slave has no name"))?;
        let slave = cloexec(slave.into_raw_fd())?;
        let master = cloexec(master.into_raw_fd())?;
        // SAFETY: `master` is an open pty master descriptor owned by nobody else.
        let master = unsafe { TTYPort::from_raw_fd(master.into_raw_fd()) };
        match std::fs::symlink_metadata(path) {
            Ok(m) if m.file_type().is_symlink() => std::fs::remove_file(path)?,
            Ok(_) => {
                return Err(io::Error::new(
                    io::ErrorKind::AlreadyExists,
                    format!("{} exists and is not a symlink", path.display()),
                ));
            }
            Err(_) => {}
        }
        std::os::unix::fs::symlink(&device, path)?;
        let stream = bridge(master, true)?;
        Ok((
            Pty {
                path: path.to_path_buf(),
                device,
                _slave: slave,
            },
            stream,
        ))
    }
}

impl Drop for Pty {
    fn drop(&mut self) {
        // Remove the link only if it is still ours (another process may have replaced it).
        if std::fs::read_link(&self.path).is_ok_and(|t| t == Path::new(&self.device)) {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}
#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn pty_round_trip_through_the_bridge() {
        let dir = tempfile::tempdir().unwrap();
        let link = dir.path().join("robot");
        let (_pty, mut robot) = Pty::create(&link).unwrap();
        let mut client = open(link.clone(), BAUD).await.unwrap();
        let all: Vec<u8> = (0..=255u8).collect();
        client.write_all(&all).await.unwrap();
        let mut got = vec![0u8; 256];
        robot.read_exact(&mut got).await.unwrap();
        assert_eq!(got, all, "8-bit transparent");
        robot.write_all(b"v,1\r\n").await.unwrap();
        let mut got = [0u8; 5];
        client.read_exact(&mut got).await.unwrap();
        assert_eq!(&got, b"v,1\r\n");
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn the_pty_guard_removes_only_its_own_link() {
        let dir = tempfile::tempdir().unwrap();
        let link = dir.path().join("robot");
        let (pty, _s) = Pty::create(&link).unwrap();
        drop(pty);
        assert!(
            std::fs::symlink_metadata(&link).is_err(),
            "our link is removed"
        );
        // Someone else's link (or a newer pty's) at the same path stays.
        let (pty, _s) = Pty::create(&link).unwrap();
        std::fs::remove_file(&link).unwrap();
        std::os::unix::fs::symlink("/dev/null", &link).unwrap();
        drop(pty);
        assert_eq!(std::fs::read_link(&link).unwrap(), Path::new("/dev/null"));
        // A regular file there is never replaced.
        std::fs::remove_file(&link).unwrap();
        std::fs::write(&link, "data").unwrap();
        assert!(Pty::create(&link).is_err());
        assert_eq!(std::fs::read_to_string(&link).unwrap(), "data");
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn flush_returns_once_the_bytes_are_on_the_device() {
        let dir = tempfile::tempdir().unwrap();
        let link = dir.path().join("robot");
        let (_pty, mut robot) = Pty::create(&link).unwrap();
        let mut client = open(link.clone(), BAUD).await.unwrap();
        client.write_all(&[0xBC, 0, 0, 0, 0, 0]).await.unwrap();
        client.flush().await.unwrap();
        assert_eq!(client.pending(), 0, "flush waited for the writer thread");
        let mut got = [0u8; 6];
        robot.read_exact(&mut got).await.unwrap();
        assert_eq!(got, [0xBC, 0, 0, 0, 0, 0]);
    }

    #[test]
    fn missing_and_non_serial_paths_are_explained() {
        let e = check_device(Path::new("/does/not/exist")).unwrap_err();
        assert!(
            e.contains("/does/not/exist") && e.contains("rfcomm bind"),
            "{e}"
        );
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("file");
        std::fs::write(&f, "x").unwrap();
        assert!(
            check_device(&f)
                .unwrap_err()
                .contains("not a serial device")
        );
        assert!(check_device(dir.path()).unwrap_err().contains("directory"));
        check_device(Path::new("/dev/null")).unwrap();
    }
}

//! Serial ports as async byte streams, and pseudo-terminals for the virtual robot.
//!
//! **Why a blocking reader thread and not tokio-serial.** tokio-serial is not on the team's
//! crate list, and serialport (with `default-features = false`, so no libudev) already does
//! everything else: raw 8N1 at 115200, the exclusive lock, pty pairs. A serial link carries
//! ~11.5 kB/s, so two plain threads per port cost nothing. [`bridge`] joins a
//! [`serialport::TTYPort`] to one end of a `tokio::io::duplex`: a reader thread (20 ms read
//! timeout, so it notices shutdown) copies port → duplex and a writer thread copies duplex →
//! port. The session sees an ordinary `AsyncRead + AsyncWrite` stream. Any read error other
//! than a timeout (BrokenPipe, EIO when the far end of a pty closes) ends the stream with
//! EOF, which the session treats as "link lost → reconnect".

use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use serialport::{DataBits, FlowControl, Parity, SerialPort, StopBits, TTYPort};
use tokio::io::{AsyncReadExt, AsyncWriteExt, DuplexStream};

/// Baud rate of every e-puck serial link (docs/protocols.md §1.1).
pub const BAUD: u32 = 115_200;
/// Read timeout of the bridge's reader thread.
const POLL: Duration = Duration::from_millis(20);
/// Size of the in-memory pipe behind a bridged port.
const PIPE: usize = 64 * 1024;

/// Open `path` raw 8N1 at `baud`, without flow control, exclusively, and bridge it.
/// The open runs on a blocking thread (an RFCOMM open can take seconds).
pub async fn open(path: PathBuf, baud: u32) -> io::Result<DuplexStream> {
    let port = tokio::task::spawn_blocking(move || {
        serialport::new(path.to_string_lossy(), baud)
            .data_bits(DataBits::Eight)
            .parity(Parity::None)
            .stop_bits(StopBits::One)
            .flow_control(FlowControl::None)
            .timeout(POLL)
            .open_native()
            .map_err(|e| io::Error::other(format!("{}: {e}", path.display())))
    })
    .await
    .map_err(io::Error::other)??;
    bridge(port, false)
}

/// Join `port` to an async stream (see the module doc). With `tolerate_hangup` (the master
/// side of a pty, whose client comes and goes), EIO and EOF on read mean "no client yet"
/// and are retried instead of ending the stream. Must be called inside a tokio runtime.
pub fn bridge(port: TTYPort, tolerate_hangup: bool) -> io::Result<DuplexStream> {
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

    std::thread::Builder::new()
        .name("serial-writer".into())
        .spawn(move || {
            let mut buf = [0u8; 4096];
            loop {
                match handle.block_on(far_r.read(&mut buf)) {
                    Ok(0) | Err(_) => break,
                    Ok(n) => {
                        if let Err(e) = wport.write_all(&buf[..n]).and_then(|()| wport.flush()) {
                            if tolerate_hangup {
                                continue;
                            }
                            tracing::debug!("serial write ended: {e}");
                            break;
                        }
                    }
                }
                if stop.load(Ordering::Relaxed) {
                    break;
                }
            }
            stop.store(true, Ordering::Relaxed);
        })?;
    Ok(near)
}

/// A pseudo-terminal standing in for a robot's serial port: the robot side is an async
/// stream (returned by [`Pty::create`]), the client side is reachable at `path` (a symlink to
/// `/dev/pts/N`, like socat's `link=`). The slave stays open while this guard lives, so reads
/// on the master never see a hang-up while clients come and go — the way a Bluetooth robot
/// outlives its PC connections. Dropping the guard (and the stream) closes the pty, and a
/// client holding it open gets EIO.
#[derive(Debug)]
pub struct Pty {
    /// The symlink clients open.
    pub path: PathBuf,
    /// The real device (`/dev/pts/N`).
    pub device: String,
    _slave: TTYPort,
}

impl Pty {
    /// Create a pty pair, point `path` at its slave (replacing an old symlink there), and
    /// bridge the master. Returns the guard and the robot-side stream. Must be called inside
    /// a tokio runtime.
    pub fn create(path: &Path) -> io::Result<(Pty, DuplexStream)> {
        let (master, slave) = TTYPort::pair().map_err(io::Error::other)?;
        let device = slave
            .name()
            .ok_or_else(|| io::Error::other("pty slave has no name"))?;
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
}

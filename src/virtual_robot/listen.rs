//! Serving a virtual robot to any software: on a pseudo-terminal (serial protocols) or on a
//! TCP port (WiFi protocol, one client at a time).

use std::io;
use std::path::Path;

use epuck_sim::Body;
use tokio::net::TcpListener;

use super::VirtualRobot;
use crate::link::impair::{Impairment, impair};
use crate::link::serial::Pty;

/// Serve `robot` on a pty whose slave is linked at `path`, forever. With a disconnect fault
/// the pty is closed (clients holding it get EIO) and a new one is linked at `path`.
/// `on_ready` is called each time a pty is in place.
pub async fn serve_pty<B: Body>(
    robot: &mut VirtualRobot<B>,
    path: &Path,
    imp: &Impairment,
    mut on_ready: impl FnMut(&Pty),
) -> io::Result<()> {
    let mut n = 0u64;
    loop {
        let (pty, stream) = Pty::create(path)?;
        on_ready(&pty);
        let mut cfg = imp.clone();
        cfg.seed = cfg.seed.wrapping_add(n);
        n += 1;
        let r = robot.serve(impair(Box::new(stream), cfg)).await;
        if let Err(e) = r {
            tracing::warn!("pty connection ended: {e}");
        }
        drop(pty);
        if imp.disconnect_every.is_none() && imp.disconnect_after_down_bytes.is_none() {
            // Without a disconnect fault the pty only ends when its bridge fails.
            return Err(io::Error::other("the pty bridge ended"));
        }
    }
}

/// Accept TCP clients on `listener` one at a time and serve each with `robot`, forever.
/// `on_client` is called with each client's address.
pub async fn serve_tcp<B: Body>(
    robot: &mut VirtualRobot<B>,
    listener: TcpListener,
    imp: &Impairment,
    mut on_client: impl FnMut(std::net::SocketAddr),
) -> io::Result<()> {
    let mut n = 0u64;
    loop {
        let (sock, peer) = listener.accept().await?;
        sock.set_nodelay(true)?;
        on_client(peer);
        let mut cfg = imp.clone();
        cfg.seed = cfg.seed.wrapping_add(n);
        n += 1;
        if let Err(e) = robot.serve(impair(Box::new(sock), cfg)).await {
            if e.kind() == io::ErrorKind::TimedOut {
                tracing::warn!(%peer, "{e}");
            } else {
                tracing::info!(%peer, "client ended: {e}");
            }
        }
    }
}

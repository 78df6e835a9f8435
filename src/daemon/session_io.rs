//! The link [`Session`] as the loop's [`RobotIo`].

use crate::frame::{SensorFrame, SensorRequest, WheelCommand};
use crate::link::{LinkError, Session};

use super::io::{LinkFault, RobotIo};

/// A session with a robot (serial, TCP or the virtual robot over a loopback).
#[derive(Debug)]
pub struct SessionIo {
    session: Option<Session>,
}

impl SessionIo {
    /// Wrap an open session.
    pub fn new(session: Session) -> Self {
        SessionIo {
            session: Some(session),
        }
    }

    /// The session (until closed).
    pub fn session(&self) -> Option<&Session> {
        self.session.as_ref()
    }
}

/// A session error after [`Session::sense`] / [`Session::actuate`] already tried to recover:
/// anything but `GaveUp` (or a configuration error) means the link is back.
fn fault(e: LinkError) -> LinkFault {
    if e.is_permanent() {
        return LinkFault::permanent(e.to_string());
    }
    let recovered = !matches!(e, LinkError::GaveUp { .. });
    let message = e.to_string();
    if recovered {
        LinkFault::recovered(message)
    } else {
        LinkFault::new(message)
    }
}

fn closed() -> LinkFault {
    LinkFault::new("the session is closed")
}

impl RobotIo for SessionIo {
    async fn sense(&mut self, req: SensorRequest) -> Result<SensorFrame, LinkFault> {
        let s = self.session.as_mut().ok_or_else(closed)?;
        s.sense(req).await.map_err(fault)
    }

    async fn actuate(&mut self, cmd: WheelCommand) -> Result<(), LinkFault> {
        let s = self.session.as_mut().ok_or_else(closed)?;
        s.actuate(cmd).await.map_err(fault)
    }

    async fn reconnect(&mut self) -> Result<(), LinkFault> {
        let s = self.session.as_mut().ok_or_else(closed)?;
        s.reconnect().await.map_err(|e| {
            if e.is_permanent() {
                LinkFault::permanent(e.to_string())
            } else {
                LinkFault::new(e.to_string())
            }
        })
    }

    async fn close(&mut self) -> Result<(), LinkFault> {
        match self.session.take() {
            Some(s) => s.close().await.map_err(|e| LinkFault::new(e.to_string())),
            None => Ok(()),
        }
    }
}

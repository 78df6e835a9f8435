//! e-puck1 advanced sercom and e-puck2 asercom2 over a serial byte stream
//! (docs/protocols.md §1.2–1.6, §2).
//!
//! Framing (§1.2): a byte ≥ 0x80 starts a *binary* batch — commands with fixed-size
//! arguments, ended by 0x00, answered after the 0x00 by the concatenation of fixed-size reply
//! blocks in command order. A byte 0x01–0x7F starts an *ASCII* line ended by `\r` or `\n`,
//! answered at once by lines starting with the lowercase command letter.
//!
//! * [`commands`] is the command set both sides share: command bytes, argument and reply
//!   lengths per robot generation, the image buffers and the stop.
//! * [`SercomCodec`] ([`codec`]) is the PC side: it encodes [`SercomRequest`]s and, because replies carry
//!   no framing, remembers what each request will be answered with, so that it can cut the
//!   byte stream into [`SercomReply`]s.
//! * The robot side — the firmware's parser — is modelled byte for byte by
//!   [`crate::virtual_robot::SercomFirmware`]; replies are built there.

pub mod codec;
pub mod commands;

pub use codec::*;
pub use commands::*;

#[cfg(test)]
mod tests;

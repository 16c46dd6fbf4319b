//! `serial:PATH:BAUD` for the SITL: the tty that the transport layer opens in raw mode (8N1,
//! no flow control, no echo) with reads that wake every 100 ms ([`Reads::Tick`], termios VMIN
//! 0 / VTIME 1), so that its thread notices a closed link. The device must open when the SITL
//! starts; if it goes away later (a read error, or its device node removed, as when a USB
//! adapter is unplugged) the thread reopens it with the shared [`Backoff`] (100 ms to 5 s).
//! The one peer is [`SERIAL_PEER`].
//!
//! Owns only the reopen thread; imports the transport layer and its siblings.

use std::fs::File;
use std::path::Path;
use std::sync::Arc;
use std::sync::mpsc::SyncSender;

use skylane_model::transport::backoff::Backoff;
use skylane_model::transport::serial::{self, Reads};

use super::stream::{Conns, End};
use super::tcp::pause;
use super::{Inbound, LinkError, LinkStats, SERIAL_PEER};

/// Opens `path` as a raw tty at `baud` (an error names the URL and what failed).
pub(super) fn open(url: &str, path: &str, baud: u32) -> Result<File, LinkError> {
    serial::open(path, baud, Reads::Tick).map_err(|cause| LinkError::Serial {
        url: url.to_owned(),
        cause,
    })
}

/// Starts the thread that serves the device, opened as `first`, and reopens it.
#[expect(clippy::too_many_arguments, reason = "one link's whole context")]
pub(super) fn start(
    link: usize,
    url: &str,
    path: String,
    baud: u32,
    first: File,
    conns: Arc<Conns>,
    tx: SyncSender<Inbound>,
    stats: Arc<LinkStats>,
) -> Result<(), LinkError> {
    let u = url.to_owned();
    std::thread::Builder::new()
        .name(format!("sitl-rx-{link}"))
        .spawn(move || {
            let mut tty = Some(first);
            let mut backoff = Backoff::new();
            loop {
                if let Some(f) = tty.take() {
                    let Ok(writer) = f.try_clone() else { return };
                    let gone = || !Path::new(&path).exists();
                    if conns.serve(link, SERIAL_PEER, &f, writer, &tx, &stats, gone) == End::Closed
                    {
                        return;
                    }
                    backoff.reset();
                }
                if !pause(&conns, backoff.wait()) {
                    return;
                }
                match open(&u, &path, baud) {
                    Ok(f) => tty = Some(f),
                    Err(_) => backoff.failed(),
                }
            }
        })
        .map(|_| ())
        .map_err(LinkError::thread(url, "receiver"))
}

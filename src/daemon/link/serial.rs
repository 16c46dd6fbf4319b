//! `serial:PATH:BAUD` for the daemon: the tty that the transport layer opens in raw mode
//! (8N1, no flow control, no echo) and non-blocking ([`serial::open`]), read and written through
//! tokio's [`AsyncFd`] (epoll on the descriptor: no thread, no extra crate). The device must
//! open when the daemon starts (a wrong path or a port that is not a tty is a clear error
//! naming the URL); if it later goes away (a USB adapter unplugged, a hang-up: the read ends or
//! fails), the link reopens it with the shared [`Backoff`] (100 ms to 5 s), for ever. The one
//! peer is [`SERIAL_PEER`].
//!
//! Owns only the tokio adapter (`AsyncRead`/`AsyncWrite` over the fd) and the reopen task;
//! imports the transport layer, tokio, and [`Streams`] from its sibling.

use std::fs::File;
use std::io::{self, Read, Write};
use std::pin::Pin;
use std::sync::Arc;
use std::task::{Context, Poll, ready};

use skylane_model::transport::backoff::Backoff;
use skylane_model::transport::peers::SERIAL_PEER;
use skylane_model::transport::serial::{self, Reads};
use tokio::io::unix::AsyncFd;
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio_util::sync::CancellationToken;

use super::LinkError;
use super::stream::Streams;

/// An open tty, readable and writable from tokio.
#[derive(Debug)]
pub(super) struct Tty(AsyncFd<File>);

/// Opens `path` as a raw tty at `baud` (an error names the URL and what failed).
pub(super) fn open(url: &str, path: &str, baud: u32) -> Result<Tty, LinkError> {
    let file = serial::open(path, baud, Reads::NonBlocking).map_err(|cause| LinkError::Serial {
        url: url.to_owned(),
        cause,
    })?;
    let fd = register(file).map_err(|cause| LinkError::Poll {
        url: url.to_owned(),
        path: path.to_owned(),
        cause,
    })?;
    Ok(Tty(fd))
}

/// Hands the open tty to tokio's reactor.
#[expect(
    unsafe_code,
    reason = "AsyncFd::register: tokio cannot check the fd's ownership"
)]
fn register(file: File) -> io::Result<AsyncFd<File>> {
    // SAFETY: the File owns its descriptor and moves into the AsyncFd, so the descriptor stays
    // open, and the same, until the AsyncFd is dropped.
    unsafe { AsyncFd::register(file) }.map_err(io::Error::from)
}

impl AsyncRead for Tty {
    fn poll_read(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        loop {
            let mut ready = ready!(self.0.poll_read_ready(cx))?;
            let unfilled = buf.initialize_unfilled();
            match ready.try_io(|f| f.get_ref().read(unfilled)) {
                Ok(Ok(n)) => {
                    buf.advance(n);
                    return Poll::Ready(Ok(()));
                }
                Ok(Err(e)) => return Poll::Ready(Err(e)),
                Err(_would_block) => continue,
            }
        }
    }
}

impl AsyncWrite for Tty {
    fn poll_write(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bytes: &[u8],
    ) -> Poll<io::Result<usize>> {
        loop {
            let mut ready = ready!(self.0.poll_write_ready(cx))?;
            match ready.try_io(|f| f.get_ref().write(bytes)) {
                Ok(r) => return Poll::Ready(r),
                Err(_would_block) => continue,
            }
        }
    }

    fn poll_flush(self: Pin<&mut Self>, _: &mut Context<'_>) -> Poll<io::Result<()>> {
        Poll::Ready(Ok(()))
    }

    fn poll_shutdown(self: Pin<&mut Self>, _: &mut Context<'_>) -> Poll<io::Result<()>> {
        Poll::Ready(Ok(()))
    }
}

/// Serves the device, opened as `first`, and reopens it whenever it goes away, until
/// `cancel`.
pub(super) async fn run(
    url: String,
    path: String,
    baud: u32,
    first: Tty,
    streams: Arc<Streams>,
    cancel: CancellationToken,
) {
    let mut tty = Some(first);
    let mut backoff = Backoff::new();
    let mut down_logged = false;
    loop {
        if let Some(t) = tty.take() {
            let (r, w) = tokio::io::split(t);
            streams.serve(SERIAL_PEER, r, w, &cancel).await;
            if cancel.is_cancelled() {
                return;
            }
            tracing::warn!("'{url}': {path} went away; reopening");
            backoff.reset();
            down_logged = true;
        }
        tokio::select! {
            _ = cancel.cancelled() => return,
            _ = tokio::time::sleep(backoff.wait()) => {}
        }
        match open(&url, &path, baud) {
            Ok(t) => {
                tracing::info!("'{url}': {path} reopened");
                tty = Some(t);
            }
            Err(e) => {
                if !down_logged {
                    tracing::warn!("{e}; retrying");
                    down_logged = true;
                }
                backoff.failed();
            }
        }
    }
}

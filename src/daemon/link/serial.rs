//! `serial:PATH:BAUD`: a tty in raw mode (8N1, no flow control, no echo) at one of the
//! standard termios rates, read and written without blocking through tokio's [`AsyncFd`]
//! (epoll on the descriptor: no thread, no extra crate). The device must open when the daemon
//! starts (a wrong path or a port that is not a tty is a clear error naming the URL); if it
//! later goes away (a USB adapter unplugged, a hang-up: the read ends or fails), the link
//! reopens it with a backoff from 100 ms to 5 s, for ever. The one peer is [`SERIAL_PEER`].

use std::fs::{File, OpenOptions};
use std::io::{self, Read, Write};
use std::net::SocketAddr;
use std::os::fd::{AsRawFd, RawFd};
use std::os::unix::fs::OpenOptionsExt;
use std::pin::Pin;
use std::sync::Arc;
use std::task::{Context, Poll, ready};
use std::time::Duration;

use tokio::io::unix::AsyncFd;
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio_util::sync::CancellationToken;

use super::stream::Streams;
use super::tcp::backoff;

/// The address a serial link's one peer goes by (in `Dest::Peer`, the autopilot's address).
pub const SERIAL_PEER: SocketAddr = SocketAddr::V4(std::net::SocketAddrV4::new(
    std::net::Ipv4Addr::UNSPECIFIED,
    0,
));
/// The first wait before reopening, and the wait after the device was up.
const REOPEN_MIN: Duration = Duration::from_millis(100);

/// An open tty, readable and writable from tokio.
#[derive(Debug)]
pub(super) struct Tty(AsyncFd<File>);

/// The termios speed of `baud`, if this platform has it.
fn speed(baud: u32) -> Option<libc::speed_t> {
    Some(match baud {
        9600 => libc::B9600,
        19200 => libc::B19200,
        38400 => libc::B38400,
        57600 => libc::B57600,
        115200 => libc::B115200,
        230400 => libc::B230400,
        #[cfg(any(target_os = "linux", target_os = "android"))]
        460800 => libc::B460800,
        #[cfg(any(target_os = "linux", target_os = "android"))]
        500000 => libc::B500000,
        #[cfg(any(target_os = "linux", target_os = "android"))]
        576000 => libc::B576000,
        #[cfg(any(target_os = "linux", target_os = "android"))]
        921600 => libc::B921600,
        #[cfg(any(target_os = "linux", target_os = "android"))]
        1000000 => libc::B1000000,
        #[cfg(any(target_os = "linux", target_os = "android"))]
        1152000 => libc::B1152000,
        #[cfg(any(target_os = "linux", target_os = "android"))]
        1500000 => libc::B1500000,
        #[cfg(any(target_os = "linux", target_os = "android"))]
        2000000 => libc::B2000000,
        #[cfg(any(target_os = "linux", target_os = "android"))]
        2500000 => libc::B2500000,
        #[cfg(any(target_os = "linux", target_os = "android"))]
        3000000 => libc::B3000000,
        _ => return None,
    })
}

/// Raw mode, 8N1, no flow control, `speed` both ways; then drops what was queued before.
#[expect(unsafe_code, reason = "termios FFI: std has no serial-port API")]
fn set_raw(fd: RawFd, speed: libc::speed_t) -> io::Result<()> {
    let check = |r: libc::c_int| match r {
        0 => Ok(()),
        _ => Err(io::Error::last_os_error()),
    };
    // SAFETY: `fd` is open for the whole call (the caller owns the File); `t` is a plain C
    // struct, zeroed, then filled by tcgetattr before anything reads it.
    unsafe {
        let mut t: libc::termios = std::mem::zeroed();
        check(libc::tcgetattr(fd, &mut t))?;
        libc::cfmakeraw(&mut t);
        t.c_cflag |= libc::CLOCAL | libc::CREAD;
        t.c_cflag &= !(libc::CSTOPB | libc::CRTSCTS | libc::PARENB);
        t.c_cc[libc::VMIN] = 1;
        t.c_cc[libc::VTIME] = 0;
        check(libc::cfsetispeed(&mut t, speed))?;
        check(libc::cfsetospeed(&mut t, speed))?;
        check(libc::tcsetattr(fd, libc::TCSANOW, &t))?;
        check(libc::tcflush(fd, libc::TCIOFLUSH))
    }
}

/// Opens `path` as a raw tty at `baud` (an error names the URL and what failed).
pub(super) fn open(url: &str, path: &str, baud: u32) -> Result<Tty, String> {
    let speed = speed(baud)
        .ok_or_else(|| format!("'{url}': baud {baud} is not available on this platform"))?;
    let file = OpenOptions::new()
        .read(true)
        .write(true)
        .custom_flags(libc::O_NOCTTY | libc::O_NONBLOCK | libc::O_CLOEXEC)
        .open(path)
        .map_err(|e| format!("'{url}': cannot open {path}: {e}"))?;
    set_raw(file.as_raw_fd(), speed)
        .map_err(|e| format!("'{url}': {path} is not a usable tty: {e}"))?;
    let fd = register(file).map_err(|e| format!("'{url}': cannot poll {path}: {e}"))?;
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
    let mut wait = REOPEN_MIN;
    let mut down_logged = false;
    loop {
        if let Some(t) = tty.take() {
            let (r, w) = tokio::io::split(t);
            streams.serve(SERIAL_PEER, r, w, &cancel).await;
            if cancel.is_cancelled() {
                return;
            }
            tracing::warn!("'{url}': {path} went away; reopening");
            wait = REOPEN_MIN;
            down_logged = true;
        }
        tokio::select! {
            _ = cancel.cancelled() => return,
            _ = tokio::time::sleep(wait) => {}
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
                wait = backoff(wait);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::SERIAL_BAUDS;

    #[test]
    #[cfg(target_os = "linux")]
    fn every_baud_the_config_allows_has_a_termios_speed_on_linux() {
        for &b in SERIAL_BAUDS {
            assert!(speed(b).is_some(), "{b}");
        }
        assert_eq!(speed(12345), None);
    }

    #[tokio::test]
    async fn a_missing_device_or_a_file_that_is_no_tty_is_an_error_naming_the_url() {
        let e = open("serial:/dev/no-such-tty:57600", "/dev/no-such-tty", 57600).unwrap_err();
        assert!(
            e.starts_with("'serial:/dev/no-such-tty:57600': cannot open"),
            "{e}"
        );
        let f = tempfile::NamedTempFile::new().unwrap();
        let p = f.path().to_str().unwrap().to_owned();
        let url = format!("serial:{p}:57600");
        let e = open(&url, &p, 57600).unwrap_err();
        assert!(e.contains(&url) && e.contains("not a usable tty"), "{e}");
    }
}

//! `serial:PATH:BAUD`: a tty in raw mode (8N1, no flow control, no echo), read by a thread
//! that wakes every 100 ms (termios VMIN 0 / VTIME 1) to notice a closed link. The device must
//! open when the SITL starts; if it goes away later (a read error, or its device node removed,
//! as when a USB adapter is unplugged) the thread reopens it with a backoff from 100 ms to
//! 5 s. The one peer is [`SERIAL_PEER`].

use std::fs::{File, OpenOptions};
use std::io;
use std::net::SocketAddr;
use std::os::fd::{AsRawFd, RawFd};
use std::os::unix::fs::OpenOptionsExt;
use std::path::Path;
use std::sync::Arc;
use std::sync::mpsc::SyncSender;

use super::stream::{Conns, End};
use super::tcp::{BACKOFF_MAX, BACKOFF_MIN, pause};
use super::{Inbound, LinkStats};

/// The address a serial link's one peer goes by.
pub const SERIAL_PEER: SocketAddr = SocketAddr::V4(std::net::SocketAddrV4::new(
    std::net::Ipv4Addr::UNSPECIFIED,
    0,
));

/// The baud rates a `serial:` link may ask for (the standard termios rates from 9600 up).
pub const BAUDS: &[u32] = &[
    9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 576000, 921600, 1000000, 1152000,
    1500000, 2000000, 2500000, 3000000,
];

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

/// Raw mode, 8N1, no flow control, `speed` both ways, reads that return after 100 ms.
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
        t.c_cc[libc::VMIN] = 0;
        t.c_cc[libc::VTIME] = 1;
        check(libc::cfsetispeed(&mut t, speed))?;
        check(libc::cfsetospeed(&mut t, speed))?;
        check(libc::tcsetattr(fd, libc::TCSANOW, &t))?;
        check(libc::tcflush(fd, libc::TCIOFLUSH))
    }
}

/// Opens `path` as a raw tty at `baud` (an error names the URL and what failed).
pub(super) fn open(url: &str, path: &str, baud: u32) -> Result<File, String> {
    let speed = speed(baud)
        .ok_or_else(|| format!("link '{url}': baud {baud} is not available on this platform"))?;
    let file = OpenOptions::new()
        .read(true)
        .write(true)
        .custom_flags(libc::O_NOCTTY | libc::O_CLOEXEC)
        .open(path)
        .map_err(|e| format!("link '{url}': cannot open {path}: {e}"))?;
    set_raw(file.as_raw_fd(), speed)
        .map_err(|e| format!("link '{url}': {path} is not a usable tty: {e}"))?;
    Ok(file)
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
) -> Result<(), String> {
    let u = url.to_owned();
    std::thread::Builder::new()
        .name(format!("sitl-rx-{link}"))
        .spawn(move || {
            let mut tty = Some(first);
            let mut wait = BACKOFF_MIN;
            loop {
                if let Some(f) = tty.take() {
                    let Ok(writer) = f.try_clone() else { return };
                    let gone = || !Path::new(&path).exists();
                    if conns.serve(link, SERIAL_PEER, &f, writer, &tx, &stats, gone) == End::Closed
                    {
                        return;
                    }
                    wait = BACKOFF_MIN;
                }
                if !pause(&conns, wait) {
                    return;
                }
                match open(&u, &path, baud) {
                    Ok(f) => tty = Some(f),
                    Err(_) => wait = (wait * 2).min(BACKOFF_MAX),
                }
            }
        })
        .map(|_| ())
        .map_err(|e| format!("link '{url}': cannot start its receiver: {e}"))
}

//! A tty as a raw MAVLink line: the standard baud rates ([`BAUDS`]) and their termios speeds,
//! and [`open`], which opens the device and sets raw mode, 8N1, no flow control, no echo, the
//! speed both ways, then drops whatever was queued before. The caller picks how reads wait
//! ([`Reads`]): the daemon's reactor wants a non-blocking descriptor, the SITL's thread a read
//! that returns every 100 ms so that it notices a stopped link.
//!
//! Owns the termios FFI (the only `unsafe` of the transport layer); imports only `std` and
//! `libc`. Knows nothing of URLs: a caller puts its link's name in front of a [`SerialError`].

use std::fs::{File, OpenOptions};
use std::io;
use std::os::fd::{AsRawFd, RawFd};
use std::os::unix::fs::OpenOptionsExt;

/// The baud rates a `serial:` link may ask for (the standard termios rates from 9600 up;
/// 460800 and above where the platform defines them: Linux does).
pub const BAUDS: &[u32] = &[
    9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 576000, 921600, 1000000, 1152000,
    1500000, 2000000, 2500000, 3000000,
];

/// How reads of an open tty wait.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reads {
    /// `O_NONBLOCK`, VMIN 1 / VTIME 0: for a reactor (epoll) that says when bytes are there.
    NonBlocking,
    /// Blocking, VMIN 0 / VTIME 1: a read returns after at most 100 ms, with 0 bytes if none
    /// came, so that a reader thread can look whether its link was closed.
    Tick,
}

/// Why a tty could not be opened as a raw line.
#[derive(Debug, thiserror::Error)]
pub enum SerialError {
    /// `baud` has no termios speed here.
    #[error("baud {baud} is not available on this platform")]
    Baud {
        /// The rate asked for.
        baud: u32,
    },
    /// The device did not open.
    #[error("cannot open {path}: {cause}")]
    Open {
        /// The device.
        path: String,
        /// What `open(2)` said.
        cause: io::Error,
    },
    /// The device opened but termios refused it (not a tty, or the speed).
    #[error("{path} is not a usable tty: {cause}")]
    NotTty {
        /// The device.
        path: String,
        /// What termios said.
        cause: io::Error,
    },
}

/// The termios speed of `baud`, if this platform has it.
pub fn speed(baud: u32) -> Option<libc::speed_t> {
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

/// Opens `path` as a raw tty at `baud`, its reads waiting as `reads` says.
pub fn open(path: &str, baud: u32, reads: Reads) -> Result<File, SerialError> {
    let speed = speed(baud).ok_or(SerialError::Baud { baud })?;
    let mut flags = libc::O_NOCTTY | libc::O_CLOEXEC;
    if reads == Reads::NonBlocking {
        flags |= libc::O_NONBLOCK;
    }
    let file = OpenOptions::new()
        .read(true)
        .write(true)
        .custom_flags(flags)
        .open(path)
        .map_err(|cause| SerialError::Open {
            path: path.to_owned(),
            cause,
        })?;
    set_raw(file.as_raw_fd(), speed, reads).map_err(|cause| SerialError::NotTty {
        path: path.to_owned(),
        cause,
    })?;
    Ok(file)
}

/// Raw mode, 8N1, no flow control, `speed` both ways, reads as `reads` says; then drops what
/// was queued before.
#[expect(unsafe_code, reason = "termios FFI: std has no serial-port API")]
fn set_raw(fd: RawFd, speed: libc::speed_t, reads: Reads) -> io::Result<()> {
    let check = |r: libc::c_int| match r {
        0 => Ok(()),
        _ => Err(io::Error::last_os_error()),
    };
    let (vmin, vtime) = match reads {
        Reads::NonBlocking => (1, 0),
        Reads::Tick => (0, 1),
    };
    // SAFETY: `fd` is open for the whole call (the caller owns the File); `t` is a plain C
    // struct, zeroed, then filled by tcgetattr before anything reads it.
    unsafe {
        let mut t: libc::termios = std::mem::zeroed();
        check(libc::tcgetattr(fd, &mut t))?;
        libc::cfmakeraw(&mut t);
        t.c_cflag |= libc::CLOCAL | libc::CREAD;
        t.c_cflag &= !(libc::CSTOPB | libc::CRTSCTS | libc::PARENB);
        t.c_cc[libc::VMIN] = vmin;
        t.c_cc[libc::VTIME] = vtime;
        check(libc::cfsetispeed(&mut t, speed))?;
        check(libc::cfsetospeed(&mut t, speed))?;
        check(libc::tcsetattr(fd, libc::TCSANOW, &t))?;
        check(libc::tcflush(fd, libc::TCIOFLUSH))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[cfg(target_os = "linux")]
    fn every_standard_baud_has_a_termios_speed_on_linux() {
        for &b in BAUDS {
            assert!(speed(b).is_some(), "{b}");
        }
        assert_eq!(speed(12345), None);
    }

    #[test]
    fn a_missing_device_a_file_that_is_no_tty_and_an_odd_baud_are_errors_naming_them() {
        for reads in [Reads::NonBlocking, Reads::Tick] {
            let e = open("/dev/no-such-tty", 57600, reads).unwrap_err();
            assert!(matches!(e, SerialError::Open { .. }), "{e}");
            assert!(
                e.to_string().starts_with("cannot open /dev/no-such-tty: "),
                "{e}"
            );
            let e = open("/dev/null", 57600, reads).unwrap_err();
            assert!(matches!(e, SerialError::NotTty { .. }), "{e}");
            assert!(
                e.to_string().starts_with("/dev/null is not a usable tty: "),
                "{e}"
            );
        }
        let e = open("/dev/null", 12345, Reads::Tick).unwrap_err();
        assert_eq!(
            e.to_string(),
            "baud 12345 is not available on this platform"
        );
    }
}

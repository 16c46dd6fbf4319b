//! A MAVLink link address as a typed value, in rust-mavlink's URL forms: `udpin:HOST:PORT`,
//! `udpout:HOST:PORT`, `tcpin:HOST:PORT` (listen, accept clients), `tcpout:HOST:PORT` (connect
//! to a server) and `serial:PATH:BAUD` (a tty, e.g. `serial:/dev/ttyTHS1:921600`).
//!
//! Parsing checks the syntax only (the kind, a host, a port number; an absolute device path and
//! a standard baud rate) and never resolves a name or opens a device, so a config gets the same
//! verdict with or without a network or the hardware; the daemon resolves the host and opens
//! the device when it opens the link. IPv6 literals go in brackets (`udpin:[::1]:14540`), and
//! [`Display`](fmt::Display) prints the same URL text back.

use std::fmt;
use std::net::Ipv6Addr;
use std::str::FromStr;

/// The baud rates a `serial:` link may ask for: the standard termios rates from 9600 up
/// (1500000 and above where the platform defines them; Linux does).
pub const SERIAL_BAUDS: &[u32] = skylane_model::transport::serial::BAUDS;

/// Which way a network link is set up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Direction {
    /// `udpin` / `tcpin`: bind HOST:PORT; answer every peer heard (UDP) or every client
    /// connected (TCP) at its own address.
    Inbound,
    /// `udpout` / `tcpout`: talk to the one peer at HOST:PORT (TCP: connect, reconnect).
    Outbound,
}

/// The transport of a network link.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Transport {
    /// Datagrams: each holds whole frames.
    Udp,
    /// A byte stream: frames are cut out of it.
    Tcp,
}

/// A link address.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum LinkAddr {
    /// `udpin`, `udpout`, `tcpin` or `tcpout`: a host (an IP literal or a name, not yet
    /// resolved) and a port.
    Net {
        /// UDP or TCP.
        transport: Transport,
        /// In (bind / listen) or out (send / connect).
        direction: Direction,
        /// An IPv4 or IPv6 literal (without brackets) or a host name.
        host: String,
        /// The port (0 = any free port, for `udpin` and `tcpin`).
        port: u16,
    },
    /// `serial:PATH:BAUD`: a tty in raw mode, 8N1, no flow control.
    Serial {
        /// The device's absolute path.
        path: String,
        /// One of [`SERIAL_BAUDS`].
        baud: u32,
    },
}

impl LinkAddr {
    /// The URL scheme: `udpin`, `udpout`, `tcpin`, `tcpout` or `serial`.
    pub fn scheme(&self) -> &'static str {
        match self {
            LinkAddr::Net {
                transport,
                direction,
                ..
            } => match (transport, direction) {
                (Transport::Udp, Direction::Inbound) => "udpin",
                (Transport::Udp, Direction::Outbound) => "udpout",
                (Transport::Tcp, Direction::Inbound) => "tcpin",
                (Transport::Tcp, Direction::Outbound) => "tcpout",
            },
            LinkAddr::Serial { .. } => "serial",
        }
    }

    /// Host and port of a network link (`None` for `serial`).
    pub fn host_port(&self) -> Option<(&str, u16)> {
        match self {
            LinkAddr::Net { host, port, .. } => Some((host.as_str(), *port)),
            LinkAddr::Serial { .. } => None,
        }
    }
}

/// A link URL that is not one of the [`LinkAddr`] forms.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("'{url}': {problem}")]
pub struct LinkAddrError {
    /// The text given.
    pub url: String,
    /// What is wrong with it.
    pub problem: LinkAddrProblem,
}

/// What is wrong with a link URL (the parts quoted as given).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LinkAddrProblem {
    /// No `KIND:` prefix.
    #[error("expected {}", FORMS)]
    NoKind,
    /// A kind that is not a link.
    #[error("link kind '{kind}' is not supported (udpin, udpout, tcpin, tcpout, serial)")]
    UnknownKind {
        /// The kind.
        kind: String,
    },
    /// A port that is not a decimal number in 0..=65535.
    #[error("port '{port}' is not a number in 0..=65535")]
    BadPort {
        /// The port.
        port: String,
    },
    /// A serial link without `PATH:BAUD`.
    #[error("expected serial:PATH:BAUD (e.g. serial:/dev/ttyTHS1:921600), got 'serial:{rest}'")]
    SerialForm {
        /// What followed `serial:`.
        rest: String,
    },
    /// An empty device path.
    #[error("the device path is empty; give e.g. serial:/dev/ttyTHS1:921600")]
    EmptyDevice,
    /// A device path that is not absolute.
    #[error("the device path '{path}' is not absolute (e.g. /dev/ttyTHS1)")]
    RelativeDevice {
        /// The path.
        path: String,
    },
    /// A baud that is not a decimal number.
    #[error("baud '{baud}' is not a number (one of {})", rates())]
    BadBaud {
        /// The baud.
        baud: String,
    },
    /// A baud not in [`SERIAL_BAUDS`].
    #[error("baud {baud} is not a standard rate (one of {})", rates())]
    NonStandardBaud {
        /// The baud.
        baud: u32,
    },
    /// `[` without `]:PORT`.
    #[error("expected [IPV6]:PORT after the kind, got '{rest}'")]
    Ipv6Form {
        /// What followed the kind.
        rest: String,
    },
    /// Brackets around something that is not an IPv6 address.
    #[error("'[{host}]' is not an IPv6 address")]
    BadIpv6 {
        /// What was in the brackets.
        host: String,
    },
    /// No `:PORT`.
    #[error("expected HOST:PORT after the kind, got '{rest}'")]
    HostPortForm {
        /// What followed the kind.
        rest: String,
    },
    /// An empty host.
    #[error("the host is empty; give an IP address or a host name")]
    EmptyHost,
    /// An IPv6 address without brackets.
    #[error("'{host}': an IPv6 address goes in brackets, e.g. [::1]:{port}")]
    BareIpv6 {
        /// The host.
        host: String,
        /// The port.
        port: String,
    },
    /// An outbound link to port 0: it would send to no one.
    #[error(
        "port 0 is no peer's port: {kind} sends to one peer; give its port (udpin and tcpin take 0 for any free port)"
    )]
    OutboundPortZero {
        /// `udpout` or `tcpout`.
        kind: &'static str,
    },
    /// An outbound link to the unspecified or the broadcast address.
    #[error("'{host}' is no peer's address: {kind} sends to one peer; give its address")]
    OutboundNoPeer {
        /// `udpout` or `tcpout`.
        kind: &'static str,
        /// The host.
        host: String,
    },
    /// A host with characters no address or name has.
    #[error("'{host}' is not an IP address or a host name")]
    BadHost {
        /// The host.
        host: String,
    },
}

/// The forms, for error messages.
const FORMS: &str = "udpin:HOST:PORT, udpout:HOST:PORT, tcpin:HOST:PORT, tcpout:HOST:PORT or \
                     serial:PATH:BAUD";

/// The standard bauds, for error messages.
fn rates() -> String {
    SERIAL_BAUDS
        .iter()
        .map(u32::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

impl FromStr for LinkAddr {
    type Err = LinkAddrError;

    fn from_str(url: &str) -> Result<LinkAddr, LinkAddrError> {
        let fail = |problem: LinkAddrProblem| LinkAddrError {
            url: url.to_owned(),
            problem,
        };
        let (kind, rest) = url
            .split_once(':')
            .ok_or_else(|| fail(LinkAddrProblem::NoKind))?;
        let (transport, direction) = match kind {
            "udpin" => (Transport::Udp, Direction::Inbound),
            "udpout" => (Transport::Udp, Direction::Outbound),
            "tcpin" => (Transport::Tcp, Direction::Inbound),
            "tcpout" => (Transport::Tcp, Direction::Outbound),
            "serial" => return parse_serial(rest).map_err(fail),
            other => {
                return Err(fail(LinkAddrProblem::UnknownKind { kind: other.into() }));
            }
        };
        let (host, port) = split_host_port(rest).map_err(fail)?;
        let port = match port.bytes().all(|b| b.is_ascii_digit()) {
            true => port.parse::<u16>().ok(),
            false => None,
        }
        .ok_or_else(|| fail(LinkAddrProblem::BadPort { port: port.into() }))?;
        if direction == Direction::Outbound {
            let kind = if transport == Transport::Udp {
                "udpout"
            } else {
                "tcpout"
            };
            if port == 0 {
                return Err(fail(LinkAddrProblem::OutboundPortZero { kind }));
            }
            let no_peer = match host.parse::<std::net::IpAddr>() {
                Ok(ip) => ip.is_unspecified() || ip == std::net::Ipv4Addr::BROADCAST,
                Err(_) => false,
            };
            if no_peer {
                return Err(fail(LinkAddrProblem::OutboundNoPeer {
                    kind,
                    host: host.to_owned(),
                }));
            }
        }
        Ok(LinkAddr::Net {
            transport,
            direction,
            host: host.to_owned(),
            port,
        })
    }
}

/// Parses `PATH:BAUD` (the device path may itself hold colons: the baud is after the last).
fn parse_serial(rest: &str) -> Result<LinkAddr, LinkAddrProblem> {
    let (path, baud) = rest
        .rsplit_once(':')
        .ok_or_else(|| LinkAddrProblem::SerialForm { rest: rest.into() })?;
    if path.is_empty() {
        return Err(LinkAddrProblem::EmptyDevice);
    }
    if !path.starts_with('/') {
        return Err(LinkAddrProblem::RelativeDevice { path: path.into() });
    }
    let baud = match baud.bytes().all(|b| b.is_ascii_digit()) {
        true => baud.parse::<u32>().ok(),
        false => None,
    }
    .ok_or_else(|| LinkAddrProblem::BadBaud { baud: baud.into() })?;
    if !SERIAL_BAUDS.contains(&baud) {
        return Err(LinkAddrProblem::NonStandardBaud { baud });
    }
    Ok(LinkAddr::Serial {
        path: path.to_owned(),
        baud,
    })
}

/// Splits `HOST:PORT` or `[IPV6]:PORT`, checking the host's syntax.
fn split_host_port(rest: &str) -> Result<(&str, &str), LinkAddrProblem> {
    if let Some(inner) = rest.strip_prefix('[') {
        let (host, port) = inner
            .split_once("]:")
            .ok_or_else(|| LinkAddrProblem::Ipv6Form { rest: rest.into() })?;
        host.parse::<Ipv6Addr>()
            .map_err(|_| LinkAddrProblem::BadIpv6 { host: host.into() })?;
        return Ok((host, port));
    }
    let (host, port) = rest
        .rsplit_once(':')
        .ok_or_else(|| LinkAddrProblem::HostPortForm { rest: rest.into() })?;
    if host.is_empty() {
        return Err(LinkAddrProblem::EmptyHost);
    }
    if host.contains(':') {
        return Err(LinkAddrProblem::BareIpv6 {
            host: host.into(),
            port: port.into(),
        });
    }
    let name_char = |c: char| c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_');
    if !host.chars().all(name_char) {
        return Err(LinkAddrProblem::BadHost { host: host.into() });
    }
    Ok((host, port))
}

impl fmt::Display for LinkAddr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let scheme = self.scheme();
        match self {
            LinkAddr::Net { host, port, .. } if host.contains(':') => {
                write!(f, "{scheme}:[{host}]:{port}")
            }
            LinkAddr::Net { host, port, .. } => write!(f, "{scheme}:{host}:{port}"),
            LinkAddr::Serial { path, baud } => write!(f, "{scheme}:{path}:{baud}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(url: &str) -> Result<LinkAddr, LinkAddrError> {
        url.parse::<LinkAddr>()
    }

    fn net(transport: Transport, direction: Direction, host: &str, port: u16) -> LinkAddr {
        LinkAddr::Net {
            transport,
            direction,
            host: host.into(),
            port,
        }
    }

    #[test]
    fn parses_kind_host_and_port_and_prints_them_back() {
        use Direction::{Inbound, Outbound};
        use Transport::{Tcp, Udp};
        for (url, want) in [
            ("udpin:0.0.0.0:14540", net(Udp, Inbound, "0.0.0.0", 14540)),
            (
                "udpout:127.0.0.1:14550",
                net(Udp, Outbound, "127.0.0.1", 14550),
            ),
            ("udpin:127.0.0.1:0", net(Udp, Inbound, "127.0.0.1", 0)),
            ("udpin:[::1]:14540", net(Udp, Inbound, "::1", 14540)),
            (
                "udpout:[fe80::2]:65535",
                net(Udp, Outbound, "fe80::2", 65535),
            ),
            (
                "udpout:gcs.example.org:14550",
                net(Udp, Outbound, "gcs.example.org", 14550),
            ),
            ("tcpin:0.0.0.0:5760", net(Tcp, Inbound, "0.0.0.0", 5760)),
            ("tcpin:127.0.0.1:0", net(Tcp, Inbound, "127.0.0.1", 0)),
            (
                "tcpout:127.0.0.1:5760",
                net(Tcp, Outbound, "127.0.0.1", 5760),
            ),
            ("tcpout:[::1]:5760", net(Tcp, Outbound, "::1", 5760)),
            ("tcpout:fc.local:5760", net(Tcp, Outbound, "fc.local", 5760)),
        ] {
            let a = parse(url).unwrap();
            assert_eq!(a, want, "{url}");
            assert_eq!(a.to_string(), url, "round trip");
            assert_eq!(a.scheme(), url.split(':').next().unwrap());
        }
    }

    #[test]
    fn parses_a_serial_device_and_baud_and_prints_them_back() {
        for (url, path, baud) in [
            ("serial:/dev/ttyTHS1:921600", "/dev/ttyTHS1", 921600),
            ("serial:/dev/ttyUSB0:57600", "/dev/ttyUSB0", 57600),
            ("serial:/dev/ttyACM0:115200", "/dev/ttyACM0", 115200),
            ("serial:/dev/ttyS0:9600", "/dev/ttyS0", 9600),
            ("serial:/dev/ttyAMA0:3000000", "/dev/ttyAMA0", 3000000),
            // A by-id path holds colons; the baud is after the last one.
            (
                "serial:/dev/serial/by-id/usb-Hex_ProfiCNC_CubeOrange:if00:921600",
                "/dev/serial/by-id/usb-Hex_ProfiCNC_CubeOrange:if00",
                921600,
            ),
        ] {
            let a = parse(url).unwrap();
            assert_eq!(
                a,
                LinkAddr::Serial {
                    path: path.into(),
                    baud
                },
                "{url}"
            );
            assert_eq!(a.to_string(), url, "round trip");
            assert_eq!(a.host_port(), None);
        }
    }

    #[test]
    fn an_unresolvable_name_parses_since_nothing_is_resolved() {
        let a = parse("udpout:no-such-host.invalid:14550").unwrap();
        assert_eq!(a.host_port(), Some(("no-such-host.invalid", 14550)));
        let a = parse("tcpout:no-such-host.invalid:5760").unwrap();
        assert_eq!(a.host_port(), Some(("no-such-host.invalid", 5760)));
    }

    #[test]
    fn refuses_bad_kind_host_and_port() {
        for (url, want) in [
            ("udpin", "expected udpin:HOST:PORT"),
            ("tcp:1.2.3.4:5", "link kind 'tcp' is not supported"),
            ("file:/tmp/x.tlog", "link kind 'file' is not supported"),
            ("udpin:nonsense", "expected HOST:PORT"),
            ("tcpin:nonsense", "expected HOST:PORT"),
            ("udpin::14540", "the host is empty"),
            ("tcpout::5760", "the host is empty"),
            ("udpout:::1:14540", "goes in brackets"),
            ("udpout:[::1:14540", "expected [IPV6]:PORT"),
            ("udpout:[nope]:14540", "'[nope]' is not an IPv6 address"),
            (
                "udpout:a b:14540",
                "'a b' is not an IP address or a host name",
            ),
            (
                "udpin:0.0.0.0:65536",
                "port '65536' is not a number in 0..=65535",
            ),
            ("tcpout:1.2.3.4:70000", "port '70000'"),
            ("udpin:0.0.0.0:-1", "port '-1'"),
            ("udpin:0.0.0.0:+1", "port '+1'"),
            ("udpin:0.0.0.0:", "port ''"),
            ("tcpin:0.0.0.0:http", "port 'http'"),
        ] {
            let e = parse(url).unwrap_err().to_string();
            assert!(e.contains(want) && e.contains(url), "{url}: {e}");
        }
    }

    #[test]
    fn refuses_a_serial_link_without_a_device_path_or_a_standard_baud() {
        for (url, want) in [
            ("serial:", "expected serial:PATH:BAUD"),
            ("serial:/dev/ttyUSB0", "expected serial:PATH:BAUD"),
            ("serial::921600", "the device path is empty"),
            ("serial:ttyUSB0:57600", "'ttyUSB0' is not absolute"),
            ("serial:/dev/ttyUSB0:", "baud '' is not a number"),
            ("serial:/dev/ttyUSB0:fast", "baud 'fast' is not a number"),
            ("serial:/dev/ttyUSB0:-9600", "baud '-9600'"),
            (
                "serial:/dev/ttyUSB0:12345",
                "baud 12345 is not a standard rate",
            ),
            (
                "serial:/dev/ttyUSB0:4800",
                "baud 4800 is not a standard rate",
            ),
            ("serial:/dev/ttyUSB0:99999999999", "baud '99999999999'"),
        ] {
            let e = parse(url).unwrap_err().to_string();
            assert!(e.contains(want) && e.contains(url), "{url}: {e}");
        }
        let e = parse("serial:/dev/ttyUSB0:12345").unwrap_err();
        assert_eq!(e.problem, LinkAddrProblem::NonStandardBaud { baud: 12345 });
        assert!(e.to_string().contains("921600"), "lists the rates: {e}");
    }
}

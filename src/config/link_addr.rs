//! A MAVLink link address, `udpin:HOST:PORT` or `udpout:HOST:PORT`, as a typed value.
//!
//! Parsing checks the syntax only (the kind, a host, a port number) and never resolves a
//! name, so a config gets the same verdict with or without a network; the daemon resolves the
//! host when it opens the link. IPv6 literals go in brackets (`udpin:[::1]:14540`), and
//! [`Display`](fmt::Display) prints the same URL text back.

use std::fmt;
use std::net::Ipv6Addr;
use std::str::FromStr;

/// Which way a link is set up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Direction {
    /// `udpin`: bind HOST:PORT and answer every peer heard at its own address.
    Inbound,
    /// `udpout`: send to the one peer at HOST:PORT.
    Outbound,
}

impl Direction {
    /// The URL scheme: `udpin` or `udpout`.
    pub fn scheme(self) -> &'static str {
        match self {
            Direction::Inbound => "udpin",
            Direction::Outbound => "udpout",
        }
    }
}

/// A link address: direction, host (an IP literal or a name, not yet resolved) and port.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct LinkAddr {
    /// `udpin` or `udpout`.
    pub direction: Direction,
    /// An IPv4 or IPv6 literal (without brackets) or a host name.
    pub host: String,
    /// The UDP port (0 = any free port, for `udpin`).
    pub port: u16,
}

/// A link URL that is not `udpin:HOST:PORT` or `udpout:HOST:PORT`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("'{url}': {problem}")]
pub struct LinkAddrError {
    /// The text given.
    pub url: String,
    /// What is wrong with it.
    pub problem: String,
}

impl FromStr for LinkAddr {
    type Err = LinkAddrError;

    fn from_str(url: &str) -> Result<LinkAddr, LinkAddrError> {
        let fail = |problem: String| LinkAddrError {
            url: url.to_owned(),
            problem,
        };
        let (kind, rest) = url
            .split_once(':')
            .ok_or_else(|| fail("expected udpin:HOST:PORT or udpout:HOST:PORT".into()))?;
        let direction = match kind {
            "udpin" => Direction::Inbound,
            "udpout" => Direction::Outbound,
            other => {
                return Err(fail(format!(
                    "link kind '{other}' is not supported (udpin, udpout)"
                )));
            }
        };
        let (host, port) = split_host_port(rest).map_err(fail)?;
        let port = match port.bytes().all(|b| b.is_ascii_digit()) {
            true => port.parse::<u16>().ok(),
            false => None,
        }
        .ok_or_else(|| fail(format!("port '{port}' is not a number in 0..=65535")))?;
        Ok(LinkAddr {
            direction,
            host: host.to_owned(),
            port,
        })
    }
}

/// Splits `HOST:PORT` or `[IPV6]:PORT`, checking the host's syntax.
fn split_host_port(rest: &str) -> Result<(&str, &str), String> {
    if let Some(inner) = rest.strip_prefix('[') {
        let (host, port) = inner
            .split_once("]:")
            .ok_or_else(|| format!("expected [IPV6]:PORT after the kind, got '{rest}'"))?;
        host.parse::<Ipv6Addr>()
            .map_err(|_| format!("'[{host}]' is not an IPv6 address"))?;
        return Ok((host, port));
    }
    let (host, port) = rest
        .rsplit_once(':')
        .ok_or_else(|| format!("expected HOST:PORT after the kind, got '{rest}'"))?;
    if host.is_empty() {
        return Err("the host is empty; give an IP address or a host name".into());
    }
    if host.contains(':') {
        return Err(format!(
            "'{host}': an IPv6 address goes in brackets, e.g. [::1]:{port}"
        ));
    }
    let name_char = |c: char| c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_');
    if !host.chars().all(name_char) {
        return Err(format!("'{host}' is not an IP address or a host name"));
    }
    Ok((host, port))
}

impl fmt::Display for LinkAddr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let scheme = self.direction.scheme();
        if self.host.contains(':') {
            write!(f, "{scheme}:[{}]:{}", self.host, self.port)
        } else {
            write!(f, "{scheme}:{}:{}", self.host, self.port)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(url: &str) -> Result<LinkAddr, String> {
        url.parse::<LinkAddr>().map_err(|e| e.to_string())
    }

    #[test]
    fn parses_kind_host_and_port_and_prints_them_back() {
        for (url, direction, host, port) in [
            ("udpin:0.0.0.0:14540", Direction::Inbound, "0.0.0.0", 14540),
            (
                "udpout:127.0.0.1:14550",
                Direction::Outbound,
                "127.0.0.1",
                14550,
            ),
            ("udpin:127.0.0.1:0", Direction::Inbound, "127.0.0.1", 0),
            ("udpin:[::1]:14540", Direction::Inbound, "::1", 14540),
            ("udpout:[::]:65535", Direction::Outbound, "::", 65535),
            (
                "udpout:gcs.example.org:14550",
                Direction::Outbound,
                "gcs.example.org",
                14550,
            ),
        ] {
            let a = parse(url).unwrap();
            assert_eq!(
                a,
                LinkAddr {
                    direction,
                    host: host.into(),
                    port
                },
                "{url}"
            );
            assert_eq!(a.to_string(), url, "round trip");
        }
    }

    #[test]
    fn an_unresolvable_name_parses_since_nothing_is_resolved() {
        let a = parse("udpout:no-such-host.invalid:14550").unwrap();
        assert_eq!((a.host.as_str(), a.port), ("no-such-host.invalid", 14550));
    }

    #[test]
    fn refuses_bad_kind_host_and_port() {
        for (url, want) in [
            ("udpin", "expected udpin:HOST:PORT"),
            ("tcpin:1.2.3.4:5", "link kind 'tcpin' is not supported"),
            ("serial:/dev/ttyS0:57600", "link kind 'serial'"),
            ("udpin:nonsense", "expected HOST:PORT"),
            ("udpin::14540", "the host is empty"),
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
            ("udpin:0.0.0.0:-1", "port '-1'"),
            ("udpin:0.0.0.0:+1", "port '+1'"),
            ("udpin:0.0.0.0:", "port ''"),
            ("udpin:0.0.0.0:http", "port 'http'"),
        ] {
            let e = parse(url).unwrap_err();
            assert!(e.contains(want) && e.contains(url), "{url}: {e}");
        }
    }
}

//! The SITL's links over real sockets on 127.0.0.1.

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::time::Duration;

use skylane_model::transport::framing::heartbeat;

use super::*;

/// A guard against a hang, never a measured time.
const GUARD: Duration = Duration::from_secs(20);

/// Receives until `want` bytes of frames have come on `rx`.
fn frames(rx: &Receiver<Inbound>, want: usize) -> (SocketAddr, Vec<u8>) {
    let mut got = Vec::new();
    let mut from = None;
    while got.len() < want {
        let pkt = rx.recv_timeout(GUARD).expect("frames arrive");
        from = Some(pkt.from);
        got.extend(pkt.bytes);
    }
    (from.unwrap(), got)
}

fn until_peers(link: &Link, n: usize) {
    let start = std::time::Instant::now();
    while link.peers().len() != n {
        assert!(
            start.elapsed() < GUARD,
            "never {n} peers: {:?}",
            link.peers()
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn parses_the_address_forms() {
    let a: SocketAddr = "127.0.0.1:14540".parse().unwrap();
    for (url, want) in [
        (
            "udpin:127.0.0.1:14540",
            LinkUrl::Udp {
                inbound: true,
                addr: a,
            },
        ),
        (
            "udpout:127.0.0.1:14540",
            LinkUrl::Udp {
                inbound: false,
                addr: a,
            },
        ),
        (
            "tcpin:127.0.0.1:14540",
            LinkUrl::Tcp {
                inbound: true,
                addr: a,
            },
        ),
        (
            "tcpout:127.0.0.1:14540",
            LinkUrl::Tcp {
                inbound: false,
                addr: a,
            },
        ),
        (
            "serial:/dev/ttyUSB0:921600",
            LinkUrl::Serial {
                path: "/dev/ttyUSB0".into(),
                baud: 921600,
            },
        ),
    ] {
        assert_eq!(parse_url(url).unwrap(), want, "{url}");
    }
    for (url, want) in [
        ("file:/tmp/x", "unsupported kind 'file'"),
        ("udpin", "expected"),
        ("udpin:nonsense", "bad address"),
        ("tcpout:127.0.0.1:99999", "bad address"),
        ("serial:/dev/ttyUSB0", "expected serial:PATH:BAUD"),
        ("serial::57600", "expected serial:PATH:BAUD"),
        (
            "serial:/dev/ttyUSB0:12345",
            "baud '12345' is not a standard rate",
        ),
        ("serial:/dev/ttyUSB0:fast", "baud 'fast'"),
    ] {
        let e = parse_url(url).unwrap_err().to_string();
        assert!(e.contains(want) && e.contains(url), "{url}: {e}");
    }
    let (tx, _rx) = channel();
    let e = Link::open(0, "serial:/dev/no-such-tty:57600", tx, Arc::default()).unwrap_err();
    let e = e.to_string();
    assert!(
        e.starts_with("link 'serial:/dev/no-such-tty:57600': cannot open /dev/no-such-tty: "),
        "{e}"
    );
}

#[test]
fn a_tcpin_link_frames_each_client_and_forgets_the_one_that_leaves() {
    let (tx, rx) = channel();
    let stats = Arc::new(LinkStats::default());
    let link = Link::open(0, "tcpin:127.0.0.1:0", tx, stats.clone()).unwrap();
    let at = link.local_addr().unwrap();
    let mut a = TcpStream::connect(at).unwrap();
    let b = TcpStream::connect(at).unwrap();
    until_peers(&link, 2);
    let (f1, f2) = (heartbeat(1), heartbeat(2));
    a.write_all(&f1[..5]).unwrap();
    std::thread::sleep(Duration::from_millis(20));
    a.write_all(&[&f1[5..], &[0x13, 0x37], &f2].concat())
        .unwrap();
    let (from, got) = frames(&rx, f1.len() + f2.len());
    assert_eq!(
        (from, got),
        (a.local_addr().unwrap(), [f1.clone(), f2].concat())
    );
    assert_eq!(stats.resyncs.load(Ordering::Relaxed), 1);
    assert!(link.send_to(&f1, from));
    assert_eq!(link.broadcast(&f1), 0);
    let mut back = vec![0u8; 2 * f1.len()];
    a.read_exact(&mut back).unwrap();
    assert_eq!(back, [f1.clone(), f1].concat());
    drop(b);
    until_peers(&link, 1);
}

#[test]
fn a_tcpout_link_retries_a_refused_server_and_reconnects_after_a_drop() {
    let port = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let (tx, rx) = channel();
    let link = Link::open(0, &format!("tcpout:127.0.0.1:{port}"), tx, Arc::default()).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    assert!(link.peers().is_empty(), "refused so far");
    let listener = TcpListener::bind(("127.0.0.1", port)).unwrap();
    for round in 0..2u8 {
        let (mut conn, _) = listener.accept().unwrap();
        let f = heartbeat(round);
        conn.write_all(&f).unwrap();
        let (_, got) = frames(&rx, f.len());
        assert_eq!(got, f, "round {round}");
        until_peers(&link, 1);
        assert!(link.send_to(&f, link.peers()[0]));
        let mut back = vec![0u8; f.len()];
        conn.read_exact(&mut back).unwrap();
        assert_eq!(back, f);
        drop(conn);
    }
}

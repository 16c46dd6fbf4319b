//! The links over real sockets on 127.0.0.1: UDP, and TCP both ways with reconnection.

use super::*;

use std::time::Duration;

use skylane_model::transport::framing::heartbeat;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};

/// A guard against a hang, never a measured time: every wait below ends long before.
const GUARD: Duration = Duration::from_secs(20);

async fn open(url: &str, tasks: &mut JoinSet<()>, cancel: &CancellationToken) -> Link {
    Link::open(&url.parse().unwrap(), tasks, cancel)
        .await
        .unwrap()
}

/// Receives until a whole heartbeat has come, returning its sender and the frames' bytes.
async fn recv_frames(link: &Link, want: usize) -> (SocketAddr, Vec<u8>) {
    let mut buf = vec![0u8; 65536];
    let mut got = Vec::new();
    let mut from = None;
    while got.len() < want {
        let r = tokio::time::timeout(GUARD, link.recv(&mut buf))
            .await
            .expect("frames arrive")
            .unwrap();
        from = Some(r.from);
        got.extend_from_slice(&buf[..r.len]);
    }
    (from.unwrap(), got)
}

/// Waits until `link` has `n` peers.
async fn until_peers(link: &Link, n: usize) {
    tokio::time::timeout(GUARD, async {
        while link.peers().len() != n {
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
    })
    .await
    .unwrap_or_else(|_| panic!("never {n} peers: {:?}", link.peers()));
}

#[tokio::test]
async fn opens_an_inbound_link_and_names_the_url_when_a_host_does_not_resolve() {
    let (mut tasks, cancel) = (JoinSet::new(), CancellationToken::new());
    let link = open("udpin:127.0.0.1:0", &mut tasks, &cancel).await;
    assert!(link.local_addr().unwrap().port() > 0);
    assert!(link.peers().is_empty());
    let out = open("udpout:127.0.0.1:14550", &mut tasks, &cancel).await;
    assert_eq!(out.peers(), vec![SocketAddr::from(([127, 0, 0, 1], 14550))]);
    // `.invalid` never resolves (RFC 6761), with or without a network.
    for url in [
        "udpout:no-such-host.invalid:14550",
        "tcpout:no-such-host.invalid:5760",
    ] {
        let e = Link::open(&url.parse().unwrap(), &mut tasks, &cancel)
            .await
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(&format!("'{url}'")) && e.contains("resolve"),
            "{e}"
        );
    }
    for (url, want) in [
        (
            "serial:/dev/no-such-tty:921600",
            "cannot open /dev/no-such-tty: ",
        ),
        ("serial:/dev/null:57600", "/dev/null is not a usable tty: "),
    ] {
        let e = Link::open(&url.parse().unwrap(), &mut tasks, &cancel)
            .await
            .unwrap_err()
            .to_string();
        assert!(e.starts_with(&format!("'{url}': {want}")), "{e}");
    }
}

#[tokio::test]
async fn a_tcpin_link_serves_every_client_and_forgets_the_one_that_leaves() {
    let (mut tasks, cancel) = (JoinSet::new(), CancellationToken::new());
    let link = open("tcpin:127.0.0.1:0", &mut tasks, &cancel).await;
    let at = link.local_addr().unwrap();
    let mut a = TcpStream::connect(at).await.unwrap();
    let b = TcpStream::connect(at).await.unwrap();
    until_peers(&link, 2).await;
    // Two frames, the first split across two writes, garbage between them.
    let (f1, f2) = (heartbeat(1), heartbeat(2));
    a.write_all(&f1[..4]).await.unwrap();
    a.flush().await.unwrap();
    tokio::time::sleep(Duration::from_millis(20)).await;
    a.write_all(&[&f1[4..], &[0x00, 0x42], &f2].concat())
        .await
        .unwrap();
    let (from, got) = recv_frames(&link, f1.len() + f2.len()).await;
    assert_eq!(from, a.local_addr().unwrap());
    assert_eq!(got, [f1.clone(), f2].concat());
    // A reply goes to that client only.
    assert!(link.send_to(&f1, from).await);
    let mut back = vec![0u8; f1.len()];
    a.read_exact(&mut back).await.unwrap();
    assert_eq!(back, f1);
    drop(b);
    until_peers(&link, 1).await;
    assert_eq!(link.peers(), vec![from]);
    cancel.cancel();
    while tasks.join_next().await.is_some() {}
    assert!(
        link.peers().is_empty(),
        "every connection closed at shutdown"
    );
}

#[tokio::test]
async fn a_tcpout_link_keeps_trying_a_refused_server_and_reconnects_after_a_drop() {
    // A port with no listener (bound, then closed), so the first attempts are refused.
    let port = TcpListener::bind("127.0.0.1:0")
        .await
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let (mut tasks, cancel) = (JoinSet::new(), CancellationToken::new());
    let link = open(&format!("tcpout:127.0.0.1:{port}"), &mut tasks, &cancel).await;
    let server: SocketAddr = ([127, 0, 0, 1], port).into();
    assert!(link.peers().is_empty());
    assert!(!link.send_to(&heartbeat(0), server).await, "not connected");
    tokio::time::sleep(Duration::from_millis(300)).await;
    let listener = TcpListener::bind(server).await.unwrap();
    for round in 0..2u8 {
        let (mut conn, _) = tokio::time::timeout(GUARD, listener.accept())
            .await
            .expect("the link connects")
            .unwrap();
        let f = heartbeat(round);
        conn.write_all(&f).await.unwrap();
        let (from, got) = recv_frames(&link, f.len()).await;
        assert_eq!((from, got), (server, f.clone()), "round {round}");
        until_peers(&link, 1).await;
        assert!(link.send_to(&f, server).await);
        let mut back = vec![0u8; f.len()];
        conn.read_exact(&mut back).await.unwrap();
        assert_eq!(back, f);
        // The server drops the connection; the link notices and connects again.
        drop(conn);
        until_peers(&link, 0).await;
    }
    cancel.cancel();
    while tasks.join_next().await.is_some() {}
}

#[test]
fn ardupilots_own_messages_decode_and_a_mavlink1_frame_is_counted() {
    use mavlink::dialects::ardupilotmega::{EKF_STATUS_REPORT_DATA, HEARTBEAT_DATA};
    let h = MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: 0,
    };
    let mut datagram = encode(
        h,
        &MavMessage::EKF_STATUS_REPORT(EKF_STATUS_REPORT_DATA::default()),
    );
    datagram.extend(encode(h, &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default())));
    let mut v1 = Vec::new();
    let msg = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
    mavlink::write_v1_msg(&mut v1, h, &msg).unwrap();
    datagram.extend(v1);
    let mut out = Vec::new();
    let d = decode_with(
        &datagram,
        |_| Auth::Unsigned,
        &mut out,
        &mut Undecoded::default(),
    );
    assert_eq!((out.len(), d.bad, d.mavlink1), (2, 0, 1), "{out:?}");
    assert!(matches!(out[0].1, MavMessage::EKF_STATUS_REPORT(_)));
}

/// A MISSION_ITEM_INT frame (CRC good) whose command is `command`, built by hand as ArduPilot
/// sends a home circle: the dialect has no `MavCmd` for 5005.
pub(crate) fn fence_item_frame(seq: u16, command: u16, radius: f32) -> Vec<u8> {
    use mavlink::Message;
    use mavlink::dialects::ardupilotmega::{MISSION_ITEM_INT_DATA, MavCmd, MavMissionType};
    let d = MISSION_ITEM_INT_DATA {
        param1: radius,
        seq,
        command: MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
        target_system: 1,
        target_component: 191,
        mission_type: MavMissionType::MAV_MISSION_TYPE_FENCE,
        ..Default::default()
    };
    let mut payload = [0u8; 255];
    let n = MavMessage::MISSION_ITEM_INT(d).ser(mavlink::MavlinkVersion::V2, &mut payload);
    payload[30..32].copy_from_slice(&command.to_le_bytes());
    let mut frame = vec![0xFD, n as u8, 0, 0, 0, 1, 1, 73, 0, 0];
    frame.extend_from_slice(&payload[..n]);
    let extra = MavMessage::extra_crc(73);
    let crc = skylane_model::transport::framing::crc(&frame[1..], extra);
    frame.extend_from_slice(&crc.to_le_bytes());
    frame
}

#[test]
fn a_fence_item_of_a_command_the_dialect_lacks_is_kept_not_counted_bad() {
    let mut datagram = fence_item_frame(0, 5005, 300.0);
    datagram.extend(fence_item_frame(1, 5999, 1.0));
    let (mut out, mut undecoded) = (Vec::new(), Undecoded::default());
    let d = decode_with(&datagram, |_| Auth::Unsigned, &mut out, &mut undecoded);
    assert_eq!((out.len(), d.bad, d.raw_items), (0, 0, 2));
    let (h, item, _) = undecoded.items[0];
    assert_eq!((h.system_id, h.component_id), (1, 1));
    assert_eq!((item.seq, item.command, item.params[0]), (0, 5005, 300.0));
    assert_eq!(
        (undecoded.items[1].1.seq, undecoded.items[1].1.command),
        (1, 5999)
    );
    // A known command still decodes as a message.
    let mut out = Vec::new();
    decode_with(
        &fence_item_frame(0, 5003, 50.0),
        |_| Auth::Unsigned,
        &mut out,
        &mut undecoded,
    );
    assert_eq!(out.len(), 1);
}

/// The model's MISSION_ITEM_INT layout reads back what this dialect writes.
#[test]
fn the_layout_reads_back_what_the_dialect_writes() {
    use mavlink::dialects::ardupilotmega::{
        MISSION_ITEM_INT_DATA, MavCmd, MavFrame, MavMessage, MavMissionType,
    };
    let d = MISSION_ITEM_INT_DATA {
        param1: 150.0,
        param2: 2.0,
        param3: 3.0,
        param4: 4.0,
        x: 473_977_420,
        y: 85_455_940,
        z: 12.5,
        seq: 7,
        command: MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
        target_system: 1,
        target_component: 191,
        frame: MavFrame::MAV_FRAME_GLOBAL,
        current: 0,
        autocontinue: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_FENCE,
    };
    let mut buf = [0u8; 255];
    let n = MavMessage::MISSION_ITEM_INT(d.clone()).ser(mavlink::MavlinkVersion::V2, &mut buf);
    let r = RawMissionItem::parse(&buf[..n]).unwrap();
    assert_eq!(r.params, [150.0, 2.0, 3.0, 4.0]);
    assert_eq!((r.x, r.y, r.z, r.seq), (473_977_420, 85_455_940, 12.5, 7));
    assert_eq!((r.command, r.frame, r.mission_type), (5003, 0, 1));
    assert_eq!((r.target_system, r.target_component), (1, 191));
    assert_eq!(RawMissionItem::parse(&[0u8; 39]), None);
}

//! A UDP relay between two sockets the test holds open, so that two processes that both send
//! (`udpout`) find each other without a port being chosen, dropped and reused.

use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// Forwards every datagram heard on one socket to the last peer heard on the other, both ways,
/// until `stop` is set.
pub fn relay(sides: [UdpSocket; 2], stop: Arc<AtomicBool>) -> Vec<JoinHandle<()>> {
    let sides = Arc::new(sides);
    let peers: Arc<Mutex<[Option<SocketAddr>; 2]>> = Arc::default();
    (0..2)
        .map(|i| {
            let (sides, peers, stop) = (sides.clone(), peers.clone(), stop.clone());
            std::thread::spawn(move || {
                sides[i]
                    .set_read_timeout(Some(Duration::from_millis(50)))
                    .unwrap();
                let mut buf = vec![0u8; 65536];
                while !stop.load(Ordering::Relaxed) {
                    let Ok((n, from)) = sides[i].recv_from(&mut buf) else {
                        continue;
                    };
                    let to = {
                        let mut p = peers.lock().unwrap();
                        p[i] = Some(from);
                        p[1 - i]
                    };
                    if let Some(to) = to {
                        let _ = sides[1 - i].send_to(&buf[..n], to);
                    }
                }
            })
        })
        .collect()
}

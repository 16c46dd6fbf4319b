//! The fence task without GPS, in virtual time (tokio's paused clock, the daemon's clock): a
//! world without origin and an autopilot that never gives an EKF origin settles after
//! `mavlink.origin_wait_s` with the fence downloaded but not placed (the goto loop may
//! engage); a world with an origin places the fence by its own origin and never flies the
//! local frame (nothing is flown there until the EKF origin: `Telemetry::at` stays unset).

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Duration;

use mavlink::dialects::ardupilotmega::{MavAutopilot, MavMessage, MavType};
use skylane_model::geo::GeoPoint;
use tokio::sync::{mpsc, watch};
use tokio_util::sync::CancellationToken;

use super::{FenceChannels, FenceItem, FenceNews, run};
use crate::config::RawConfig;
use crate::daemon::notify::Notifier;
use crate::daemon::{Clock, Outgoing, Shared, Telemetry};
use crate::world::World;

fn shared() -> Arc<Shared> {
    let config = RawConfig::default().validate().unwrap();
    let clock = Clock::start(config.control.time_scale);
    let notify = Notifier::silent_with_watchdog(Duration::from_secs(1));
    Arc::new(Shared::new(config, clock, notify))
}

/// A three-vertex exclusion polygon's vertex `seq`, in latitudes and longitudes.
fn vertex(seq: u16) -> FenceItem {
    FenceItem {
        command: 5002,
        frame: 0,
        param1: 3.0,
        x: 473_977_420 + i32::from(seq) * 1000,
        y: 85_455_940 + i32::from(seq % 2) * 1000,
        z: 0.0,
    }
}

/// Runs the fence task for `seconds` (simulated) for a PX4 heard from the start, in a world
/// with `origin`, answering its fence download; the STATUSTEXTs it sent.
async fn fence_task(shared: &Arc<Shared>, origin: Option<GeoPoint>, seconds: f64) -> Vec<String> {
    let mut heard = Telemetry::new(1, origin);
    heard.heartbeat_at = Some(0.0);
    heard.identity = Some(crate::control::Identity {
        autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
        mav_type: MavType::MAV_TYPE_QUADROTOR,
    });
    let (_tel, tel_rx) = watch::channel(heard);
    let (_base, base_rx) = watch::channel(Arc::new(World::from_boxes(0.0, [])));
    let (flown, _flown_rx) = watch::channel(Arc::new(World::from_boxes(0.0, [])));
    let (fence, _fence_rx) = watch::channel(Arc::new(super::Fence::default()));
    let (news_tx, news) = mpsc::channel(64);
    let (out, mut out_rx) = mpsc::channel::<Outgoing>(4096);
    let ch = FenceChannels {
        tel: tel_rx,
        base: base_rx,
        flown,
        fence,
        news,
        out,
    };
    let cancel = CancellationToken::new();
    let task = tokio::spawn(run(shared.clone(), ch, cancel.clone()));
    let mut texts = Vec::new();
    let end = shared.now() + seconds;
    while shared.now() < end {
        tokio::time::sleep(Duration::from_millis(5)).await;
        while let Ok(o) = out_rx.try_recv() {
            let answer = match o.msg {
                MavMessage::MISSION_REQUEST_LIST(_) => Some(FenceNews::Count(3, 0)),
                MavMessage::MISSION_REQUEST_INT(r) => Some(FenceNews::Item(r.seq, vertex(r.seq))),
                MavMessage::STATUSTEXT(t) => {
                    let s = String::from_utf8_lossy(t.text.as_ref()).into_owned();
                    texts.push(s.trim_end_matches('\0').to_string());
                    None
                }
                _ => None,
            };
            if let Some(a) = answer {
                news_tx.send(a).await.unwrap();
            }
        }
    }
    cancel.cancel();
    task.await.unwrap();
    texts
}

#[tokio::test(start_paused = true)]
async fn without_gps_a_world_without_origin_settles_after_the_bounded_wait_unplaced() {
    let shared = shared();
    let wait = shared.config.mavlink.origin_wait_s;
    let texts = fence_task(&shared, None, wait * 0.8).await;
    assert!(
        !shared.fence_settled.load(Ordering::Relaxed),
        "not before the wait is over"
    );
    assert!(!shared.local_frame.load(Ordering::Relaxed));
    assert!(texts.is_empty(), "{texts:?}");
    // Started afresh: the whole wait, then the download and the limits (absent: no answer).
    let shared = self::shared();
    let texts = fence_task(&shared, None, wait + 20.0).await;
    assert!(
        shared.local_frame.load(Ordering::Relaxed),
        "the local frame is flown"
    );
    assert!(
        shared.fence_settled.load(Ordering::Relaxed),
        "the goto loop may engage"
    );
    assert!(
        !shared.fence_blocked.load(Ordering::Relaxed),
        "unplaced is not blocked"
    );
    assert!(
        texts
            .iter()
            .any(|t| t == "skylane: no EKF origin, flying local frame"),
        "{texts:?}"
    );
    assert!(
        texts
            .iter()
            .any(|t| t == "skylane: no GPS, geofence not used"),
        "{texts:?}"
    );
}

#[tokio::test(start_paused = true)]
async fn without_gps_a_world_with_an_origin_places_the_fence_by_it_never_the_local_frame() {
    let shared = shared();
    let origin = GeoPoint {
        lat: 47.397742,
        lon: 8.545594,
        alt: 488.0,
    };
    let wait = shared.config.mavlink.origin_wait_s;
    let texts = fence_task(&shared, Some(origin), wait * 6.0).await;
    assert!(
        !shared.local_frame.load(Ordering::Relaxed),
        "never the local frame"
    );
    assert!(
        !texts.iter().any(|t| t.contains("geofence not used")),
        "{texts:?}"
    );
    assert!(
        texts
            .iter()
            .any(|t| t.starts_with("skylane: geofence 1 excl")),
        "{texts:?}"
    );
    assert!(
        shared.fence_settled.load(Ordering::Relaxed),
        "placed by the world's origin"
    );
}

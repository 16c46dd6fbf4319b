//! `skylane check-config` checks the signing key file as the daemon would at start, and link
//! addresses by their syntax only (no name is resolved, so the network does not change the
//! verdict).
// clippy.toml lets #[test] fns unwrap but not their helpers (rust-clippy#11119).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

use std::os::unix::fs::PermissionsExt;
use std::process::Command;

#[test]
fn check_config_refuses_a_signing_key_that_is_too_open() {
    let dir = tempfile::tempdir().unwrap();
    let key = dir.path().join("signing.key");
    std::fs::write(&key, "00".repeat(32) + "\n").unwrap();
    let cfg = dir.path().join("c.yaml");
    // Signing keeps its timestamps in the state directory: check-config refuses it without.
    std::fs::create_dir(dir.path().join("state")).unwrap();
    std::fs::write(
        &cfg,
        "state_dir: state\nmavlink:\n  signing: {key_file: signing.key}\n",
    )
    .unwrap();
    let run = || {
        Command::new(env!("CARGO_BIN_EXE_skylane"))
            .arg("check-config")
            .arg(&cfg)
            .output()
            .unwrap()
    };
    std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o644)).unwrap();
    let open = run();
    assert!(!open.status.success());
    let err = String::from_utf8_lossy(&open.stderr);
    assert!(err.contains("0600"), "{err}");
    std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o600)).unwrap();
    let ok = run();
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
}

/// Link hosts are not resolved to check a config: an unresolvable name passes (the daemon
/// resolves it when it opens the link), so the verdict is the same with or without a network.
#[test]
fn check_config_accepts_a_link_host_that_does_not_resolve() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("c.yaml");
    std::fs::write(
        &cfg,
        "mavlink:\n  links: ['udpout:no-such-host.invalid:14550']\n",
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_skylane"))
        .arg("check-config")
        .arg(&cfg)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let printed = String::from_utf8_lossy(&out.stdout);
    assert!(
        printed.contains("udpout:no-such-host.invalid:14550"),
        "{printed}"
    );
}

#[test]
fn check_config_refuses_a_malformed_link_naming_its_key() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("c.yaml");
    std::fs::write(&cfg, "mavlink:\n  links: ['udpout:gcs:port']\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_skylane"))
        .arg("check-config")
        .arg(&cfg)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("c.yaml") && err.contains("mavlink.links[0]") && err.contains("port 'port'"),
        "{err}"
    );
}

//! What `skylane run` checks at start, before it opens a link, and `skylane check-config`
//! checks too (the one place both call): the world file loads, a goal given at start can be
//! planned to (finite, above ground, outside every building's buffer) and flown by the profile
//! (a fixed-wing's above its ground clearance, [`crate::flight::check_goal`]), the tlog and its sidecar
//! can be written (an existing log is neither truncated nor changed), the signing key loads.

use std::fs::OpenOptions;
use std::io::ErrorKind;
use std::path::Path;

use anyhow::{Context, anyhow, bail};

use crate::config::{Config, Mission};
use crate::geometry::Vec3;
use crate::planner::{Planner, PlannerConfig};
use crate::world::World;

/// Loads the config's `world`, if it names one.
pub fn load_world(cfg: &Config) -> anyhow::Result<Option<World>> {
    Ok(cfg.world.as_deref().map(World::load).transpose()?)
}

/// Checks what `run` would refuse at start, given the world it would fly in (`None`: the
/// config names none). `goal_from` names where the goal came from (`--goal`, or
/// `config file 'F': mission.goal`) and starts the error.
pub fn check(cfg: &Config, world: Option<&World>, goal_from: &str) -> anyhow::Result<()> {
    if let Mission::Goto { goal: Some(goal) } = cfg.mission() {
        if let Some(world) = world {
            check_point(world, cfg.world.as_deref(), "goal", *goal)
                .with_context(|| goal_from.to_string())?;
        }
        // The rule `simulate` applies (no world: the profile's own clearance).
        let buffer = world.map_or(0.0, |w| w.buffer);
        crate::flight::check_goal(&cfg.profile(), buffer, goal)
            .with_context(|| goal_from.to_string())?;
    }
    if let Some(asked) = &cfg.log.tlog {
        let inputs = [
            ("the config's world file", cfg.world.as_deref()),
            (
                "the signing key",
                cfg.mavlink.signing.as_ref().map(|s| s.key_file.as_path()),
            ),
        ];
        for (what, input) in inputs {
            if input.is_some_and(|i| super::outputs::same_file(asked, i)) {
                bail!(
                    "log.tlog '{}' is {what}: skylane never writes onto its own input",
                    asked.display()
                );
            }
        }
        // An existing log is kept; the run logs to the first free numbered name beside it.
        let path = crate::tlog::free_path(asked).ok_or_else(|| {
            anyhow!(
                "tlog '{}' and its numbered names beside it are all taken",
                asked.display()
            )
        })?;
        check_writable(&path, "tlog")?;
        let side = crate::tlog::sidecar_path(&path);
        check_writable(&side, "tlog sidecar")?;
    }
    if let Some(sc) = &cfg.mavlink.signing {
        crate::daemon::signing::Key::load(&sc.key_file)?;
        if cfg.state_directory().is_none() {
            return Err(crate::daemon::DaemonError::NoStateDir.into());
        }
    }
    if let Some(dir) = cfg.state_directory() {
        check_state_dir(&dir)?;
    }
    Ok(())
}

/// The state directory must be an existing directory: the daemon keeps its signing
/// timestamps and the mission it flies there, and does not create it (systemd's
/// `StateDirectory=` does).
pub fn check_state_dir(dir: &Path) -> anyhow::Result<()> {
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => bail!("state_dir '{}' is not a directory", dir.display()),
        Err(e) => bail!(
            "state_dir '{}': {e}; create it (under systemd, StateDirectory= does)",
            dir.display()
        ),
    }
}

/// Checks that `p` (`what`: `goal`, `start`) is a point the planner can plan to or from in
/// `world` (loaded from `file`, named in the error when known).
pub fn check_point(
    world: &World,
    file: Option<&Path>,
    what: &'static str,
    p: Vec3,
) -> anyhow::Result<()> {
    let planner = Planner::new(world.clone(), PlannerConfig::default());
    planner.check_point(what, &p).map_err(|e| match file {
        Some(f) => anyhow!("{e} in world file '{}'", f.display()),
        None => e.into(),
    })
}

/// Checks that the log writer could open `path` (`what` names it in the error, as the
/// writer's own error does): an existing file is opened for append and left as it was; a
/// new one is created and removed again.
pub fn check_writable(path: &Path, what: &str) -> anyhow::Result<()> {
    let opened = match OpenOptions::new().write(true).create_new(true).open(path) {
        Ok(_) => std::fs::remove_file(path),
        Err(e) if e.kind() == ErrorKind::AlreadyExists => {
            OpenOptions::new().append(true).open(path).map(|_| ())
        }
        Err(e) => Err(e),
    };
    opened.with_context(|| format!("cannot create {what} '{}'", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_block() -> World {
        World::from_yaml(
            "buffer: 10\nobstacles:\n  - {name: block, box: [250, -60, 0, 350, 60, 80]}\n",
            "w.yaml",
        )
        .unwrap()
    }

    fn goto(goal: [f64; 3], tlog: Option<&Path>) -> Config {
        let mut raw = crate::config::RawConfig::default();
        raw.mission.goal = Some(goal);
        raw.world = Some("w.yaml".into());
        raw.log.tlog = tlog.map(Path::to_path_buf);
        raw.validate().unwrap()
    }

    #[test]
    fn refuses_a_goal_inside_a_building_naming_both() {
        let w = one_block();
        let e = check(&goto([300.0, 0.0, 30.0], None), Some(&w), "--goal").unwrap_err();
        let e = format!("{e:#}");
        assert!(
            e.starts_with(
                "--goal: goal [300, 0, 30] is inside the buffer zone of obstacles[0] (block)"
            ) && e.contains("world file 'w.yaml'"),
            "{e}"
        );
        assert!(check(&goto([0.0, 0.0, 30.0], None), Some(&w), "--goal").is_ok());
        // No world yet (check-config of a file without one): nothing to check the goal in.
        assert!(check(&goto([300.0, 0.0, 30.0], None), None, "--goal").is_ok());
    }

    /// Issue 25, item 3: `simulate` refused a fixed-wing goal below its ground clearance and
    /// `run` took it (and then held, planless, for ever); `check-config` passed it.
    #[test]
    fn a_fixed_wing_goal_below_its_ground_clearance_is_refused_by_run_and_check_config() {
        let fixed_wing = |z: f64| {
            let mut raw = crate::config::RawConfig::default();
            raw.mission.goal = Some([0.0, 200.0, z]);
            raw.vehicle.profile = crate::vehicle::ProfileKind::FixedWing;
            raw.world = Some("w.yaml".into());
            raw.validate().unwrap()
        };
        let w = one_block();
        for world in [Some(&w), None] {
            let e = check(&fixed_wing(10.0), world, "--goal").unwrap_err();
            let e = format!("{e:#}");
            assert!(
                e.starts_with(
                    "--goal: fixed-wing goal at 10.0 m is below its ground clearance of 41.9 m"
                ),
                "{e}"
            );
            assert!(check(&fixed_wing(60.0), world, "--goal").is_ok());
        }
        // A multicopter may fly there.
        assert!(check(&goto([0.0, 200.0, 10.0], None), Some(&w), "--goal").is_ok());
    }

    #[test]
    fn a_tlog_check_leaves_an_existing_log_alone_and_no_new_file_behind() {
        let dir = tempfile::tempdir().unwrap();
        let old = dir.path().join("old.tlog");
        std::fs::write(&old, b"frames").unwrap();
        check(&goto([0.0, 0.0, 30.0], Some(&old)), None, "").unwrap();
        assert_eq!(std::fs::read(&old).unwrap(), b"frames");
        assert!(!crate::tlog::sidecar_path(&old).exists());
        let new = dir.path().join("new.tlog");
        check(&goto([0.0, 0.0, 30.0], Some(&new)), None, "").unwrap();
        assert!(!new.exists());
        let e = check_writable(&dir.path().join("no/such.tlog"), "tlog").unwrap_err();
        let e = format!("{e:#}");
        assert!(
            e.starts_with("cannot create tlog '") && e.contains("no/such.tlog"),
            "{e}"
        );
    }

    #[test]
    fn check_config_refuses_a_state_dir_that_is_a_file_or_missing() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("f");
        std::fs::write(&file, b"x").unwrap();
        for (state_dir, want) in [
            (file.clone(), "is not a directory"),
            (dir.path().join("missing"), "No such file or directory"),
        ] {
            let raw = crate::config::RawConfig {
                state_dir: Some(state_dir),
                ..Default::default()
            };
            let e = check(&raw.validate().unwrap(), None, "").unwrap_err();
            let e = format!("{e:#}");
            assert!(e.starts_with("state_dir '") && e.contains(want), "{e}");
        }
        let raw = crate::config::RawConfig {
            state_dir: Some(dir.path().to_path_buf()),
            ..Default::default()
        };
        assert!(check(&raw.validate().unwrap(), None, "").is_ok());
    }
}

# skylane configuration. Every key is optional; the values shown are the defaults.
# Units are SI (metres, seconds, m/s, m/s²). Frame: x north, y east, z up.
# Validate with: skylane check-config FILE. Read by `skylane run --config FILE` (the daemon),
# `skylane simulate --config FILE` and `skylane bench --config FILE`.

# World file (relative to this file). Default: none (give --world).
# world: worlds/city.yaml

# Vehicle (goto only: a surveil mission flies the surveillance airframe, see surveil below, and
# refuses any vehicle key that differs from these defaults).
vehicle:
  profile: multicopter      # multicopter | fixed-wing (fixed-wing: v 17.8-35.7, a 4.9, cruise 30)
  # Overrides of the profile's limits (unset = the profile's value):
  # v_min: 0.0              # m/s, 0..=100; must be 0 for a multicopter, > 0 for a fixed-wing
  # v_max: 15.0             # m/s, (0, 150]
  # a_max: 5.0              # m/s², (0, 50]
  # cruise: 8.0             # m/s, above v_min and at most v_max

planner:
  algorithm: grossberg      # grossberg | dijkstra
  vertices: sections        # sections (the paper, 6 per building) | corners
  corner_spacing: 50.0      # m between edge points in corners mode; 0 = corners only, else 1..=10000
  shortcut: true            # string-pull the path
  receding: true            # re-settle the network at every vertex of the walk
  progress: true            # walk prefers neighbours closer to the goal
  corridor: true            # big cities: roadmap in a corridor that widens until a path fits
  network:                  # Grossberg network, eq. 2-3 (all > 0)
    a: 10.0                 # passive decay A
    b: 1.0                  # activity bound B
    d: 0.05                 # line-closeness gain D
    mu: 0.1                 # lateral weight scale mu (w_ij = mu / d_ij)
    e2: 100.0               # goal excitation E2
    d_per_min: 1.0          # m, floor on d_per and d_ij
    tolerance: 1.0e-12      # relative change per sweep counted as settled
    max_iterations: 500     # sweeps per settle, 1..=100000

mpc:
  dt: 0.1                   # s, control period and model step, 0.01..=0.5
  q_pos: 1.0                # weight on position error (per m²), 1e-6..=1e6
  q_vel: 0.5                # weight on velocity error (per (m/s)²), 0..=1e6
  r_du: 0.2                 # weight on control increments (per (m/s²)²), 1e-6..=1e6
  du_max: 0.0               # m/s² per step and component; 0 = a_max
  max_iter: 40              # solver iterations per tick, 1..=1000
  tolerance: 1.0e-6         # solver gap/feasibility tolerance, 1e-12..=1e-2
  time_limit_ms: 20.0       # Clarabel's time limit per tick, 0.05..=1000
  solver: ipm               # first solver each tick: ipm (the specialised interior-point
                            # solver, Clarabel when it fails) | clarabel (Clarabel only)
  disturbance_bandwidth: 1.5  # rad/s, 0..=10: a multicopter's command carries the negative of
                            # the air's push (wind, drag) estimated from the telemetry at this
                            # bandwidth while the autopilot flies skylane's setpoints (1.5
                            # measured best, see README "What skylane does in wind"); 0 = off
  estimate_sigmas: 3.0      # 0..=10: a multicopter holds while this many of the autopilot's
                            # reported position deviations (PX4's ODOMETRY) exceed half the
                            # planning buffer, until they fit again for 5 s; 0 = not judged

mavlink:
  links:                    # the first is the autopilot's; others e.g. a ground station's
    - udpin:0.0.0.0:14540   # udpin:HOST:PORT (bind, answer each peer) | udpout:HOST:PORT
                            # | tcpin:HOST:PORT (listen, every client a peer) | tcpout:HOST:PORT
                            # (connect, reconnect with backoff) | serial:PATH:BAUD (e.g.
                            # serial:/dev/ttyTHS1:921600; a standard rate 9600..=3000000)
                            # (HOST: an IP, [IPv6] in brackets, or a name resolved when the
                            # daemon opens the link, not by check-config); PORT 0..=65535
  autopilot_system: 1       # the autopilot's MAVLink system id (also ours), 1..=255; in a
                            # surveil mission only ours (commands to us name it, component 191)
  autopilot_component: 1    # the autopilot's component id (every fleet vehicle's, in surveil)
  component: 191            # ours: MAV_COMP_ID_ONBOARD_COMPUTER
  gcs_systems: [255]        # system ids whose goals (NAV_WAYPOINT), targets (DO_SET_ROI_*) and
                            # mode/arm commands to us are taken; others: COMMAND_ACK DENIED and
                            # a STATUSTEXT "command from system N refused". 255 = QGC, MAVProxy
                            # (MAVSDK uses 245); [] = nobody. Without signing an id is no proof.
  signing: null             # MAVLink 2 signing, off. On:
  #   key_file: signing.key           # 32 raw bytes | 64 hex digits | a passphrase whose SHA-256
  #                                   # is the key (MAVProxy's `signing setup PASSPHRASE`); must be
  #                                   # mode 0600 or stricter and owned by the running user
  #   link_id: 0                      # our signature link id, 0..=255
  #   accept_unsigned_telemetry: true # take unsigned HEARTBEAT, LOCAL_POSITION_NED, ATTITUDE, ...
  #                                   # (an autopilot that does not sign); commands, setpoints and
  #                                   # anything else must be signed. Wrong signatures and replayed
  #                                   # timestamps are always refused (and counted)
  autopilot: auto           # whose rules: auto (the HEARTBEAT's autopilot: 12 PX4, 3 ArduPilot;
                            # any other is not engaged) | px4 | ardupilot. The control mode,
                            # its number and the mode names follow the stack (PX4 OFFBOARD,
                            # ArduCopter GUIDED 4); ArduPlane is refused (README "Autopilots")
  fence: strict             # an autopilot fence item skylane cannot read (an unknown command):
                            # strict = the fence is not understood: do not engage, and hold if
                            # engaged, saying why every 10 s | ignore_unknown = fly the zones it
                            # read (the item journalled). Never taken as "no fence"
  origin_wait_s: 10         # a world without `origin` and an autopilot that gives no EKF origin
                            # (no GPS: motion capture, optical flow): after this many seconds
                            # (0..3600) fly its local frame without its geofence, which holds
                            # latitudes and longitudes (README "Indoors, without GPS"). A world
                            # with an origin waits for the EKF origin, saying so every 10 s

mission:
  kind: goto                # goto: one vehicle to `goal` through the world's buildings |
                            # surveil: the `surveil.fleet` keeps `surveil.target` in view
  goal: null                # [x, y, z] metres, z up; null = wait for a NAV_WAYPOINT from a GCS
                            # (goto only; a surveil mission refuses it)
  auto_engage: false        # true = arm and switch to OFFBOARD ourselves (SITL and tests only);
                            # in surveil, each fleet vehicle once its setpoints stream
  source: goal              # goal = mission.goal / --goal / a GCS's goals; autopilot = fly the
                            # mission uploaded to the autopilot, item by item (--mission autopilot)

# Fleet surveillance, read when mission.kind is surveil (checked always). The fleet is
# fixed-wings flying the surveillance airframe (18-27 m/s, bank <= 30 deg at <= 45 deg/s,
# |u_a| <= 1.5 m/s²: the limits flown and logged, whatever the vehicle section) with a side
# camera 30 deg below the right wing (20 deg half field of view).
# Telemetry per vehicle: LOCAL_POSITION_NED (speed, heading atan2(ve, vn)) and ATTITUDE
# (bank); a vehicle silent for control.stale_after_s gets no setpoints and is left out of the
# guidance until it is heard again. The world file (optional here) gives the no-fly zones.
# Targets at run time: COMMAND_INT MAV_CMD_DO_SET_ROI_LOCATION in MAV_FRAME_LOCAL_NED, x, y in
# 1e-4 m (north, east) as for NAV_WAYPOINT (COMMAND_LONG: params 5, 6 in metres); other frames
# UNSUPPORTED, out of range DENIED; MAV_CMD_DO_SET_ROI_NONE clears the target. Without a target
# nothing is sent (the autopilots' offboard failsafe loiters) and a STATUSTEXT says so.
surveil:
  fleet: []                 # system ids of the fleet's autopilots, 1..=8 distinct ids in 1..=255
                            # (required for a surveil mission), e.g. [1, 2]
  target: null              # [x, y] metres (north, east) on the ground at the start; null = wait
                            # for a DO_SET_ROI_LOCATION; |x|, |y| <= 1e6
  target_velocity: [0.0, 0.0] # [vn, ve] m/s, speed <= 15; a target set at run time moves at it too
  altitude: 100.0           # height above the target's ground the camera geometry assumes,
                            # 20..=1000 m (each vehicle's own height comes from its telemetry)
  guidance: optimizer       # optimizer: the receding-horizon planner through the shipped
                            # networks (needs altitude 100, what they were trained for);
                            # orbit: each UAV on its own clockwise circle around the target
  horizon_s: 12.0           # reference rolled out with the guidance and the airframe model every
                            # guidance period, 4..=60 s (the MPC tracks its first 2 s)

control:
  rate_hz: 20.0             # control loop and setpoint rate, 1..=100 Hz (PX4 needs > 2 Hz)
  stale_after_s: 0.5        # no LOCAL_POSITION_NED for this long stops the setpoints, 0.1..=5 s
  replan_interval_s: 1.0    # shortest time between replans, 0.1..=60 s
  stray_m: 25.0             # replan when this far from the plan, 1..=1000 m
  time_scale: 1.0           # simulated seconds per wall second (SITL runs only), 1..=50

# Flight log (also `skylane run --tlog FILE`). Every MAVLink frame the daemon receives (that
# parses) and sends, in the standard tlog format (8-byte big-endian µs since the Unix epoch,
# then the raw frame), readable by MAVProxy, QGroundControl, mavlogdump.py and `skylane report`.
# The plans go to FILE.plan.jsonl beside it. Written by a thread of its own: a full queue drops
# records (counted: tlog_dropped), a write error is logged once and counted (tlog_errors).
log:
  tlog: null                # path (relative to this file); null = no log

# State that outlives the process (relative to this file): signing-timestamp (signing's
# high-water mark, so a restart never reuses a timestamp), signing-streams (the newest
# timestamp accepted from each sender, so a restart takes no replay) and mission.json, the goal/target
# last accepted, written atomically, so a daemon restarted after a crash (systemd Restart=)
# resumes its mission; it is resumed only while the config still starts from the same
# mission.goal / surveil.target. null = systemd's $STATE_DIRECTORY (StateDirectory=), else none.
state_dir: null

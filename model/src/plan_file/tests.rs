use super::raw::{item_from_raw, item_to_raw};
use super::*;

const ZURICH: GeoPoint = GeoPoint {
    lat: 47.397742,
    lon: 8.545594,
    alt: 488.0,
};

fn sample() -> PlanFile {
    let mut takeoff = MissionFileItem::waypoint(47.3978, 8.5456, 15.0);
    takeoff.command = 22;
    let speed = MissionFileItem {
        command: 178,
        frame: FRAME_MISSION,
        params: [1.0, 6.5, -1.0, 0.0, 0.0, 0.0, 0.0],
        autocontinue: true,
    };
    let jump = MissionFileItem {
        command: DO_JUMP,
        frame: FRAME_MISSION,
        params: [2.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        autocontinue: true,
    };
    let rtl = MissionFileItem {
        command: 20,
        frame: FRAME_MISSION,
        params: [0.0; 7],
        autocontinue: true,
    };
    PlanFile {
        items: vec![
            takeoff,
            speed,
            MissionFileItem::waypoint(47.398_123_456_7, 8.546_987_654_3, 20.0),
            MissionFileItem::waypoint(-33.856_78, 151.215_3, 32.5),
            jump,
            rtl,
        ],
        home: Some(ZURICH),
        polygons: vec![FencePolygon {
            inclusion: false,
            vertices: vec![[47.3, 8.5], [47.31, 8.5], [47.31, 8.51]],
        }],
        circles: vec![FenceCircle {
            inclusion: true,
            center: [47.39, 8.54],
            radius: 300.0,
        }],
        rally_points: vec![[47.39, 8.54, 30.0]],
        cruise_speed: Some(15.0),
        hover_speed: Some(5.0),
        firmware_type: FIRMWARE_PX4,
        vehicle_type: VEHICLE_QUADROTOR,
    }
}

/// Equal, NaN equal to NaN.
fn same_items(a: &[MissionFileItem], b: &[MissionFileItem], tol: f64) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert_eq!(
            (x.command, x.frame, x.autocontinue),
            (y.command, y.frame, y.autocontinue)
        );
        for (p, q) in x.params.iter().zip(&y.params) {
            assert!(
                (p.is_nan() && q.is_nan()) || (p - q).abs() <= tol,
                "{x:?} vs {y:?}"
            );
        }
    }
}

#[test]
fn a_plan_reads_back_what_was_written_in_both_formats() {
    let plan = sample();
    let back = parse(&to_text(&plan, Format::Qgc), Format::Qgc, "t.plan").unwrap();
    same_items(&plan.items, &back.items, 0.0);
    assert_eq!(back.home, plan.home);
    assert_eq!(back.polygons, plan.polygons);
    assert_eq!(back.circles, plan.circles);
    assert_eq!(back.rally_points, plan.rally_points);
    assert_eq!(
        (back.cruise_speed, back.hover_speed),
        (Some(15.0), Some(5.0))
    );
    assert_eq!((back.firmware_type, back.vehicle_type), (12, 2));

    let text = to_text(&plan, Format::Wpl);
    assert!(text.starts_with("QGC WPL 110\n0\t1\t0\t16\t"), "{text}");
    let back = parse(&text, Format::Wpl, "t.waypoints").unwrap();
    // A WPL file writes NaN ("unset") as 0, as Mission Planner does.
    let unset_as_0: Vec<MissionFileItem> = plan
        .items
        .iter()
        .map(|it| MissionFileItem {
            params: it.params.map(|v| if v.is_nan() { 0.0 } else { v }),
            ..*it
        })
        .collect();
    same_items(&unset_as_0, &back.items, 1e-8);
    let h = back.home.unwrap();
    assert!((h.lat - ZURICH.lat).abs() < 1e-8 && (h.alt - 488.0).abs() < 1e-6);
}

#[test]
fn a_qgroundcontrol_plan_with_nulls_and_do_jump_ids_is_read() {
    // As QGroundControl saves: NaN params as null, doJumpId numbering from 1 after the
    // planned home, DO_JUMP's param1 naming a doJumpId.
    let text = r#"{"fileType":"Plan","groundStation":"QGroundControl","version":1,
      "geoFence":{"circles":[],"polygons":[{"inclusion":true,"polygon":[[47.1,8.1],[47.2,8.1],[47.2,8.2]],"version":1}],"version":2},
      "rallyPoints":{"points":[],"version":2},
      "mission":{"version":2,"firmwareType":3,"vehicleType":2,"cruiseSpeed":15,"hoverSpeed":5,
        "plannedHomePosition":[47.1,8.1,400],
        "items":[
          {"type":"SimpleItem","command":22,"frame":3,"autoContinue":true,"doJumpId":1,"params":[0,0,0,null,47.1,8.1,10],"Altitude":10,"AltitudeMode":1,"AMSLAltAboveTerrain":null},
          {"type":"SimpleItem","command":16,"frame":3,"autoContinue":true,"doJumpId":2,"params":[0,0,0,null,47.15,8.15,20]},
          {"type":"SimpleItem","command":177,"frame":2,"autoContinue":true,"doJumpId":3,"params":[2,1,0,0,0,0,0]}
        ]}}"#;
    let plan = parse(text, Format::Qgc, "qgc.plan").unwrap();
    assert_eq!(plan.items.len(), 3);
    assert!(plan.items[0].params[3].is_nan());
    assert_eq!(plan.items[2].params[0], 2.0, "DO_JUMP to the second item");
    assert_eq!(plan.firmware_type, FIRMWARE_ARDUPILOT);
    assert!(plan.polygons[0].inclusion);
}

fn refusal(text: &str, format: Format) -> String {
    parse(text, format, "bad").unwrap_err().to_string()
}

const ITEM_OK: &str = r#"{"type":"SimpleItem","command":16,"frame":3,"autoContinue":true,"params":[0,0,0,0,47.1,8.1,20]}"#;

fn plan_with(item: &str) -> String {
    format!(
        r#"{{"fileType":"Plan","version":1,"mission":{{"version":2,"firmwareType":12,"items":[{ITEM_OK},{item}]}}}}"#
    )
}

#[test]
fn bad_plan_files_are_refused_naming_the_item_and_why() {
    let cases = [
        (plan_with(r#"{"type":"SimpleItem","command":16,"frame":3,"autoContinue":true,"params":[0,0,0,0,null,8.1,20]}"#),
         "'bad': mission.items[1]: param5 (latitude / x) is not a finite number"),
        (plan_with(r#"{"type":"SimpleItem","command":16,"frame":3,"autoContinue":true,"params":[0,0,0,0,91,8.1,20]}"#),
         "mission.items[1]: param5 (latitude) 91 is outside -90..=90"),
        (plan_with(r#"{"type":"SimpleItem","command":16,"frame":3,"autoContinue":true,"params":[0,0,0,0,47,8.1]}"#),
         "mission.items[1]: 'params' must be an array of 7 numbers or nulls"),
        (plan_with(r#"{"type":"SimpleItem","command":70000,"frame":3,"autoContinue":true,"params":[0,0,0,0,47,8.1,1]}"#),
         "mission.items[1]: command 70000 is outside 0..=65535"),
        (plan_with(r#"{"type":"SimpleItem","command":16,"frame":3,"params":[0,0,0,0,47,8.1,1]}"#),
         "mission.items[1]: 'autoContinue' is missing"),
        (plan_with(r#"{"type":"ComplexItem","complexItemType":"survey"}"#),
         "mission.items[1]: a ComplexItem"),
        (plan_with(r#"{"type":"SimpleItem","command":177,"frame":2,"autoContinue":true,"params":[9,1,0,0,0,0,0]}"#),
         "mission.items[1]: DO_JUMP to 9, which is not an item"),
        (plan_with(r#"{"type":"SimpleItem","command":16,"frame":3,"autoContinue":true,"params":[0,0,0,0,47,8.1,1e999]}"#),
         "'bad' is not JSON"),
        (r#"{"fileType":"Mission","version":1}"#.to_string(), "fileType must be \"Plan\""),
        (r#"{"fileType":"Plan","version":1,"mission":{"version":1,"firmwareType":12,"items":[]}}"#.to_string(),
         "mission: version 1 is not read"),
        (r#"{"fileType":"Plan","version":1,"mission":{"version":2,"items":[]}}"#.to_string(),
         "mission: 'firmwareType' is missing"),
        ("[1, 2".to_string(), "'bad' is not JSON: EOF while parsing a list at line 1 column 5"),
    ];
    for (text, want) in cases {
        let got = refusal(&text, Format::Qgc);
        assert!(got.contains(want), "{got}\n  wanted: {want}");
    }
}

#[test]
fn bad_waypoint_files_are_refused_naming_the_line_and_why() {
    let home = "0\t1\t0\t16\t0\t0\t0\t0\t47.1\t8.1\t400\t1\n";
    let cases = [
        (
            "QGC WPL 120\n".to_string(),
            "line 1: the first line is 'QGC WPL 120'",
        ),
        (
            format!("QGC WPL 110\n{home}1\t0\t3\t16\t0\t0\t0\t0\t47.1\t8.1\n"),
            "line 3: 10 fields",
        ),
        (
            format!("QGC WPL 110\n{home}1\t0\t3\t16\t0\t0\t0\t0\t47.1\tinf\t20\t1\n"),
            "line 3: param6 (longitude / y) is not a finite number",
        ),
        (
            format!("QGC WPL 110\n{home}1\t0\t3\t16\t0\t0\t0\t0\t47.1\tabc\t20\t1\n"),
            "line 3: param6 'abc' is not a number",
        ),
        (
            format!("QGC WPL 110\n{home}2\t0\t3\t16\t0\t0\t0\t0\t47.1\t8.1\t20\t1\n"),
            "line 3: sequence number 2, expected 1",
        ),
        (
            format!("QGC WPL 110\n{home}1\t0\t3\t16\t0\t0\t0\t0\t47.1\t181\t20\t1\n"),
            "line 3: param6 (longitude) 181 is outside",
        ),
        (
            format!("QGC WPL 110\n{home}1\t0\t3\t16\t0\t0\t0\t0\t47.1\t8.1\t20\t7\n"),
            "line 3: autocontinue '7' is not a whole number",
        ),
    ];
    for (text, want) in cases {
        let got = refusal(&text, Format::Wpl);
        assert!(got.contains(want), "{got}\n  wanted: {want}");
    }
}

#[test]
fn files_too_large_or_too_long_or_unknown_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.waypoints");
    std::fs::write(&big, vec![b' '; (MAX_FILE_BYTES + 1) as usize]).unwrap();
    assert!(
        read(&big)
            .unwrap_err()
            .to_string()
            .contains("larger than 8388608 bytes")
    );
    let mut long = String::from("QGC WPL 110\n");
    for i in 0..=MAX_ITEMS + 1 {
        long.push_str(&format!("{i}\t0\t3\t16\t0\t0\t0\t0\t47.1\t8.1\t20\t1\n"));
    }
    assert!(refusal(&long, Format::Wpl).contains("more than the 5000 allowed"));
    let other = dir.path().join("x.kml");
    assert!(
        read(&other)
            .unwrap_err()
            .to_string()
            .contains("unknown plan file extension")
    );
    assert!(matches!(
        read(&dir.path().join("none.plan")),
        Err(PlanFileError::Io { .. })
    ));
}

#[test]
fn items_go_to_the_wire_layout_scaled_as_qgroundcontrol_and_mavsdk_do() {
    let wp = MissionFileItem::waypoint(47.398_123_456_7, -8.546_987_654_3, 20.0);
    let raw = item_to_raw(&wp, 3).unwrap();
    assert_eq!(
        (raw.x, raw.y, raw.z, raw.seq),
        (473_981_235, -85_469_877, 20.0, 3)
    );
    let back = item_from_raw(&raw, true);
    assert!((back.params[4] - wp.params[4]).abs() < 1e-7 && back.params[3].is_nan());
    let jump = MissionFileItem {
        command: DO_JUMP,
        frame: FRAME_MISSION,
        params: [2.0, 3.0, 0.0, 0.0, 5.0, f64::NAN, 0.0],
        autocontinue: true,
    };
    let raw = item_to_raw(&jump, 0).unwrap();
    assert_eq!(
        (raw.x, raw.y),
        (5, 0),
        "MAV_FRAME_MISSION: no 1e7, NaN as 0"
    );
    let local = MissionFileItem {
        frame: 1,
        params: [0.0, 0.0, 0.0, 0.0, 300.0, 0.0, -10.0],
        ..wp
    };
    assert_eq!(
        item_to_raw(&local, 9).unwrap_err().to_string(),
        "item 9: x 300 does not fit MISSION_ITEM_INT"
    );
    let plan = sample();
    let px4 = plan.mission_raw(false).unwrap();
    let ardupilot = plan.mission_raw(true).unwrap();
    assert_eq!((px4.len(), ardupilot.len()), (6, 7));
    assert_eq!(
        px4[4].params[0], 1.0,
        "PX4 numbers items from 0: DO_JUMP to item 1"
    );
    assert_eq!(ardupilot[5].params[0], 2.0, "ArduPilot: home is 0");
    assert_eq!((ardupilot[0].x, ardupilot[1].command), (473_977_420, 22));
    let fence = plan.fence_raw().unwrap();
    assert_eq!(fence.len(), 4);
    assert_eq!(
        (fence[0].command, fence[0].params[0], fence[3].command),
        (5002, 3.0, 5003)
    );
    assert!(
        fence
            .iter()
            .all(|f| f.mission_type == raw::MISSION_TYPE_FENCE)
    );
}

#[test]
fn a_waypoints_file_writes_nan_params_as_0_as_mission_planner_does() {
    let mut wp = MissionFileItem::waypoint(47.39, 8.54, 20.0);
    wp.params[3] = f64::NAN;
    let plan = PlanFile {
        items: vec![wp],
        ..PlanFile::default()
    };
    let text = to_text(&plan, Format::Wpl);
    assert!(!text.to_ascii_lowercase().contains("nan"), "{text}");
    let line = text.lines().nth(2).unwrap();
    assert_eq!(line.split('\t').nth(7), Some("0.000000"), "{line}");
    // `nan`, as mavwp writes it, is still read.
    let mut fields: Vec<&str> = line.split('\t').collect();
    fields[7] = "nan";
    let mavwp = format!(
        "{}{}\n",
        text.strip_suffix(&format!("{line}\n")).unwrap(),
        fields.join("\t")
    );
    let back = parse(&mavwp, Format::Wpl, "m.waypoints").unwrap();
    assert!(back.items[0].params[3].is_nan(), "{mavwp}");
}

#[test]
fn a_qgc_json_mission_file_is_refused_not_read_as_wpl() {
    let dir = tempfile::tempdir().unwrap();
    let old = dir.path().join("old.mission");
    std::fs::write(
        &old,
        "{\n  \"MAV_AUTOPILOT\": 3,\n  \"items\": [],\n  \"version\": 2\n}\n",
    )
    .unwrap();
    let e = read(&old).unwrap_err();
    assert!(matches!(e, PlanFileError::OldQgcMission { .. }), "{e}");
    assert!(e.to_string().contains("save it as a .plan"), "{e}");
    // A WPL .mission (Mission Planner's) is read.
    let wpl = dir.path().join("mp.mission");
    std::fs::write(&wpl, to_text(&sample(), Format::Wpl)).unwrap();
    assert_eq!(read(&wpl).unwrap().items.len(), sample().items.len());
}

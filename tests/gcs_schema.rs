//! The daemon's side of the ground-station schema (`gcs/leeway_gcs/schema.json`, which the
//! tables of `docs/ground-station-schema.md` and `leeway-gcs` are made from): the decision values it publishes, its
//! parameters, its component id, and the STATUSTEXT of every phase, each as the schema says.
//! A new phase fails to compile here (the match below has no wildcard) until the schema
//! names its text.

use leeway::daemon::gcs::{COMPONENT_ID, DECISION_NAMES, PHASE_NAME};
use leeway::daemon::params::{ParamError, NAMES};
use leeway::pilot::decision::NoDecision;
use leeway::pilot::phase::{FcRequest, HoldReason, Phase, Refusal, Takeover};
use serde_json::Value;

fn schema() -> Value {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("gcs/leeway_gcs/schema.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn names(v: &Value, key: &str) -> Vec<String> {
    v[key]
        .as_array()
        .unwrap_or_else(|| panic!("schema has no {key} list"))
        .iter()
        .map(|e| e["name"].as_str().unwrap().to_string())
        .collect()
}

/// The schema entry a text matches: an exact entry, else the longest prefix entry.
fn classify<'a>(s: &'a Value, text: &str) -> Option<&'a Value> {
    let entries = s["statustext"].as_array().unwrap();
    if let Some(e) = entries
        .iter()
        .find(|e| e["match"] == "exact" && e["text"].as_str() == Some(text))
    {
        return Some(e);
    }
    entries
        .iter()
        .filter(|e| e["match"] == "prefix" && text.starts_with(e["text"].as_str().unwrap()))
        .max_by_key(|e| e["text"].as_str().unwrap().len())
}

/// The phase name the schema must give each phase's STATUSTEXT.
fn phase_name(p: Phase) -> &'static str {
    match p {
        Phase::Idle => "idle",
        Phase::Engaging => "engaging",
        Phase::Flying => "flying",
        Phase::Hold(HoldReason::GoalReached) => "goal",
        Phase::Hold(_) => "hold",
        Phase::Failsafe => "failsafe",
        Phase::PilotOverride(_) => "override",
        Phase::Refused(_) => "refused",
    }
}

#[test]
fn the_daemon_publishes_what_the_schema_says() {
    let s = schema();
    assert_eq!(s["component"], u64::from(COMPONENT_ID));
    let decision: Vec<String> = s["named_value_float"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|v| v["group"] == "decision")
        .map(|v| v["name"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(
        decision, DECISION_NAMES,
        "decision values, in publishing order"
    );
    assert_eq!(names(&s, "params"), NAMES, "parameters, in index order");
    // The predicted outcome's class codes are the schema's (leeway-gcs reads them from it).
    let pcls = s["named_value_float"]
        .as_array()
        .unwrap()
        .iter()
        .find(|v| v["name"] == "lw_pcls")
        .expect("lw_pcls in the schema");
    use leeway::daemon::gcs::{PREDICTED_CELL, PREDICTED_GOAL, PREDICTED_OBSTACLE, PREDICTED_OUT};
    for (code, word) in [
        (PREDICTED_CELL, "cell"),
        (PREDICTED_GOAL, "goal"),
        (PREDICTED_OUT, "out"),
        (PREDICTED_OBSTACLE, "obstacle"),
    ] {
        assert_eq!(pcls["values"][format!("{code}")], word, "lw_pcls {code}");
    }
    assert!(
        s["named_value_float"]
            .as_array()
            .unwrap()
            .iter()
            .any(|v| v["name"] == PHASE_NAME && v["group"] == "state"),
        "the phase value {PHASE_NAME} is in the schema"
    );

    let no_decisions = [
        NoDecision::OutsideArea,
        NoDecision::HeadingOutside,
        NoDecision::InGoal,
        NoDecision::InObstacle,
        NoDecision::NotFinite,
    ];
    let mut phases = vec![
        Phase::Idle,
        Phase::Flying,
        Phase::Failsafe,
        Phase::Hold(HoldReason::GoalReached),
        Phase::Hold(HoldReason::Abort),
        Phase::Engaging,
        Phase::PilotOverride(Takeover::ModeChanged(3)),
        Phase::PilotOverride(Takeover::Disarmed),
        Phase::PilotOverride(Takeover::VehicleEmergency),
        Phase::PilotOverride(Takeover::RcOverride(255, 190)),
        Phase::PilotOverride(Takeover::OtherSetpoints(255, 190)),
        Phase::PilotOverride(Takeover::Sticks {
            // The longest: a mapped channel is 1-8; 0 and 65535 are no value.
            channel: 8,
            pulse_us: 65534,
        }),
        Phase::Refused(Refusal::Denied(FcRequest::Arm, "FAILED".into())),
        Phase::Refused(Refusal::Denied(FcRequest::Mode, "DENIED".into())),
        Phase::Refused(Refusal::NoResponse(3)),
        Phase::Hold(HoldReason::Terrain { agl_cm: 190 }),
        Phase::Hold(HoldReason::Terrain { agl_cm: i32::MIN }),
    ];
    phases.extend(no_decisions.map(|n| Phase::Hold(HoldReason::NoDecision(n))));
    for p in phases {
        let text = p.to_string();
        let p = &p;
        assert!(text.len() <= 50, "{text:?} does not fit a STATUSTEXT");
        let e =
            classify(&s, &text).unwrap_or_else(|| panic!("the schema has no entry for {text:?}"));
        assert_eq!(e["phase"], phase_name(p.clone()), "{text:?}");
    }
    // The terrain hold has an entry of its own; the guard's warnings are of no phase.
    let hold = Phase::Hold(HoldReason::Terrain { agl_cm: 190 }).to_string();
    assert_eq!(
        classify(&s, &hold).unwrap()["text"],
        "hold: terrain ",
        "{hold}"
    );
    use leeway::pilot::terrain_guard::{climb_text, resume_text, Clearance};
    let c = Clearance {
        now_m: 2.1,
        ahead_m: 1.0,
        plan_ahead_m: 1.0,
    };
    let guard = leeway::pilot::settings::GuardSettings::default();
    for text in [climb_text(c, &guard), resume_text(c)] {
        let e = classify(&s, &text).unwrap_or_else(|| panic!("no entry for {text:?}"));
        assert!(
            e["phase"].is_null() && e["text"] == "terrain guard: ",
            "{text:?}"
        );
    }
    assert!(
        s["named_value_float"]
            .as_array()
            .unwrap()
            .iter()
            .any(|v| v["name"] == leeway::daemon::gcs::GUARD_NAME && v["group"] == "state"),
        "lw_guard is in the schema"
    );
    // The watch over a held vehicle: warnings of no phase (never a hold's own text).
    use leeway::pilot::hold_watch::Drift;
    for d in [
        Drift::LeftArea {
            x: -1234.0,
            y: -5678.0,
        },
        Drift::LowOverGround {
            clearance_m: -123.4,
            min_agl_m: 10.0,
        },
    ] {
        let text = d.text();
        assert!(text.len() <= 50, "{text:?} does not fit a STATUSTEXT");
        let e = classify(&s, &text).unwrap_or_else(|| panic!("no entry for {text:?}"));
        assert!(
            e["phase"].is_null() && e["text"] == "held vehicle: ",
            "{text:?}"
        );
    }
    // The parameter refusals are warnings of no phase.
    let refusals = [
        ParamError::Unknown("LW_NOPE".into()).to_string(),
        ParamError::Value {
            name: "LW_TLM_TMO",
            value: "3.4e38".into(),
            why: "range 0.2..30 s".into(),
        }
        .to_string(),
        ParamError::InFlight("LW_RULE").to_string(),
        ParamError::ReadOnly {
            name: "LW_SP_HZ".into(),
        }
        .to_string(),
    ];
    for text in refusals {
        let e = classify(&s, &text).unwrap_or_else(|| panic!("no entry for {text:?}"));
        assert!(e["phase"].is_null(), "{text:?}");
    }

    // Replanning in flight: its values, in publishing order, and its texts (phase-less).
    let replan: Vec<String> = s["named_value_float"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|v| v["group"] == "replan")
        .map(|v| v["name"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(replan, leeway::daemon::gcs::REPLAN_NAMES);
    let learned: Vec<String> = s["named_value_float"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|v| v["group"] == "learning")
        .map(|v| v["name"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(learned, leeway::daemon::learning::LEARNED_NAMES);
    let air_data: Vec<String> = s["named_value_float"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|v| v["group"] == "air_data")
        .map(|v| v["name"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(air_data, leeway::daemon::air_data::AIR_DATA_NAMES);
    assert!(air_data.iter().all(|n| n.len() <= 10));
    assert!(learned.iter().all(|n| n.len() <= 10));
    assert!(replan.iter().all(|n| n.len() <= 10));
    use leeway::daemon::replanning::{Say, Switched};
    let switched = Switched {
        destination: [-95.0, 45.0],
        took_ms: 12.3,
        sweeps: 21,
        value: Some(0.61),
        wind: None,
    };
    let Some(Say::Info(report)) = switched.report(0).into_iter().next() else {
        panic!("a switch reports a text first");
    };
    let wind = leeway::replan::FreeStream {
        speed: 0.62,
        towards_deg: 345.0,
    };
    let by_wind = Switched {
        wind: Some(wind),
        value: Some(-0.61),
        ..switched
    };
    let Some(Say::Info(wind_report)) = by_wind.report(0).into_iter().next() else {
        panic!("a wind switch reports a text first");
    };
    assert!(wind_report.starts_with("replanned: wind "), "{wind_report}");
    let refused = format!(
        "replan refused: {}",
        leeway::replan::ReplanError::Outside { x: 150.0, y: 0.0 }
    );
    let asked = leeway::daemon::replanning::wind_text(wind, 0.05);
    let pinned = leeway::daemon::replanning::pinned_text(leeway::replan::FreeStream {
        speed: 5.0,
        towards_deg: 359.6,
    });
    use leeway::daemon::learning::{PIN_NO_REPLAN, PIN_OFF_LEARNING, PIN_OFF_NOT_LEARNING};
    let pin_refused = ParamError::Pinned("LW_WPIN_SPD").to_string();
    for text in [
        report,
        wind_report,
        asked,
        refused,
        "replanning to (-95, 45)".into(),
        pinned,
        PIN_NO_REPLAN.into(),
        PIN_OFF_LEARNING.into(),
        PIN_OFF_NOT_LEARNING.into(),
        pin_refused,
        format!(
            "mission item 0: {}",
            leeway::daemon::mission_protocol::LOCAL_UNCHECKED
        ),
        format!(
            "reposition refused: {}",
            leeway::daemon::mission_protocol::LOCAL_UNCHECKED
        ),
    ] {
        assert!(text.len() <= 50, "{text:?} does not fit a STATUSTEXT");
        let e = classify(&s, &text).unwrap_or_else(|| panic!("no entry for {text:?}"));
        assert!(e["phase"].is_null(), "{text:?}");
    }
    // Every text the mission protocol can say.
    use leeway::daemon::mission_protocol::{Current, Effect, MissionProtocol};
    use leeway::link::dialect::*;
    let current = Current {
        destination: [0.0, 0.0],
        site: None,
        cruise_agl: 5.0,
        fc_frame: None,
    };
    let count = |n, kind| {
        MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: n,
            target_system: 1,
            target_component: 191,
            mission_type: kind,
            opaque_id: 0,
        })
    };
    let mission = MavMissionType::MAV_MISSION_TYPE_MISSION;
    let mut said = Vec::new();
    let mut p = MissionProtocol::default();
    for m in [
        count(0, mission),
        count(99, mission),
        count(1, MavMissionType::MAV_MISSION_TYPE_FENCE),
        count(1, mission),
    ] {
        said.extend(p.on_message(0.0, (255, 190), &m, &current, |_| Ok(())));
    }
    said.extend(p.on_message(0.0, (7, 1), &count(1, mission), &current, |_| Ok(())));
    let item = MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        command: MavCmd::MAV_CMD_NAV_LAND,
        mission_type: mission,
        ..Default::default()
    });
    said.extend(p.on_message(0.0, (255, 190), &item, &current, |_| Ok(())));
    p.on_message(0.0, (255, 190), &count(1, mission), &current, |_| Ok(()));
    said.extend((1..10).flat_map(|k| p.tick(f64::from(k) * 1.5)));
    let texts: Vec<String> = said
        .into_iter()
        .filter_map(|e| match e {
            Effect::Warn(w) => Some(w),
            _ => None,
        })
        .collect();
    assert_eq!(texts.len(), 6, "{texts:?}");
    for text in texts {
        assert!(text.len() <= 50, "{text:?} does not fit a STATUSTEXT");
        let e = classify(&s, &text).unwrap_or_else(|| panic!("no entry for {text:?}"));
        assert!(e["phase"].is_null(), "{text:?}");
    }
}

/// The ardupilot-blimp profile's own texts are in the schema, at the severity it sends them.
#[test]
fn the_profiles_texts_are_in_the_schema() {
    use leeway::fc::FF_LIMITED;
    let s = schema();
    let e = classify(&s, &format!("{FF_LIMITED}0.45>0.18 m/s")).expect("in the schema");
    assert_eq!(e["text"], FF_LIMITED);
    assert_eq!(e["severity"], "WARNING");
    assert!(
        FF_LIMITED.len() + "0.45>0.18 m/s".len() <= 50,
        "one STATUSTEXT"
    );
}

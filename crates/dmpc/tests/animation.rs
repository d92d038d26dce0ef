//! The animation page's data read back from the HTML: frames every `round(0.05 / t_s)` samples
//! and the last, poses and slots as recorded, rings red exactly after a violation, and the
//! statistics of the last frame equal the run's summary; records of another scenario and bad
//! options are errors.

// The page stores poses `as f32` and statistics as `f64`: bitwise equality with the same
// conversion is the contract.
#![allow(clippy::float_cmp)]

mod common;

use common::{example_path, robot};
use mwmr_dmpc::sim::animation::{Animation, AnimationOptions, animation_html};
use mwmr_dmpc::{ControllerKind, Scenario, SimError, run};

/// Standard base64 decoding (RFC 4648), written apart from the encoder under test.
fn decode(text: &str) -> Vec<u8> {
    let value = |c: u8| -> u32 {
        match c {
            b'A'..=b'Z' => u32::from(c - b'A'),
            b'a'..=b'z' => u32::from(c - b'a') + 26,
            b'0'..=b'9' => u32::from(c - b'0') + 52,
            b'+' => 62,
            b'/' => 63,
            _ => panic!("not base64: {c}"),
        }
    };
    let mut out = Vec::new();
    for quad in text.as_bytes().chunks(4) {
        let data: Vec<u8> = quad.iter().copied().filter(|&c| c != b'=').collect();
        let mut n = 0u32;
        for (k, &c) in data.iter().enumerate() {
            n |= value(c) << (18 - 6 * k);
        }
        let bytes = n.to_be_bytes();
        out.extend_from_slice(&bytes[1..data.len()]);
    }
    out
}

fn doubles(text: &str) -> Vec<f64> {
    decode(text)
        .chunks_exact(8)
        .map(|b| f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]))
        .collect()
}

fn floats(text: &str) -> Vec<f32> {
    decode(text)
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

/// The JSON data of the page.
fn payload(html: &str) -> serde_json::Value {
    let start = html
        .find(r#"<script id="mwmr-data" type="application/json">"#)
        .expect("the data element")
        + r#"<script id="mwmr-data" type="application/json">"#.len();
    let end = start + html[start..].find("</script>").expect("its end");
    serde_json::from_str(&html[start..end]).expect("JSON")
}

fn short_example(n: u32, duration: f64) -> Scenario {
    let mut s = Scenario::load(&example_path(n)).expect("the example loads");
    s.duration = duration;
    s
}

#[test]
fn frames_poses_and_final_statistics_match_the_record() {
    let s = short_example(1, 1.3);
    let record = run(&s, ControllerKind::Pid, 1, &mut |_, _| true).expect("runs");
    let html = animation_html(&s, &record).expect("an animation");
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert!(
        html.contains("window.mwmrPlayer"),
        "the player's script is inline"
    );
    assert!(!html.contains("{{"), "every template marker is filled");
    let p = payload(&html);

    // 1.3 s at 0.025 s: 52 steps, 53 samples; a frame every 2 samples, 0..=52.
    let samples: Vec<usize> = p["samples"]
        .as_array()
        .expect("samples")
        .iter()
        .map(|v| v.as_u64().expect("an index") as usize)
        .collect();
    assert_eq!(samples, (0..=52).step_by(2).collect::<Vec<_>>());
    let m = s.robots.len();
    let poses = floats(p["poses"].as_str().expect("poses"));
    let slots = floats(p["slots"].as_str().expect("slots"));
    assert_eq!(poses.len(), samples.len() * m * 3);
    for (f, &k) in samples.iter().enumerate() {
        assert!((p["times"][f].as_f64().expect("a time") - record.time[k]).abs() < 1e-9);
        for i in 0..m {
            let pose = record.states[k][i].pose;
            let at = (f * m + i) * 3;
            for (got, want) in poses[at..at + 3].iter().zip([pose.x, pose.y, pose.z]) {
                assert_eq!(*got, want as f32);
            }
            let d = record.desired[k][i];
            assert_eq!(slots[(f * m + i) * 2], d.x as f32);
            assert_eq!(slots[(f * m + i) * 2 + 1], d.y as f32);
        }
    }
    // The statistics of the last frame are the summary's, bit for bit (the same sums in the
    // same order).
    let stats = doubles(p["stats"].as_str().expect("stats"));
    assert_eq!(stats.len(), samples.len() * 6);
    let last = &stats[stats.len() - 6..];
    let sum = &record.summary;
    assert_eq!(last[..3], [sum.rms.x, sum.rms.y, sum.rms.theta]);
    let min_last = record.nearest[52]
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    assert_eq!(last[3], min_last);
    assert_eq!(Some(last[4]), sum.min_robot_distance);
    assert_eq!(last[5], sum.safety_violations as f64);
    assert_eq!(p["r_coll"].as_f64(), Some(s.dmpc.r_coll));
    assert_eq!(
        p["obstacles"].as_array().map(Vec::len),
        Some(s.obstacles.len())
    );
}

#[test]
fn a_ring_is_red_in_the_frame_after_each_violation() {
    // Two robots 0.3 m apart (R_coll = 0.45 m), the follower's slot 1 m away: it leaves.
    let mut s = short_example(1, 2.0);
    s.obstacles.clear();
    s.robots = vec![
        robot(1, [0.0, 0.0], 0.0, true),
        robot(2, [0.3, 0.0], 0.0, false),
    ];
    s.formation = mwmr_dmpc::Formation {
        offsets: vec![[-0.5, 0.0], [0.5, 0.0]],
        changes: vec![],
    };
    s.reference = Some(mwmr_dmpc::reference::Reference::Line {
        start: [0.0, 0.0],
        velocity: [0.0, 0.0],
        heading: 0.0,
    });
    let record = run(&s, ControllerKind::Pid, 1, &mut |_, _| true).expect("runs");
    let close: Vec<bool> = record
        .nearest
        .iter()
        .map(|d| d[0] < s.dmpc.r_coll)
        .collect();
    assert!(
        close[0] && !close[close.len() - 1],
        "the pair starts close and parts"
    );
    let options = AnimationOptions {
        frame_interval: 0.1,
    };
    let p = payload(
        &Animation::new(&s, &record, &options)
            .expect("an animation")
            .to_html(),
    );
    let flags = decode(p["flags"].as_str().expect("flags"));
    // A frame every 4 samples: frame f covers samples (4(f − 1), 4f].
    for f in 0..flags.len() / 2 {
        let covered = if f == 0 { 0..1 } else { 4 * f - 3..4 * f + 1 };
        let any = covered.clone().any(|k| close[k]);
        for i in 0..2 {
            assert_eq!(flags[f * 2 + i] & 1 == 1, any, "frame {f} robot {i}");
            assert_eq!(flags[f * 2 + i] & 2, 0, "no obstacles");
        }
    }
    let stats = doubles(p["stats"].as_str().expect("stats"));
    let counted = close.iter().filter(|&&c| c).count();
    assert_eq!(stats[stats.len() - 1], counted as f64);
    assert_eq!(counted, record.summary.safety_violations);
}

#[test]
fn the_last_frame_is_the_last_sample_whatever_the_interval() {
    let s = short_example(2, 1.0);
    let record = run(&s, ControllerKind::Pid, 1, &mut |_, _| true).expect("runs");
    for (interval, frames) in [(0.025, 41), (0.07, 15), (0.3, 5), (10.0, 2)] {
        let a = Animation::new(
            &s,
            &record,
            &AnimationOptions {
                frame_interval: interval,
            },
        )
        .expect("an animation");
        // stride round(interval / 0.025): 1, 3 (0..=39 and 40), 12 (0..=36 and 40), 400.
        assert_eq!(a.frames(), frames, "interval {interval}");
    }
}

#[test]
fn bad_options_and_foreign_records_are_errors() {
    let s = short_example(1, 0.5);
    let record = run(&s, ControllerKind::Pid, 1, &mut |_, _| true).expect("runs");
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let e = Animation::new(
            &s,
            &record,
            &AnimationOptions {
                frame_interval: bad,
            },
        )
        .expect_err("rejected");
        assert!(matches!(e, SimError::Scenario(_)));
        assert!(e.to_string().contains("frame_interval"), "{e}");
    }
    let other = short_example(3, 0.5);
    let e = animation_html(&other, &record).expect_err("another scenario's record");
    assert!(e.to_string().contains("does not match"), "{e}");
    let mut cut = record.clone();
    cut.states.pop();
    let e = animation_html(&s, &cut).expect_err("a truncated record");
    assert!(e.to_string().contains("does not match"), "{e}");
}

#[test]
fn a_name_cannot_break_out_of_the_page() {
    let mut s = short_example(1, 0.25);
    s.name = "</script><script>alert(1)</script>{{DATA}}".to_owned();
    let record = run(&s, ControllerKind::Pid, 1, &mut |_, _| true).expect("runs");
    let html = animation_html(&s, &record).expect("an animation");
    assert_eq!(
        html.matches("<script").count(),
        2,
        "the data and the player only"
    );
    assert_eq!(p_name(&html), s.name);
}

fn p_name(html: &str) -> String {
    payload(html)["name"].as_str().expect("a name").to_owned()
}

//! The longest stretch without a progress event in the runs README's examples make: the
//! library's progress callback (what the command line's bar draws) timed, for `report`
//! on an HDR map and on the room, `pack --budget` (per volume and per brick) and
//! `convert` of an HDR map. The bar's clock redraws every second whatever happens; this
//! measures the real steps.
//!
//! `cargo run --release --example feedback_gaps` (reads `../shared/data/probes/grace.hdr`
//! and `fixtures/room/room.json`; writes into a temporary folder).

use probepack::progress::Event;
use std::path::Path;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Times a run: the longest gap between two events (the start and the return count as
/// events) and the phase it fell in.
fn gaps(what: &str, run: impl FnOnce(&(dyn Fn(Event<'_>) + Sync))) {
    let start = Instant::now();
    let state = Mutex::new((start, Duration::ZERO, String::from("start"), String::new()));
    let note = |label: String| {
        let mut s = state.lock().unwrap();
        let now = Instant::now();
        let gap = now - s.0;
        if gap > s.1 {
            s.1 = gap;
            s.2 = format!("{} -> {label}", s.3);
        }
        s.0 = now;
        s.3 = label;
    };
    let phase = Mutex::new(String::new());
    let cb = |e: Event<'_>| match e {
        Event::Begin { phase: p, .. } => {
            *phase.lock().unwrap() = p.to_string();
            note(format!("begin {p}"));
        }
        Event::Advance { item, .. } => {
            let p = phase.lock().unwrap().clone();
            note(format!("{p}: {item}"));
        }
        Event::End => note("end".into()),
    };
    run(&cb);
    note("return".into());
    let s = state.lock().unwrap();
    println!(
        "{what:<34} total {:>7.2} s  longest without an event {:>6.2} s  ({})",
        start.elapsed().as_secs_f64(),
        s.1.as_secs_f64(),
        s.2
    );
}

fn main() {
    let grace = Path::new("../shared/data/probes/grace.hdr");
    let room = Path::new("fixtures/room/room.json");
    let out = std::env::temp_dir().join(format!("probepack-gaps-{}", std::process::id()));
    let read = probepack::io::ReadOptions::default();
    for (what, input) in [("report grace.hdr", grace), ("report room.json", room)] {
        let data = probepack::report::Input::read(input, None, &read).expect("input");
        let opts = probepack::report::ReportOptions::default();
        gaps(what, |cb| {
            probepack::report::run_with(&data, "x", &opts, cb).expect("report");
        });
    }
    for (what, per_brick) in [
        ("pack --budget rel-rmse-p95=0.02", None),
        ("pack --budget … --per-brick", Some(4)),
    ] {
        let opts = probepack::pack::pipeline::PackFileOptions {
            budget: Some(probepack::budget::Budget::parse("rel-rmse-p95=0.02").unwrap()),
            per_brick,
            ..probepack::pack::pipeline::PackFileOptions::new(
                "ad-rbf".parse().unwrap(),
                probepack::pack::Storage::Bc6h,
                probepack::pack::Profile::Default,
            )
        };
        gaps(what, |cb| {
            probepack::pack_file_with(room, &out, "room", &opts, cb).expect("pack");
        });
    }
    gaps("convert grace.hdr --to ad-rbf", |cb| {
        let opts = probepack::convert::ConvertOptions {
            to: Some("ad-rbf".parse().unwrap()),
            ..Default::default()
        };
        probepack::convert::convert_file_with(grace, &out.join("g.ppvol"), &opts, cb)
            .expect("convert");
    });
    let _ = std::fs::remove_dir_all(&out);
}

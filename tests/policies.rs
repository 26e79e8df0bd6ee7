//! The user-chosen policies for negative reconstructions, on the room volume (whose SH3
//! rings negative): each removes the negatives and reports what it cost.

use probepack::convert::{convert_file, ConvertOptions, Dering};
use std::path::Path;

const ROOM: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/room/room.json");

#[test]
fn dering_and_nonnegative_refit_remove_negatives_and_report_their_cost() {
    let dir = std::env::temp_dir().join(format!("probepack-policies-{}", std::process::id()));
    let o = ConvertOptions {
        to: Some("sh3".parse().unwrap()),
        dering: Some(Dering::parse("auto").unwrap()),
        ..Default::default()
    };
    let r = convert_file(Path::new(ROOM), &dir.join("d.ppvol"), &o, &|_| {}).unwrap();
    let c = r.dering.unwrap();
    assert!(
        c.min_before < -1e-3,
        "the room's SH3 rings negative: {}",
        c.min_before
    );
    // the window search guarantees non-negativity on its direction set, to rounding
    assert!(c.min_after > -1e-9, "{}", c.min_after);
    assert!(c.changed > 0 && c.mean_rms_change > 0.0);
    let o = ConvertOptions {
        to: Some("ad-rbf".parse().unwrap()),
        nonnegative: true,
        ..Default::default()
    };
    let r = convert_file(Path::new(ROOM), &dir.join("n.ppvol"), &o, &|_| {}).unwrap();
    let c = r.nonnegative.unwrap();
    assert!(c.min_before < 0.0 && c.min_after >= 0.0);
    assert!(c.changed > 0 && c.mean_rms_change > 0.0);
    // SH output cannot be refit non-negatively: an error, not garbage.
    let o = ConvertOptions {
        to: Some("sh3".parse().unwrap()),
        nonnegative: true,
        ..Default::default()
    };
    assert!(convert_file(Path::new(ROOM), &dir.join("x.ppvol"), &o, &|_| {}).is_err());
    assert!(Dering::parse("hanning").is_err() && Dering::parse("lanczos:2.5").is_ok());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_grace_probe_rings_negative_in_sh3_and_deringing_fixes_it() {
    // spec: "SH3 that rings negative (the grace probe)".
    let dir = std::env::temp_dir().join(format!("probepack-policies-grace-{}", std::process::id()));
    let grace = format!(
        "{}/../shared/data/probes/grace.hdr",
        env!("CARGO_MANIFEST_DIR")
    );
    let o = ConvertOptions {
        to: Some("sh3".parse().unwrap()),
        dering: None,
        ..Default::default()
    };
    let plain = convert_file(Path::new(&grace), &dir.join("g.json"), &o, &|_| {}).unwrap();
    assert!(plain.dering.is_none());
    let loaded = probepack::io::read(&dir.join("g.json"), None, &Default::default()).unwrap();
    let c: Vec<f64> = loaded.data.set().coeffs.iter().map(|&v| v as f64).collect();
    let dirs = probepack::metrics::DirectionSet::fibonacci(2048).dirs;
    let mut min = f64::INFINITY;
    for ch in 0..3 {
        let chan: Vec<f64> = (0..9).map(|k| c[3 * k + ch]).collect();
        min = min.min(probepack::stability::dering::min_reconstruction(
            &chan, 3, &dirs,
        ));
    }
    assert!(min < 0.0, "grace SH3 radiance rings negative: min {min}");
    // Deringing the SH3 (re-read, now canonical SH3) removes it, at a reported cost.
    let o = ConvertOptions {
        to: Some("sh3".parse().unwrap()),
        dering: Some(Dering::parse("auto").unwrap()),
        ..Default::default()
    };
    let r = convert_file(&dir.join("g.json"), &dir.join("g2.json"), &o, &|_| {}).unwrap();
    let d = r.dering.unwrap();
    assert!(
        d.min_before < 0.0 && d.min_after > -1e-9 && d.mean_rms_change > 0.0,
        "{d:?}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

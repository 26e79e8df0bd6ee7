//! The user-chosen policies for negative reconstructions, on the room volume (whose SH3
//! rings negative): each removes the negatives and reports what it cost.

use probepack::convert::{convert_file, ConvertOptions, Dering};
use std::path::Path;

const ROOM: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/room/room.json");

#[test]
fn dering_and_nonnegative_refit_remove_negatives_and_report_their_cost() {
    let dir = std::env::temp_dir().join(format!("probepack-policies-{}", std::process::id()));
    let o = ConvertOptions {
        to: Some("sh3".into()),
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
        to: Some("ad-rbf".into()),
        nonnegative: true,
        ..Default::default()
    };
    let r = convert_file(Path::new(ROOM), &dir.join("n.ppvol"), &o, &|_| {}).unwrap();
    let c = r.nonnegative.unwrap();
    assert!(c.min_before < 0.0 && c.min_after >= 0.0);
    assert!(c.changed > 0 && c.mean_rms_change > 0.0);
    // SH output cannot be refit non-negatively: an error, not garbage.
    let o = ConvertOptions {
        to: Some("sh3".into()),
        nonnegative: true,
        ..Default::default()
    };
    assert!(convert_file(Path::new(ROOM), &dir.join("x.ppvol"), &o, &|_| {}).is_err());
    assert!(Dering::parse("hanning").is_err() && Dering::parse("lanczos:2.5").is_ok());
    std::fs::remove_dir_all(&dir).unwrap();
}

//! What the command line lists and accepts: an unknown `--to` / `--encoding` names
//! every encoding the command accepts and nothing it refuses (names from
//! `src/names.rs`), and `check -q` prints only what failed.

use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_probepack");
const ROOM: &str = "fixtures/room/room.json";

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

#[test]
fn unknown_target_encoding_lists_exactly_what_convert_and_pack_accept() {
    let out = std::env::temp_dir().join(format!("probepack-names-{}.json", std::process::id()));
    let out = out.to_str().unwrap();
    for args in [
        vec!["convert", ROOM, "-o", out, "--to", "foo"],
        vec!["convert", ROOM, "-o", out, "--to", "sh12"],
        vec!["pack", ROOM, "-o", out, "--encoding", "foo"],
    ] {
        let o = run(&args);
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        let listed = probepack::names::stored_encoding_names();
        assert!(e.contains(&listed), "{args:?} lists {listed}: {e}");
        for name in ["ad-ycocg", "ad-ycocg-sbb", "sh1..sh9", "ambient-cube"] {
            assert!(e.contains(name), "{args:?} lists {name}: {e}");
        }
        assert!(
            !e.contains("sh30"),
            "{args:?} lists sh30, which it refuses: {e}"
        );
        assert!(!std::path::Path::new(out).exists(), "{args:?} wrote {out}");
    }
    // The largest listed SH order is accepted.
    let o = run(&["convert", ROOM, "-o", out, "--to", "sh9", "-q"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::remove_file(out).unwrap();
}

#[test]
fn check_quiet_prints_nothing_when_every_case_passes() {
    let o = run(&["check", "-q"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        o.stdout.is_empty(),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(
        o.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

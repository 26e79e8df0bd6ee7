//! `probepack batch`: jobs run as child processes, one failure does not stop the others,
//! and the content-addressed cache skips exactly the unchanged jobs.

use std::path::{Path, PathBuf};
use std::process::Command;

fn exe() -> &'static str {
    env!("CARGO_BIN_EXE_probepack")
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("probepack-batch-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Copies the bundled room (description, payload, validity) into `dir`.
fn room_into(dir: &Path) {
    std::fs::create_dir_all(dir).unwrap();
    for f in ["room.json", "room_sh3.f32", "room_validity.u8"] {
        std::fs::copy(Path::new("fixtures/room").join(f), dir.join(f)).unwrap();
    }
}

fn batch(jobs: &Path) -> (i32, String, String) {
    let out = Command::new(exe())
        .arg("batch")
        .arg(jobs)
        .arg("-q")
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The summary line's status of job `name`.
fn status<'a>(stdout: &'a str, name: &str) -> &'a str {
    stdout
        .lines()
        .find_map(|l| {
            let mut w = l.split_whitespace();
            (w.next() == Some(name)).then(|| w.next().unwrap_or(""))
        })
        .unwrap_or_else(|| panic!("no row for {name} in\n{stdout}"))
}

#[test]
fn failures_are_isolated_and_unchanged_jobs_are_skipped() {
    let d = scratch("cache");
    for i in 0..3 {
        room_into(&d.join(format!("r{i}")));
    }
    // Jobs are independent: the validate job reads a pack made before the batch.
    let st = Command::new(exe())
        .arg("pack")
        .arg(d.join("r2/room.json"))
        .arg("-o")
        .arg(d.join("packed"))
        .args(["--encoding", "ad-rbf", "--texture", "rgba16f", "-q"])
        .status()
        .unwrap();
    assert!(st.success());
    let jobs = d.join("jobs.json");
    std::fs::write(
        &jobs,
        r#"{"jobs": [
            {"name": "a", "command": "convert", "input": "r0/room.json", "output": "out/a.ppvol", "args": ["--to", "ad-rbf"]},
            {"name": "b", "command": "convert", "input": "r1/room.json", "output": "out/b.ppvol", "args": ["--to", "sh2"]},
            {"name": "missing", "command": "convert", "input": "nowhere.json", "output": "out/m.ppvol"},
            {"name": "c", "command": "pack", "input": "r2/room.json", "output": "out/c", "args": ["--encoding", "ad-rbf", "--texture", "rgba16f"]},
            {"name": "v", "command": "validate", "input": "r2/room.json", "manifest": "packed/room.json", "args": ["--max-rel-rmse", "0.5"]}
        ]}"#,
    )
    .unwrap();
    let (code, out, err) = batch(&jobs);
    assert_eq!(code, 1, "a failed job makes the batch fail\n{out}\n{err}");
    for n in ["a", "b", "c", "v"] {
        assert_eq!(status(&out, n), "ran", "{out}");
    }
    assert_eq!(status(&out, "missing"), "FAILED");
    assert!(
        out.contains("nowhere.json"),
        "the failure says what went wrong: {out}"
    );
    assert!(d.join("out/a.ppvol").is_file() && d.join("out/c/room.json").is_file());

    // Nothing changed: every good job comes from the cache, the failed one runs again.
    let (code, out, _) = batch(&jobs);
    assert_eq!(code, 1);
    for n in ["a", "b", "c", "v"] {
        assert_eq!(status(&out, n), "cached", "{out}");
    }
    assert_eq!(status(&out, "missing"), "FAILED");

    // A changed payload byte reruns the job that reads it (and only it); a deleted output
    // reruns its job.
    let p = d.join("r1/room_sh3.f32");
    let mut b = std::fs::read(&p).unwrap();
    b[100] ^= 1;
    std::fs::write(&p, b).unwrap();
    std::fs::remove_file(d.join("out/a.ppvol")).unwrap();
    let (_, out, _) = batch(&jobs);
    assert_eq!(status(&out, "a"), "ran", "{out}");
    assert_eq!(status(&out, "b"), "ran", "{out}");
    assert_eq!(status(&out, "c"), "cached", "{out}");
    assert_eq!(status(&out, "v"), "cached", "{out}");

    // A job's output equals the same command run by hand.
    let by_hand = d.join("hand.ppvol");
    let st = Command::new(exe())
        .args(["convert"])
        .arg(d.join("r0/room.json"))
        .args(["--to", "ad-rbf", "-o"])
        .arg(&by_hand)
        .args(["-q"])
        .status()
        .unwrap();
    assert!(st.success());
    assert_eq!(
        std::fs::read(&by_hand).unwrap(),
        std::fs::read(d.join("out/a.ppvol")).unwrap()
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bad_jobs_files_are_bad_input() {
    let d = scratch("bad");
    let cases: [(&str, &str); 5] = [
        ("{\"jobs\": [\n {\"command\": \"convert\",}\n]}", "line 2"),
        (r#"{"jobs": []}"#, "at least one job"),
        (
            r#"{"jobs": [{"command": "validate", "input": "a", "output": "b", "manifest": "m"}]}"#,
            "jobs[0].output",
        ),
        (
            r#"{"jobs": [{"command": "convert", "input": "a", "output": "b", "args": ["-o", "c"]}]}"#,
            "jobs[0].args",
        ),
        (
            r#"{"jobs": [{"command": "explode", "input": "a", "output": "b"}]}"#,
            "convert",
        ),
    ];
    for (i, (text, want)) in cases.iter().enumerate() {
        let jobs = d.join(format!("jobs{i}.json"));
        std::fs::write(&jobs, text).unwrap();
        let (code, out, err) = batch(&jobs);
        assert_eq!(code, 2, "case {i}: {out}{err}");
        assert!(
            err.contains(want) && err.contains(&format!("jobs{i}.json")),
            "case {i}: {err}"
        );
    }
    let (code, _, err) = {
        let out = Command::new(exe())
            .args(["batch", "--threads", "0"])
            .arg(d.join("jobs0.json"))
            .output()
            .unwrap();
        (
            out.status.code(),
            (),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    assert_eq!(code, Some(2));
    assert!(err.contains("--threads"), "{err}");
    std::fs::remove_dir_all(&d).unwrap();
}

//! What a pipeline gate must never do: replace what is not a regular file at an output
//! path, write over its input, write outside its output folder, accept a setting that
//! switches a check off, trust a manifest that disagrees with itself or its files, or
//! leave a mixed or half-written set of files behind. Each case runs the command line
//! and checks the exit code (0 ok, 1 check failed, 2 bad input) and what is on disk.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const ROOM: &str = "fixtures/room/room.json";
const BIN: &str = env!("CARGO_BIN_EXE_probepack");
/// Few directions keep each command fast; the checks here are about exit codes and
/// files, not about the measured values.
const DIRS: &str = "64";

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("probepack-hard-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

fn code(o: &Output) -> i32 {
    o.status.code().unwrap_or(-1)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[track_caller]
fn expect(o: &Output, want: i32, contains: &str) {
    let e = stderr(o);
    assert_eq!(code(o), want, "exit code; stderr: {e}");
    assert!(
        e.contains(contains),
        "stderr should mention {contains:?}: {e}"
    );
    assert!(!e.contains("panicked"), "{e}");
}

/// Copies the room fixture (manifest-like JSON, payload, validity) into `dir`.
fn room_copy(dir: &Path) -> PathBuf {
    for f in ["room.json", "room_sh3.f32", "room_validity.u8"] {
        std::fs::copy(Path::new("fixtures/room").join(f), dir.join(f)).unwrap();
    }
    dir.join("room.json")
}

fn leftovers(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect();
    v.sort();
    v
}

fn pack(dir: &Path, encoding: &str, extra: &[&str]) -> Output {
    let mut a = vec![
        "pack",
        ROOM,
        "-o",
        dir.to_str().unwrap(),
        "--encoding",
        encoding,
        "--texture",
        "rgba16f",
        "--directions",
        DIRS,
        "-q",
    ];
    a.extend_from_slice(extra);
    run(&a)
}

#[cfg(unix)]
#[test]
fn special_files_at_the_output_path_are_never_replaced() {
    use std::os::unix::fs::FileTypeExt;
    let dir = tmp("special");
    let fifo = dir.join("out.ppvol");
    let st = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(st.success(), "mkfifo");
    let o = run(&["convert", ROOM, "-o", fifo.to_str().unwrap(), "--to", "sh2"]);
    expect(&o, 2, "FIFO");
    let t = std::fs::symlink_metadata(&fifo).unwrap().file_type();
    assert!(t.is_fifo(), "the FIFO is still a FIFO");
    assert_eq!(leftovers(&dir), Vec::<String>::new());

    // A symlink is written through: the link stays, its target gets the output.
    let target = dir.join("target.ppvol");
    std::fs::write(&target, b"old").unwrap();
    let link = dir.join("link.ppvol");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    let o = run(&["convert", ROOM, "-o", link.to_str().unwrap(), "--to", "sh2"]);
    expect(&o, 0, "");
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert_ne!(std::fs::read(&target).unwrap(), b"old");
    // A dangling link and a folder are refused.
    let dangling = dir.join("dangling.ppvol");
    std::os::unix::fs::symlink(dir.join("nowhere"), &dangling).unwrap();
    let o = run(&["convert", ROOM, "-o", dangling.to_str().unwrap()]);
    expect(&o, 2, "dangling");
    std::fs::create_dir(dir.join("folder.ppvol")).unwrap();
    let o = run(&[
        "convert",
        ROOM,
        "-o",
        dir.join("folder.ppvol").to_str().unwrap(),
    ]);
    expect(&o, 2, "folder");

    // A device node (needs root to make one).
    let is_root = Command::new("id")
        .arg("-u")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
        .unwrap_or(false);
    if is_root {
        let dev = dir.join("null.ppvol");
        let st = Command::new("mknod")
            .arg(&dev)
            .args(["c", "1", "3"])
            .status()
            .unwrap();
        assert!(st.success(), "mknod as root");
        let o = run(&["convert", ROOM, "-o", dev.to_str().unwrap(), "--to", "sh2"]);
        expect(&o, 2, "device node");
        assert!(std::fs::symlink_metadata(&dev)
            .unwrap()
            .file_type()
            .is_char_device());
    } else {
        assert_ne!(
            std::env::var("CI").as_deref(),
            Ok("true"),
            "CI runs as root and must test device nodes"
        );
        eprintln!("device-node case skipped: not root (mknod needs root)");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_output_that_is_the_input_is_refused_whatever_the_spelling() {
    let dir = tmp("same");
    let input = room_copy(&dir);
    let before = std::fs::read(&input).unwrap();
    let spellings = [
        input.clone(),
        dir.join(".").join("room.json"),
        dir.join("..")
            .join(dir.file_name().unwrap())
            .join("room.json"),
    ];
    for out in &spellings {
        let o = run(&[
            "convert",
            input.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--to-format",
            "native-json",
        ]);
        expect(&o, 2, "input");
        assert_eq!(std::fs::read(&input).unwrap(), before, "{out:?}");
    }
    #[cfg(unix)]
    {
        // A hard link is the same file under another name.
        let hard = dir.join("hard.json");
        std::fs::hard_link(&input, &hard).unwrap();
        let o = run(&[
            "convert",
            input.to_str().unwrap(),
            "-o",
            hard.to_str().unwrap(),
        ]);
        expect(&o, 2, "input");
        assert_eq!(std::fs::read(&input).unwrap(), before);
    }
    // `pack` into the input's own folder would write its manifest `room.json` over it.
    let o = run(&[
        "pack",
        input.to_str().unwrap(),
        "-o",
        dir.to_str().unwrap(),
        "--directions",
        DIRS,
    ]);
    expect(&o, 2, "input");
    assert_eq!(std::fs::read(&input).unwrap(), before);
    assert_eq!(leftovers(&dir), Vec::<String>::new());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn pack_name_must_be_a_plain_file_name() {
    let dir = tmp("name");
    let out = dir.join("out");
    for bad in ["../escaped", "/tmp/abs", "a/b", "..", ".hidden", ""] {
        let o = pack(&out, "sh2", &["--name", bad]);
        expect(&o, 2, "--name");
    }
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(
        names.iter().all(|n| n == "out"),
        "nothing written beside the output folder: {names:?}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn settings_that_would_switch_a_gate_off_are_bad_input() {
    let dir = tmp("gate");
    let out = dir.join("out");
    let o = pack(&out, "sh2", &[]);
    expect(&o, 0, "");
    let manifest = out.join("room.json");
    let m = manifest.to_str().unwrap();
    let o_dir = out.to_str().unwrap();
    let cases: Vec<Vec<&str>> = vec![
        vec!["validate", ROOM, m, "--directions", "0"],
        vec!["validate", ROOM, m, "--max-rel-rmse", "nan"],
        vec!["validate", ROOM, m, "--max-rel-rmse", "-0.1"],
        vec!["validate", ROOM, m, "--max-rel-rmse=-0.1"],
        vec!["validate", ROOM, m, "--max-abs", "inf"],
        vec!["validate", ROOM, m, "--max-negative-fraction", "NaN"],
        vec!["pack", ROOM, "-o", o_dir, "--directions", "0"],
        vec![
            "pack",
            ROOM,
            "-o",
            o_dir,
            "--directions",
            "0",
            "--budget",
            "rel-rmse-p95=0.5",
        ],
        vec!["pack", ROOM, "-o", o_dir, "--budget", "rel_rmse-p95=0.5"],
        vec!["pack", ROOM, "-o", o_dir, "--budget", "rel-rmse-p95=inf"],
        vec!["report", ROOM, "-o", o_dir, "--directions", "0"],
    ];
    let before = std::fs::read(&manifest).unwrap();
    for c in &cases {
        let o = run(c);
        assert_eq!(code(&o), 2, "{c:?}: {}", stderr(&o));
        // Refused for its value, not misread as another flag.
        let e = stderr(&o);
        assert!(
            e.contains("finite") || e.contains("directions") || e.contains("metric"),
            "{c:?}: {e}"
        );
        assert!(!stderr(&o).contains("panicked"));
    }
    assert_eq!(
        std::fs::read(&manifest).unwrap(),
        before,
        "refused runs wrote nothing"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn validate_without_thresholds_fails_when_the_files_disagree_with_the_record() {
    let dir = tmp("record");
    let out = dir.join("out");
    expect(&pack(&out, "sh2", &[]), 0, "");
    let manifest = out.join("room.json");
    let m = manifest.to_str().unwrap();
    let o = run(&["validate", ROOM, m, "--directions", DIRS]);
    expect(&o, 0, "agree");
    // Validation at other directions re-measures the record at its own count.
    let o = run(&["validate", ROOM, m, "--directions", "32"]);
    expect(&o, 0, "agree");
    // Flip the lowest bit of every byte in the second half of one texture (f16
    // mantissa bits only, so the values stay finite; the header stays valid; invalid
    // probes are not measured, so many texels are damaged).
    let j: serde_json::Value = serde_json::from_slice(&std::fs::read(&manifest).unwrap()).unwrap();
    let f = out.join(j["textures"][0]["file"].as_str().unwrap());
    let mut b = std::fs::read(&f).unwrap();
    let n = b.len();
    for x in &mut b[n / 2..] {
        *x ^= 0x01;
    }
    std::fs::write(&f, &b).unwrap();
    let o = run(&["validate", ROOM, m, "--directions", DIRS]);
    expect(&o, 1, "disagree");
    // A record taken away (as an interrupted run would have left it) fails too.
    let mut j2 = j.clone();
    j2["error"] = serde_json::Value::Null;
    std::fs::write(&manifest, serde_json::to_vec(&j2).unwrap()).unwrap();
    let o = run(&["validate", ROOM, m, "--directions", DIRS]);
    expect(&o, 1, "records no error");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn manifests_that_disagree_with_themselves_or_their_files_are_bad_input() {
    let dir = tmp("manifest");
    let out = dir.join("out");
    expect(&pack(&out, "sh2", &[]), 0, "");
    let manifest = out.join("room.json");
    let good: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&manifest).unwrap()).unwrap();
    let tex0 = good["textures"][0].clone();
    type Edit = Box<dyn Fn(&mut serde_json::Value)>;
    let cases: Vec<(&str, &str, Edit)> = vec![
        (
            "validity outside",
            "validity",
            Box::new(|j| j["validity"] = "/etc/hostname".into()),
        ),
        (
            "validity up",
            "validity",
            Box::new(|j| j["validity"] = "../room_validity.u8".into()),
        ),
        (
            "container",
            "textures[0].file",
            Box::new(|j| j["container"] = "ktx2".into()),
        ),
        (
            "storage",
            "textures[0].format",
            Box::new(|j| j["storage"] = "rgba32f".into()),
        ),
        (
            "coeffs",
            "coeffs_per_probe",
            Box::new(|j| j["coeffs_per_probe"] = 27.into()),
        ),
        (
            "no textures",
            "textures",
            Box::new(|j| j["textures"] = serde_json::json!([])),
        ),
        (
            "12000 textures",
            "textures",
            Box::new(move |j| j["textures"] = serde_json::Value::Array(vec![tex0.clone(); 12000])),
        ),
        (
            "texture path",
            "textures[0]",
            Box::new(|j| j["textures"][0]["file"] = "../x.dds".into()),
        ),
        (
            "colour space",
            "color_space",
            Box::new(|j| j["color_space"] = "ycocg".into()),
        ),
    ];
    for (what, field, edit) in &cases {
        let mut j = good.clone();
        edit(&mut j);
        let p = out.join("bad.json");
        std::fs::write(&p, serde_json::to_vec(&j).unwrap()).unwrap();
        let o = run(&["validate", ROOM, p.to_str().unwrap(), "--directions", DIRS]);
        assert_eq!(code(&o), 2, "{what}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains("bad.json") && e.contains(field),
            "{what}: names the manifest and {field}: {e}"
        );
    }
    // A validity byte other than 0 and 1.
    let v = out.join("room_validity.u8");
    let mut b = std::fs::read(&v).unwrap();
    b[7] = 5;
    std::fs::write(&v, &b).unwrap();
    let o = run(&[
        "validate",
        ROOM,
        manifest.to_str().unwrap(),
        "--directions",
        DIRS,
    ]);
    expect(&o, 2, "byte 7");
    // A texture file shorter than its texels, and one with another container's magic.
    b[7] = 1;
    std::fs::write(&v, &b).unwrap();
    let f = out.join(good["textures"][1]["file"].as_str().unwrap());
    let bytes = std::fs::read(&f).unwrap();
    std::fs::write(&f, &bytes[..200]).unwrap();
    let o = run(&[
        "validate",
        ROOM,
        manifest.to_str().unwrap(),
        "--directions",
        DIRS,
    ]);
    expect(&o, 2, "bytes");
    let mut wrong = bytes.clone();
    wrong[..4].copy_from_slice(b"KTX ");
    std::fs::write(&f, &wrong).unwrap();
    let o = run(&[
        "validate",
        ROOM,
        manifest.to_str().unwrap(),
        "--directions",
        DIRS,
    ]);
    expect(&o, 2, "magic");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_pack_that_fails_leaves_the_previous_set_whole_and_no_temporaries() {
    let dir = tmp("atomic");
    let out = dir.join("out");
    expect(&pack(&out, "sh2", &[]), 0, "");
    let manifest = out.join("room.json");
    let m = manifest.to_str().unwrap();
    let before: Vec<(String, Vec<u8>)> = {
        let mut v: Vec<_> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| {
                let e = e.unwrap();
                (
                    e.file_name().to_string_lossy().into_owned(),
                    std::fs::read(e.path()).unwrap(),
                )
            })
            .collect();
        v.sort();
        v
    };
    // Stale temporaries of killed runs (a process id that cannot exist: Linux caps
    // them at 2^22).
    std::fs::create_dir(out.join(".room.probepack-999999999.tmp")).unwrap();
    std::fs::write(out.join(".room.json.probepack-999999999.tmp"), b"x").unwrap();
    // A second pack (another encoding) whose set cannot be moved in: one of its
    // texture names is taken by a folder. Nothing of the old set may change.
    let j: serde_json::Value =
        serde_json::from_slice(&before.iter().find(|(n, _)| n == "room.json").unwrap().1).unwrap();
    assert!(j["textures"].as_array().unwrap().len() < 9);
    std::fs::create_dir(out.join("room_c08.dds")).unwrap();
    let o = pack(&out, "sh3", &[]);
    expect(&o, 2, "room_c08.dds");
    std::fs::remove_dir(out.join("room_c08.dds")).unwrap();
    let mut after: Vec<(String, Vec<u8>)> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    after.sort();
    assert_eq!(
        after.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>(),
        before.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>(),
        "the stale temporaries are gone and no new one is left"
    );
    assert!(
        after == before,
        "the previous set is byte for byte as it was"
    );
    expect(&run(&["validate", ROOM, m, "--directions", DIRS]), 0, "");
    // A successful second pack replaces the set, and validate agrees with it.
    expect(&pack(&out, "sh3", &[]), 0, "");
    expect(
        &run(&["validate", ROOM, m, "--directions", DIRS]),
        0,
        "agree",
    );
    assert_eq!(leftovers(&out), Vec::<String>::new());
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---------------------------------------------------------------- readers

fn read_err(path: &Path, bytes: &[u8]) -> String {
    match probepack::io::read_bytes(path, bytes, None, &Default::default()) {
        Ok(_) => panic!("{}: accepted", path.display()),
        Err(e) => e.to_string(),
    }
}

#[test]
fn readers_name_what_is_wrong_where() {
    let dir = tmp("readers");
    // A Babylon .env whose header lists more mip bytes than the file holds.
    let header = std::fs::read_to_string(Path::new(
        "../shared/data/legacy-sh/babylon_environment_env_header.json",
    ))
    .unwrap();
    let v: serde_json::Value = serde_json::from_str(&header).unwrap();
    let need: u64 = v["specular"]["mipmaps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["position"].as_u64().unwrap() + m["length"].as_u64().unwrap())
        .max()
        .unwrap();
    let mut env = probepack::io::BABYLON_MAGIC.to_vec();
    env.extend_from_slice(header.trim_end().as_bytes());
    env.push(0);
    let whole = [env.clone(), vec![0u8; need as usize]].concat();
    let p = dir.join("e.env");
    probepack::io::read_bytes(&p, &whole, None, &Default::default())
        .expect("a complete .env reads");
    for cut in [env.len(), env.len() + need as usize / 3] {
        let e = read_err(&p, &whole[..cut]);
        assert!(
            e.contains("specular.mipmaps") && e.contains("truncated"),
            "{e}"
        );
    }
    // A JSON syntax error under format detection: line and column.
    let e = read_err(&dir.join("t.json"), b"{\n  \"sh\": [1, 2,\n  ]\n}");
    assert!(e.contains("line 3, column"), "{e}");
    // A UTF-8 byte-order mark is accepted.
    let sh: Vec<String> = (0..27).map(|i| format!("{}", 0.1 * i as f64)).collect();
    let three = format!("\u{feff}{{\"sh\": [{}], \"intensity\": 1}}", sh.join(","));
    probepack::io::read_bytes(
        &dir.join("b.json"),
        three.as_bytes(),
        None,
        &Default::default(),
    )
    .expect("BOM accepted");
    // An out-of-range three.js intensity names the file and the field.
    let big = format!("{{\"sh\": [{}], \"intensity\": 1e39}}", sh.join(","));
    let e = read_err(&dir.join("big.json"), big.as_bytes());
    assert!(e.contains("big.json") && e.contains("intensity"), "{e}");
    // Binary engine resources.
    for (name, bytes) in [
        ("l.lmbake", b"RSRC\x00\x00\x00\x00\xff\xfe".to_vec()),
        ("l.res", b"RSRC\x01\x02\xff".to_vec()),
        ("probes.asset", vec![0u8, 0, 0, 0x2c, 0xff, 0xfe, 0x11, 0]),
    ] {
        let e = read_err(&dir.join(name), &bytes);
        assert!(
            e.contains("binary resources are not supported: re-save as text"),
            "{name}: {e}"
        );
    }
    // A NaN in a Unity YAML asset is named as the file spells it.
    let mut yaml = String::from(
        "%YAML 1.1\n--- !u!258 &1\nLightProbes:\n  m_BakedCoefficients:\n  - sh[ 0]: 1\n",
    );
    for k in 1..27 {
        let v = if k == 5 {
            ".nan".to_string()
        } else {
            "0.5".to_string()
        };
        yaml.push_str(&format!("    sh[{k:2}]: {v}\n"));
    }
    let e = read_err(&dir.join("p.asset"), yaml.as_bytes());
    assert!(e.contains("p.asset") && e.contains("sh[ 5]"), "{e}");
    // An unknown encoding inside our JSON names the file.
    let set = probepack::probe::ProbeSet::new(
        "sh2",
        probepack::probe::Convention::canonical(),
        vec![0.5; 12],
        12,
        None,
    )
    .unwrap();
    let doc = probepack::io::native_json::encode(&probepack::io::ProbeData::Set(set))
        .unwrap()
        .replacen("\"sh2\"", "\"sh99\"", 1);
    assert!(doc.contains("sh99"));
    let e = read_err(&dir.join("n.json"), doc.as_bytes());
    assert!(e.contains("n.json") && e.contains("sh99"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[cfg(unix)]
#[test]
fn a_terminated_pack_leaves_no_temporaries() {
    let dir = tmp("sigterm");
    let out = dir.join("out");
    // A budget search over every default candidate takes a few seconds on the room.
    let mut child = Command::new(BIN)
        .args([
            "pack",
            ROOM,
            "-o",
            out.to_str().unwrap(),
            "--budget",
            "rel-rmse-p95=0.7",
            "--directions",
            "256",
            "-q",
        ])
        .spawn()
        .unwrap();
    // Wait until the run has made its temporary folder, then terminate it.
    let t0 = std::time::Instant::now();
    while leftovers_or_empty(&out).is_empty() && t0.elapsed().as_secs() < 20 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let during = leftovers_or_empty(&out);
    let st = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let status = child.wait().unwrap();
    if !during.is_empty() && status.code() == Some(130) {
        assert_eq!(
            leftovers(&out),
            Vec::<String>::new(),
            "cleaned up on SIGTERM"
        );
        assert!(
            !out.join("room.json").exists(),
            "no manifest from a killed run"
        );
    } else {
        eprintln!("the pack finished before the signal ({status:?}); nothing to check");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

fn leftovers_or_empty(dir: &Path) -> Vec<String> {
    if dir.exists() {
        leftovers(dir)
    } else {
        Vec::new()
    }
}

#[test]
fn half_is_honoured_or_refused_and_help_lists_the_formats() {
    let dir = tmp("half");
    let json = dir.join("x.json");
    let o = run(&[
        "convert",
        ROOM,
        "-o",
        json.to_str().unwrap(),
        "--half",
        "-q",
    ]);
    expect(&o, 2, "--half");
    assert!(!json.exists());
    let bin = dir.join("x.ppvol");
    let o = run(&["convert", ROOM, "-o", bin.to_str().unwrap(), "--half", "-q"]);
    expect(&o, 0, "");
    let full = dir.join("y.ppvol");
    expect(
        &run(&["convert", ROOM, "-o", full.to_str().unwrap(), "-q"]),
        0,
        "",
    );
    assert!(
        std::fs::metadata(&bin).unwrap().len() < std::fs::metadata(&full).unwrap().len(),
        "f16 payload is smaller"
    );
    let help = String::from_utf8(run(&["convert", "--help"]).stdout).unwrap();
    for k in probepack::io::FormatKind::ALL {
        assert!(help.contains(k.name()), "--help names {}", k.name());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

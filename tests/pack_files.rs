//! `pack` and `validate` end to end on the bundled room volume: files are written,
//! decoded from disk, and the recorded error is the error of the files.

use probepack::bc1::Transfer;
use probepack::metrics::Metric;
use probepack::pack::pipeline::{pack_file, PackFileOptions};
use probepack::pack::{Profile, Storage};
use probepack::validate::{validate, Thresholds};
use std::path::{Path, PathBuf};

const ROOM: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/room/room.json");
/// Fewer directions than the CLI default keep the debug-profile test quick; the
/// metrics are solid-angle weighted so the mean barely depends on it.
const DIRS: usize = 512;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("probepack-packfiles-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn opts(encoding: &str, storage: Storage, container: &str) -> PackFileOptions {
    PackFileOptions {
        container: container.parse().unwrap(),
        directions: DIRS,
        ..PackFileOptions::new(encoding.parse().unwrap(), storage, Profile::Fast)
    }
}

#[test]
fn float_packing_adds_no_error_and_validate_agrees() {
    let dir = tmp("f32");
    let (path, m) = pack_file(
        Path::new(ROOM),
        &dir,
        "room",
        &opts("ad-rbf", Storage::Rgba32f, "dds"),
        &|_| {},
    )
    .unwrap();
    assert_eq!(m.textures.len(), 12);
    assert_eq!(m.dims, [18, 10, 18]);
    let e = m.error.clone().unwrap();
    // f32 textures hold the converted coefficients exactly.
    assert_eq!(e.compression.rmse.max, 0.0);
    assert_eq!(e.total.rel_rmse.mean, e.conversion.rel_rmse.mean);
    assert_eq!(e.total.probes, 2016, "invalid probes are not measured");
    // sh3 -> ad-rbf loses what RBF cannot hold of SH3: a few percent, not nothing.
    assert!(
        e.conversion.rel_rmse.mean > 1e-3 && e.conversion.rel_rmse.mean < 0.2,
        "{:?}",
        e.conversion.rel_rmse
    );
    let t = Thresholds::max(Metric::RelRmse, e.total.rel_rmse.mean * 1.001);
    let v = validate(Path::new(ROOM), None, &Default::default(), &path, &t, DIRS).unwrap();
    assert!(v.pass, "{:?}", v.checks);
    assert_eq!(v.error, e, "validate recomputes exactly what pack recorded");
    let t = Thresholds {
        per_probe: true,
        ..Thresholds::max(Metric::RelRmse, e.total.rel_rmse.mean * 0.5)
    };
    let v = validate(Path::new(ROOM), None, &Default::default(), &path, &t, DIRS).unwrap();
    assert!(!v.pass);
    assert!(v.checks[0].failing_count > 0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bc6h_ktx2_packing_records_the_error_of_the_files() {
    let dir = tmp("bc6h");
    let (path, m) = pack_file(
        Path::new(ROOM),
        &dir,
        "room",
        &opts("ad-ycocg", Storage::Bc6hSigned, "ktx2"),
        &|_| {},
    )
    .unwrap();
    assert_eq!(m.textures.len(), 24);
    for t in &m.textures {
        assert!(dir.join(t.file.as_ref().unwrap()).exists(), "{:?}", t.file);
    }
    let e = m.error.unwrap();
    assert!(e.compression.rmse.mean > 0.0, "BC6H is lossy");
    // Damage one texture: validate must fail with an error naming it, not panic.
    let victim = dir.join(m.textures[3].file.as_ref().unwrap());
    let bytes = std::fs::read(&victim).unwrap();
    std::fs::write(&victim, &bytes[..bytes.len() / 2]).unwrap();
    let err = validate(
        Path::new(ROOM),
        None,
        &Default::default(),
        &path,
        &Thresholds::default(),
        DIRS,
    )
    .unwrap_err();
    assert!(
        err.to_string()
            .contains(m.textures[3].file.as_ref().unwrap()),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_manifest_that_does_not_match_its_input_is_rejected() {
    let dir = tmp("mismatch");
    let (path, _) = pack_file(
        Path::new(ROOM),
        &dir,
        "room",
        &opts("sh2", Storage::Rgba16f, "dds"),
        &|_| {},
    )
    .unwrap();
    let text = std::fs::read_to_string(&path).unwrap().replacen(
        "\"dims\": [\n    18,",
        "\"dims\": [\n    17,",
        1,
    );
    std::fs::write(&path, text).unwrap();
    let err = validate(
        Path::new(ROOM),
        None,
        &Default::default(),
        &path,
        &Thresholds::default(),
        DIRS,
    )
    .unwrap_err();
    assert!(err.to_string().contains("room.json"), "{err}");
    let text = std::fs::read_to_string(&path).unwrap().replacen(
        "\"encoding\"",
        "\"unknown_key\": 1, \"encoding\"",
        1,
    );
    std::fs::write(&path, text).unwrap();
    let err = probepack::pack::manifest::Manifest::read(&path).unwrap_err();
    assert!(err.to_string().contains("unknown_key"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bc1_packing_with_sqrt_transfer_round_trips_through_files() {
    let dir = tmp("bc1");
    let mut o = opts("ambient-cube", Storage::Bc1, "dds");
    o.pack.bc1_transfer = Transfer::Sqrt;
    let (_, m) = pack_file(Path::new(ROOM), &dir, "room", &o, &|_| {}).unwrap();
    assert!(m.textures.iter().all(|t| t.transfer == "sqrt"));
    let e = m.error.unwrap();
    // 8-bit storage: compression error well under the conversion error of AC.
    assert!(
        e.compression.rel_rmse.mean < e.conversion.rel_rmse.mean,
        "{:?} vs {:?}",
        e.compression.rel_rmse,
        e.conversion.rel_rmse
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn nonnegative_lobes_need_no_bias_and_other_encodings_are_refused() {
    let pack = |name: &str, o: &PackFileOptions| {
        pack_file(Path::new(ROOM), &tmp(name), "room", o, &|_| {})
    };
    let ls = opts("ad-rbf", Storage::R11g11b10f, "ktx2");
    let nn = PackFileOptions {
        nonnegative: true,
        ..ls.clone()
    };
    let (_, m_ls) = pack("ls", &ls).unwrap();
    let (_, m_nn) = pack("nn", &nn).unwrap();
    // The room's least-squares lobes go negative: every texture needs a bias; the
    // non-negative fit needs none, and stores with less compression error.
    assert!(m_ls.stats.textures_biased > 0);
    assert_eq!(m_nn.stats.textures_biased, 0);
    assert!(m_nn.textures.iter().all(|t| t.bias == [0.0; 3]));
    let (e_ls, e_nn) = (m_ls.error.unwrap(), m_nn.error.unwrap());
    assert!(e_nn.compression.rel_rmse.mean < e_ls.compression.rel_rmse.mean);
    // The constraint costs conversion error (least squares is the optimum).
    assert!(e_nn.conversion.rel_rmse.mean > e_ls.conversion.rel_rmse.mean);
    // SH has no non-negative fit: an error naming the flag, nothing written.
    let dir = tmp("nn-sh3");
    let e = pack_file(
        Path::new(ROOM),
        &dir,
        "room",
        &PackFileOptions {
            nonnegative: true,
            ..opts("sh3", Storage::Rgba16f, "dds")
        },
        &|_| {},
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("--nonnegative") && e.contains("sh3"), "{e}");
    assert!(!dir.join("room.json").exists());
    for d in ["ls", "nn", "nn-sh3"] {
        let _ = std::fs::remove_dir_all(tmp(d));
    }
}

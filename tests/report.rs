//! `report` on a small volume and on an HDR map: candidates, errors, Pareto fronts,
//! every output file.

use probepack::encoding::{Converter, Encoding};
use probepack::pack::Storage;
use probepack::report::{run, write_outputs, Input, ReportOptions};

fn small_volume() -> Input {
    let sh3 = Encoding::from_name("sh3").unwrap();
    let dims = [6, 4, 3];
    let n = 72;
    let coeffs: Vec<f32> = (0..n * 27)
        .map(|i| {
            let (p, k) = (i / 27, (i % 27) / 3);
            if k == 0 {
                1.5 + 0.3 * (p as f32 * 0.4).sin()
            } else {
                0.2 * ((p * 7 + i) as f32 * 0.3).cos()
            }
        })
        .collect();
    let mut valid = vec![true; n];
    valid[5] = false;
    Input::Probes {
        encoding: sh3,
        coeffs,
        dims,
        valid: Some(valid),
        convention: probepack::probe::Convention::canonical(),
    }
}

fn opts() -> ReportOptions {
    ReportOptions {
        encodings: ["sh3", "ad-rbf", "sh2"]
            .map(|n| Encoding::from_name(n).unwrap())
            .to_vec(),
        storages: vec![Storage::Rgba32f, Storage::Bc6hSigned, Storage::Bc1],
        directions: 256,
        lookup_samples: 20_000,
        peers: Vec::new(),
        normalised: Vec::new(),
        ..Default::default()
    }
}

#[test]
fn report_measures_the_engine_peers_next_to_the_storages() {
    use probepack::report::Peer;
    let o = ReportOptions {
        peers: Peer::ALL.to_vec(),
        ..opts()
    };
    let r = run(&small_volume(), "small", &o).unwrap();
    // 3 encodings × 3 storages, plus APV L1 on sh2, APV L2 and VLM on sh3.
    assert_eq!(r.candidates.len(), 9 + 3);
    let find = |e: &str, s: &str| {
        r.candidates
            .iter()
            .find(|c| c.encoding == e && c.storage == s)
            .unwrap_or_else(|| panic!("{e} {s}"))
    };
    for (enc, peer, bytes) in [
        ("sh2", "unity-apv-l1", 16.0),
        ("sh3", "unity-apv-l2", 32.0),
        ("sh3", "unreal-vlm", 28.0),
    ] {
        let p = find(enc, peer);
        assert_eq!(p.bytes_per_probe, bytes);
        assert_eq!(p.profile, None);
        // 8-bit normalised terms: a real but small loss, below BC1's at this size.
        let bc1 = find(enc, "bc1");
        assert!(p.compression.rel_rmse.mean > 0.0, "{peer}");
        assert!(
            p.compression.rel_rmse.mean < bc1.compression.rel_rmse.mean,
            "{peer}: {} vs bc1 {}",
            p.compression.rel_rmse.mean,
            bc1.compression.rel_rmse.mean
        );
        // The same conversion as the encoding's other candidates.
        assert_eq!(p.conversion, find(enc, "rgba32f").conversion);
    }
}

#[test]
fn report_measures_every_candidate_and_marks_the_fronts() {
    let r = run(&small_volume(), "small", &opts()).unwrap();
    assert_eq!(r.candidates.len(), 9);
    assert_eq!(r.probes, 71, "the invalid probe is not measured");
    for c in &r.candidates {
        if c.encoding == "sh3" {
            assert_eq!(c.conversion.rel_rmse.max, 0.0, "sh3 -> sh3 is exact");
        }
        if c.storage == "rgba32f" {
            assert_eq!(c.compression.rmse.max, 0.0);
            assert_eq!(c.total, c.conversion);
        } else {
            assert!(c.compression.rmse.mean > 0.0);
        }
        assert!(c.lookup_ns > 0.0 && c.bytes_per_probe > 0.0);
    }
    // Brute-force Pareto check.
    for (i, a) in r.candidates.iter().enumerate() {
        let dominated = r.candidates.iter().enumerate().any(|(j, b)| {
            j != i
                && b.total.rel_rmse.mean <= a.total.rel_rmse.mean
                && b.bytes_per_probe <= a.bytes_per_probe
                && (b.total.rel_rmse.mean < a.total.rel_rmse.mean
                    || b.bytes_per_probe < a.bytes_per_probe)
        });
        assert_eq!(a.pareto_bytes, !dominated, "{} {}", a.encoding, a.storage);
    }
    // sh3 float is exact, so it is on both fronts unless something is as exact and cheaper.
    assert!(r.candidates.iter().any(|c| c.pareto_lookup));
    let dir = std::env::temp_dir().join(format!("probepack-report-{}", std::process::id()));
    let files = write_outputs(&dir, &r).unwrap();
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("report.json")).unwrap()).unwrap();
    assert_eq!(json["candidates"].as_array().unwrap().len(), 9);
    let csv = std::fs::read_to_string(dir.join("report.csv")).unwrap();
    assert_eq!(csv.lines().count(), 10);
    let svg = std::fs::read_to_string(dir.join("pareto.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("circle"));
    assert!(files
        .iter()
        .any(|f| f.to_string_lossy().ends_with("_error.png")));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn report_on_an_hdr_map_measures_against_ground_truth() {
    let p = format!(
        "{}/../shared/data/probes/pisa.hdr",
        env!("CARGO_MANIFEST_DIR")
    );
    let (map, _) = probepack::envmap::EnvMap::read(
        std::path::Path::new(&p),
        probepack::envmap::NonFinitePolicy::Reject,
    )
    .unwrap();
    let mut o = opts();
    o.encodings = vec!["sh3".parse().unwrap(), "ad-rgb".parse().unwrap()];
    o.storages = vec![Storage::Rgba32f];
    let r = run(&Input::EnvMap(Box::new(map)), "pisa.hdr", &o).unwrap();
    assert_eq!(r.input_kind, "envmap");
    let sh3 = &r.candidates[0];
    let rgb = &r.candidates[1];
    // Fitted to the exact irradiance: a few percent, Bézier better than SH3.
    assert!(sh3.conversion.rel_rmse.mean > 0.005 && sh3.conversion.rel_rmse.mean < 0.05);
    assert!(rgb.conversion.rel_rmse.mean < sh3.conversion.rel_rmse.mean);
    let _ = Converter::new(
        &Encoding::from_name("sh3").unwrap(),
        &Encoding::from_name("ad-rgb").unwrap(),
    );
}

#[test]
fn report_measures_each_profile_and_the_signal_pack_stores() {
    use probepack::report::Profile;
    use probepack::signal::StoredSignal;
    let mut o = opts();
    o.storages = vec![Storage::Rgba16f, Storage::Bc6h];
    o.profiles = vec![
        "fast".parse::<Profile>().unwrap(),
        "default".parse::<Profile>().unwrap(),
    ];
    let r = run(&small_volume(), "small", &o).unwrap();
    // Per encoding: rgba16f once (no profile), bc6h once per profile.
    assert_eq!(r.candidates.len(), 3 * 3);
    for c in &r.candidates {
        let want_signal = if c.encoding == "ad-rbf" {
            "irradiance"
        } else {
            "radiance"
        };
        assert_eq!(
            c.signal, want_signal,
            "{} keeps what pack stores",
            c.encoding
        );
        match c.storage.as_str() {
            "rgba16f" => assert_eq!(c.profile, None),
            _ => assert!(c.profile.is_some()),
        }
    }
    for e in ["sh3", "ad-rbf", "sh2"] {
        let bc = |p: &str| {
            r.candidates
                .iter()
                .find(|c| c.encoding == e && c.profile.as_deref() == Some(p))
                .unwrap()
                .compression
                .rel_rmse
                .mean
        };
        // Default searches what Fast searches and more, by the same measure.
        assert!(
            bc("default") <= bc("fast"),
            "{e}: {} vs {}",
            bc("default"),
            bc("fast")
        );
    }
    // The report's default profile is pack's.
    assert_eq!(ReportOptions::default().profiles, vec![Profile::Default]);
    // An explicit signal applies to every candidate; SH3 stays exact in irradiance.
    o.signal = Some(StoredSignal::Irradiance);
    o.storages = vec![Storage::Rgba32f];
    let r = run(&small_volume(), "small", &o).unwrap();
    assert!(r.candidates.iter().all(|c| c.signal == "irradiance"));
    assert_eq!(r.candidates[0].conversion.rel_rmse.max, 0.0);
    o.profiles.clear();
    assert!(run(&small_volume(), "small", &o).is_err());
}

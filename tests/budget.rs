//! Error-budgeted packing and leave-outs on constructed scenes and the room volume:
//! each shows the saving and that the budget holds when the written files are decoded.

use probepack::budget::Budget;
use probepack::encoding::Encoding;
use probepack::io::{self, FormatKind, ProbeData};
use probepack::pack::pipeline::{pack_file, PackFileOptions};
use probepack::pack::{PackOptions, Storage};
use probepack::probe::{AxisOrder, Convention, ProbeSet, ProbeVolume};
use std::path::{Path, PathBuf};

const DIRS: usize = 256;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("probepack-budget-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// An SH3 volume written in our binary format; `f(x, y, z, k, c)` gives coefficient k of
/// channel c.
fn scene(
    dir: &Path,
    dims: [u32; 3],
    valid: impl Fn(u32, u32, u32) -> bool,
    f: impl Fn(u32, u32, u32, usize, usize) -> f32,
) -> PathBuf {
    let mut coeffs = Vec::new();
    let mut v = Vec::new();
    for z in 0..dims[2] {
        for y in 0..dims[1] {
            for x in 0..dims[0] {
                let ok = valid(x, y, z);
                v.push(ok);
                for k in 0..9 {
                    for c in 0..3 {
                        coeffs.push(if ok { f(x, y, z, k, c) } else { 0.0 });
                    }
                }
            }
        }
    }
    let set = ProbeSet::new("sh3", Convention::canonical(), coeffs, 27, None).unwrap();
    let vol = ProbeVolume::new(
        set,
        dims,
        [0.0; 3],
        [1.0; 3],
        AxisOrder::Xyz,
        v,
        Path::new("<test>"),
    )
    .unwrap();
    let p = dir.join("scene.ppvol");
    io::write(
        &p,
        FormatKind::NativeBin,
        &ProbeData::Volume(vol),
        &Default::default(),
    )
    .unwrap();
    p
}

fn opts(budget: Option<&str>, encoding: &str, storage: Storage) -> PackFileOptions {
    let candidates = ["sh2", "sh3", "ambient-cube", "ad-rbf", "ad-linear"]
        .iter()
        .flat_map(|e| {
            [Storage::Bc6h, Storage::Rgba16f, Storage::Rgba32f].map(|s| (e.to_string(), s))
        })
        .collect();
    PackFileOptions {
        from: None,
        read: Default::default(),
        encoding: encoding.into(),
        pack: PackOptions {
            storage,
            bc6h_profile: probepack::bc6h::Bc6hProfile::Fast,
            ..Default::default()
        },
        container: "dds".into(),
        profile_name: "fast".into(),
        directions: DIRS,
        budget: budget.map(|b| Budget::parse(b).unwrap()),
        candidates,
    }
}

/// A smooth sky-like SH3 signal: positive DC, band 1 and 2 varying across the volume.
fn smooth(x: u32, y: u32, z: u32, k: usize) -> f32 {
    let t = (x as f32 * 0.3 + y as f32 * 0.2 + z as f32 * 0.1).sin();
    match k {
        0 => 2.0 + 0.5 * t,
        1..=3 => 0.4 * t * (k as f32 * 0.7).cos(),
        _ => 0.1 * t * (k as f32).sin(),
    }
}

#[test]
fn a_grey_scene_is_stored_as_one_channel() {
    let dir = tmp("grey");
    let input = scene(
        &dir,
        [6, 4, 4],
        |_, _, _| true,
        |x, y, z, k, _| smooth(x, y, z, k),
    );
    let (_, m) = pack_file(
        &input,
        &dir.join("out"),
        "grey",
        &opts(None, "sh3", Storage::Rgba32f),
        &|_| {},
    )
    .unwrap();
    let lo = m.left_out.unwrap();
    assert_eq!(lo.single_chroma, Some([1.0, 1.0, 1.0]));
    assert_eq!(
        m.textures.len(),
        3,
        "9 grey coefficients in 3 textures instead of 9"
    );
    assert_eq!(lo.textures_saved_by_chroma, 6);
    assert_eq!(lo.bytes_per_probe, 3.0 * 16.0);
    // The saving costs nothing: f32 storage of a grey signal stays exact to rounding.
    let e = m.error.unwrap();
    assert!(e.total.rel_rmse.max < 1e-6, "{:?}", e.total.rel_rmse);
}

#[test]
fn a_tinted_scene_keeps_its_colour() {
    let dir = tmp("tint");
    let tint = [1.0f32, 0.6, 0.3];
    let input = scene(
        &dir,
        [4, 4, 2],
        |_, _, _| true,
        |x, y, z, k, c| smooth(x, y, z, k) * tint[c],
    );
    let (path, m) = pack_file(
        &input,
        &dir.join("out"),
        "tint",
        &opts(None, "sh3", Storage::Rgba16f),
        &|_| {},
    )
    .unwrap();
    let ch = m.left_out.unwrap().single_chroma.unwrap();
    for c in 0..3 {
        assert!((ch[c] - tint[c]).abs() < 1e-6);
    }
    let (_, decoded, _) = probepack::pack::manifest::read_packed(&path).unwrap();
    // rgb = scalar * chroma: the decoded probe has the tint.
    assert!(
        (decoded[1] / decoded[0] - 0.6).abs() < 1e-3
            && (decoded[2] / decoded[0] - 0.3).abs() < 1e-3
    );
}

#[test]
fn textures_nothing_references_are_left_out() {
    // A scene without band 2 (a dark-detail scene): the five band-2 textures are all
    // zero and are not written.
    let dir = tmp("band2");
    let input = scene(
        &dir,
        [4, 4, 4],
        |_, _, _| true,
        |x, y, z, k, c| {
            if k >= 4 {
                0.0
            } else {
                smooth(x, y, z, k) * (1.0 + 0.1 * c as f32)
                    + if c == 1 { 0.05 * (x as f32).cos() } else { 0.0 }
            }
        },
    );
    let (_, m) = pack_file(
        &input,
        &dir.join("out"),
        "b2",
        &opts(None, "sh3", Storage::Bc6h),
        &|_| {},
    )
    .unwrap();
    let lo = m.left_out.unwrap();
    assert_eq!(lo.single_chroma, None);
    assert_eq!(lo.constant_textures, 5);
    assert_eq!(m.textures.iter().filter(|t| t.file.is_none()).count(), 5);
    assert_eq!(lo.bytes_per_probe, 4.0);
    assert_eq!(lo.full_bytes_per_probe, 9.0);
}

#[test]
fn invalid_probes_inside_walls_are_filled_from_their_neighbours() {
    let dir = tmp("walls");
    // A wall at x = 3 of an 8-wide volume: probes there are invalid and stored as 0.
    let input = scene(
        &dir,
        [8, 2, 2],
        |x, _, _| x != 3,
        |_, _, _, k, c| if k == 0 { 1.0 + c as f32 } else { 0.0 },
    );
    let (path, m) = pack_file(
        &input,
        &dir.join("out"),
        "walls",
        &opts(None, "sh3", Storage::Rgba32f),
        &|_| {},
    )
    .unwrap();
    assert_eq!(m.left_out.unwrap().invalid_probes_filled, 4);
    let (_, decoded, valid) = probepack::pack::manifest::read_packed(&path).unwrap();
    let valid = valid.unwrap();
    assert_eq!(valid.iter().filter(|v| !**v).count(), 4);
    // The filled probe holds its neighbours' value, not the zeros of the input: a
    // trilinear lookup between x = 2 and x = 3 no longer darkens towards the wall.
    let idx = 3; // (3, 0, 0)
    assert_eq!(
        &decoded[idx * 27..idx * 27 + 3],
        &decoded[2 * 27..2 * 27 + 3]
    );
    assert!(decoded[idx * 27] > 0.9);
}

#[test]
fn the_budget_picks_the_cheapest_candidate_that_meets_it_on_the_files() {
    let dir = tmp("mixed");
    let input = scene(
        &dir,
        [8, 4, 4],
        |x, y, _| !(x == 0 && y == 0),
        |x, y, z, k, c| {
            smooth(x, y, z, k) * [1.0, 0.8, 0.5][c]
                + if c == 1 { 0.05 * (x as f32).cos() } else { 0.0 }
        },
    );
    let budget = "rel-rmse-p95=0.01";
    let (_, m) = pack_file(
        &input,
        &dir.join("out"),
        "mixed",
        &opts(Some(budget), "sh3", Storage::Bc6h),
        &|_| {},
    )
    .unwrap();
    let rec = m.budget.clone().unwrap();
    let chosen = &rec.tried[rec.chosen];
    assert!(chosen.met);
    // Every candidate tried before the choice was at most as cheap and missed the budget.
    for t in &rec.tried[..rec.chosen] {
        assert!(
            !t.met && t.bytes_per_probe <= chosen.bytes_per_probe + 1e-9,
            "{t:?}"
        );
    }
    assert_eq!(m.encoding, chosen.encoding);
    assert_eq!(m.storage, chosen.storage);
    // The packed files meet the budget when decoded (the manifest error is measured
    // from the files).
    let b = Budget::parse(budget).unwrap();
    assert!(b.met(&m.error.unwrap().total));
}

#[test]
fn the_room_volume_under_a_budget() {
    let dir = tmp("room");
    let room = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/fixtures/room/room.json"
    ));
    let budget = "rel-rmse-p95=0.02";
    let (_, m) = pack_file(
        room,
        &dir,
        "room",
        &opts(Some(budget), "sh3", Storage::Bc6h),
        &|_| {},
    )
    .unwrap();
    let lo = m.left_out.clone().unwrap();
    assert_eq!(lo.invalid_probes_filled, 3240 - 2016);
    let b = Budget::parse(budget).unwrap();
    let e = m.error.unwrap();
    assert!(b.met(&e.total), "{:?}", e.total.rel_rmse);
    let rec = m.budget.unwrap();
    let full_sh3_f32 = 9.0 * 16.0;
    assert!(
        rec.tried[rec.chosen].bytes_per_probe < full_sh3_f32,
        "saved against float SH3"
    );
    let _ = Encoding::from_name(&m.encoding).unwrap();
}

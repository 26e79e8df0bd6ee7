//! Error-budgeted packing and leave-outs on constructed scenes and the room volume:
//! each shows the saving and that the budget holds when the written files are decoded.

mod common;

use probepack::budget::Budget;
use probepack::encoding::Encoding;
use probepack::io;
use probepack::pack::pipeline::{pack_file, PackFileOptions};
use probepack::pack::{Profile, Storage};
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
    common::write_sh3_volume(dir, dims, coeffs, v)
}

fn opts(budget: Option<&str>, encoding: &str, storage: Storage) -> PackFileOptions {
    let candidates = ["sh2", "sh3", "ambient-cube", "ad-rbf", "ad-linear"]
        .iter()
        .flat_map(|e| {
            [Storage::Bc6h, Storage::Rgba16f, Storage::Rgba32f].map(|s| (e.parse().unwrap(), s))
        })
        .collect();
    PackFileOptions {
        directions: DIRS,
        budget: budget.map(|b| Budget::parse(b).unwrap()),
        candidates,
        ..PackFileOptions::new(encoding.parse().unwrap(), storage, Profile::Fast)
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

/// `opts` for a per-brick search of side `size` among `cands`.
fn brick_opts(budget: &str, size: u32, cands: &[(&str, Storage)]) -> PackFileOptions {
    PackFileOptions {
        per_brick: Some(size),
        candidates: cands
            .iter()
            .map(|(e, s)| (e.parse().unwrap(), *s))
            .collect(),
        ..opts(Some(budget), "sh3", Storage::Bc6h)
    }
}

/// Re-measures a packed volume from its files with `validate` (an independent reader
/// of the same files) and returns its total error.
fn validated(input: &Path, manifest: &Path) -> probepack::metrics::Summary {
    let v = probepack::validate::validate(
        input,
        None,
        &Default::default(),
        manifest,
        &Default::default(),
        DIRS,
    )
    .unwrap();
    v.error.total
}

/// A scene black (nothing lit there) for x ≤ 12 and lit beyond.
fn dark_half(x: u32, y: u32, z: u32, k: usize, c: usize) -> f32 {
    if x <= 12 {
        0.0
    } else {
        smooth(x, y, z, k) * [1.0, 0.8, 0.5][c]
    }
}

#[test]
fn per_brick_dark_regions_are_constant_bricks_and_the_budget_holds() {
    let dir = tmp("bricks-dark");
    let input = scene(&dir, [16, 4, 4], |_, _, _| true, dark_half);
    let budget = "rel-rmse-p95=0.02";
    let cands = [
        ("ambient-cube", Storage::Rgba16f),
        ("sh3", Storage::Bc6h),
        ("sh3", Storage::Rgba16f),
        ("sh3", Storage::Rgba32f),
    ];
    let (path, m) = pack_file(
        &input,
        &dir.join("out"),
        "dark",
        &brick_opts(budget, 4, &cands),
        &|_| {},
    )
    .unwrap();
    let b = m.bricks.clone().unwrap();
    // x: 15 cells / 3 = 5 bricks (starting at x = 0, 3, 6, 9, 12); y, z: 1 each. The
    // bricks from x = 0, 3, 6 and 9 lie in the dark (x ≤ 12): constant, exactly zero.
    assert_eq!(b.grid, [5, 1, 1]);
    assert_eq!(b.constant_bricks, 4, "{:?}", b.choices);
    for e in &b.bricks[..4] {
        assert!(e.constant.as_ref().unwrap().iter().all(|&v| v == 0.0));
    }
    assert_eq!(m.left_out.as_ref().unwrap().constant_bricks, 4);
    let textured: usize = b
        .choices
        .iter()
        .filter(|c| c.storage != "constant")
        .map(|c| c.bricks)
        .sum();
    assert_eq!(textured, 1);
    // The saving: fewer bytes than the one choice for the whole volume.
    let per_volume = b.per_volume_bytes_per_probe.unwrap();
    assert!(
        b.bytes_per_probe < per_volume,
        "{} vs {per_volume}",
        b.bytes_per_probe
    );
    // The budget holds on the files, measured by validate.
    let total = validated(&input, &path);
    assert!(Budget::parse(budget).unwrap().met(&total), "{total:?}");
    assert_eq!(total, m.error.unwrap().total);
}

#[test]
fn per_brick_stores_every_probe_copy_where_the_manifest_says() {
    // Float storage only: every stored copy of a probe (its owner's and the shared
    // boundary copies of neighbouring bricks) must hold the probe's own coefficients.
    // Black for x < 10 (constant bricks), so per brick needs fewer bytes than one
    // float choice for the volume and is written.
    let dir = tmp("bricks-layout");
    let dims = [11, 7, 5];
    let input = scene(
        &dir,
        dims,
        |_, _, _| true,
        |x, y, z, k, c| {
            if x < 10 {
                0.0
            } else {
                smooth(x, y, z, k) + 0.01 * (x * 7 + y * 3 + z + c as u32) as f32
            }
        },
    );
    let (path, m) = pack_file(
        &input,
        &dir.join("out"),
        "layout",
        &brick_opts("rmse-max=1e-6", 4, &[("sh3", Storage::Rgba32f)]),
        &|_| {},
    )
    .unwrap();
    let b = m.bricks.unwrap();
    let grid = probepack::pack::bricks::BrickGrid::new(dims, 4).unwrap();
    assert_eq!(b.grid, grid.bricks);
    let data = io::read(&input, None, &Default::default()).unwrap().data;
    let coeffs = &data.set().coeffs;
    let g = &b.groups[0];
    let texs: Vec<_> = g
        .textures
        .iter()
        .map(|t| {
            let tex = probepack::container::read_texture(
                &path.parent().unwrap().join(t.file.as_ref().unwrap()),
            )
            .unwrap();
            assert_eq!([tex.width, tex.height, tex.shape.slices()], t.size);
            (t.slot.clone(), tex.to_f32().unwrap(), t.size)
        })
        .collect();
    let mut copies = 0;
    for (bi, e) in b.bricks.iter().enumerate() {
        let Some(a) = e.atlas else {
            assert!(e.constant.as_ref().unwrap().iter().all(|&v| v == 0.0));
            continue;
        };
        for (t, p) in grid.extent(bi) {
            let l = [t % 4, (t / 4) % 4, t / 16].map(|v| v as u32);
            for (slot, texels, size) in &texs {
                let [x, y, z] = [0, 1, 2].map(|k| a[k] + l[k]);
                let i = (x + size[0] * (y + size[1] * z)) as usize;
                for (c, ch) in slot.channels.iter().enumerate() {
                    if let Some(k) = ch {
                        assert_eq!(
                            texels[4 * i + c],
                            coeffs[p * 27 + k],
                            "brick {bi} probe {p}"
                        );
                    }
                }
            }
            copies += 1;
        }
    }
    // ⌈10/3⌉ × ⌈6/3⌉ × ⌈4/3⌉ = 4 × 2 × 2 bricks, the 4 from x = 9 lit; their shared
    // y and z boundaries make more copies than their 2 × 7 × 5 probes.
    assert_eq!(b.bricks.len(), 16);
    assert_eq!(b.constant_bricks, 12);
    assert!(copies > 2 * 7 * 5, "{copies}");
    assert_eq!(m.error.unwrap().total.rmse.max, 0.0);
}

#[test]
fn per_brick_mixed_scene_uses_several_encodings_and_saves_bytes() {
    // Dark on the left, a smooth sky in the middle that a cheap basis holds, and a
    // strongly directional (high-order) region on the right that needs SH3.
    let dir = tmp("bricks-mixed");
    let input = scene(
        &dir,
        [22, 4, 4],
        |x, y, _| !(x == 20 && y == 1),
        |x, y, z, k, c| {
            if x < 7 {
                0.0
            } else if x < 13 {
                if k == 0 {
                    1.0 + 0.01 * c as f32
                } else {
                    0.0
                }
            } else {
                smooth(x, y, z, k) * (1.0 + 2.0 * (k >= 4) as u32 as f32)
            }
        },
    );
    let budget = "rel-rmse-max=0.01";
    let cands = [
        ("ambient-cube", Storage::Rgba16f),
        ("sh2", Storage::Rgba16f),
        ("sh3", Storage::Rgba16f),
    ];
    let o = brick_opts(budget, 4, &cands);
    let (path, m) = pack_file(&input, &dir.join("out"), "mixed", &o, &|_| {}).unwrap();
    let b = m.bricks.clone().unwrap();
    let encs: std::collections::BTreeSet<_> = b
        .choices
        .iter()
        .map(|c| (c.encoding.as_str(), c.storage.as_str()))
        .collect();
    assert!(encs.len() >= 3, "{:?}", b.choices);
    // What each choice cost, recorded: within the budget on every brick.
    let limit = Budget::parse(budget).unwrap().limits[0].value;
    for c in &b.choices {
        assert!(c.worst[0] <= limit, "{c:?}");
    }
    assert!(b.constant_bricks >= 2);
    // One choice for the whole volume must be SH3 (the right region needs it).
    let per_volume = b.per_volume_bytes_per_probe.unwrap();
    assert_eq!(per_volume, 9.0 * 8.0);
    assert!(
        b.bytes_per_probe < per_volume,
        "{} vs {per_volume}",
        b.bytes_per_probe
    );
    let total = validated(&input, &path);
    assert!(Budget::parse(budget).unwrap().met(&total), "{total:?}");
    // Same bytes with one thread.
    let dir1 = dir.join("one-thread");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let (p1, _) = pool
        .install(|| pack_file(&input, &dir1, "mixed", &o, &|_| {}))
        .unwrap();
    let mut names: Vec<_> = std::fs::read_dir(path.parent().unwrap())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    names.sort();
    for n in names {
        let a = std::fs::read(path.parent().unwrap().join(&n)).unwrap();
        let b = std::fs::read(p1.parent().unwrap().join(&n)).unwrap();
        if n.to_string_lossy().ends_with(".json") {
            // the per-volume comparison record holds measured lookup times
            let strip = |v: &[u8]| {
                let mut j: serde_json::Value = serde_json::from_slice(v).unwrap();
                j["bricks"]["per_volume_bytes_per_probe"].take();
                j
            };
            assert_eq!(strip(&a), strip(&b), "{n:?}");
        } else {
            assert_eq!(a, b, "{n:?}");
        }
    }
}

#[test]
fn per_brick_needs_a_budget_and_a_block_aligned_side() {
    let dir = tmp("bricks-bad");
    let input = scene(
        &dir,
        [8, 4, 4],
        |_, _, _| true,
        |x, y, z, k, _| smooth(x, y, z, k),
    );
    let mut o = brick_opts("rel-rmse-p95=0.1", 4, &[("sh3", Storage::Rgba16f)]);
    o.budget = None;
    assert!(pack_file(&input, &dir.join("a"), "a", &o, &|_| {}).is_err());
    let o = brick_opts("rel-rmse-p95=0.1", 6, &[("sh3", Storage::Rgba16f)]);
    let e = pack_file(&input, &dir.join("b"), "b", &o, &|_| {}).unwrap_err();
    assert!(e.to_string().contains("multiple of 4"), "{e}");
    assert!(!dir.join("b").join("b.json").exists());
}

#[test]
fn the_room_volume_per_brick() {
    let dir = tmp("room-bricks");
    let room = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/fixtures/room/room.json"
    ));
    let budget = "rel-rmse-p95=0.1";
    let cands = [
        ("ambient-cube", Storage::Bc6h),
        ("sh2", Storage::Bc6h),
        ("sh3", Storage::Bc6h),
        ("ad-rbf", Storage::Bc6h),
        ("sh3", Storage::Rgba16f),
    ];
    let (path, m) = pack_file(room, &dir, "room", &brick_opts(budget, 4, &cands), &|_| {}).unwrap();
    // The room has no dark or constant region: the allocation over its 108 bricks
    // needs more bytes than one choice for the volume (the shared copies cost 2.37
    // texels per probe), so the per-volume choice is written and the per-brick
    // figure recorded beside it.
    assert!(m.bricks.is_none());
    assert_eq!(m.left_out.unwrap().invalid_probes_filled, 3240 - 2016);
    let rec = m.budget.unwrap();
    let pb = rec.per_brick.expect("the per-brick allocation is recorded");
    assert_eq!(pb.size, 4);
    assert!(pb.bytes_per_probe.unwrap() >= rec.tried[rec.chosen].bytes_per_probe);
    let total = validated(room, &path);
    assert!(Budget::parse(budget).unwrap().met(&total), "{total:?}");
}

#[test]
fn damaged_per_brick_manifests_are_errors_not_panics() {
    let dir = tmp("bricks-damaged");
    // Black for x ≤ 6 (two constant bricks), lit beyond, one invalid probe.
    let input = scene(
        &dir,
        [12, 4, 4],
        |x, _, _| x != 4,
        |x, y, z, k, c| {
            if x <= 6 {
                0.0
            } else {
                smooth(x, y, z, k) + 0.1 * c as f32
            }
        },
    );
    let cands = [("sh2", Storage::Rgba16f), ("sh3", Storage::Rgba16f)];
    let (path, m) = pack_file(
        &input,
        &dir.join("out"),
        "d",
        &brick_opts("rel-rmse-p95=0.05", 4, &cands),
        &|_| {},
    )
    .unwrap();
    let good: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    let b = m.bricks.as_ref().unwrap();
    assert!(
        !b.groups.is_empty() && b.constant_bricks == 2,
        "{:?}",
        b.choices
    );
    type Edit = fn(&mut serde_json::Value);
    let edits: [(&str, Edit); 8] = [
        ("size 6", |j| j["bricks"]["size"] = 6.into()),
        ("grid", |j| j["bricks"]["grid"][0] = 7.into()),
        ("a brick less", |j| {
            j["bricks"]["bricks"].as_array_mut().unwrap().pop();
        }),
        ("group out of range", |j| {
            for b in j["bricks"]["bricks"].as_array_mut().unwrap() {
                if b.get("group").is_some() {
                    b["group"] = 99.into();
                }
            }
        }),
        ("atlas slot out of range", |j| {
            for b in j["bricks"]["bricks"].as_array_mut().unwrap() {
                if b.get("atlas").is_some() {
                    b["atlas"][2] = 4000.into();
                }
            }
        }),
        ("constant of the wrong length", |j| {
            for b in j["bricks"]["bricks"].as_array_mut().unwrap() {
                if let Some(k) = b.get_mut("constant") {
                    k.as_array_mut().unwrap().push(1.0.into());
                }
            }
        }),
        ("texture file with a path", |j| {
            j["bricks"]["groups"][0]["textures"][0]["file"] = "../x.dds".into();
        }),
        ("unknown key", |j| j["bricks"]["extra"] = 1.into()),
    ];
    for (what, edit) in edits {
        let mut j = good.clone();
        edit(&mut j);
        let p = dir
            .join("out")
            .join(format!("bad-{}.json", what.replace(' ', "-")));
        std::fs::write(&p, serde_json::to_vec(&j).unwrap()).unwrap();
        let r = probepack::pack::pipeline::read_packed_bricks(&p);
        assert!(r.is_err(), "{what}: accepted");
        let v = probepack::validate::validate(
            &input,
            None,
            &Default::default(),
            &p,
            &Default::default(),
            DIRS,
        );
        assert!(v.is_err(), "{what}: validated");
    }
    // A truncated atlas file.
    let f = good["bricks"]["groups"][0]["textures"][0]["file"]
        .as_str()
        .unwrap()
        .to_string();
    let fp = dir.join("out").join(&f);
    let bytes = std::fs::read(&fp).unwrap();
    std::fs::write(&fp, &bytes[..bytes.len() - 7]).unwrap();
    let e = probepack::pack::pipeline::read_packed_bricks(&path).unwrap_err();
    assert!(e.to_string().contains(&f), "{e}");
}

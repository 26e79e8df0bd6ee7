//! The shipped lookup shaders on a real GPU API: `pack` writes DDS/KTX2 files, wgpu
//! (Vulkan; Mesa's lavapipe on CI) samples them in the generated compute shader at probe
//! centres, cell centres and random points (some outside the volume) for random normals,
//! and every result is compared with the CPU lookup (`probepack::lookup`) on the decoded
//! coefficients, filtered as the GPU filters them (f32 weights from `u·size − ½`; BC1 in
//! 8 bits). Under `CI=true` a missing adapter fails the test; elsewhere it says it
//! skipped.

#[path = "gpu/harness.rs"]
mod harness;

use probepack::bc1::{Bc1Profile, Transfer};
use probepack::bc6h::Bc6hProfile;
use probepack::encoding::Encoding;
use probepack::lookup::Lookup;
use probepack::pack::pipeline::{pack_file, PackFileOptions};
use probepack::pack::{PackOptions, Storage};
use probepack::shader::{self, Lang, ShaderSpec};
use std::path::{Path, PathBuf};

const ROOM: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/room/room.json");

/// Relative error of the float formats' filtering: the GPU blends in f32 with weights
/// computed in f32, the emulation too, but the operation order (and FMA) may differ:
/// a few ulps of the largest texel blended.
const FILTER_REL: f32 = 4e-6;
/// BC1 texels and filtering, in the stored [0, 1] domain: the GPU's palette
/// `(a·171 + b·85) >> 8` truncates (up to 2/255 from the exact-ratio decoder the CPU
/// uses) and the 8-bit filter rounds its result to unorm8 (1/255).
const BC1_ABS: f32 = 3.0 / 255.0;
/// The shader's f32 arithmetic against `probepack::lookup`'s (different order, FMA,
/// `exp` against `exp_neg`, the SH recurrence against closed forms), relative to
/// Σ|weight·value|.
const ALU_REL: f32 = 2e-5;
/// Absolute floor of the comparison (f32 rounding of sums that cancel to ~0).
const ABS_FLOOR: f32 = 1e-6;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("probepack-gpu-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The adapter, or `None` after saying why (a failure under `CI=true`).
fn gpu_or_skip() -> Option<harness::Gpu> {
    match harness::gpu() {
        Ok(g) => {
            eprintln!("GPU adapter: {}", g.name);
            Some(g)
        }
        Err(e) => {
            if std::env::var("CI").as_deref() == Ok("true") {
                panic!(
                    "CI=true and no usable GPU adapter: {e} (.ci/run installs mesa-vulkan-drivers)"
                );
            }
            eprintln!("SKIPPED: no usable GPU adapter ({e}); install mesa-vulkan-drivers");
            None
        }
    }
}

fn pack(
    input: &Path,
    dir: &Path,
    enc: &str,
    storage: Storage,
    transfer: Transfer,
    container: &str,
) -> PathBuf {
    let opts = PackFileOptions {
        from: None,
        read: Default::default(),
        encoding: enc.parse().unwrap(),
        pack: PackOptions {
            storage,
            bc6h_profile: Bc6hProfile::Fast,
            bc1_profile: Bc1Profile::RangeFit,
            bc1_transfer: transfer,
        },
        container: container.parse().unwrap(),
        profile: probepack::pack::Profile::Fast,
        // The error record is not what this test checks.
        directions: 16,
        budget: None,
        candidates: Vec::new(),
        per_brick: None,
        signal: None,
        nonnegative: false,
    };
    pack_file(input, dir, "v", &opts, &|_| {}).unwrap().0
}

/// xorshift64* in [0, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 40) as f32 / (1u64 << 24) as f32
    }
    fn unit(&mut self) -> [f32; 3] {
        loop {
            let v = [0; 3].map(|_| self.next() * 2.0 - 1.0);
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            if l > 0.1 && l <= 1.0 {
                return v.map(|x| x / l);
            }
        }
    }
}

/// Queries: every probe centre and cell centre (up to `cap` of each), and `random`
/// points in the volume grown by one cell (so the clamp is exercised), each with a
/// random normal; the normals are scaled by a random length (the shader normalises).
fn queries(
    m: &probepack::pack::manifest::Manifest,
    random: usize,
    cap: usize,
) -> Vec<([f32; 3], [f32; 3])> {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let [x, y, z] = m.dims;
    let at = |u: [f32; 3]| [0, 1, 2].map(|a| m.origin[a] + u[a] * m.spacing[a]);
    let mut q = Vec::new();
    let mut centres = Vec::new();
    for k in 0..z {
        for j in 0..y {
            for i in 0..x {
                centres.push([i as f32, j as f32, k as f32]);
            }
        }
    }
    let step = centres.len().div_ceil(cap).max(1);
    for c in centres.iter().step_by(step) {
        let n = rng.unit();
        q.push((at(*c), n));
        // The cell centre beyond it (past the last probe: clamped).
        let n = rng.unit();
        q.push((at(c.map(|v| v + 0.5)), n.map(|v| v * 3.0)));
    }
    for _ in 0..random {
        let u = [x, y, z].map(|d| rng.next() * (d as f32 + 1.0) - 1.0);
        let n = rng.unit();
        let len = 0.25 + rng.next();
        q.push((at(u), n.map(|v| v * len)));
    }
    q
}

/// Trilinear filtering of `raw` (logical texels of `dims`, allocated at `alloc`) at
/// `uvw`, as the GPU does: `t = uvw·size − ½`, f32 weights (8-bit weights and an unorm8
/// result for BC1), clamp to edge; also the largest |texel| blended.
fn filter(
    raw: &[[f32; 3]],
    dims: [u32; 3],
    alloc: [u32; 3],
    uvw: [f32; 3],
    bc1: bool,
) -> ([f32; 3], f32) {
    let mut idx = [[0usize; 2]; 3];
    let mut wt = [[0f32; 2]; 3];
    for a in 0..3 {
        let t = uvw[a] * alloc[a] as f32 - 0.5;
        let i0 = t.floor();
        let mut f = t - i0;
        if bc1 {
            f = (f * 256.0).round_ties_even() / 256.0;
        }
        // Texels past the logical ones (BC padding) are only reached with weight ~0
        // (the shader clamps to logical centres): the last logical texel stands in.
        let c = |i: f32| (i.max(0.0) as usize).min(dims[a] as usize - 1);
        idx[a] = [c(i0), c(i0 + 1.0)];
        wt[a] = [1.0 - f, f];
    }
    let mut acc = [0f32; 3];
    let mut big = 0f32;
    for (kz, wz) in wt[2].iter().enumerate() {
        for (ky, wy) in wt[1].iter().enumerate() {
            for (kx, wx) in wt[0].iter().enumerate() {
                let i =
                    idx[0][kx] + dims[0] as usize * (idx[1][ky] + dims[1] as usize * idx[2][kz]);
                let w = wx * wy * wz;
                for c in 0..3 {
                    acc[c] += w * raw[i][c];
                    big = big.max(raw[i][c].abs());
                }
            }
        }
    }
    if bc1 {
        acc = acc.map(|v| (v * 255.0).round_ties_even() / 255.0);
    }
    (acc, big)
}

/// Largest error over the tolerance bound, and the largest error, of the GPU results
/// of the volume at `manifest` against the CPU emulation.
fn check(gpu: &harness::Gpu, manifest: &Path, random: usize, cap: usize) -> (f32, f32, usize) {
    let b = harness::bind(gpu, manifest);
    let m = &b.manifest;
    let q = queries(m, random, cap);
    let batch = harness::batch(gpu, &b, &q);
    let got = harness::run(gpu, &b, &batch);
    let enc = Encoding::from_name(&m.encoding).unwrap();
    let lookup = Lookup::new(&enc);
    let storage = Storage::from_name(&m.storage).unwrap();
    let alloc = shader::allocated_size(storage, m.dims);
    let bc1 = storage == Storage::Bc1;
    let sqrt = b.spec.transfer() == Transfer::Sqrt;
    let cpp = enc.coeffs_per_probe();
    // Offset → (channel, coefficient).
    let mut inv = vec![(0usize, 0usize); cpp];
    for c in 0..3 {
        for i in 0..enc.channel(c).len() {
            inv[enc.offset(c, i)] = (c, i);
        }
    }
    let mix: f32 = if enc.space() == probepack::encoding::ColorSpace::YCoCg {
        3.0
    } else {
        1.0
    };
    let (mut worst, mut max_err) = (0f32, 0f32);
    for ((p, n), g) in q.iter().zip(&got) {
        // The shader's addressing, in the same f32 operations.
        let u = [0, 1, 2].map(|a| {
            ((p[a] - m.origin[a]) * (1.0 / m.spacing[a])).clamp(0.0, (m.dims[a] - 1) as f32)
        });
        let uvw = [0, 1, 2].map(|a| (u[a] + 0.5) * (1.0 / alloc[a] as f32));
        let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let d = n.map(|v| v / l);
        let d64 = d.map(f64::from);
        let w: Vec<Vec<f64>> = (0..3)
            .map(|c| {
                let mut w = vec![0.0; enc.channel(c).len()];
                enc.channel(c).eval_dense(d64, &mut w);
                w
            })
            .collect();
        let mut stored = vec![0f32; if b.spec.mono() { cpp / 3 } else { cpp }];
        let (mut bound, mut mag) = (0f32, 0f32);
        for (k, t) in m.textures.iter().enumerate() {
            let v: [f32; 3] = match &b.raw[k] {
                None => t.constant.unwrap(),
                Some(raw) => {
                    let (s, big) = filter(raw, m.dims, alloc, uvw, bc1);
                    let s = if sqrt { s.map(|x| x * x) } else { s };
                    let tol = if bc1 {
                        BC1_ABS * if sqrt { 2.0 } else { 1.0 }
                    } else {
                        FILTER_REL * big
                    };
                    for ch in 0..3 {
                        if let Some(o) = t.slot.channels[ch] {
                            let wabs = if b.spec.mono() {
                                w[0][o]
                            } else {
                                w[inv[o].0][inv[o].1]
                            }
                            .abs() as f32;
                            bound += wabs * t.scale[ch].abs() * tol;
                        }
                    }
                    [0, 1, 2].map(|c| s[c] * t.scale[c] + t.bias[c])
                }
            };
            for ch in 0..3 {
                if let Some(o) = t.slot.channels[ch] {
                    stored[o] = v[ch];
                    let wabs = if b.spec.mono() {
                        w[0][o]
                    } else {
                        w[inv[o].0][inv[o].1]
                    }
                    .abs() as f32;
                    mag += wabs * v[ch].abs();
                }
            }
        }
        let coeffs: Vec<f32> = match m.mono_chroma {
            Some(ch) => stored
                .iter()
                .flat_map(|&s| [s * ch[0], s * ch[1], s * ch[2]])
                .collect(),
            None => stored,
        };
        let want = lookup.eval(&coeffs, d);
        let chroma = m
            .mono_chroma
            .map_or(1.0, |c| c.iter().fold(0f32, |a, &x| a.max(x.abs())));
        let tol = mix * chroma * (bound + ALU_REL * mag) + ABS_FLOOR;
        for c in 0..3 {
            let e = (g[c] - want[c]).abs();
            assert!(
                e.is_finite(),
                "{}: GPU {g:?} CPU {want:?} at {p:?} {n:?}",
                b.spec.entry()
            );
            max_err = max_err.max(e);
            worst = worst.max(e / tol);
        }
    }
    (worst, max_err, q.len())
}

fn report(entry: &str, (worst, max_err, n): (f32, f32, usize)) {
    eprintln!(
        "{entry:<28} {n:>5} lookups, max |GPU − CPU| {max_err:.3e}, {:.3} of the tolerance",
        worst
    );
    assert!(worst <= 1.0, "{entry}: GPU and CPU lookups differ by {worst:.3} times the tolerance (max abs {max_err:.3e})");
}

#[test]
fn every_encoding_on_exact_textures() {
    let Some(gpu) = gpu_or_skip() else { return };
    // RGBA32F holds the coefficients exactly: this checks each encoding's weights and
    // layout in the shader.
    // One encoding per weight function (closed-form SH, `sh3` and `ad-rbf` are in the
    // storage test): the SH recurrence, the cube, the linear and Bézier faces, SG.
    for enc in ["sh4", "ambient-cube", "ad-linear-sbb", "ad-ycocg", "sg12"] {
        let dir = tmp(&format!("exact-{enc}"));
        let path = pack(
            Path::new(ROOM),
            &dir,
            enc,
            Storage::Rgba32f,
            Transfer::Linear,
            "dds",
        );
        report(&format!("{enc}/rgba32f"), check(&gpu, &path, 600, 300));
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn every_storage_as_written() {
    let Some(gpu) = gpu_or_skip() else { return };
    let cases = [
        ("ad-rbf", Storage::Bc6h, Transfer::Linear),
        ("ad-rbf", Storage::Bc6hSigned, Transfer::Linear),
        ("ad-rbf", Storage::Bc1, Transfer::Linear),
        ("ad-rbf", Storage::Bc1, Transfer::Sqrt),
        ("ad-rbf", Storage::Rgba16f, Transfer::Linear),
        ("sh3", Storage::Bc6hSigned, Transfer::Linear),
        ("sh3", Storage::Rgba16f, Transfer::Linear),
        ("ad-ycocg", Storage::Bc6h, Transfer::Linear),
        ("ad-ycocg", Storage::Bc1, Transfer::Sqrt),
        ("ad-rbf", Storage::R11g11b10f, Transfer::Linear),
        ("sh3", Storage::Rgb9e5, Transfer::Linear),
    ];
    {
        for (k, (enc, storage, transfer)) in cases.into_iter().enumerate() {
            let container = if k % 2 == 0 { "dds" } else { "ktx2" };
            let dir = tmp(&format!("st-{enc}-{k}"));
            let path = pack(Path::new(ROOM), &dir, enc, storage, transfer, container);
            let spec = ShaderSpec::from_manifest(
                &probepack::pack::manifest::Manifest::read(&path).unwrap(),
                &path,
            )
            .unwrap();
            report(
                &format!("{} ({container})", spec.entry()),
                check(&gpu, &path, 800, 600),
            );
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
}

/// A grey copy of the room fixture (every coefficient's r = g = b = its luminance):
/// `pack` stores it single-chroma.
fn grey_room(dir: &Path) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let src = Path::new(ROOM).parent().unwrap();
    for f in ["room.json", "room_validity.u8"] {
        std::fs::copy(src.join(f), dir.join(f)).unwrap();
    }
    let bytes = std::fs::read(src.join("room_sh3.f32")).unwrap();
    let v: Vec<f32> = bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect();
    let grey: Vec<u8> = v
        .chunks_exact(3)
        .flat_map(|t| {
            let y = 0.25 * t[0] + 0.5 * t[1] + 0.25 * t[2];
            [y, y, y]
        })
        .flat_map(|x| x.to_le_bytes())
        .collect();
    std::fs::write(dir.join("room_sh3.f32"), grey).unwrap();
    dir.join("room.json")
}

#[test]
fn single_chroma_volumes() {
    let Some(gpu) = gpu_or_skip() else { return };
    let src = grey_room(&tmp("grey-src"));
    for (enc, storage) in [
        ("ad-rbf", Storage::Bc6h),
        ("sh3", Storage::Bc1),
        ("ambient-cube", Storage::Rgba16f),
    ] {
        let dir = tmp(&format!("mono-{enc}"));
        let path = pack(&src, &dir, enc, storage, Transfer::Linear, "ktx2");
        let m = probepack::pack::manifest::Manifest::read(&path).unwrap();
        assert!(
            m.mono_chroma.is_some(),
            "{enc}: a grey scene packs single-chroma"
        );
        assert!(m.shader.as_deref().unwrap().ends_with("/mono"));
        report(m.shader.as_deref().unwrap(), check(&gpu, &path, 600, 400));
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn every_shader_translates_to_every_language() {
    // No GPU needed: naga validates and writes every layout in every language.
    let mut n = 0;
    for enc in [
        "sh1",
        "sh2",
        "sh3",
        "sh4",
        "sh9",
        "ambient-cube",
        "ad-rbf",
        "ad-rbf-talk",
        "ad-cos2",
        "ad-linear",
        "ad-linear-sbb",
        "ad-rgb",
        "ad-ycocg",
        "ad-ycocg-sbb",
        "sg12",
        "sg9:3",
    ] {
        for storage in Storage::ALL {
            let transfers: &[Transfer] = if storage == Storage::Bc1 {
                &[Transfer::Linear, Transfer::Sqrt]
            } else {
                &[Transfer::Linear]
            };
            for &t in transfers {
                for mono in [false, true] {
                    let Ok(spec) = ShaderSpec::new(enc, storage, t, mono) else {
                        assert!(
                            mono && enc.starts_with("ad-ycocg"),
                            "{enc} {storage:?} {mono}"
                        );
                        continue;
                    };
                    for lang in Lang::ALL {
                        let s = spec
                            .source(lang)
                            .unwrap_or_else(|e| panic!("{}: {lang:?}: {e}", spec.entry()));
                        assert!(s.contains("probe_lookup"), "{}: {lang:?}", spec.entry());
                        n += 1;
                    }
                }
            }
        }
    }
    eprintln!("{n} shaders validated and translated");
}

#[test]
fn manifests_name_their_shader_and_bad_layouts_are_errors() {
    let dir = tmp("manifest");
    let path = pack(
        Path::new(ROOM),
        &dir,
        "ad-rbf",
        Storage::Bc1,
        Transfer::Sqrt,
        "dds",
    );
    let mut m = probepack::pack::manifest::Manifest::read(&path).unwrap();
    assert_eq!(m.shader.as_deref(), Some("ad-rbf/bc1-sqrt"));
    let spec = ShaderSpec::from_manifest(&m, &path).unwrap();
    assert_eq!(spec.entry(), "ad-rbf/bc1-sqrt");
    // A manifest whose textures are not a layout pack writes has no shader.
    m.textures.swap(0, 1);
    let e = ShaderSpec::from_manifest(&m, &path)
        .unwrap_err()
        .to_string();
    assert!(e.contains("textures[0]") && e.contains("c00"), "{e}");
    m.textures.truncate(3);
    let e = ShaderSpec::from_manifest(&m, &path)
        .unwrap_err()
        .to_string();
    assert!(e.contains("12 textures"), "{e}");
    // Unknown languages name the ones naga writes here.
    let e = Lang::from_name("spirv").unwrap_err().to_string();
    assert!(e.contains("wgsl, hlsl, glsl, msl"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

//! The shipped lookup shaders on a real GPU API: `pack` writes DDS/KTX2 files, wgpu
//! (Vulkan; Mesa's lavapipe on CI) samples them in the generated compute shader at probe
//! centres, cell centres and random points (some outside the volume) for random normals,
//! and every result is compared with the CPU lookup (`probepack::lookup`) on the decoded
//! coefficients, filtered as the GPU filters them (f32 weights from `u·size − ½`; BC1 in
//! 8 bits). Under `CI=true` a missing adapter fails the test; elsewhere it says it
//! skipped.

#[path = "gpu/harness.rs"]
mod harness;

use probepack::bc1::Transfer;
use probepack::encoding::Encoding;
use probepack::lookup::Lookup;
use probepack::pack::pipeline::{pack_file, PackFileOptions};
use probepack::pack::{Layout, PackOptions, Profile, Storage};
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
            eprintln!("GPU adapter: {}", g.name());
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
    pack_in(
        input,
        dir,
        enc,
        storage,
        transfer,
        container,
        Layout::PerLobe,
    )
}

fn pack_in(
    input: &Path,
    dir: &Path,
    enc: &str,
    storage: Storage,
    transfer: Transfer,
    container: &str,
    layout: Layout,
) -> PathBuf {
    let opts = PackFileOptions {
        pack: PackOptions::with_profile(storage, Profile::Fast, transfer),
        container: container.parse().unwrap(),
        // The error record is not what this test checks.
        directions: 16,
        layout,
        ..PackFileOptions::new(enc.parse().unwrap(), storage, Profile::Fast)
    };
    pack_file(input, dir, "v", &opts, &|_| {}).unwrap().0
}

/// A per-brick pack of `input` (side 4) under `budget` among `cands`.
fn pack_bricks(
    input: &Path,
    dir: &Path,
    budget: &str,
    cands: &[(&str, Storage)],
    transfer: Transfer,
    container: &str,
) -> PathBuf {
    let opts = PackFileOptions {
        pack: PackOptions::with_profile(Storage::Bc6h, Profile::Fast, transfer),
        container: container.parse().unwrap(),
        directions: 16,
        budget: Some(probepack::budget::Budget::parse(budget).unwrap()),
        candidates: cands
            .iter()
            .map(|(e, s)| (e.parse().unwrap(), *s))
            .collect(),
        per_brick: Some(4),
        layout: Default::default(),
        ..PackFileOptions::new("sh3".parse().unwrap(), Storage::Bc6h, Profile::Fast)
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

/// One set of textures read as a shader reads it: the layout, the decoded raw texels
/// (`None` for a texture left out as constant), their logical and allocated sizes.
struct TexSet<'a> {
    enc: &'a Encoding,
    textures: &'a [probepack::pack::manifest::ManifestTexture],
    raw: Vec<Option<&'a [[f32; 3]]>>,
    dims: [u32; 3],
    alloc: [u32; 3],
    storage: Storage,
    transfer: Transfer,
    mono_chroma: Option<[f32; 3]>,
    /// Per texture, an absolute tolerance added for the other half of an antipodal
    /// texture ([`HALF_BLEED_REL`] of its largest texel; 0 per lobe).
    bleed: Vec<f32>,
}

/// The CPU lookup (`probepack::lookup`) on the coefficients filtered from `set` at `uvw`
/// as the GPU filters them, in direction `n`, and the tolerance of a GPU result.
fn emulate(set: &TexSet, uvw: [f32; 3], n: [f32; 3]) -> ([f32; 3], f32) {
    let enc = set.enc;
    let lookup = Lookup::new(enc);
    let bc1 = set.storage == Storage::Bc1;
    let sqrt = set.transfer == Transfer::Sqrt;
    let mono = set.mono_chroma.is_some();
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
    let wabs = |o: usize| if mono { w[0][o] } else { w[inv[o].0][inv[o].1] }.abs() as f32;
    let mut stored = vec![0f32; if mono { cpp / 3 } else { cpp }];
    let (mut bound, mut mag) = (0f32, 0f32);
    for (k, t) in set.textures.iter().enumerate() {
        let v: [f32; 3] = match set.raw[k] {
            None => t.constant.unwrap(),
            Some(raw) => {
                let (s, big) = filter(raw, set.dims, set.alloc, uvw, bc1);
                let s = if sqrt { s.map(|x| x * x) } else { s };
                let tol = if bc1 {
                    BC1_ABS * if sqrt { 2.0 } else { 1.0 }
                } else {
                    FILTER_REL * big
                } + set.bleed[k];
                for ch in 0..3 {
                    if let Some(o) = t.slot.channels[ch] {
                        bound += wabs(o) * t.scale[ch].abs() * tol;
                    }
                }
                [0, 1, 2].map(|c| s[c] * t.scale[c] + t.bias[c])
            }
        };
        for ch in 0..3 {
            if let Some(o) = t.slot.channels[ch] {
                stored[o] = v[ch];
                mag += wabs(o) * v[ch].abs();
            }
        }
    }
    let coeffs: Vec<f32> = match set.mono_chroma {
        Some(ch) => stored
            .iter()
            .flat_map(|&s| [s * ch[0], s * ch[1], s * ch[2]])
            .collect(),
        None => stored,
    };
    let want = lookup.eval(&coeffs, d);
    let chroma = set
        .mono_chroma
        .map_or(1.0, |c| c.iter().fold(0f32, |a, &x| a.max(x.abs())));
    (want, mix * chroma * (bound + ALU_REL * mag) + ABS_FLOOR)
}

/// Largest ratio of |GPU − CPU| to its tolerance, and the largest |GPU − CPU|.
fn compare(
    entry: &str,
    q: &[([f32; 3], [f32; 3])],
    got: &[[f32; 3]],
    want: impl Fn([f32; 3], [f32; 3]) -> ([f32; 3], f32),
) -> (f32, f32, usize) {
    let (mut worst, mut max_err) = (0f32, 0f32);
    for ((p, n), g) in q.iter().zip(got) {
        let (want, tol) = want(*p, *n);
        for c in 0..3 {
            let e = (g[c] - want[c]).abs();
            assert!(
                e.is_finite(),
                "{entry}: GPU {g:?} CPU {want:?} at {p:?} {n:?}"
            );
            max_err = max_err.max(e);
            worst = worst.max(e / tol);
        }
    }
    (worst, max_err, q.len())
}

/// Largest error over the tolerance bound, and the largest error, of the GPU results
/// of the volume at `manifest` against the CPU emulation. An antipodal volume is
/// emulated per lobe: each half filtered on its own at the per-lobe coordinate (what
/// the layout means), both lobes of every pair evaluated by the CPU lookup; its queries
/// add normals at and near `n·v = 0` for every pair's axis v.
fn check(gpu: &harness::Gpu, manifest: &Path, random: usize, cap: usize) -> (f32, f32, usize) {
    let b = harness::bind(gpu, manifest);
    let m = &b.manifest;
    let mut q = queries(m, random, cap);
    let enc = Encoding::from_name(&m.encoding).unwrap();
    let storage = Storage::from_name(&m.storage).unwrap();
    let probes = m.probes();
    let (mut textures, mut raw, mut bleed) = (Vec::new(), Vec::new(), Vec::new());
    for (t, r) in m.textures.iter().zip(&b.raw) {
        let Some(far) = &t.far else {
            textures.push(t.clone());
            raw.push(r.as_deref());
            bleed.push(0.0);
            continue;
        };
        assert_eq!(r.as_ref().map_or(2 * probes, Vec::len), 2 * probes);
        let big = r
            .iter()
            .flatten()
            .flatten()
            .fold(0f32, |a, v| a.max(v.abs()));
        let mut near = t.clone();
        near.size = m.dims;
        let mut other = near.clone();
        other.slot = probepack::pack::TextureSlot {
            name: far.name.clone(),
            channels: far.channels,
            meaning: far.meaning.clone(),
        };
        textures.push(near);
        textures.push(other);
        raw.push(r.as_deref().map(|r| &r[..probes]));
        raw.push(r.as_deref().map(|r| &r[probes..]));
        bleed.extend([HALF_BLEED_REL * big; 2]);
        q.extend(boundary_queries(m, far.axis, 40, q.len() as u64));
    }
    let batch = harness::batch(gpu, &b, &q);
    let got = harness::run(gpu, &b, &batch);
    let set = TexSet {
        enc: &enc,
        textures: &textures,
        raw,
        dims: m.dims,
        alloc: shader::allocated_size(storage, m.dims),
        storage,
        transfer: b.spec.transfer(),
        mono_chroma: m.mono_chroma,
        bleed,
    };
    compare(&b.spec.entry(), &q, &got, |p, n| {
        // The shader's addressing, in the same f32 operations.
        let u = [0, 1, 2].map(|a| {
            ((p[a] - m.origin[a]) * (1.0 / m.spacing[a])).clamp(0.0, (m.dims[a] - 1) as f32)
        });
        let uvw = [0, 1, 2].map(|a| (u[a] + 0.5) * (1.0 / set.alloc[a] as f32));
        emulate(&set, uvw, n)
    })
}

/// The antipodal halves' filtering on the GPU: the coordinate `(u + h + ½)·(1/2Z)` times
/// the size 2Z, minus ½, in f32, is off by up to ~2Z·2⁻²⁴ texels at the halves'
/// boundary, which blends that weight of the other half's texel (≤ 2.2e-6 for the
/// room's Z = 18; twice that as margin), relative to the largest texel of the texture.
const HALF_BLEED_REL: f32 = 5e-6;

/// `n` queries at random positions (probe centres among them) whose normals lie at or
/// within 1e-7 to 1e-2 of the plane `n·axis = 0` (both sides), `seed` varying them.
fn boundary_queries(
    m: &probepack::pack::manifest::Manifest,
    axis: [f32; 3],
    n: usize,
    seed: u64,
) -> Vec<([f32; 3], [f32; 3])> {
    let mut rng = Rng(0xD1B5_4A32_D192_ED03 ^ seed.wrapping_mul(0x9E37_79B9));
    let eps = [0.0, 1e-7, -1e-7, 1e-4, -1e-4, 1e-2, -1e-2];
    (0..n)
        .map(|i| {
            let u = m.dims.map(|d| {
                let v = rng.next() * (d - 1) as f32;
                if i % 2 == 0 {
                    v.round()
                } else {
                    v
                }
            });
            let p = [0, 1, 2].map(|a| m.origin[a] + u[a] * m.spacing[a]);
            let t = rng.unit();
            let dt = t[0] * axis[0] + t[1] * axis[1] + t[2] * axis[2];
            let e = eps[i % eps.len()];
            (p, [0, 1, 2].map(|k| t[k] - dt * axis[k] + e * axis[k]))
        })
        .collect()
}

/// As [`check`] for a per-brick volume: the brick of each position chosen as the
/// manifest says (`formats/manifest.md`), its atlas slot filtered or its constant
/// evaluated by the CPU lookup.
fn check_bricks(
    gpu: &harness::Gpu,
    manifest: &Path,
    random: usize,
    cap: usize,
) -> (f32, f32, usize) {
    let b = harness::bind_bricks(gpu, manifest);
    let m = &b.manifest;
    let bm = m.bricks.as_ref().unwrap();
    let q = queries(m, random, cap);
    let batch = harness::batch(gpu, &b, &q);
    let got = harness::run(gpu, &b, &batch);
    let encs: Vec<Encoding> = bm
        .groups
        .iter()
        .map(|g| Encoding::from_name(&g.encoding).unwrap())
        .collect();
    let sets: Vec<TexSet> = bm
        .groups
        .iter()
        .zip(&b.raw)
        .zip(b.spec.groups())
        .zip(&encs)
        .map(|(((g, raw), spec), enc)| {
            let size = g.atlas_bricks.map(|a| a * bm.size);
            TexSet {
                enc,
                textures: &g.textures,
                raw: raw.iter().map(|r| Some(r.as_slice())).collect(),
                dims: size,
                alloc: size,
                storage: Storage::from_name(&g.storage).unwrap(),
                transfer: spec.transfer(),
                mono_chroma: g.mono_chroma,
                bleed: vec![0.0; g.textures.len()],
            }
        })
        .collect();
    let cells = bm.size - 1;
    compare(&b.spec.entry(), &q, &got, |p, n| {
        let u = [0, 1, 2].map(|a| {
            ((p[a] - m.origin[a]) * (1.0 / m.spacing[a])).clamp(0.0, (m.dims[a] - 1) as f32)
        });
        // The manifest's brick rule on the integer part of u (exact).
        let bc = [0, 1, 2].map(|a| ((u[a].floor() as u32) / cells).min(bm.grid[a] - 1));
        let l = [0, 1, 2].map(|a| u[a] - (bc[a] * cells) as f32);
        let e = &bm.bricks[(bc[0] + bm.grid[0] * (bc[1] + bm.grid[1] * bc[2])) as usize];
        match (e.group, e.atlas, &e.constant) {
            (Some(g), Some(at), None) => {
                let set = &sets[g];
                let uvw =
                    [0, 1, 2].map(|a| (at[a] as f32 + l[a] + 0.5) * (1.0 / set.alloc[a] as f32));
                emulate(set, uvw, n)
            }
            (None, None, Some(k)) => {
                let enc = Encoding::from_name(&e.encoding).unwrap();
                let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                let d = n.map(|v| v / len);
                let d64 = d.map(f64::from);
                let mut mag = 0f32;
                for c in 0..3 {
                    let mut w = vec![0.0; enc.channel(c).len()];
                    enc.channel(c).eval_dense(d64, &mut w);
                    for (i, wi) in w.iter().enumerate() {
                        mag += (*wi as f32 * k[enc.offset(c, i)]).abs();
                    }
                }
                let mix = if enc.space() == probepack::encoding::ColorSpace::YCoCg {
                    3.0
                } else {
                    1.0
                };
                (
                    Lookup::new(&enc).eval(k, d),
                    mix * ALU_REL * mag + ABS_FLOOR,
                )
            }
            _ => panic!("brick entry {e:?}"),
        }
    })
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

/// A copy of the room fixture with each probe's 27 SH3 values (probe index, values)
/// rewritten by `f`.
fn room_variant(dir: &Path, f: impl Fn(usize, &mut [f32])) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let src = Path::new(ROOM).parent().unwrap();
    for f in ["room.json", "room_validity.u8"] {
        std::fs::copy(src.join(f), dir.join(f)).unwrap();
    }
    let bytes = std::fs::read(src.join("room_sh3.f32")).unwrap();
    let mut v: Vec<f32> = bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect();
    for (p, probe) in v.chunks_exact_mut(27).enumerate() {
        f(p, probe);
    }
    let out: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
    std::fs::write(dir.join("room_sh3.f32"), out).unwrap();
    dir.join("room.json")
}

/// A grey copy of the room fixture (every coefficient's r = g = b = its luminance):
/// `pack` stores it single-chroma.
fn grey_room(dir: &Path) -> PathBuf {
    room_variant(dir, |_, p| {
        for t in p.chunks_exact_mut(3) {
            let y = 0.25 * t[0] + 0.5 * t[1] + 0.25 * t[2];
            t.fill(y);
        }
    })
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
fn per_brick_volumes() {
    let gpu = gpu_or_skip();
    // The budget spreads the bricks over several atlases (BC6H, BC1 with the √
    // transfer, RGBA16F; colour and single-chroma); dark bricks are constants. Each set
    // binds at most 16 textures (`shader::MAX_TEXTURES_PER_STAGE`).
    let colour_cands = [("sh2", Storage::Bc1), ("sh3", Storage::Bc6h)];
    let grey_cands = [
        ("sh2", Storage::Bc1),
        ("ad-rbf", Storage::Bc6h),
        ("sh3", Storage::Rgba16f),
    ];
    // The room with its probes at x < 7 dark in colour, and at x < 13 in grey
    // (single-chroma atlases).
    let dark = |p: usize, v: &mut [f32]| {
        if p % 18 < 7 {
            v.fill(0.0);
        }
    };
    let colour = room_variant(&tmp("bricks-src-colour"), dark);
    let grey = room_variant(&tmp("bricks-src-grey"), |p, v| {
        for t in v.chunks_exact_mut(3) {
            let y = 0.25 * t[0] + 0.5 * t[1] + 0.25 * t[2];
            t.fill(y);
        }
        // Darker than the colour variant: one single-chroma choice for the whole
        // volume is cheap, so per brick wins (and is written) only when most bricks
        // are constants.
        if p % 18 < 13 {
            v.fill(0.0);
        }
    });
    // Over the limit (sh3/bc6h with 9 textures and ad-rbf/rgba16f with 12 here), per
    // brick is refused by name and the per-volume choice written.
    let over = [
        ("ambient-cube", Storage::Bc6h),
        ("sh2", Storage::Bc1),
        ("sh3", Storage::Bc6h),
        ("ad-rbf", Storage::Rgba16f),
    ];
    let dir = tmp("bricks-over");
    let path = pack_bricks(
        &colour,
        &dir,
        "rel-rmse-p95=0.1",
        &over,
        Transfer::Sqrt,
        "dds",
    );
    let m = probepack::pack::manifest::Manifest::read(&path).unwrap();
    assert!(m.bricks.is_none());
    let failed = m.budget.unwrap().per_brick.unwrap().failed.unwrap();
    assert!(
        failed.contains("16 sampled textures per shader stage")
            && failed.contains("maxSampledTexturesPerShaderStage"),
        "{failed}"
    );
    let _ = std::fs::remove_dir_all(&dir);
    for (k, (src, budget, cands, transfer)) in [
        // Absolute: a lit probe beside a black one has a huge relative error.
        (&colour, "rmse-p95=0.003", &colour_cands[..], Transfer::Sqrt),
        (&grey, "rel-rmse-p95=0.1", &grey_cands[..], Transfer::Linear),
    ]
    .into_iter()
    .enumerate()
    {
        let container = if k % 2 == 0 { "dds" } else { "ktx2" };
        let dir = tmp(&format!("bricks-{k}"));
        let path = pack_bricks(src, &dir, budget, cands, transfer, container);
        let m = probepack::pack::manifest::Manifest::read(&path).unwrap();
        let bm = m.bricks.as_ref().unwrap();
        let entry = m.shader.clone().unwrap();
        assert!(
            bm.groups.len() >= 2 && bm.constant_bricks > 0,
            "{budget}: several atlases and constant bricks: {entry}"
        );
        // Every language, as for the per-volume shaders.
        let spec = ShaderSpec::from_manifest(&m, &path).unwrap_err();
        assert!(spec.to_string().contains("per-brick"), "{spec}");
        let spec = shader::BrickShaderSpec::from_manifest(&m, &path).unwrap();
        for lang in Lang::ALL {
            spec.source(lang)
                .unwrap_or_else(|e| panic!("{entry}: {lang:?}: {e}"));
        }
        assert_eq!(spec.entry(), entry);
        // A group whose textures are not the layout pack writes has no shader.
        let mut bad = m.clone();
        bad.bricks.as_mut().unwrap().groups[0].textures.swap(0, 1);
        let e = shader::BrickShaderSpec::from_manifest(&bad, &path)
            .unwrap_err()
            .to_string();
        assert!(e.contains("bricks.groups[0].textures[0]"), "{e}");
        // Within the stage limit every WebGPU implementation allows.
        let groups: Vec<(String, usize)> = bm
            .groups
            .iter()
            .map(|g| (g.encoding.clone(), g.textures.len()))
            .collect();
        shader::check_texture_limit(&groups).unwrap();
        if let Some(gpu) = &gpu {
            report(&entry, check_bricks(gpu, &path, 1500, 1500));
        }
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
                    // naga's IR holds one fetch per texture of the layout.
                    let c = spec.static_counts().unwrap();
                    assert_eq!(c.texture_fetches, spec.textures().len(), "{}", spec.entry());
                    assert!(c.alu_ops > 0, "{}", spec.entry());
                }
            }
        }
    }
    for (enc, storage, t, mono) in [
        ("sh3", Storage::Bc6h, Transfer::Linear, false),
        ("ad-rbf", Storage::Bc1, Transfer::Sqrt, true),
        ("ad-ycocg", Storage::Rgba16f, Transfer::Linear, false),
        ("ad-rgb", Storage::Bc6hSigned, Transfer::Linear, false),
        ("sg12", Storage::Rgba32f, Transfer::Linear, false),
    ] {
        let spec = shader::BrickShaderSpec::new(enc, storage, t, mono).unwrap();
        for lang in Lang::ALL {
            let s = spec
                .source(lang)
                .unwrap_or_else(|e| panic!("{}: {lang:?}: {e}", spec.entry()));
            assert!(s.contains("probe_lookup"), "{}: {lang:?}", spec.entry());
            n += 1;
        }
        // One fetch per atlas texture; the constant evaluator fetches nothing.
        let c = spec.static_counts().unwrap();
        assert_eq!(spec.texture_count(), spec.groups()[0].textures().len());
        assert_eq!(c.texture_fetches, spec.texture_count(), "{}", spec.entry());
    }
    // The antipodal layout: every encoding with antipodal lobes, half the fetches.
    for enc in probepack::pack::antipodal::ANTIPODAL_ENCODINGS.split(", ") {
        for (storage, t) in [
            (Storage::Bc6h, Transfer::Linear),
            (Storage::Bc1, Transfer::Sqrt),
            (Storage::Rgba16f, Transfer::Linear),
        ] {
            let spec = ShaderSpec::new(enc, storage, t, false)
                .unwrap()
                .with_layout(Layout::Antipodal)
                .unwrap();
            assert!(spec.entry().ends_with("/antipodal"));
            for lang in Lang::ALL {
                spec.source(lang)
                    .unwrap_or_else(|e| panic!("{}: {lang:?}: {e}", spec.entry()));
                n += 1;
            }
            let c = spec.static_counts().unwrap();
            let full = probepack::pack::layout(spec.encoding()).len();
            assert_eq!(2 * c.texture_fetches, full, "{}", spec.entry());
            assert_eq!(spec.textures().len(), c.texture_fetches);
        }
        // No single-chroma form.
        let e = ShaderSpec::new(enc, Storage::Bc6h, Transfer::Linear, true)
            .and_then(|s| s.with_layout(Layout::Antipodal));
        assert!(e.is_err(), "{enc}");
    }
    let e = ShaderSpec::new("sh3", Storage::Bc6h, Transfer::Linear, false)
        .unwrap()
        .with_layout(Layout::Antipodal)
        .unwrap_err()
        .to_string();
    assert!(e.contains("ad-rbf"), "{e}");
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

#[test]
fn shader_command_per_brick_and_bad_requests() {
    let bin = env!("CARGO_BIN_EXE_probepack");
    let run = |args: &[&str]| std::process::Command::new(bin).args(args).output().unwrap();
    let o = run(&[
        "shader",
        "--per-brick",
        "--encoding",
        "ad-rbf",
        "--texture",
        "bc6h",
        "--lang",
        "hlsl",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("probe_lookup") && text.contains("probe_brick_table"));
    // A language naga does not write, and --manifest with layout flags: exit 2, named.
    let o = run(&[
        "shader",
        "--encoding",
        "sh3",
        "--texture",
        "bc6h",
        "--lang",
        "spirv",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("wgsl, hlsl, glsl, msl"));
    let o = run(&["shader", "--manifest", "x.json", "--per-brick"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--per-brick"));
}

#[test]
fn static_counts_of_a_known_function() {
    // Two binary operations and one built-in in the callee, called twice; one sample;
    // in probe_lookup a loop (its comparison and increment), one addition, one
    // comparison and one select.
    let src = "
@group(0) @binding(0) var s: sampler;
@group(0) @binding(1) var t: texture_3d<f32>;
fn f(a: vec3<f32>) -> vec3<f32> { return normalize(a * 2.0 + a); }
fn probe_lookup(p: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    var acc = textureSampleLevel(t, s, p, 0.0).xyz;
    for (var i = 0u; i < 4u; i++) { acc = acc + f(n); }
    let q = f(p);
    return select(acc, q, p.x > 0.0);
}";
    let c = shader::wgsl_static_counts(src, "test").unwrap();
    assert_eq!(c.texture_fetches, 1);
    assert_eq!(c.loops, 1);
    assert_eq!(c.alu_ops, 5 + 2 * 3, "{c:?}");
}

/// The preview's difference of an exact layout against the input, in 8-bit steps: the
/// shader's f32 arithmetic on the same coefficients differs by ~1e-6 of the white,
/// far below the step of `DIFF_GAIN`·255 (one step is 1/2040 of the white).
const PREVIEW_EXACT_STEPS: u8 = 1;
/// A BC6H volume's difference must show: its error (~1e-2 of the white) is ≥ 20 steps;
/// at least this many steps somewhere.
const PREVIEW_LOSSY_STEPS: u8 = 4;

#[test]
fn report_times_each_shader_and_renders_previews() {
    use probepack::gpu::preview::CELL_PX;
    use probepack::report::{run, write_outputs, Input, Profile, ReportOptions};
    let gpu = gpu_or_skip();
    let data = Input::read(Path::new(ROOM), None, &Default::default()).unwrap();
    let opts = ReportOptions {
        encodings: vec![Encoding::from_name("sh3").unwrap()],
        storages: vec![Storage::Rgba32f, Storage::Bc6h],
        profiles: vec![Profile::Fast],
        directions: 64,
        lookup_samples: 2000,
        peers: vec![probepack::report::Peer::ALL[1]],
        gpu_lookups: 2048,
        // Timed on lavapipe too (a software adapter is not timed by default).
        gpu_software: true,
        preview: true,
        // Normalised layouts have no shader yet (their cost is n/a); not timed here.
        normalised: vec![],
        ..Default::default()
    };
    let r = run(&data, "room", &opts).unwrap();
    let dir = tmp("report-preview");
    let files = write_outputs(&dir, &r).unwrap();
    let csv = std::fs::read_to_string(dir.join("report.csv")).unwrap();
    assert!(csv
        .lines()
        .next()
        .unwrap()
        .ends_with(",gpu_ns,gpu_texture_fetches,gpu_alu_ops"));
    for c in &r.candidates {
        if c.storage.starts_with("unity") || c.storage.starts_with("unreal") {
            // Engine layouts have no shipped shader.
            assert!(c.gpu.ns.is_none() && c.gpu.na.is_some(), "{c:?}");
            continue;
        }
        // Static counts come from naga, adapter or not: sh3 reads 9 textures.
        assert_eq!(c.gpu.texture_fetches, Some(9), "{}", c.storage);
        assert!(c.gpu.alu_ops.unwrap() > 9);
        if gpu.is_some() {
            let ns = c.gpu.ns.unwrap_or_else(|| panic!("{:?}", c.gpu.na));
            assert!(ns > 0.0 && ns.is_finite());
        } else {
            assert!(c.gpu.ns.is_none() && c.gpu.na.is_some());
        }
    }
    if gpu.is_none() {
        // No adapter: n/a with the reason, never a failed report.
        assert!(r.gpu_adapter.starts_with("n/a: "), "{}", r.gpu_adapter);
        assert!(r.preview_na.is_some() && r.previews.is_empty());
        assert!(csv.contains(",n/a,9,"), "{csv}");
        return;
    }
    assert!(r.preview_na.is_none(), "{:?}", r.preview_na);
    let read = |name: &str| {
        let p = dir.join(name);
        assert!(files.contains(&p), "{name} written");
        let img = image::open(&p).unwrap().to_rgb8();
        // 18 × 10 probes per slice, CELL_PX pixels each.
        assert_eq!(img.dimensions(), (18 * CELL_PX, 10 * CELL_PX), "{name}");
        img.into_raw()
    };
    let exact = read("preview_sh3_rgba32f_difference.png");
    let lossy = read("preview_sh3_bc6h_fast_difference.png");
    let reference = read("preview_sh3_rgba32f_reference.png");
    let packed = read("preview_sh3_bc6h_fast_packed.png");
    let max = |v: &[u8]| v.iter().copied().max().unwrap();
    assert!(max(&reference) > 128 && max(&packed) > 128, "lit spheres");
    assert!(max(&exact) <= PREVIEW_EXACT_STEPS, "exact: {}", max(&exact));
    assert!(max(&lossy) >= PREVIEW_LOSSY_STEPS, "bc6h: {}", max(&lossy));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn antipodal_layouts_on_the_gpu() {
    let Some(gpu) = gpu_or_skip() else { return };
    // The double-depth pairs against the per-lobe meaning of the layout, in storages
    // whose decoding and filtering differ (BC6H UF16 and SF16, BC1 with the √
    // transfer and 8-bit weights, half floats), for the RBF, cube and YCoCg (Bézier
    // and linear faces) lookups.
    let cases = [
        ("ad-rbf", Storage::Bc6h, Transfer::Linear),
        ("ad-rbf", Storage::Bc1, Transfer::Sqrt),
        ("ad-ycocg", Storage::Rgba16f, Transfer::Linear),
        ("ambient-cube", Storage::Bc6hSigned, Transfer::Linear),
    ];
    for (k, (enc, storage, transfer)) in cases.into_iter().enumerate() {
        let container = if k % 2 == 0 { "dds" } else { "ktx2" };
        let dir = tmp(&format!("antipodal-{enc}-{k}"));
        let path = pack_in(
            Path::new(ROOM),
            &dir,
            enc,
            storage,
            transfer,
            container,
            Layout::Antipodal,
        );
        let m = probepack::pack::manifest::Manifest::read(&path).unwrap();
        let entry = m.shader.clone().unwrap();
        assert!(entry.ends_with("/antipodal"), "{entry}");
        assert_eq!(
            2 * m.textures.len(),
            probepack::pack::layout(&Encoding::from_name(enc).unwrap()).len()
        );
        report(
            &format!("{entry} ({container})"),
            check(&gpu, &path, 500, 300),
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// Texel-exact storages decode an antipodal pack to the per-lobe pack's coefficients
/// bit for bit, and its error record from the files (at the probes and between them,
/// each half filtered on its own) is the per-lobe pack's; in BC6H `validate` recomputes
/// the record from the files; bad manifests and layouts that do not apply are refused
/// by name.
#[test]
fn antipodal_files_read_back_as_the_per_lobe_layout() {
    use probepack::pack::manifest::read_packed;
    for (enc, storage) in [("ad-rbf", Storage::Rgba16f), ("ad-ycocg", Storage::Rgba32f)] {
        let a = pack_in(
            Path::new(ROOM),
            &tmp(&format!("ap-rb-{enc}")),
            enc,
            storage,
            Transfer::Linear,
            "dds",
            Layout::Antipodal,
        );
        let p = pack(
            Path::new(ROOM),
            &tmp(&format!("pl-rb-{enc}")),
            enc,
            storage,
            Transfer::Linear,
            "dds",
        );
        let (ma, ca, _) = read_packed(&a).unwrap();
        let (mp, cp, _) = read_packed(&p).unwrap();
        assert_eq!(ca, cp, "{enc}/{}", storage.name());
        assert_eq!(ma.error, mp.error, "{enc}: same coefficients, same record");
        assert_eq!(ma.textures[0].size, [18, 10, 36]);
    }
    let dir = tmp("ap-bc6h");
    let path = pack_in(
        Path::new(ROOM),
        &dir,
        "ad-rbf",
        Storage::Bc6h,
        Transfer::Linear,
        "ktx2",
        Layout::Antipodal,
    );
    let m = probepack::pack::manifest::Manifest::read(&path).unwrap();
    assert!(m.error.as_ref().unwrap().between.is_some());
    let bin = env!("CARGO_BIN_EXE_probepack");
    let run = |args: &[&str]| std::process::Command::new(bin).args(args).output().unwrap();
    let o = run(&[
        "validate",
        ROOM,
        path.to_str().unwrap(),
        "--directions",
        "16",
    ]);
    let out = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(o.status.code(), Some(0), "{out}");
    assert!(out.contains("agree"), "{out}");
    // The shader named in the manifest, in every language.
    let spec = ShaderSpec::from_manifest(&m, &path).unwrap();
    assert_eq!(spec.entry(), "ad-rbf/bc6h/antipodal");
    for lang in Lang::ALL {
        spec.source(lang).unwrap();
    }
    // A far half removed, a size of the per-lobe layout, an unknown layout: named.
    let text = std::fs::read_to_string(&path).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["textures"][0]["size"] = serde_json::json!([18, 10, 18]);
    let e = probepack::pack::manifest::Manifest::parse(&path, v.to_string().as_bytes())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("textures[0].size") && e.contains("antipodal"),
        "{e}"
    );
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["layout"] = serde_json::json!("zigzag");
    let e = probepack::pack::manifest::Manifest::parse(&path, v.to_string().as_bytes())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("layout") && e.contains("per-lobe, antipodal"),
        "{e}"
    );
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["textures"][1]["far"] = serde_json::Value::Null;
    let e = probepack::pack::manifest::Manifest::parse(&path, v.to_string().as_bytes())
        .unwrap_err()
        .to_string();
    assert!(e.contains("textures[1].far"), "{e}");
    // Layouts that do not apply: exit 2, named.
    for (args, want) in [
        (vec!["--encoding", "sh3"], "antipodal lobes"),
        (
            vec!["--encoding", "ad-rbf", "--budget", "rel-rmse-mean=0.1"],
            "--budget",
        ),
    ] {
        let out = tmp("ap-bad");
        let mut a = vec![
            "pack",
            ROOM,
            "-o",
            out.to_str().unwrap(),
            "--texture",
            "bc6h",
        ];
        a.extend(args);
        a.extend(["--layout", "antipodal", "-q"]);
        let o = run(&a);
        assert_eq!(o.status.code(), Some(2));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(want) && err.contains("--layout"), "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn report_offers_the_antipodal_layout() {
    use probepack::report::{run, Input, Profile, ReportOptions};
    let gpu = gpu_or_skip();
    let data = Input::read(Path::new(ROOM), None, &Default::default()).unwrap();
    let opts = ReportOptions {
        encodings: vec![Encoding::from_name("ad-rbf").unwrap()],
        storages: vec![Storage::Bc6h],
        profiles: vec![Profile::Fast],
        directions: 16,
        lookup_samples: 200,
        peers: vec![],
        normalised: vec![],
        gpu_lookups: 1024,
        gpu_software: true,
        antipodal: true,
        ..Default::default()
    };
    let r = run(&data, "room", &opts).unwrap();
    let find = |st: &str| r.candidates.iter().find(|c| c.storage == st).unwrap();
    let (plain, ap) = (find("bc6h"), find("antipodal-bc6h"));
    assert_eq!(plain.gpu.texture_fetches, Some(12));
    assert_eq!(ap.gpu.texture_fetches, Some(6));
    assert_eq!((plain.textures, ap.textures), (12, 6));
    assert_eq!(ap.bytes_per_probe, plain.bytes_per_probe);
    // The same coefficients in BC6H up to the pair's shared value map: the errors
    // differ by encoder noise only.
    let (a, b) = (ap.total.rel_rmse.mean, plain.total.rel_rmse.mean);
    assert!((a - b).abs() < 0.1 * b, "{a} against {b}");
    if gpu.is_some() {
        assert!(
            ap.gpu.ns.is_some() && plain.gpu.ns.is_some(),
            "{:?}",
            ap.gpu
        );
    }
}

//! The per-probe normalised layout with its values in BC7 (intel_tex_2's ISPC kernels,
//! a dev-dependency) against `norm-bc6h`, on a volume's irradiance: the same R16F scale
//! texture, the values `n ∈ [−1, 1]` mapped to `t = (n + 1)/2` for BC7's unsigned
//! normalised channels (8-bit input, decoded by bcdec_rs), and `n = 2t − 1` back
//! (`formats/pack-layouts.md`). Errors at the probes and between them, measured as
//! `report` measures `norm-bc6h` (scale and values filtered apart).
//!
//! `cargo run --example norm_bc7 [IN.json] [ENC,ENC]` (default: fixtures/room/room.json,
//! ad-rbf,sh3).

use probepack::codec::normalised::{Normalised, Volume};
use probepack::codec::{PackOptions, Profile, RangeMap, Storage, Transfer};
use probepack::encoding::{Converter, Encoding};
use probepack::io::ProbeData;
use probepack::metrics::{compare_probes, summarize, DirectionSet, Summary};
use probepack::pack::between::{FilterSet, FilterTexture};
use std::path::Path;

const DIRECTIONS: usize = 512;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let input = args
        .get(1)
        .map_or("fixtures/room/room.json", String::as_str);
    let encs = args.get(2).map_or("ad-rbf,sh3", String::as_str);
    let loaded = probepack::io::read(Path::new(input), None, &Default::default())?;
    let data = probepack::io::canonical(loaded.data)?;
    let data = probepack::signal::to_signal(data, probepack::signal::StoredSignal::Irradiance)?;
    let ProbeData::Volume(v) = &data else {
        return Err("a volume input".into());
    };
    let dims = v.dims;
    let valid = Some(v.valid.as_slice());
    let in_enc = v.set.encoding.clone();
    let input_c = v.set.coeffs.clone();
    let n = v.valid.len();
    let set = DirectionSet::fibonacci(DIRECTIONS);
    println!(
        "| encoding | layout | B/probe | comp mean | total mean | total p95 | total max | between total mean | between total max |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for name in encs.split(',') {
        let enc: Encoding = name.parse()?;
        let mut c = vec![0.0f32; n * enc.coeffs_per_probe()];
        Converter::new(&in_enc, &enc).apply_par(&input_c, &mut c, &|_| {});
        let prep = probepack::pack::pipeline::prepare(&enc, &c, dims, valid);
        let opts = PackOptions::with_profile(Storage::Bc6h, Profile::Default, Transfer::Linear);
        let bc6 = Normalised::Bc6h.pack(&prep, dims, &opts, input)?;
        let bc7 = with_bc7_values(&bc6, &prep, dims);
        for (label, vol) in [("norm-bc6h", &bc6), ("norm-bc7", &bc7)] {
            let comp = summarize(&compare_probes(&set, &enc, &c, &enc, &vol.decoded, valid));
            let total: Summary = summarize(&compare_probes(
                &set,
                &in_enc,
                &input_c,
                &enc,
                &vol.decoded,
                valid,
            ));
            let b = vol
                .between(DIRECTIONS, &in_enc, &input_c, valid)
                .ok_or("no cell with valid corners")?;
            println!(
                "| {name} | {label} | {} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} |",
                vol.bytes_per_probe,
                comp.rel_rmse.mean,
                total.rel_rmse.mean,
                total.rel_rmse.p95,
                total.rel_rmse.max,
                b.total.rel_rmse.mean,
                b.total.rel_rmse.max
            );
        }
    }
    Ok(())
}

/// `vol`'s scale with the normalised values re-encoded in BC7 (opaque, slow settings).
fn with_bc7_values(
    vol: &Volume,
    prep: &probepack::pack::pipeline::Prepared,
    dims: [u32; 3],
) -> Volume {
    let scale = vol.scale.clone().expect("a scale layout");
    let cpp = prep.stored_cpp;
    let [w, h, d] = dims.map(|v| v as usize);
    let (pw, ph) = (w.div_ceil(4) * 4, h.div_ceil(4) * 4);
    // t = (n + 1)/2 stored, n = 2t − 1 decoded.
    let map = RangeMap {
        scale: [2.0; 3],
        bias: [-1.0; 3],
        transfer: Transfer::Linear,
    };
    let mut textures = Vec::new();
    let mut written = 0;
    for slot in &prep.slots {
        let mut raw = vec![[0.0f32; 3]; w * h * d];
        for z in 0..d {
            // RGBA8, padded to whole blocks by repeating the last texel.
            let mut rgba = vec![255u8; pw * ph * 4];
            for y in 0..ph {
                for x in 0..pw {
                    let p = x.min(w - 1) + w * (y.min(h - 1) + h * z);
                    let s = scale.at(p);
                    for (c, ch) in slot.channels.iter().enumerate() {
                        let nv = match ch {
                            Some(i) if s > 0.0 => prep.stored[p * cpp + i] / s,
                            _ => 0.0,
                        };
                        let t = ((nv + 1.0) * 0.5).clamp(0.0, 1.0);
                        rgba[4 * (x + pw * y) + c] = (t * 255.0).round() as u8;
                    }
                }
            }
            let surface = intel_tex_2::RgbaSurface {
                data: &rgba,
                width: pw as u32,
                height: ph as u32,
                stride: 4 * pw as u32,
            };
            let blocks = intel_tex_2::bc7::compress_blocks(
                &intel_tex_2::bc7::opaque_slow_settings(),
                &surface,
            );
            for (b, block) in blocks.chunks_exact(16).enumerate() {
                let mut px = [0u8; 64];
                bcdec_rs::bc7(block, &mut px, 16);
                let (x0, y0) = (4 * (b % (pw / 4)), 4 * (b / (pw / 4)));
                for j in 0..4 {
                    for i in 0..4 {
                        let (x, y) = (x0 + i, y0 + j);
                        if x < w && y < h {
                            let q = &px[4 * (4 * j + i)..];
                            raw[x + w * (y + h * z)] = [0, 1, 2].map(|c| f32::from(q[c]) / 255.0);
                        }
                    }
                }
            }
        }
        written += 1;
        textures.push(FilterTexture {
            slot: slot.clone(),
            size: dims,
            raw: Some(raw),
            constant: None,
            map,
        });
    }
    let filter = FilterSet {
        encoding: prep.encoding.clone(),
        stored_cpp: cpp,
        chroma: prep.chroma,
        textures,
    };
    let mut out = Volume {
        dims,
        scale: Some(scale),
        chroma_over_y: Vec::new(),
        textures: Vec::new(),
        stats: Default::default(),
        filter,
        decoded: Vec::new(),
        bytes_per_probe: written as f64 + probepack::codec::normalised::SCALE_BYTES,
    };
    // At a probe the filter's weight is 1 on its own texel: the decoded probe.
    out.decoded = (0..w * h * d)
        .flat_map(|p| {
            let cell = [p % w, (p / w) % h, p / (w * h)].map(|v| v as u32);
            out.coeffs_at(cell, [0.0; 3]).into_iter().map(|v| v as f32)
        })
        .collect();
    out
}
